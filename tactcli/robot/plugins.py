"""Rig and sensor plug-ins: a tapping rig from another package, in the simulator's place.

A rig plug-in is a callable (usually a `Rig` subclass) that takes the simulator's
keywords, `outline` (the object's `Outline`), `run_seed` (the run's seed, for its
run-to-run effects) and `sim` (the `SimConfig` of `--sim-profile`), plus its own
`--rig-option`s, and returns a `tactcli.robot.rig.Rig`. The public `Rig.taps_at`
checks the workspace and the taps' shape, so a plug-in implements `_taps_at` only;
its `describe()` and `sensor` name go into every file it taps for (docs/extending.md).
It is found by an entry point in the `tactcli.rigs` group or as `module:Callable`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tactcli import plugins
from tactcli.errors import UsageError
from tactcli.robot.rig import Rig
from tactcli.words import article

ENTRY_POINT_GROUP = "tactcli.rigs"


@dataclass(frozen=True)
class RigPlugin:
    """A rig plug-in chosen on the command line: its spec and options (picklable)."""

    spec: str
    options: dict[str, Any] = field(default_factory=dict)

    def make(self, **sim_keywords: Any) -> Rig:
        """The rig, built with the simulator's keywords and the plug-in's options."""
        rig = plugins.make(find(self.spec), self.spec, "--rig-plugin", self.options, **sim_keywords)
        if not isinstance(rig, Rig):
            raise UsageError(
                f"--rig-plugin {self.spec} made {article(type(rig).__name__)}, not a tactcli Rig; "
                "subclass tactcli.robot.rig.Rig (docs/extending.md)"
            )
        return rig

    def describe(self, rig: Rig) -> dict[str, Any]:
        """Its provenance: the plug-in's spec, class, version and options."""
        cls = type(rig)
        return {
            "spec": self.spec,
            "class": f"{cls.__module__}:{cls.__qualname__}",
            "version": plugins.version_of(rig),
            "options": dict(self.options),
        }


def rig_plugin_of(spec: str | None, items: list[str] | None) -> RigPlugin | None:
    """`--rig-plugin` and its `--rig-option`s, or None; options without a plug-in refused."""
    if spec is None:
        if items:
            raise UsageError("--rig-option sets a rig plug-in; add --rig-plugin or drop it")
        return None
    opts = plugins.parse_options(items or [], "--rig-option")
    find(spec)  # installed and importable, before any work
    return RigPlugin(spec, opts)


def find(spec: str) -> Any:
    """The plug-in's factory, by entry-point name or `module:Callable`; one line if not."""
    factory = plugins.find(spec, ENTRY_POINT_GROUP, "--rig-plugin")
    if not callable(factory):
        raise UsageError(f"--rig-plugin {spec} is not callable; point it at a Rig class or factory")
    return factory


def available() -> list[str]:
    """Rig plug-ins installed through the `tactcli.rigs` entry points."""
    return plugins.available(ENTRY_POINT_GROUP)


def sensor_name(rig: Rig) -> str:
    """The dataset's `sensor` attribute for a plug-in rig: its own, else its name."""
    return str(getattr(rig, "sensor", "") or f"plugin:{rig.name}")

"""Forward-model plug-ins: how another package carries the belief to the next step (eq. 12).

The built-ins (`fixed`, `adaptive`, `oracle`; forward.py, docs/forward.md) are chosen by
name. A plug-in is a class with a `name`, a `params()` dict it is recorded by, and:

- `start(n_contours, n_angles, n_positions, angle_step_deg, shift_classes)`, once per
  run before the first decision, to size any per-contour state;
- `predict(rows, belief, decided_deg, seen)` after each round of decisions, for the
  contours `rows` (indices into the run's contours): `belief` (m, n_classes) is the
  belief eq. 12 shifts (angle-major rows, class c = angle_class * n_positions +
  position_class), `decided_deg` (m,) the angles just decided and `seen` (m,) whether a
  contour has decided before. It returns P_fwd (m, n_classes), the next decision's
  prediction, rows summing to 1.

It is found by an entry point in the `tactcli.forward_models` group or as
`module:Class` (`explore --forward mypkg.turns:MyModel`).
"""

from __future__ import annotations

import inspect
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from tactcli import plugins
from tactcli.errors import UsageError
from tactcli.explore.forward import ForwardModel

F64 = NDArray[np.float64]
ENTRY_POINT_GROUP = "tactcli.forward_models"
METHODS = ("name", "params", "start", "predict")


@runtime_checkable
class ForwardPlugin(Protocol):
    """What the contour-following loop asks a forward model, decision by decision."""

    name: str

    def params(self) -> dict[str, Any]:
        """The model's own parameters, recorded in every file it writes."""
        ...

    def start(
        self,
        n_contours: int,
        n_angles: int,
        n_positions: int,
        angle_step_deg: float,
        shift_classes: int,
    ) -> None:
        """Before the first decision of a run."""
        ...

    def predict(
        self, rows: NDArray[np.int64], belief: F64, decided_deg: F64, seen: NDArray[np.bool_]
    ) -> F64:
        """P_fwd (m, n_classes) for the next decision of contours `rows`."""
        ...


def from_cli(spec: str, options: dict[str, Any]) -> ForwardModel | ForwardPlugin:
    """`--forward` and its options: a built-in's member, else the plug-in's object."""
    builtins = tuple(m.value for m in ForwardModel)
    if spec in builtins:
        if options:
            raise UsageError(f"--forward {spec} takes no --forward-option; give a plug-in")
        return ForwardModel(spec)
    cls = plugins.find(spec, ENTRY_POINT_GROUP, "--forward", builtins)
    obj = plugins.make(cls, spec, "--forward", options)
    check(obj, spec)
    return obj  # type: ignore[no-any-return]


def is_plugin(forward: object) -> bool:
    return not isinstance(forward, ForwardModel | str)


def check(obj: Any, spec: str, n_angles: int = 3, n_positions: int = 2) -> None:
    """The protocol, and a trial prediction for two small beliefs: one line if wrong."""
    if inspect.isclass(obj):
        raise UsageError(f"--forward {spec}: got a class where an object was expected")
    missing = [a for a in METHODS if not hasattr(obj, a)]
    if missing:
        raise UsageError(
            f"--forward {spec} is not a forward model: it lacks {', '.join(missing)} "
            "(docs/extending.md)"
        )
    name = obj.name
    if not isinstance(name, str) or not name or name in {m.value for m in ForwardModel}:
        raise UsageError(
            f"--forward {spec}: its name {name!r} must be a non-empty string and not a "
            "built-in's; rename it in the plug-in"
        )
    n = n_angles * n_positions
    belief = np.full((2, n), 1.0 / n)
    try:
        plugins.check_params(obj)
        obj.start(2, n_angles, n_positions, 360.0 / n_angles, 1)
        out = np.asarray(
            obj.predict(np.arange(2), belief, np.zeros(2), np.array([False, True])), dtype=float
        )
    except Exception as e:
        raise UsageError(
            f"--forward {spec}: a trial prediction failed ({type(e).__name__}: {e}); "
            "fix the plug-in (docs/extending.md)"
        ) from e
    if out.shape != (2, n) or not np.all(np.isfinite(out)) or np.any(out < 0):
        raise UsageError(
            f"--forward {spec}: predict() must return one finite, non-negative belief a "
            f"row, shape (rows, classes); got shape {out.shape}"
        )


def label(forward: ForwardModel | ForwardPlugin | str) -> str:
    """The name tables and files show."""
    return str(
        forward.value if isinstance(forward, ForwardModel) else getattr(forward, "name", forward)
    )

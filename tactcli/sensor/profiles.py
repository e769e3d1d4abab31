"""Named simulator profiles: parameter sets of `SimConfig` with a stated origin.

- `geometric`: the first contact model, calibrated on Sec. 4.1's errors alone (taps to
  a fixed depth, eq. 2 as printed); kept for comparison (docs/simulator.md).
- `ideal`: the ideal fingertip, the bound on one tap's evidence (IdealTapSimulator).
- `calibrated`: the default, the contact model with force-limited taps fitted by
  `tactcli sim calibrate` to Sec. 4.1's errors and decision times
  (tactcli/calibrate/objectives/paper-sec41.toml).

A profile can also be a file that `tactcli sim calibrate` wrote: a TOML or JSON table of
SimConfig fields (with `base`, the profile they modify).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from tactcli.errors import FormatError, UsageError
from tactcli.sensor.simulator import IdealTapSimulator, SimConfig, TapSimulator

GEOMETRIC = SimConfig(profile="geometric")
IDEAL = SimConfig(
    model="ideal",
    profile="ideal",
    sample_noise_counts=1.0,
    xy_repeatability_mm=0.02,
    z_repeatability_mm=0.0,
    jerk_probability=0.0,
    gain_spread=0.0,
    offset_spread_counts=0.0,
    run_object_offset_mm=0.0,
    run_depth_offset_mm=0.0,
    run_gain_drift=0.0,
    run_offset_drift_counts=0.0,
)
FIELDS = {f.name for f in fields(SimConfig)}
#: The file `tactcli sim calibrate tactcli/calibrate/objectives/paper-sec41.toml` wrote.
CALIBRATED_FILE = Path(__file__).with_name("calibrated.toml")


def with_values(base: SimConfig, values: dict[str, Any], where: str) -> SimConfig:
    """`base` with some fields replaced; an unknown field or a wrong type is an error."""
    unknown = sorted(set(values) - FIELDS)
    if unknown:
        raise UsageError(f"{where}: {unknown[0]!r} is not a simulator parameter")
    typed: dict[str, Any] = {}
    for k, v in values.items():
        want = type(getattr(base, k))
        if want is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if want is tuple and isinstance(v, list):
            v = tuple(float(x) for x in v)
        if not isinstance(v, want):
            raise UsageError(f"{where}: {k} must be a {want.__name__}, not {v!r}")
        typed[k] = v
    return replace(base, **typed)


def differences(cfg: SimConfig, ref: SimConfig) -> dict[str, Any]:
    """The fields (but the profile's name) where `cfg` differs from `ref`, in field order."""
    return {
        f.name: getattr(cfg, f.name)
        for f in fields(SimConfig)
        if f.name != "profile" and getattr(cfg, f.name) != getattr(ref, f.name)
    }


def _calibrated() -> SimConfig:
    data = tomllib.loads(CALIBRATED_FILE.read_text())["simulator"]
    base = data.pop("base")
    assert base == "geometric", "the calibrated profile is fitted on the geometric one"
    data["profile"] = "calibrated"
    return with_values(GEOMETRIC, data, str(CALIBRATED_FILE))


def load(name_or_path: str) -> SimConfig:
    """A named profile, or a profile file (TOML or JSON: `base` plus SimConfig fields)."""
    if name_or_path in PROFILES:
        return PROFILES[name_or_path]
    p = Path(name_or_path)
    if not p.is_file():
        raise UsageError(
            f"--sim-profile {name_or_path!r} is neither a profile ({', '.join(PROFILES)}) "
            "nor a profile file"
        )
    try:
        text = p.read_text()
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise FormatError(f"{p}: not a readable profile file ({e}); write TOML or JSON") from e
    if not isinstance(data, dict):
        raise FormatError(f"{p}: a profile file holds one table of simulator parameters")
    values = dict(data.get("simulator", data))
    base_name = str(values.pop("base", DEFAULT_PROFILE))
    if base_name not in PROFILES:
        raise FormatError(f"{p}: base {base_name!r} is not a profile ({', '.join(PROFILES)})")
    values.setdefault("profile", p.stem)
    return with_values(PROFILES[base_name], values, str(p))


CALIBRATED = _calibrated()
PROFILES: dict[str, SimConfig] = {
    "calibrated": CALIBRATED,
    "geometric": GEOMETRIC,
    "ideal": IDEAL,
}
DEFAULT_PROFILE = "calibrated"


def make_simulator(cfg: SimConfig | None = None) -> TapSimulator:
    """The simulator `cfg.model` names; None is the default profile."""
    if cfg is None:
        cfg = PROFILES[DEFAULT_PROFILE]
    if cfg.model == "ideal":
        return IdealTapSimulator(cfg)
    if cfg.model == "contact":
        return TapSimulator(cfg)
    raise ValueError(f"simulator model {cfg.model!r} is not 'contact' or 'ideal'")

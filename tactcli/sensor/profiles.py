"""Named simulator profiles: parameter sets of `SimConfig` with a stated origin.

- `geometric`: the first contact model, calibrated on Sec. 4.1's errors alone (taps to
  a fixed depth, eq. 2 as printed); kept for comparison (docs/simulator.md).
- `ideal`: the ideal fingertip, the bound on one tap's evidence (IdealTapSimulator).
- `calibrated-0.1`: tactcli 0.1.0's default, fitted on one seed pair with wide noise
  bounds, kept for comparison.
- `calibrated`: the default, the contact model with force-limited taps fitted by
  `tactcli sim calibrate` to Sec. 4.1's errors, decision times and passive/active
  position ratio over three seed pairs, with the robot's noise held to its stated
  accuracy (tactcli/calibrate/objectives/paper-sec41.toml).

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
#: The file `tactcli sim calibrate .../paper-sec41-0.1.toml` wrote (tactcli 0.1.0's default).
CALIBRATED_0_1_FILE = Path(__file__).with_name("calibrated-0.1.toml")


#: How a message names each simulator parameter's type.
_KIND_WORDS = {
    float: "a number",
    int: "a whole number",
    str: "a string",
    bool: "true or false",
    tuple: "a list of numbers",
}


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
            if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
                raise UsageError(f"{where}: {k} must be a list of numbers, not {v!r}")
            v = tuple(float(x) for x in v)
        if not isinstance(v, want):
            raise UsageError(f"{where}: {k} must be {_KIND_WORDS[want]}, not {v!r}")
        typed[k] = v
    cfg = replace(base, **typed)
    check(cfg, where)
    return cfg


MODELS = ("contact", "ideal")
PRESS_CONTROLS = ("depth", "force")
#: Fields that must be above 0: sizes, rates, stiffness, the press and its limit.
POSITIVE = (
    "surface_spacing_mm",
    "sample_rate_hz",
    "press_depth_mm",
    "max_depth_mm",
    "stiffness_counts_per_mm",
    "dielectric_mm",
    "skin_spread_mm",
    "taxel_diameter_mm",
    "ideal_scale_mm",
    "edge_length_mm",
)
#: Fields that may be 0 but not below: spreads, noise, repeatabilities, durations.
NON_NEGATIVE = (
    "descend_s",
    "press_s",
    "hold_s",
    "release_s",
    "edge_gain",
    "gain_spread",
    "offset_counts",
    "offset_spread_counts",
    "sample_noise_counts",
    "xy_repeatability_mm",
    "z_repeatability_mm",
    "jerk_counts",
    "run_object_offset_mm",
    "run_depth_offset_mm",
    "run_gain_drift",
    "run_offset_drift_counts",
    "run_yaw_deg",
    "yaw_repeatability_deg",
    "ideal_amplitude_counts",
)


def check(cfg: SimConfig, where: str) -> None:
    """One line for the first value a tap could not be simulated with, naming the field
    and its range: a NaN noise gave garbage taps, a negative one ran silently."""
    import math

    if cfg.model not in MODELS:
        raise UsageError(f"{where}: model {cfg.model!r} is not one of {', '.join(MODELS)}")
    if cfg.press_control not in PRESS_CONTROLS:
        raise UsageError(
            f"{where}: press_control {cfg.press_control!r} is not one of "
            f"{', '.join(PRESS_CONTROLS)}"
        )
    for f in fields(SimConfig):
        v = getattr(cfg, f.name)
        values = v if isinstance(v, tuple) else (v,)
        if any(isinstance(x, float) and not math.isfinite(x) for x in values):
            raise UsageError(f"{where}: {f.name} must be a finite number, not {v!r}")
    for name in POSITIVE:
        if not getattr(cfg, name) > 0:
            raise UsageError(f"{where}: {name} must be above 0, not {getattr(cfg, name)!r}")
    for name in NON_NEGATIVE:
        if getattr(cfg, name) < 0:
            raise UsageError(f"{where}: {name} must be 0 or more, not {getattr(cfg, name)!r}")
    for name in ("jerk_probability", "skin_share"):
        if not 0.0 <= getattr(cfg, name) <= 1.0:
            raise UsageError(f"{where}: {name} must be in [0, 1], not {getattr(cfg, name)!r}")
    if not 0.0 < cfg.output_max_counts <= 255.0:
        raise UsageError(
            f"{where}: output_max_counts must be in (0, 255] (the 8-bit scale), "
            f"not {cfg.output_max_counts!r}"
        )
    if cfg.n_samples < 1:
        raise UsageError(f"{where}: n_samples must be at least 1, not {cfg.n_samples}")
    if len(cfg.centre_mm) != 2:
        raise UsageError(f"{where}: centre_mm must be two numbers (x, z), not {cfg.centre_mm}")
    if cfg.press_control == "force" and cfg.max_depth_mm < cfg.press_depth_mm:
        raise UsageError(
            f"{where}: max_depth_mm {cfg.max_depth_mm:g} is below press_depth_mm "
            f"{cfg.press_depth_mm:g}; a force-limited press needs room to go deeper"
        )


def differences(cfg: SimConfig, ref: SimConfig) -> dict[str, Any]:
    """The fields (but the profile's name) where `cfg` differs from `ref`, in field order."""
    return {
        f.name: getattr(cfg, f.name)
        for f in fields(SimConfig)
        if f.name != "profile" and getattr(cfg, f.name) != getattr(ref, f.name)
    }


#: A field's unit, from how its name ends (longest first).
UNITS = (
    ("_counts_per_mm", "counts/mm"),
    ("_counts", "counts"),
    ("_mm", "mm"),
    ("_deg", "deg"),
    ("_hz", "Hz"),
    ("_s", "s"),
)


def shown(name: str, value: Any) -> str:
    """A profile value as people read it: 4 significant digits and its unit."""

    def num(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    text = (
        "(" + ", ".join(num(v) for v in value) + ")"
        if isinstance(value, tuple | list)
        else num(value)
    )
    unit = next((u for end, u in UNITS if name.endswith(end)), "")
    return f"{text} {unit}" if unit else text


def _calibrated(path: Path = CALIBRATED_FILE, name: str = "calibrated") -> SimConfig:
    data = tomllib.loads(path.read_text())["simulator"]
    base = data.pop("base")
    assert base == "geometric", "a calibrated profile is fitted on the geometric one"
    data["profile"] = name
    return with_values(GEOMETRIC, data, str(path))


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
    if not values:
        raise FormatError(f"{p}: the profile file sets no simulator parameter; add some")
    base_name = str(values.pop("base", DEFAULT_PROFILE))
    if base_name not in PROFILES:
        raise FormatError(f"{p}: base {base_name!r} is not a profile ({', '.join(PROFILES)})")
    values.setdefault("profile", p.stem)
    return with_values(PROFILES[base_name], values, str(p))


CALIBRATED = _calibrated()
#: tactcli 0.1.0's default: one seed pair, wide noise bounds, no motion step in the fit
#: (tactcli/calibrate/objectives/paper-sec41-0.1.toml wrote it; docs/simulator.md).
CALIBRATED_0_1 = _calibrated(CALIBRATED_0_1_FILE, "calibrated-0.1")
PROFILES: dict[str, SimConfig] = {
    "calibrated": CALIBRATED,
    "calibrated-0.1": CALIBRATED_0_1,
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

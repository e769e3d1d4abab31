"""The calibration objective file: what to match, with which settings, over which
parameters, with which optimiser (docs/simulator.md, "Calibration")."""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from tactcli.calibrate import sec41
from tactcli.errors import FormatError, UsageError
from tactcli.perception.likelihood import Evidence
from tactcli.sensor import profiles
from tactcli.sensor.simulator import SimConfig

KINDS = ("paper-sec41", "dataset")
METHODS = ("differential-evolution", "nelder-mead")


@dataclass(frozen=True)
class Optimiser:
    method: str = "differential-evolution"
    seed: int = 0
    maxiter: int = 10
    popsize: int = 4  # differential evolution: candidates per generation = popsize x dims
    workers: int = 2


@dataclass(frozen=True)
class Objective:
    path: Path
    kind: str
    base_name: str  # the profile the objective's [simulator] table modifies
    base: SimConfig  # the fixed parameters the search starts from
    bounds: dict[str, tuple[float, float]]  # searched parameter -> (low, high)
    optimiser: Optimiser
    seeds: tuple[int, int] = (1, 2)  # the two collection runs: train and test
    #: every (train, test) pair a candidate is measured on; the fit takes their mean
    seed_pairs: tuple[tuple[int, int], ...] = ((1, 2),)
    ratio_weight: float = 0.0  # weight of the P2/P3 position-ratio term in the loss
    trials: int = 2000
    evidence: Evidence = Evidence.taxel_sum
    epsilon: float = 0.01
    targets: sec41.Sec41 = sec41.PAPER
    dataset: Path | None = None  # kind = dataset: the recorded grid to match
    sha256: str = ""

    @property
    def start(self) -> dict[str, float]:
        """The base's values of the searched parameters (Nelder-Mead starts there)."""
        out = {}
        for k in self.bounds:
            name, i = split_name(k)
            v = getattr(self.base, name)
            out[k] = float(v if i is None else v[i])
        return out

    def candidate(self, values: dict[str, float]) -> SimConfig:
        """The simulator a candidate's searched values give (`field[i]` sets one entry
        of a tuple field, e.g. `centre_mm[0]`)."""
        plain: dict[str, object] = {}
        for k, v in values.items():
            name, i = split_name(k)
            if i is None:
                plain[name] = v
            else:
                cur = list(plain.get(name, getattr(self.base, name)))  # type: ignore[call-overload]
                cur[i] = v
                plain[name] = tuple(cur)
        return replace(self.base, **plain)  # type: ignore[arg-type]


def split_name(key: str) -> tuple[str, int | None]:
    """A searched parameter's field and, for `field[i]`, the tuple entry it sets."""
    if key.endswith("]") and "[" in key:
        name, _, rest = key.partition("[")
        try:
            return name, int(rest[:-1])
        except ValueError:
            return key, None
    return key, None


def _real_valued(base: SimConfig, key: str) -> bool:
    name, i = split_name(key)
    if name not in profiles.FIELDS:
        return False
    v = getattr(base, name)
    if i is None:
        return isinstance(v, float)
    return isinstance(v, tuple) and 0 <= i < len(v) and isinstance(v[i], float)


def _whole(t: dict[str, Any], key: str, default: int, p: Path, where: str = "") -> int:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int):
        raise FormatError(f"{p}: {where}{key} must be a whole number, not {v!r}")
    return v


def _number(t: dict[str, Any], key: str, default: float, p: Path, where: str = "") -> float:
    import math

    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise FormatError(f"{p}: {where}{key} must be a finite number, not {v!r}")
    return float(v)


def _table(data: dict[str, Any], name: str, p: Path) -> dict[str, Any]:
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise FormatError(f"{p}: [{name}] must be a table")
    return t


def load(path: str | Path) -> Objective:
    """Read and check an objective file; every problem is one line naming the field."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"objective file {p} does not exist; give a .toml objective")
    try:
        raw = p.read_bytes()
        data = tomllib.loads(raw.decode())
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise FormatError(f"{p}: not valid TOML ({e})") from e
    obj = _table(data, "objective", p)
    kind = str(obj.get("kind", "paper-sec41"))
    if kind not in KINDS:
        raise FormatError(f"{p}: objective kind {kind!r} is not one of {', '.join(KINDS)}")
    sim = dict(_table(data, "simulator", p))
    base_name = str(sim.pop("base", profiles.DEFAULT_PROFILE))
    if base_name not in profiles.PROFILES:
        raise FormatError(
            f"{p}: base {base_name!r} is not a profile ({', '.join(profiles.PROFILES)})"
        )
    base = profiles.with_values(profiles.PROFILES[base_name], sim, f"{p} [simulator]")
    bounds: dict[str, tuple[float, float]] = {}
    for name, b in _table(data, "search", p).items():
        if not _real_valued(base, name):
            raise FormatError(
                f"{p}: [search] {name} is not a real-valued simulator parameter "
                "(name a float field, or one entry of a tuple field as centre_mm[0])"
            )
        ok = isinstance(b, list) and len(b) == 2 and all(isinstance(v, int | float) for v in b)
        if not ok or not float(b[0]) < float(b[1]):
            raise FormatError(f"{p}: [search] {name} must be [low, high] with low < high")
        bounds[name] = (float(b[0]), float(b[1]))
    if not bounds:
        raise FormatError(f"{p}: [search] names no parameter; add e.g. edge_gain = [0.5, 8.0]")
    opt = _table(data, "optimiser", p)
    unknown = sorted(set(opt) - {"method", "seed", "maxiter", "popsize", "workers"})
    if unknown:
        raise FormatError(f"{p}: [optimiser] has no field {unknown[0]!r}")
    d = Optimiser()
    o = Optimiser(
        method=str(opt.get("method", d.method)),
        seed=_whole(opt, "seed", d.seed, p, "[optimiser] "),
        maxiter=_whole(opt, "maxiter", d.maxiter, p, "[optimiser] "),
        popsize=_whole(opt, "popsize", d.popsize, p, "[optimiser] "),
        workers=_whole(opt, "workers", d.workers, p, "[optimiser] "),
    )
    if o.seed < 0:
        raise FormatError(f"{p}: [optimiser] seed must be 0 or more")
    if o.method not in METHODS:
        raise FormatError(f"{p}: optimiser method {o.method!r} is not one of {', '.join(METHODS)}")
    if o.maxiter < 1 or o.popsize < 1 or o.workers < 1:
        raise FormatError(f"{p}: [optimiser] maxiter, popsize and workers must be at least 1")
    from tactcli.scale.executor import max_processes

    if o.workers > max_processes():
        raise FormatError(
            f"{p}: [optimiser] workers = {o.workers} is more processes than this machine "
            f"runs usefully; give {max_processes()} or fewer"
        )
    if "seeds" in obj and "seed_pairs" in obj:
        raise FormatError(f"{p}: give seeds (one pair) or seed_pairs, not both")
    pairs = obj.get("seed_pairs", [obj.get("seeds", [1, 2])])
    if not (isinstance(pairs, list) and pairs):
        raise FormatError(f"{p}: seed_pairs must be a list of [train, test] run seeds")
    for seeds in pairs:
        ok = isinstance(seeds, list) and len(seeds) == 2
        if not (ok and all(isinstance(s, int) for s in seeds)):
            raise FormatError(f"{p}: seeds must be two run seeds, [train, test]")
        if seeds[0] == seeds[1]:
            raise FormatError(f"{p}: the train and test seeds must differ, as two collection runs")
    if len({s for pair in pairs for s in pair}) < 2 * len(pairs):
        raise FormatError(f"{p}: seed_pairs must be independent: no seed in two pairs")
    ratio_weight = _number(obj, "ratio_weight", 0.0, p)
    if ratio_weight < 0:
        raise FormatError(f"{p}: ratio_weight must be 0 or more")
    seeds = pairs[0]
    if any(s < 0 for pair in pairs for s in pair):
        raise FormatError(f"{p}: run seeds must be 0 or more")
    trials = _whole(obj, "trials", 2000, p)
    if trials < 1:
        raise FormatError(f"{p}: trials must be at least 1")
    try:
        evidence = Evidence(str(obj.get("evidence", Evidence.taxel_sum.value)))
    except ValueError as e:
        raise FormatError(f"{p}: evidence must be one of mean, taxel-sum, sum") from e
    epsilon = _number(obj, "epsilon", 0.01, p)
    if not 0 < epsilon < 1:
        raise FormatError(f"{p}: epsilon must be in (0, 1), the histogram's additive floor")
    targets = sec41.PAPER
    t = _table(data, "targets", p)
    if t:
        unknown = sorted(set(t) - set(sec41.PAPER.to_dict()))
        if unknown:
            raise FormatError(f"{p}: [targets] has no field {unknown[0]!r}")
        targets = replace(sec41.PAPER, **{k: _number(t, k, 0.0, p, "[targets] ") for k in t})
        if any(not v > 0 for k, v in targets.to_dict().items() if k in t and k != "p1_class_mm"):
            raise FormatError(f"{p}: [targets] must be positive numbers")
    dataset = None
    if kind == "dataset":
        if "dataset" not in obj:
            raise FormatError(f"{p}: kind = dataset needs dataset = 'path/to/recorded.h5'")
        dataset = (p.parent / str(obj["dataset"])).resolve()
        if not dataset.is_file():
            raise UsageError(f"{p}: dataset {dataset} does not exist")
    objective = Objective(
        path=p,
        kind=kind,
        base_name=base_name,
        base=base,
        bounds=bounds,
        optimiser=o,
        seeds=(int(seeds[0]), int(seeds[1])),
        seed_pairs=tuple((int(a), int(b)) for a, b in pairs),
        ratio_weight=ratio_weight,
        trials=trials,
        evidence=evidence,
        epsilon=epsilon,
        targets=targets,
        dataset=dataset,
        sha256=hashlib.sha256(raw).hexdigest(),
    )
    for end, pick in (("low", 0), ("high", 1)):  # both corners of the search simulate
        corner = {k: b[pick] for k, b in bounds.items()}
        try:
            profiles.check(objective.candidate(corner), f"{p} [search], every {end} bound")
        except UsageError as e:
            raise FormatError(str(e)) from None
    return objective

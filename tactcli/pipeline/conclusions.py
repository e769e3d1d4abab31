"""The paper's qualitative conclusions, each checked against the study's result files.

The paper ends its results with six claims (active beats passive, ..., the weighted prior
at alpha = 1 decides from the prior alone). REPORT.md states for each whether it holds
on this run and the numbers that decide it, so a reader need not infer it from the
headline table. The tests are written out here, one function each, so that what
"holds" means is visible and tested; every number is read from the result files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tactcli.formats import exploration
from tactcli.formats.evaluation import EvaluationFile
from tactcli.words import count

HOLDS, PARTLY, FAILS = "holds", "partly", "does not hold"
WIDE_MARGIN = 2.0  # "by a wide margin": the passive error at least this many times the active
CENTRE_FRACTION = 1 / 3  # "near the centre": within the middle third of the position range


@dataclass(frozen=True)
class Conclusion:
    claim: str
    verdict: str  # HOLDS, PARTLY or FAILS
    evidence: str


def run_summary(path: Path) -> dict[str, Any]:
    """One exploration run's settings, outcome and contour-averaged errors (contour 0)."""
    attrs, g = exploration.read(path)
    opts = json.loads(attrs["options_json"])
    m = g["metrics"]
    k = int(g["runs"]["n_decisions"][0])
    return {
        "shape": attrs.get("shape"),
        "strategy": opts["strategy"],
        "alpha": opts["alpha"],
        "threshold": opts["threshold"],
        "active": not opts["passive"],
        "closed": bool(m["closed"][0]),
        "angle": float(m["angle_error_deg"][0]),
        "position": float(m["position_error_mm"][0]),
        "taps": float(m["taps_per_decision"][0]),
        "decision_taps": np.asarray(g["runs"]["taps"][0, :k]),
        "decision_belief": np.asarray(g["runs"]["belief"][0, :k]),
        "lost": _lost_reasons(attrs.get("lost_reasons"))[0],
    }


def _lost_reasons(value: Any) -> list[str]:
    """Each contour's reason for ending unclosed: a list in the file (JSON text in files
    written by earlier tactcli versions)."""
    if isinstance(value, str):
        return list(json.loads(value))
    return list(value) if value is not None and len(value) else [""]


def wide_margin(passive: float, active: float) -> bool:
    """Active perception beats passive by a wide margin (WIDE_MARGIN times or more)."""
    return bool(passive >= WIDE_MARGIN * active)


def near_centre(best_mm: float, positions_mm: np.ndarray) -> bool:
    """A position lies within the middle CENTRE_FRACTION of the recorded range."""
    lo, hi = float(np.min(positions_mm)), float(np.max(positions_mm))
    half = 0.5 * CENTRE_FRACTION * (hi - lo)
    return bool(abs(best_mm - 0.5 * (lo + hi)) <= half)


def improves(best: float, best_se: float, base: float, base_se: float) -> bool:
    """`best` is below `base` by more than two standard errors of the difference."""
    return bool(base - best > 2.0 * float(np.hypot(best_se, base_se)))


def prior_alone(decision_taps: np.ndarray) -> bool:
    """Every decision after the first took no tap: it was decided from the prior (eq. 11)."""
    return bool(len(decision_taps) > 1 and np.all(decision_taps[1:] == 0))


def best_over_alpha(table: dict[str, np.ndarray]) -> tuple[int, int]:
    """A strategy's best sweep cell (alpha index, threshold index) by angle error, over
    alpha > 0 (its alpha = 0 row is the strategy-free active loop)."""
    err = np.where(table["alphas"][:, None] > 0, table["angle_error_deg"], np.inf)
    i, j = np.unravel_index(np.nanargmin(err), err.shape)
    return int(i), int(j)


def _verdict(parts: list[bool]) -> str:
    """HOLDS when every part of a claim holds, PARTLY when some do."""
    return HOLDS if parts and all(parts) else PARTLY if any(parts) else FAILS


def _active_beats_passive(ev: EvaluationFile, sweep: dict[str, Any] | None) -> Conclusion:
    p = float(np.min(ev.modes["passive"].summary["angle_error_deg"]))
    a = float(np.min(ev.modes["active"].summary["angle_error_deg"]))
    parts = [f"evaluate {p:.1f}° passive against {a:.1f}° active ({p / a:.2f}x)"]
    ok = [wide_margin(p, a)]
    if sweep is not None:
        cp = float(np.nanmin(sweep["sweep/passive"]["angle_error_deg"]))
        ca = float(np.nanmin(sweep["sweep/active"]["angle_error_deg"]))
        parts.append(f"replayed contours {cp:.1f}° against {ca:.1f}° ({cp / ca:.2f}x)")
        ok.append(wide_margin(cp, ca))
    return Conclusion(
        "active beats passive by a wide margin",
        _verdict(ok),
        "best angle errors: " + "; ".join(parts) + f" (a wide margin: {WIDE_MARGIN:.2f}x or more)",
    )


def _best_near_centre(ev: EvaluationFile) -> Conclusion:
    per_pos, _ = ev.modes["passive"].angle_error_by_position(0.5)
    pos = ev.class_position_mm
    j = int(np.argmin(per_pos))
    ends = f"{per_pos[0]:.0f}° and {per_pos[-1]:.0f}° at the ends"
    return Conclusion(
        "perception is best near the sensor centre",
        HOLDS if near_centre(float(pos[j]), pos) else FAILS,
        f"passive angle error is lowest at position class {pos[j]:+g} mm ({per_pos[j]:.1f}°; "
        f"{ends}), range {pos.min():+g} to {pos.max():+g} mm (near: its middle third)",
    )


def _needs_active_and_high(runs: list[dict[str, Any]]) -> Conclusion | None:
    passive = [r for r in runs if not r["active"]]
    active = [r for r in runs if r["active"]]
    if not passive or not active:
        return None
    high = max(r["threshold"] for r in active)
    low = min(r["threshold"] for r in active)
    needs_active = not any(r["closed"] for r in passive) and any(
        r["closed"] for r in active if r["threshold"] == high
    )
    needs_high = low < high and not any(r["closed"] for r in active if r["threshold"] == low)
    outcome = "; ".join(
        f"{'active' if r['active'] else 'passive'} θ {r['threshold']:g} "
        f"{'completes' if r['closed'] else 'fails'}"
        for r in runs
    )
    return Conclusion(
        "contour following needs active perception and a high threshold",
        _verdict([needs_active, needs_high]),
        f"live circle: {outcome}",
    )


def _strategies_improve(sweep: dict[str, Any]) -> Conclusion:
    parts, ok = [], []
    for name in ("weighted-prior", "weighted-posterior"):
        s = sweep[f"sweep/{name}"]
        err, se = s["angle_error_deg"], s["angle_error_deg_se"]
        zero = s["alphas"] == 0
        if not zero.any() or zero.all():
            continue
        i0 = np.unravel_index(np.nanargmin(np.where(zero[:, None], err, np.inf)), err.shape)
        i1 = best_over_alpha(s)
        ok.append(improves(err[i1], se[i1], err[i0], se[i0]))
        parts.append(
            f"{name} {err[i1]:.1f} ± {se[i1]:.2f}° (α {s['alphas'][i1[0]]:g}) against "
            f"{err[i0]:.1f} ± {se[i0]:.2f}° at α 0"
        )
    return Conclusion(
        "both strategies improve on α = 0",
        _verdict(ok),
        "best angle errors over the sweep: " + "; ".join(parts) + " (by more than 2 SE)",
    )


def _posterior_best(sweep: dict[str, Any]) -> Conclusion:
    best = {}
    for name in ("weighted-prior", "weighted-posterior"):
        s = sweep[f"sweep/{name}"]
        i = best_over_alpha(s)
        err, pos, taps = (
            s[k][i] for k in ("angle_error_deg", "position_error_mm", "taps_per_decision")
        )
        best[name] = (float(err), float(pos), float(taps))
    wpost, wprior = best["weighted-posterior"], best["weighted-prior"]
    return Conclusion(
        "the weighted posterior is best overall",
        HOLDS if wpost[0] < wprior[0] else FAILS,
        "best angle errors over α > 0: weighted posterior "
        f"{wpost[0]:.1f}° / {wpost[1]:.2f} mm ({wpost[2]:.1f} taps), weighted prior "
        f"{wprior[0]:.1f}° / {wprior[1]:.2f} mm ({wprior[2]:.1f} taps)",
    )


def _prior_alone(runs: list[dict[str, Any]]) -> Conclusion | None:
    ones = [r for r in runs if r["strategy"] == "weighted-prior" and r["alpha"] == 1]
    if not ones:
        return None
    r = ones[0]
    taps, belief = r["decision_taps"], r["decision_belief"]
    if len(taps) == 0:
        return None
    later = taps[1:]
    first = count(int(taps[0]), "tap")
    return Conclusion(
        "weighted prior with α = 1 decides from the prior alone after the first decision",
        HOLDS if prior_alone(taps) else FAILS,
        f"live circle, θ {r['threshold']:g}: the first decision took {first} "
        f"(belief {belief[0]:.2f}), the other {len(later)} decisions {int(later.sum())} taps "
        "in all",
    )


def check(
    ev: EvaluationFile | None,
    sweep: dict[str, Any] | None,
    live: dict[str, list[dict[str, Any]]],
) -> list[Conclusion]:
    """The conclusions a study's results can test: its evaluation, its sweep's tables and
    its live runs (`run_summary`s under the report's keys, e.g. "live_circle"). A study
    without, say, a sweep leaves out the claims that need one."""
    out: list[Conclusion | None] = []
    if ev is not None:
        out += [_active_beats_passive(ev, sweep), _best_near_centre(ev)]
    if live.get("live_circle"):
        out.append(_needs_active_and_high(live["live_circle"]))
    if sweep is not None:
        out += [_strategies_improve(sweep), _posterior_best(sweep)]
    if live.get("live_strategies"):
        out.append(_prior_alone(live["live_strategies"]))
    return [c for c in out if c is not None]


def section(conclusions: list[Conclusion]) -> list[str]:
    """REPORT.md's table of the paper's qualitative conclusions."""
    if not conclusions:
        return []
    lines = [
        "## The paper's qualitative conclusions",
        "",
        "| conclusion (paper) | on this run | the numbers |",
        "|---|---|---|",
    ]
    lines += [f"| {c.claim} | {c.verdict} | {c.evidence} |" for c in conclusions]
    held = sum(c.verdict == HOLDS for c in conclusions)
    lines += ["", f"{held} of {len(conclusions)} hold on this run.", ""]
    return lines

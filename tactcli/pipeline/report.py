"""reports/REPORT.md: every headline figure of the paper beside tactcli's measurement.

The paper's values are those of its Secs. 4.1-4.3 (the project's paper-results notes);
every measured value is read from the result files, never recomputed.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from tactcli import __version__, paper
from tactcli.calibrate import sec41
from tactcli.formats import evaluation, exploration
from tactcli.formats.common import atomic_text
from tactcli.pipeline import conclusions
from tactcli.pipeline.conclusions import run_summary
from tactcli.pipeline.runner import StageResult, read_lock
from tactcli.pipeline.spec import Study

#: Numbers behind the headline rows, for their verdicts: a tuple of values in PAPER's
#: order, or for a qualitative row whether it holds.
Values = dict[str, tuple[float, ...] | bool]

#: The paper's counts: Monte Carlo trials per threshold and contours per sweep cell.
PAPER_TRIALS, PAPER_CONTOURS = 10_000, 5_000


def small_counts_banner(
    ev: evaluation.EvaluationFile | None, sweep_attrs: dict[str, Any] | None
) -> list[str]:
    """A warning above the headline table when the study's counts are far below the
    paper's, so its numbers show the pipeline working rather than what it measures."""
    parts = []
    if ev is not None:
        trials = int(json.loads(str(ev.attrs.get("options_json", "{}"))).get("trials", 0))
        if 0 < trials < PAPER_TRIALS / 10:
            parts.append(f"{trials:,} trials a threshold (the paper: {PAPER_TRIALS:,})")
    if sweep_attrs is not None:
        contours = int(json.loads(str(sweep_attrs["options_json"])).get("contours", 0))
        if 0 < contours < PAPER_CONTOURS / 10:
            parts.append(f"{contours:,} contours a sweep cell (the paper: {PAPER_CONTOURS:,})")
    if not parts:
        return []
    return [
        f"> **Counts too small to judge.** This study runs {' and '.join(parts)}: its "
        "numbers show that the pipeline works, not what the method achieves; "
        "`make reproduce` runs the full study.",
        "",
    ]


PAPER = {
    "P1": ("passive, best position class: angle error", "3.7°"),
    "P2": ("passive, all positions, best over thresholds: angle / position", "12.2° / 0.8 mm"),
    "P3": ("active (fixation), best over thresholds: angle / position", "3.3° / 0.2 mm"),
    "P4": ("active: taps to get close to the minimum errors", "~5"),
    "P5": ("contour following, replayed circle, passive: angle / position", "~27° / ~6 mm"),
    "P6": ("contour following, replayed circle, active: angle / position", "~4° / ~0.2 mm"),
    "P7": ("weighted prior, best: angle / position (taps)", "2.6° / 0.15 mm (just above 1 tap)"),
    "P8": ("weighted posterior, best: angle / position (taps)", "1.4° / 0.04 mm (2-3 taps)"),
    "P9": (
        "live circle: passive θ 0.2, 0.9 and active θ 0.2 fail; active θ 0.9 completes",
        "qualitative",
    ),
    "P10": ("live 2 cm, 4 cm circles and tape holder traced at θ 0.85", "qualitative"),
    "P11": ("live strategies, α ∈ {0, 0.7, 1}: best angle error for both", "1.98°"),
}


#: The paper's numbers behind PAPER's text (deg, then mm, or taps), for the verdicts.
PAPER_VALUES: dict[str, tuple[float, ...]] = {
    "P1": (3.7,),
    "P2": (12.2, 0.8),
    "P3": (3.3, 0.2),
    "P4": (5.0,),
    "P5": (27.0, 6.0),
    "P6": (4.0, 0.2),
    "P7": (2.6, 0.15),
    "P8": (1.4, 0.04),
    "P11": (1.98,),
}
#: A number is "close" within this factor of the paper's either way. The paper states
#: no spread for its figures, so the band is tactcli's own, and said so in the report.
CLOSE_FACTOR = 1.5


def verdict(key: str, got: tuple[float, ...] | bool | None, bold: bool = True) -> str:
    """The verdict column: `close` when every number is within CLOSE_FACTOR of the
    paper's; otherwise `differs`, with each ratio and which way it differs (errors: lower
    is better; P4's taps: fewer is faster). For P9 and P10, whether the pattern the paper
    describes holds. `bold=False` under the small-counts banner, where nothing is judged."""
    if got is None:
        return "-"
    mark = "**" if bold else ""
    if isinstance(got, bool):
        return "holds" if got else f"{mark}differs{mark}"
    ratios = [g / p for g, p in zip(got, PAPER_VALUES[key], strict=True)]
    text = " / ".join(f"{r:.2g}×" for r in ratios)
    if all(1 / CLOSE_FACTOR <= r <= CLOSE_FACTOR for r in ratios):
        return f"close ({text})"
    better, worse = ("fewer taps", "more taps") if key == "P4" else ("better", "worse")
    ways = [
        f"{r:.2g}× ({better if r < 1 / CLOSE_FACTOR else worse})"
        for r in ratios
        if not 1 / CLOSE_FACTOR <= r <= CLOSE_FACTOR
    ]
    return f"{mark}differs{mark}: {', '.join(ways)} the paper's; all {text}"


def _evaluation_rows(ev: evaluation.EvaluationFile, values: Values) -> dict[str, str]:
    p, a = ev.modes["passive"], ev.modes["active"]
    # Pooled as the ring figure is: one threshold leaves too few trials per class.
    per_pos, trials = p.angle_error_by_position(0.5)
    ths = p.pooled_angle_error(0.5)[2]
    j = int(np.argmin(per_pos))
    pos = ev.class_position_mm
    rows = {
        "P1": f"{per_pos[j]:.1f}° (position class {pos[j]:+g} mm; θ {ths.min():g}-"
        f"{ths.max():g} pooled, {int(trials[j])} trials)"
    }
    values["P1"] = (float(per_pos[j]),)
    for key, res in (("P2", p), ("P3", a)):
        s = res.summary
        i, k = int(np.argmin(s["angle_error_deg"])), int(np.argmin(s["position_error_mm"]))
        rows[key] = (
            f"{s['angle_error_deg'][i]:.1f}° / {s['position_error_mm'][k]:.2f} mm "
            f"(θ {res.thresholds[i]:g} / {res.thresholds[k]:g})"
        )
        values[key] = (float(s["angle_error_deg"][i]), float(s["position_error_mm"][k]))
    s = a.summary
    got = sec41.statistics(ev)
    i = int(np.flatnonzero(a.thresholds == got.p4_threshold)[0])
    values["P4"] = (float(got.p4_taps),)
    rows["P4"] = (
        f"{got.p4_taps:.1f} taps: the lowest θ within 25 % of the minimum angle error "
        f"({s['angle_error_deg'][i]:.1f}° at θ {got.p4_threshold:g}; "
        f"{100 * s['capped_fraction'][-1]:.0f} % of θ {a.thresholds[-1]:g} trials "
        "hit the tap cap)"
    )
    rows["fixation"] = f"{ev.fixation_mm:+g} mm (class {ev.fixation_class})"
    return rows


def _pct(got: float, want: float) -> str:
    return f"{100 * (got / want - 1):+.0f} %"


def sec41_section(ev: evaluation.EvaluationFile, variants: list[dict[str, str]]) -> list[str]:
    """The Sec. 4.1 targets the simulator was fitted to, met or not, and the same figures
    for the other profiles and normalisations the study ran (docs/simulator.md)."""
    got = sec41.statistics(ev)
    ok = sec41.verdicts(got)
    tol = f"±{100 * sec41.TOLERANCE:.0f} %"
    mark = {True: "met", False: "**not met**"}
    pa = sec41.PAPER
    rows = [
        (
            "P1 passive, best class: angle",
            f"{pa.p1_angle_deg:g}° {tol}",
            f"{got.p1_angle_deg:.1f}° ({_pct(got.p1_angle_deg, pa.p1_angle_deg)})",
            "p1_angle_deg",
        ),
        (
            "P1 its position class",
            f"within {sec41.P1_CLASS_WITHIN_MM:g} mm of 0",
            f"{got.p1_class_mm:+.1f} mm",
            "p1_class_mm",
        ),
        (
            "P2 passive, all classes: angle",
            f"{pa.p2_angle_deg:g}° {tol}",
            f"{got.p2_angle_deg:.1f}° ({_pct(got.p2_angle_deg, pa.p2_angle_deg)})",
            "p2_angle_deg",
        ),
        (
            "P2 position",
            f"{pa.p2_position_mm:g} mm {tol}",
            f"{got.p2_position_mm:.2f} mm ({_pct(got.p2_position_mm, pa.p2_position_mm)})",
            "p2_position_mm",
        ),
        (
            "P3 active: angle",
            f"{pa.p3_angle_deg:g}° {tol}",
            f"{got.p3_angle_deg:.1f}° ({_pct(got.p3_angle_deg, pa.p3_angle_deg)})",
            "p3_angle_deg",
        ),
        (
            "P3 position",
            f"{pa.p3_position_mm:g} mm {tol}",
            f"{got.p3_position_mm:.2f} mm ({_pct(got.p3_position_mm, pa.p3_position_mm)})",
            "p3_position_mm",
        ),
        (
            "P4 active: taps near the minimum",
            f"<= {pa.p4_taps:g} taps",
            f"{got.p4_taps:.1f} (θ {got.p4_threshold:g})",
            "p4_taps",
        ),
        (
            "P2 / P3 position: what active perception buys",
            f"{pa.position_ratio:g} (at least {sec41.RATIO_AT_LEAST:g})",
            f"{got.position_ratio:.2f}",
            "position_ratio",
        ),
    ]
    met = sum(ok.values())
    lines = [
        "## The simulator against Sec. 4.1 (the evidence it was fitted to)",
        "",
        f"{met} of {len(ok)} targets met (tactcli/calibrate/sec41.py defines each).",
        "",
        "| target | paper | tactcli | verdict |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {mark[ok[k]]} |" for a, b, c, k in rows]
    lines.append("")
    present = [v for v in variants if Path(v["evaluation"]).exists()]
    if present:
        lines += [
            "The same figures for the other simulator profiles and eq. 2's normalisations "
            "(docs/simulator.md, docs/evidence.md):",
            "",
            "| profile / evidence | P1 | P2 | P3 | P4 (θ) | passive taps at θ 0.2 | targets met |",
            "|---|---|---|---|---|---|---|",
        ]
        for v in present:
            e = evaluation.read(Path(v["evaluation"]))
            g = sec41.statistics(e)
            p = e.modes["passive"]
            j = np.flatnonzero(np.isclose(p.thresholds, 0.2))
            taps = f"{p.summary['decision_taps'][j[0]]:.1f}" if j.size else "-"
            lines.append(
                f"| {v['label']} | {g.p1_angle_deg:.1f}° ({g.p1_class_mm:+.1f} mm) | "
                f"{g.p2_angle_deg:.1f}° / {g.p2_position_mm:.2f} mm | "
                f"{g.p3_angle_deg:.1f}° / {g.p3_position_mm:.2f} mm | "
                f"{g.p4_taps:.1f} ({g.p4_threshold:g}) | {taps} | "
                f"{sum(sec41.verdicts(g).values())} of {len(sec41.verdicts(g))} |"
            )
        lines += [
            "",
            "What moved: geometric / mean was tactcli's default before the calibrated "
            'profile and the taxel-sum normalisation; docs/simulator.md ("What moved") '
            "sets that default's contour-following figures (P5-P11) beside these.",
            "",
        ]
    return lines


def seed_pairs_section(pairs: list[dict[str, str]]) -> list[str]:
    """Sec. 4.1 on each independent (train, test) seed pair the study ran, with the
    mean and the spread across them: how much of each figure is one draw of the runs'
    placement (docs/simulator.md, "Seed pairs")."""
    present = [p for p in pairs if Path(p["evaluation"]).exists()]
    if len(present) < 2:
        return []
    got = [sec41.statistics(evaluation.read(Path(p["evaluation"]))) for p in present]
    mean, sd = sec41.mean_and_spread(got)
    ok = sec41.verdicts(mean)
    pa = sec41.PAPER
    rows = [
        ("P1 angle (°)", "p1_angle_deg", f"{pa.p1_angle_deg:g}", "{:.2f}"),
        ("P1 class (mm)", "p1_class_mm", f"within {sec41.P1_CLASS_WITHIN_MM:g}", "{:+.1f}"),
        ("P2 angle (°)", "p2_angle_deg", f"{pa.p2_angle_deg:g}", "{:.1f}"),
        ("P2 position (mm)", "p2_position_mm", f"{pa.p2_position_mm:g}", "{:.2f}"),
        ("P3 angle (°)", "p3_angle_deg", f"{pa.p3_angle_deg:g}", "{:.2f}"),
        ("P3 position (mm)", "p3_position_mm", f"{pa.p3_position_mm:g}", "{:.2f}"),
        ("P4 taps", "p4_taps", f"<= {pa.p4_taps:g}", "{:.1f}"),
        ("P2 / P3 position", "position_ratio", f"{pa.position_ratio:g} (>= 2.5)", "{:.2f}"),
    ]
    lines = [
        "## Sec. 4.1 over independent seed pairs",
        "",
        "The same default simulator and evaluation on each (train, test) pair of collection "
        "runs; the verdict is taken at the mean over the pairs.",
        "",
        "| figure | paper | "
        + " | ".join(f"seeds {p['label']}" for p in present)
        + " | mean ± SD | verdict |",
        "|---|---|" + "---|" * len(present) + "---|---|",
    ]
    for name, key, paper_text, fmt in rows:
        each = " | ".join(fmt.format(getattr(g, key)) for g in got)
        m, d = getattr(mean, key), sd[key]
        verdict = "met" if ok[key] else "**not met**"
        lines.append(
            f"| {name} | {paper_text} | {each} | {fmt.format(m)} ± {abs(d):.2f} | {verdict} |"
        )
    lines += ["", f"{sum(ok.values())} of {len(ok)} targets met at the mean.", ""]
    return lines


def model_line(path: Path) -> str:
    """Which simulator profile and eq. 2 normalisation the study's model was made with."""
    from tactcli.formats import model
    from tactcli.formats.common import attr_str, open_h5

    with open_h5(path, model.FORMAT, model.VERSION) as f:  # the attributes, not the tables
        sim = json.loads(attr_str(f, "simulator_json", "{}") or "{}")
        evidence = attr_str(f, "evidence", "mean")
    prof = sim.get("profile", "not recorded") if sim else "none (not simulated)"
    return (
        f"Simulator profile: **{prof}**; eq. 2's normalisation: **{evidence}** "
        f"(model `{path}`; docs/simulator.md, docs/evidence.md)."
    )


def _sweep_rows(
    attrs: dict[str, Any], g: dict[str, dict[str, np.ndarray]], values: Values
) -> dict[str, str]:
    contours = json.loads(attrs["options_json"]).get("contours", "?")
    seconds = attrs.get("sweep_seconds")
    rows = {}
    for key, mode in (("P5", "passive"), ("P6", "active")):
        s = g[f"sweep/{mode}"]
        best = float(np.nanmin(s["angle_error_deg"])), float(np.nanmin(s["position_error_mm"]))
        rows[key] = f"{best[0]:.1f}° / {best[1]:.2f} mm"
        values[key] = best
    for key, name in (("P7", "weighted-prior"), ("P8", "weighted-posterior")):
        s = g[f"sweep/{name}"]
        i, j = conclusions.best_over_alpha(s)
        values[key] = (float(s["angle_error_deg"][i, j]), float(s["position_error_mm"][i, j]))
        rows[key] = (
            f"{s['angle_error_deg'][i, j]:.1f}° / {s['position_error_mm'][i, j]:.2f} mm "
            f"({s['taps_per_decision'][i, j]:.1f} taps; α {s['alphas'][i]:g}, "
            f"θ {s['thresholds'][j]:g})"
        )
    drift = []
    for mode in ("passive", "active"):
        s = g[f"sweep/{mode}"]
        if "offset_error_mm" not in s:
            continue  # a sweep written before tactcli recorded the drift
        j = int(np.nanargmin(s["position_error_mm"][0]))
        drift.append(
            f"{mode} {s['position_error_mm'][0, j]:.2f} mm against the classes, "
            f"{s['offset_error_mm'][0, j]:.2f} mm against the true offset, "
            f"{s['clamped_fraction'][0, j]:.0%} of decisions beyond the data range "
            f"(θ {s['thresholds'][j]:g})"
        )
    if drift:
        rows["drift"] = "; ".join(drift)
    n_a = len(g["sweep/weighted-prior"]["alphas"])
    n_t = len(g["sweep/passive"]["thresholds"])
    rows["sweep_grid"] = f"{n_a} α x {n_t} θ x {contours} contours per cell"
    if seconds is not None:
        rows["sweep_grid"] += f", {float(seconds):.0f} s"
    return rows


BUILTIN_SWEEPS = ("passive", "active", "weighted-prior", "weighted-posterior")


def plugin_section(
    sweep: tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]] | None,
    live_files: list[str],
) -> list[str]:
    """Plug-in strategies beside the paper's: their best sweep cell next to each built-in
    strategy's (the same starts and tap draws), and their live runs."""
    from tactcli.pipeline.conclusions import best_over_alpha, run_summary

    rows = []
    if sweep is not None:
        g = sweep[1]
        groups = [k.removeprefix("sweep/") for k in g if k.startswith("sweep/")]
        plugins = [k for k in groups if k not in BUILTIN_SWEEPS]
        for name in ["weighted-prior", "weighted-posterior", *plugins] if plugins else []:
            t = g[f"sweep/{name}"]
            i, j = best_over_alpha(t)
            rows.append(
                f"| {name} | replay sweep, best over α > 0 | {t['angle_error_deg'][i, j]:.2f}° | "
                f"{t['position_error_mm'][i, j]:.2f} mm | {t['taps_per_decision'][i, j]:.2f} | "
                f"α {t['alphas'][i]:g}, θ {t['thresholds'][j]:g} |"
            )
    for f in live_files:
        r = run_summary(Path(f))
        closed = "closed" if r["closed"] else f"not closed ({r['lost']})"
        rows.append(
            f"| {r['strategy']} | live, {r['shape']}, {closed} | {r['angle']:.2f}° | "
            f"{r['position']:.2f} mm | {r['taps']:.2f} | α {r['alpha']:g}, "
            f"θ {r['threshold']:g} |"
        )
    if not rows:
        return []
    return [
        "## Plug-in strategies",
        "",
        "Strategies from plug-ins (docs/extending.md) beside the paper's, on the same "
        "starts and tap draws: the sweep's cells are paired contour by contour.",
        "",
        "| strategy | where | angle error | position error | taps/decision | cell |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def benchmark_section(path: Path) -> list[str]:
    """The shape benchmark's table (beyond the paper: docs/forward.md)."""
    from tactcli.formats.exploration import read_benchmark

    opts, rows = read_benchmark(path)
    lines = [
        "## Beyond the paper: forward models across shapes",
        "",
        f"Live simulator, {opts['contours']} random starts per cell, θ {opts['threshold']:g}, "
        "α 0.7; mean ± standard error over starts. *fixed* is the paper's Δ = 5° shift, "
        "*adaptive* the turn-rate filter of docs/forward.md, *oracle* the edge's true turn "
        "from the outline (a bound for any forward model, not one a robot can run). "
        "Corners: found per loop / the "
        "outline's; where a lost loop left the edge (its last decision within 3 mm of it), the "
        "distance to the nearest corner (median).",
        "",
        "| shape | setting | angle (°) | position (mm) | taps / decision | closed | "
        "left the edge | Hausdorff (mm) | corners | left the edge from a corner (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        corners = (
            f"{r['corners_found']:.1f} / {r['corners_true']:.0f}" if r["corners_true"] else "-"
        )
        near = "-" if np.isnan(r["lost_corner_mm"]) else f"{r['lost_corner_mm']:.1f}"
        lines.append(
            f"| {r['shape']} | {r['setting']} | {r['angle_error_deg']:.1f} ± "
            f"{r['angle_error_deg_se']:.1f} | {r['position_error_mm']:.2f} ± "
            f"{r['position_error_mm_se']:.2f} | {r['taps_per_decision']:.1f} | "
            f"{r['closed']:.2f} ± {r['closed_se']:.2f} | {r['left_edge']:.2f} | "
            f"{r['hausdorff_mm']:.1f} | {corners} | {near} |"
        )
    lines += [
        "",
        f"What a forward model has to learn: the edge's turn per {paper.STEP_MM:g} mm step "
        "along each outline, "
        f"against the fixed shift Δ = {opts['delta_deg']:g}° (one angle class).",
        "",
        "| shape | turn per step (°), mean ± SD | mean abs(turn − Δ) (°) |",
        "|---|---|---|",
    ]
    seen = set()
    for r in rows:
        if r["shape"] in seen or "fixed_misfit_deg" not in r:
            continue
        seen.add(r["shape"])
        lines.append(
            f"| {r['shape']} | {r['turn_mean_deg']:.1f} ± {r['turn_sd_deg']:.1f} | "
            f"{r['fixed_misfit_deg']:.1f} |"
        )
    cell = {(r["shape"], r["setting"]): r for r in rows}
    models = [m for m in dict.fromkeys(str(r["forward"]) for r in rows) if m != "fixed"]
    for model in models:  # adaptive, oracle and any plug-in's, each against fixed
        lines += [
            "",
            f"{model.capitalize()} against fixed, same strategy (angle error, closure):",
            "",
        ]
        for r in rows:
            if r["forward"] != model:
                continue
            fixed = cell.get((r["shape"], r["setting"].replace(model, "fixed")))
            if fixed is None:
                continue
            d = r["angle_error_deg"] - fixed["angle_error_deg"]
            se = float(np.hypot(r["angle_error_deg_se"], fixed["angle_error_deg_se"]))
            verdict = "better" if d < -2 * se else ("worse" if d > 2 * se else "within 2 SE")
            lines.append(
                f"- {r['shape']}, {r['setting'].removesuffix(' ' + model)}: {d:+.1f} ± {se:.1f}° "
                f"({verdict}); closed {fixed['closed']:.2f} -> {r['closed']:.2f}"
            )
    lines.append("")
    return lines


HEADLINE_CAP = paper.MAX_TAPS  # explore's default --max-taps


def _live_rows(live: dict[str, list[dict[str, Any]]], values: Values) -> dict[str, str]:
    rows = {}
    if live.get("live_circle"):
        parts = []
        # Fig. 15: only active perception at a high threshold completes the circle.
        values["P9"] = all(
            bool(r["closed"]) == (bool(r["active"]) and r["threshold"] >= 0.5)
            for r in live["live_circle"]
        )
        for r in live["live_circle"]:
            parts.append(
                f"{'active' if r['active'] else 'passive'} θ {r['threshold']:g}: "
                f"{'completes' if r['closed'] else 'fails'}"
            )
        rows["P9"] = "; ".join(parts)
    if live.get("live_shapes"):
        parts = []
        values["P10"] = all(bool(r["closed"]) for r in live["live_shapes"])
        for r in live["live_shapes"]:
            parts.append(
                f"{r['shape']}: {'traced' if r['closed'] else 'not closed'} "
                f"({r['angle']:.1f}°, {r['position']:.2f} mm)"
            )
        rows["P10"] = "; ".join(parts)
    if live.get("live_strategies"):
        best: dict[str, tuple[float, float]] = {}
        for r in live["live_strategies"]:
            if r["alpha"] > 0:
                cur = best.get(r["strategy"], (np.inf, 0.0))
                if r["angle"] < cur[0]:
                    best[r["strategy"]] = (r["angle"], r["alpha"])
        rows["P11"] = "; ".join(f"{k}: {v[0]:.2f}° (α {v[1]:g})" for k, v in sorted(best.items()))
        if best:
            values["P11"] = (min(v[0] for v in best.values()),)
    for r in live.get("live_headline") or []:
        capped = int(np.sum(r["decision_taps"] >= HEADLINE_CAP))
        rows["headline"] = (
            f"`tactcli explore --live sim --shape circle --strategy {r['strategy']} --alpha "
            f"{r['alpha']:g} --threshold {r['threshold']:g} --seed 4`: "
            f"{'closes the loop' if r['closed'] else 'does not close the loop'}, "
            f"{r['taps']:.1f} taps a decision, {capped} of {len(r['decision_taps'])} "
            f"decisions at the {HEADLINE_CAP}-tap cap, {r['angle']:.1f}° / {r['position']:.2f} mm."
        )
    return rows


def write(study: Study, results: list[StageResult], seconds: float) -> Path:
    rep = study.report
    # Each result file is read once, for the headline table and the conclusions alike.
    ev = evaluation.read(Path(rep["evaluation"])) if rep.get("evaluation") else None
    sweep = exploration.read(Path(rep["sweep"])) if rep.get("sweep") else None
    live = {
        key: [run_summary(Path(f)) for f in rep.get(key) or []]
        for key in ("live_circle", "live_shapes", "live_strategies", "live_headline")
    }
    measured: dict[str, str] = {}
    values: Values = {}
    if ev is not None:
        measured.update(_evaluation_rows(ev, values))
    if sweep is not None:
        measured.update(_sweep_rows(*sweep, values))
    measured.update(_live_rows(live, values))
    lock = read_lock(study)
    import h5py
    import matplotlib
    import numpy

    banner = small_counts_banner(ev, sweep[0] if sweep is not None else None)
    lines = [
        f"# tactcli reproduction report: {study.name}",
        "",
        "Martinez-Hernandez et al., *Active sensorimotor control for tactile exploration*, "
        "Robotics and Autonomous Systems 87 (2017), reproduced on tactcli's simulated iCub "
        "fingertip (no rig). Pipeline: "
        f"`{study.path}`; written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "## Headline figures",
        "",
        *banner,
        "| id | what | paper | tactcli | verdict |",
        "|---|---|---|---|---|",
    ]
    for key, (what, ref) in PAPER.items():
        got = measured.get(key, "not run in this study")
        judged = verdict(key, values.get(key), bold=not banner)
        lines.append(f"| {key} | {what} | {ref} | {got} | {judged} |")
    lines += [
        "",
        f"Verdict: *close* when every number is within a factor of {CLOSE_FACTOR:g} of the "
        "paper's (the ratios are tactcli's over the paper's); the paper states no spread "
        "for these figures, so the band is ours. P9 and P10 hold when the pattern the "
        "paper describes holds.",
        "",
        f"Fixation position used by active perception: {measured.get('fixation', '?')}.",
        *(["", f"The headline command: {measured['headline']}"] if "headline" in measured else []),
        f"Contour sweep: {measured.get('sweep_grid', '?')} (the paper: 21 α x 21 θ x "
        "5,000 contours; its time here is measured by benchmarks/bench_explore.py and "
        "discussed in docs/exploration.md).",
        *(
            [
                "",
                "Drift in the replayed sweep, at P5's and P6's best position: "
                f"{measured['drift']}. Replay clamps a fingertip beyond the recorded range "
                "to the end class and scores it there, as the paper's off-line validation "
                "does; the paper's ~6 mm (P5) is that class error, bounded by the range, "
                "and the true offset says how far the passive fingertip actually drifted.",
            ]
            if "drift" in measured
            else []
        ),
        "",
        "Pipeline parameters: "
        + (", ".join(f"{k} = {v}" for k, v in study.params.items()) or "none")
        + " (`tactcli pipeline FILE --set NAME=VALUE` or `make reproduce CONTOURS=N` "
        "changes one).",
        "",
        "Where the numbers differ from the paper's and why: docs/simulator.md (how the "
        "defaults were chosen) and docs/exploration.md.",
        "",
    ]
    if rep.get("model") and Path(rep["model"]).exists():
        lines[lines.index("## Headline figures") : lines.index("## Headline figures")] = [
            model_line(Path(rep["model"])),
            "",
        ]
    if ev is not None:
        lines += sec41_section(ev, list(rep.get("variants") or []))
        lines += seed_pairs_section(list(rep.get("seed_pairs") or []))
    lines += conclusions.section(
        conclusions.check(ev, sweep[1] if sweep is not None else None, live)
    )
    lines += ["## Figures", ""]
    for fig in rep.get("figures", []):
        rel = os.path.relpath(fig["file"], study.reports)
        lines += [f"### {fig['caption']}", "", f"![{fig['caption']}]({rel})", ""]
    lines += plugin_section(sweep, list(rep.get("live_plugins") or []))
    if rep.get("benchmark") and Path(rep["benchmark"]).exists():
        lines += benchmark_section(Path(rep["benchmark"]))
    lines += ["## Stages", "", "| stage | command | time (s) | this run |", "|---|---|---|---|"]
    ran = {r.name: r for r in results}
    for stage in study.stages:
        r = ran.get(stage.name)
        t = r.seconds if r else float(lock.get(stage.name, {}).get("seconds", 0.0))
        what = (f"ran ({r.reason})" if r.ran else "skipped (up to date)") if r else "-"
        lines.append(f"| {stage.name} | `tactcli {' '.join(stage.run)}` | {t:.1f} | {what} |")
    lines += [
        "",
        f"Total wall time of this run: {seconds:.1f} s.",
        "",
        "## Versions",
        "",
        f"tactcli {__version__}; Python {platform.python_version()}; numpy "
        f"{numpy.__version__}; h5py {h5py.__version__}; matplotlib {matplotlib.__version__}; "
        f"{platform.machine()}, {os.cpu_count()} cores.",
        "",
    ]
    out = study.reports / "REPORT.md"
    atomic_text(out, "\n".join(lines))
    return out

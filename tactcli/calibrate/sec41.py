"""The paper's Sec. 4.1 figures (P1-P4) as read from an evaluation, and its targets.

One definition for the calibration objective, REPORT.md and the docs:
- P1: passive angle error of the best position class, pooled over angles and the
  thresholds >= 0.5 (as the ring figure, Fig. 9), and that class's centre;
- P2, P3: passive and active errors over all classes, best over thresholds (Fig. 10);
- P4: active decision time at the lowest threshold whose angle error is within 25 % of
  the active minimum ("~5 taps is sufficient to obtain errors close to the minimum").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tactcli.formats import evaluation

P4_WITHIN = 1.25  # "close to the minimum": within 25 % of the active minimum angle error


@dataclass(frozen=True)
class Sec41:
    """The Sec. 4.1 figures of one evaluation (errors are mean absolute errors)."""

    p1_angle_deg: float
    p1_class_mm: float
    p2_angle_deg: float
    p2_position_mm: float
    p3_angle_deg: float
    p3_position_mm: float
    p4_taps: float
    p4_threshold: float
    #: passive over active position error, P2 over P3 (the paper's 0.8 / 0.2 = 4): how
    #: much active perception buys in position
    position_ratio: float = float("nan")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


#: The paper's values (Sec. 4.1, paper-results.md); P4 is an upper bound (<= 7 taps).
PAPER = Sec41(
    p1_angle_deg=3.7,
    p1_class_mm=0.0,
    p2_angle_deg=12.2,
    p2_position_mm=0.8,
    p3_angle_deg=3.3,
    p3_position_mm=0.2,
    p4_taps=7.0,
    p4_threshold=float("nan"),
    position_ratio=4.0,
)
TOLERANCE = 0.30  # each error within +-30 % of the paper's
P1_CLASS_WITHIN_MM = 2.0  # the best passive class within 2 mm of the centre
RATIO_AT_LEAST = 2.5  # active must cut passive's position error at least this much


def statistics(ev: evaluation.EvaluationFile) -> Sec41:
    """P1-P4 of an evaluation file's passive and active results."""
    p, a = ev.modes["passive"], ev.modes["active"]
    per_pos, _ = p.angle_error_by_position(0.5)
    j = int(np.argmin(per_pos))
    ps, s = p.summary, a.summary
    best = float(s["angle_error_deg"].min())
    i = int(np.flatnonzero(s["angle_error_deg"] <= P4_WITHIN * best)[0])
    return Sec41(
        p1_angle_deg=float(per_pos[j]),
        p1_class_mm=float(ev.class_position_mm[j]),
        p2_angle_deg=float(ps["angle_error_deg"].min()),
        p2_position_mm=float(ps["position_error_mm"].min()),
        p3_angle_deg=best,
        p3_position_mm=float(s["position_error_mm"].min()),
        p4_taps=float(s["decision_taps"][i]),
        p4_threshold=float(a.thresholds[i]),
        # an active error of 0 (the ideal fingertip) counts as a micrometre: a large ratio
        position_ratio=float(
            ps["position_error_mm"].min() / max(float(s["position_error_mm"].min()), 1e-3)
        ),
    )


def mean_and_spread(runs: list[Sec41]) -> tuple[Sec41, dict[str, float]]:
    """The figures averaged over (train, test) seed pairs, and each one's standard
    deviation across the pairs (0 for one pair): what a fit to more than one draw of
    the runs' placement reports."""
    names = list(runs[0].to_dict())
    table = np.array([[r.to_dict()[n] for n in names] for r in runs], dtype=np.float64)
    mean = table.mean(axis=0)
    sd = table.std(axis=0, ddof=1) if len(runs) > 1 else np.zeros(len(names))
    return Sec41(**{n: float(v) for n, v in zip(names, mean, strict=True)}), {
        n: float(v) for n, v in zip(names, sd, strict=True)
    }


def verdicts(got: Sec41, paper: Sec41 = PAPER) -> dict[str, bool]:
    """Whether each target is met: errors within the tolerance, P1's class near the
    centre, P4 at most the paper's bound."""
    out = {}
    for name in ("p1_angle_deg", "p2_angle_deg", "p2_position_mm", "p3_angle_deg"):
        out[name] = abs(getattr(got, name) / getattr(paper, name) - 1.0) <= TOLERANCE
    out["p3_position_mm"] = abs(got.p3_position_mm / paper.p3_position_mm - 1.0) <= TOLERANCE
    out["p1_class_mm"] = abs(got.p1_class_mm - paper.p1_class_mm) <= P1_CLASS_WITHIN_MM
    out["p4_taps"] = got.p4_taps <= paper.p4_taps
    out["position_ratio"] = got.position_ratio >= RATIO_AT_LEAST
    return out


def loss(got: Sec41, paper: Sec41 = PAPER, ratio_weight: float = 0.0) -> float:
    """Distance to the targets in units of the tolerance: each error's log ratio over
    log(1.3), squared; P4 and P1's class count only past their bounds; with
    `ratio_weight`, the passive/active position ratio's log distance to the paper's.
    Below 1 for each term means that target is met."""
    scale = np.log1p(TOLERANCE)
    total = 0.0
    for name in (
        "p1_angle_deg",
        "p2_angle_deg",
        "p2_position_mm",
        "p3_angle_deg",
        "p3_position_mm",
    ):
        total += (np.log(max(getattr(got, name), 1e-6) / getattr(paper, name)) / scale) ** 2
    total += (max(0.0, np.log(got.p4_taps / paper.p4_taps)) / scale) ** 2
    total += max(0.0, abs(got.p1_class_mm) - P1_CLASS_WITHIN_MM) ** 2
    if ratio_weight:  # log distance to the paper's 4, 1 at RATIO_AT_LEAST
        r = max(got.position_ratio, 1e-6) / paper.position_ratio
        total += ratio_weight * (np.log(r) / np.log(paper.position_ratio / RATIO_AT_LEAST)) ** 2
    return float(total)

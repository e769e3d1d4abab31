"""REPORT.md's check of the paper's qualitative conclusions: what "holds" means, and the
check read from real exploration files written by the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.pipeline import conclusions as cc

runner = CliRunner()


def test_what_each_verdict_asks() -> None:
    assert cc.wide_margin(24.5, 1.9) and not cc.wide_margin(7.0, 4.0)
    positions = np.linspace(-8.5, 8.5, 18)
    assert cc.near_centre(0.5, positions) and not cc.near_centre(6.5, positions)
    assert cc.improves(1.0, 0.1, 2.0, 0.1)
    assert not cc.improves(1.9, 0.1, 2.0, 0.1)  # within 2 SE of the difference
    assert cc.prior_alone(np.array([40, 0, 0]))
    assert not cc.prior_alone(np.array([40, 0, 1])) and not cc.prior_alone(np.array([40]))


def _run(active: bool, threshold: float, closed: bool) -> dict:
    return {"active": active, "threshold": threshold, "closed": closed}


def test_needing_active_perception_and_a_high_threshold_is_judged_in_two_parts() -> None:
    paper = [_run(False, 0.2, False), _run(False, 0.9, False)]
    paper += [_run(True, 0.2, False), _run(True, 0.9, True)]
    got = cc._needs_active_and_high(paper)
    assert got is not None and got.verdict == cc.HOLDS
    assert "active θ 0.2 fails; active θ 0.9 completes" in got.evidence
    low_ok = [*paper[:2], _run(True, 0.2, True), _run(True, 0.9, True)]
    got = cc._needs_active_and_high(low_ok)
    assert got is not None and got.verdict == cc.PARTLY
    all_ok = [_run(False, 0.2, True), _run(False, 0.9, True), *low_ok[2:]]
    got = cc._needs_active_and_high(all_ok)
    assert got is not None and got.verdict == cc.FAILS
    assert cc._needs_active_and_high(paper[:2]) is None  # no active run: nothing to judge


def test_prior_alone_is_read_from_live_runs(small_data: dict[str, Path], tmp_path: Path) -> None:
    """alpha = 1 decides from eq. 11's prior after the first decision; alpha = 0.5 cannot,
    since its prior stays below a 0.9 threshold."""
    runs = []
    for alpha in ("1", "0.5"):
        out = tmp_path / f"prior_{alpha}.h5"
        res = runner.invoke(
            app,
            [
                "explore",
                "--model",
                str(small_data["model"]),
                "--live",
                "sim",
                "--shape",
                "circle",
                "--strategy",
                "weighted-prior",
                "--alpha",
                alpha,
                "--threshold",
                "0.9",
                "--max-taps",
                "50",
                "--max-decisions",
                "5",
                "--out",
                str(out),
            ],
        )
        assert res.exit_code == 0, res.output
        runs.append(cc.run_summary(out))
    one, half = runs
    assert one["alpha"] == 1 and len(one["decision_taps"]) == 5
    got = cc._prior_alone(runs)
    assert got is not None and got.verdict == cc.HOLDS
    assert "the other 4 decisions 0 taps in all" in got.evidence
    assert half["decision_taps"][1:].sum() > 0
    got = cc._prior_alone([{**one, "decision_taps": half["decision_taps"]}])
    assert got is not None and got.verdict == cc.FAILS


def test_report_section_counts_what_holds() -> None:
    rows = [
        cc.Conclusion("a", cc.HOLDS, "x"),
        cc.Conclusion("b", cc.FAILS, "y"),
        cc.Conclusion("c", cc.PARTLY, "z"),
    ]
    lines = cc.section(rows)
    assert "| b | does not hold | y |" in lines
    assert "1 of 3 hold on this run." in lines
    assert cc.section([]) == []

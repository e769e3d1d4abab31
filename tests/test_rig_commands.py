"""`tactcli rig home|jog` against the emulated controllers, through the real CLI."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.robot.emulators import FakeGrbl, FakeNxt, FakeRCX

runner = CliRunner()


def test_home_runs_each_controllers_homing_cycle() -> None:
    grbl = FakeGrbl()
    try:
        res = runner.invoke(app, ["rig", "home", "--robot", "grbl", "--port", grbl.port])
        assert res.exit_code == 0, res.output
        assert "$H" in grbl.log and "homed the grbl axes" in res.stdout
    finally:
        grbl.close()
    rcx, brick = FakeRCX(), FakeNxt(deg_per_s_per_power=2000.0)
    try:
        res = runner.invoke(
            app,
            ["rig", "home", "--robot", "rcx", "--port", rcx.port, "--z-axis", "nxt",
             "--z-port", brick.port, "--nxt-mm-per-degree", "0.02", "--nxt-home-height", "5"],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
        assert "@ORIGIN" in rcx.log
        assert brick.angle() >= brick.switch_deg and not brick.powered  # homed, motor off
    finally:
        rcx.close()
        brick.close()


def test_jog_moves_across_before_down_and_reports_where_it_is() -> None:
    grbl = FakeGrbl()
    try:
        args = ["rig", "jog", "--robot", "grbl", "--port", grbl.port]
        res = runner.invoke(app, [*args, "--dx", "10", "--dy", "5", "--dz", "-1"])
        assert res.exit_code == 0, res.output
        assert grbl.position == [10.0, 5.0, -1.0]  # left where the jog put it
        moves = [line for line in grbl.log if line.startswith("G1")]
        assert moves[-2].startswith("G1 X10.000 Y5.000") and moves[-1].startswith("G1 Z-1.000")
        assert "at x 10.000 y 5.000 mm, z -1.000 mm above contact" in res.stdout
        res = runner.invoke(app, [*args, "--dx", "-5", "--dz", "3"])  # up before across
        assert res.exit_code == 0, res.output
        moves = [line for line in grbl.log if line.startswith("G1")]
        assert moves[-2].startswith("G1 Z2.000") and moves[-1].startswith("G1 X5.000")
    finally:
        grbl.close()


@pytest.mark.parametrize(
    ("extra", "words"),
    [(["--dz", "-5"], "past the press limit"), (["--dx", "-10"], "outside the workspace")],
)
def test_a_jog_past_a_limit_is_refused_before_it_moves(extra: list[str], words: str) -> None:
    grbl = FakeGrbl()
    try:
        res = runner.invoke(app, ["rig", "jog", "--robot", "grbl", "--port", grbl.port, *extra])
        assert res.exit_code == 2 and words in res.stderr
        assert not any(line.startswith(("G1 Z-5", "G1 X-10")) for line in grbl.log)
        assert grbl.position[2] >= 0.0  # the finger is up
    finally:
        grbl.close()

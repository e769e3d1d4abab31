"""`tactcli rig home|jog` against the emulated controllers, through the real CLI."""

from __future__ import annotations

from pathlib import Path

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


def test_collect_dry_run_prints_every_command_and_opens_nothing(tmp_path: Path) -> None:
    """`collect --dry-run` runs the real drivers against emulated controllers: it lists
    what the collect would send, port by port, and touches neither the ports named (they
    do not exist here) nor the output."""
    res = runner.invoke(
        app,
        ["collect", "--robot", "rcx", "--port", str(tmp_path / "ttyUSB0"),
         "--z-port", str(tmp_path / "ttyACM0"), "--n-angles", "1", "--taps-per-class", "1",
         "--dry-run", "--out", str(tmp_path / "x.h5")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    rcx, z = f"rcx {tmp_path / 'ttyUSB0'}: ", f"grbl z {tmp_path / 'ttyACM0'}: "
    assert lines[0] == rcx + "@SERVO ON"
    moves = [i for i, line in enumerate(lines) if line.startswith(rcx + "@MOVE")]
    assert len(moves) == 90  # one tap at each position class across the edge
    for i in moves:  # each tap: move, press and await, retract and await
        assert lines[i + 1 : i + 5] == [
            z + "G1 Z-2.000 F600",
            z + "G4 P0",
            z + "G1 Z5.000 F600",
            z + "G4 P0",
        ]
    assert lines[-1] == rcx + "@SERVO OFF"  # the run ends with the servo off
    assert not any(tmp_path.iterdir())  # no output written, no port created

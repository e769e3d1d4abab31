"""`tactcli rig home|jog` against the emulated controllers, through the real CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.robot.emulators import FakeGrbl, FakeNxt, FakeRCX, Faults

runner = CliRunner()


def test_home_runs_each_controllers_homing_cycle() -> None:
    grbl = FakeGrbl()
    try:
        res = runner.invoke(app, ["rig", "home", "--robot", "grbl", "--port", grbl.port])
        assert res.exit_code == 0, res.output
        assert "$H" in grbl.log and "homed the grbl axes" in res.stdout
    finally:
        grbl.close()
    # Homing enabled ($22=1): Grbl starts locked until homed, which is what home is for;
    # any other command still refuses it.
    locked = FakeGrbl(Faults(locked_at_start=True))
    try:
        jog = runner.invoke(app, ["rig", "jog", "--robot", "grbl", "--port", locked.port])
        assert jog.exit_code == 1 and "starts locked" in jog.stderr
        res = runner.invoke(app, ["rig", "home", "--robot", "grbl", "--port", locked.port])
        assert res.exit_code == 0, res.output
        assert "$H" in locked.log and locked.state == "Idle"
    finally:
        locked.close()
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
        sent = len(grbl.log)
        res = runner.invoke(app, [*args, "--dx", "5"])  # across while pressed: refused
        assert res.exit_code == 2 and "would drag it" in res.stderr and "--dz 1" in res.stderr
        moved = [line for line in grbl.log[sent:] if line.startswith("G1")]
        assert moved == ["G1 Z5.000 F600"]  # no x-y move; the refusal's exit lifts it
        res = runner.invoke(app, [*args, "--dx", "-5", "--dz", "3"])  # up before across
        assert res.exit_code == 0, res.output
        moves = [line for line in grbl.log if line.startswith("G1")]
        assert moves[-2].startswith("G1 Z8.000") and moves[-1].startswith("G1 X5.000")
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
    # `rig dry-run` is the same listing, with --out optional
    res = runner.invoke(
        app,
        ["rig", "dry-run", "--robot", "rcx", "--port", str(tmp_path / "ttyUSB0"),
         "--z-port", str(tmp_path / "ttyACM0"), "--n-angles", "1", "--taps-per-class", "1"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert res.stdout.splitlines() == lines
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("robot", ["grbl", "rcx"])
def test_the_dry_run_on_in_process_ports_lists_what_it_lists_over_ptys(robot: str) -> None:
    """`rig dry-run` puts the emulated controllers on in-process ports (emulated://N);
    over ptys, as the tests' rigs run, the drivers send the same commands in order."""
    from tactcli.collect.grid import GridConfig
    from tactcli.collect.run import CollectConfig
    from tactcli.robot.dry_run import collect_commands
    from tactcli.robot.hardware import GrblConfig, RcxConfig
    from tactcli.robot.rig import Robot

    hw = (
        GrblConfig(port="/dev/ttyUSB0")
        if robot == "grbl"
        else RcxConfig(port="/dev/ttyUSB0", z_port="/dev/ttyACM0")
    )
    cfg = CollectConfig(
        out=Path("unused.h5"),
        grid=GridConfig(n_angles=2, angle_step_deg=90.0),
        robot=Robot(robot),
        hardware=hw,
    )
    direct = collect_commands(cfg)
    assert direct == collect_commands(cfg, direct=False)
    assert sum(": G4 P0" in line for line in direct) >= 2 * 180  # every move awaited


def test_an_in_process_grbl_still_blocks_a_dwell_behind_a_move() -> None:
    """On an in-process port a line is handled in the client's thread only when it cannot
    block: a `G4` behind a move that takes its time goes to Grbl's line worker, so the
    write returns, a real-time `?` is answered while the dwell waits, and the dwell's
    `ok` comes only once the move has ended."""
    import serial

    from tactcli.robot.emulators import FakeGrbl

    grbl = FakeGrbl(seconds_per_mm=0.5, direct=True)
    port = serial.serial_for_url(grbl.port, timeout=5.0)
    try:
        port.write(b"G1 Z-1.000 F600\n")
        assert port.readline() == b"ok\n"  # planned: the move takes 0.5 s
        port.write(b"G4 P0\n")  # returns at once: the dwell waits in the worker
        port.write(b"?")
        status = port.readline()
        assert status.startswith(b"<Run|"), status  # answered while the dwell blocks
        assert port.readline() == b"ok\n"  # the dwell's, once the move has ended
        assert grbl.position[2] == -1.0 and not grbl.moving
    finally:
        port.close()
        grbl.close()


def test_touch_off_finds_the_object_top_and_a_collect_then_taps_what_the_simulator_taps(
    tmp_path: Path,
) -> None:
    """The object's top sits 12.3 mm below the gantry's zero. A collect pressing 2 mm
    below z = 0 would tap air (every tap zero); `rig touch-off` lowers the fingertip
    until the skin reads a touch and makes that z = 0 (Grbl's active work offset), and the same
    collect then gives the simulator's taps, bit for bit."""
    from tactcli.formats import dataset
    from tactcli.paper import CIRCLE_RADIUS_MM
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.sensor import profiles
    from tactcli.shapes import Circle

    finger = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    ch = "touch-off-grbl"
    grid = ["--seed", "4", "--angle-step", "90", "--n-angles", "1"]
    can = ["--can-interface", "virtual", "--can-channel", ch]
    with EmulatedRig(
        Circle(CIRCLE_RADIUS_MM), 4, ch, robot="grbl", sim=finger, contact_z=-12.3,
        idle_readings=120,
    ) as world:  # fmt: skip
        port = ["--robot", "grbl", "--port", world.port]
        res = runner.invoke(app, ["rig", "jog", *port, "--dx", "300", "--dy", "150"])
        assert res.exit_code == 0, res.output  # over the object's centre
        res = runner.invoke(app, ["collect", "--out", str(tmp_path / "air.h5"), *grid, *port, *can])
        assert res.exit_code == 0, res.output
        assert dataset.read(tmp_path / "air.h5").taps.max() == 0  # pressed into air
        res = runner.invoke(app, ["rig", "jog", *port])  # where the collect left it
        x, y = (float(v) for v in res.stdout.split()[2:5:2])
        res = runner.invoke(app, ["rig", "jog", *port, "--dx", f"{300 - x}", "--dy", f"{150 - y}"])
        assert res.exit_code == 0, res.output  # back over the centre, the flat top
        res = runner.invoke(app, ["rig", "touch-off", *port, *can, "--travel", "30"])
        assert res.exit_code == 0, res.output
        assert "touch at z -12.350 mm" in res.stdout
        assert world.z.log.count("G10 L20 P0 Z0") == 1  # the active system's offset, once
        # z = 0 one fine step (0.05 mm) below the true top, and the finger 5 mm above it
        assert -12.3 - 0.05 - 1e-9 <= world.z.wco[2] < -12.3
        assert world.z.position[2] == pytest.approx(world.z.wco[2] + 5.0)
        world.taps = 0  # the emulated skin keys each tap's noise by its count
        res = runner.invoke(app, ["collect", "--out", str(tmp_path / "hw.h5"), *grid, *port, *can])
        assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["collect", "--out", str(tmp_path / "sim.h5"), *grid])
    assert res.exit_code == 0, res.output
    hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
    assert hw.taps.max() > 100
    np.testing.assert_array_equal(hw.taps, sim.taps)


def test_touch_off_with_no_object_below_gives_up_lifted() -> None:
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.shapes import Circle

    ch = "touch-off-none"
    with EmulatedRig(Circle(20.0), 4, ch, robot="grbl", contact_z=-50.0, idle_readings=120) as w:
        args = ["rig", "touch-off", "--robot", "grbl", "--port", w.port, "--travel", "3"]
        res = runner.invoke(app, [*args, "--can-interface", "virtual", "--can-channel", ch])
        assert res.exit_code == 1
        assert "no touch within 3 mm below the start" in res.stderr
        assert w.z.position[2] == pytest.approx(5.0) and w.z.wco == [0.0, 0.0, 0.0]


def test_touch_off_on_the_nxt_axis_measures_its_home_height_and_collect_uses_it(
    tmp_path: Path,
) -> None:
    """The paper's NXT z axis, joined to the emulated skin: its switch is 5 mm above the
    object's top, the user guessed 8. Touch-off measures it (to within a fine step and
    the motor's stopping tolerance) and names the option to give; a collect with the
    measured height taps the object."""
    from tactcli.formats import dataset
    from tactcli.paper import CIRCLE_RADIUS_MM
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.sensor import profiles
    from tactcli.shapes import Circle

    finger = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    ch = "touch-off-nxt"
    with EmulatedRig(
        Circle(CIRCLE_RADIUS_MM), 4, ch, sim=finger, nxt_home_mm=5.0, idle_readings=120
    ) as world:
        axes = ["--robot", "rcx", "--port", world.port, "--z-axis", "nxt",
                "--z-port", str(world.z_port), "--nxt-mm-per-degree", "0.02"]  # fmt: skip
        can = ["--can-interface", "virtual", "--can-channel", ch]
        res = runner.invoke(app, ["rig", "jog", *axes, "--nxt-home-height", "8", "--dx", "300",
                                  "--dy", "150"])  # fmt: skip
        assert res.exit_code == 0, res.output
        args = ["rig", "touch-off", *axes, "--nxt-home-height", "8", *can]
        res = runner.invoke(app, [*args, "--step", "0.05"])
        assert res.exit_code == 2 and "stopping tolerance" in res.stderr
        res = runner.invoke(app, [*args, "--step", "0.1"])
        assert res.exit_code == 0, res.output
        home = float(res.stdout.split("--nxt-home-height ")[1].split()[0])
        assert 5.0 < home <= 5.2  # z = 0 where the first touch reads, a little below the top
        assert not world.z.powered  # motor off
        world.taps = 0
        grid = ["--seed", "4", "--angle-step", "90", "--n-angles", "1"]
        res = runner.invoke(
            app, ["collect", "--out", str(tmp_path / "hw.h5"), *grid, *axes, *can,
                  "--nxt-home-height", f"{home}"],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
    assert dataset.read(tmp_path / "hw.h5").taps.max() > 100

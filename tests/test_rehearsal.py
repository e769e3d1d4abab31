"""Rehearsing a rig with no fingertip: `--sensor sim` on a real robot's drivers, and
`tactcli emulate` serving the controllers from the shell."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import RunError
from tactcli.formats import dataset
from tactcli.robot.emulators import FakeGrbl, FakeRCX
from tactcli.robot.hardware import GrblConfig, SensorKind, hardware_rig
from tactcli.robot.serial_line import CartesianRobot, GrblDialect, LineDevice
from tactcli.sensor.sim_skin import SimSkinConfig
from tactcli.shapes import Circle
from tests.helpers import ctrl_c_heard, firing_depths

runner = CliRunner()
GRID = ["--angle-step", "90", "--n-angles", "2"]


def _collect(out: Path, *rig: str) -> None:
    res = runner.invoke(app, ["collect", "--out", str(out), "--seed", "4", *GRID, *rig])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("robot", ["grbl", "rcx"])
def test_a_real_robot_with_the_simulated_skin_taps_what_the_simulator_taps(
    tmp_path: Path, robot: str
) -> None:
    """The taps come from the pose the controller reports (x-y from the robot, the press
    from the z axis), keyed as a simulated run keys them: the same taps, bit for bit."""
    z = FakeGrbl()
    xy = z if robot == "grbl" else FakeRCX()
    try:
        ports = ["--port", xy.port] + ([] if robot == "grbl" else ["--z-port", z.port])
        _collect(tmp_path / "hw.h5", "--robot", robot, *ports, "--sensor", "sim")
    finally:
        xy.close()
        if z is not xy:
            z.close()
    _collect(tmp_path / "sim.h5")
    hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
    assert hw.taps.shape == (180, 100, 12) and hw.source == f"robot:{robot}"
    assert hw.taps.max() > 100  # real presses, not the no-load zeros
    np.testing.assert_array_equal(hw.taps, sim.taps)
    assert z.moves >= 2 * 180  # every tap pressed and retracted through the z driver


def test_the_simulated_skin_reads_no_load_while_the_finger_is_up() -> None:
    grbl = FakeGrbl()
    rig = hardware_rig(
        GrblConfig(port=grbl.port, sensor=SensorKind.sim),
        SimSkinConfig(Circle(10.0), run_seed=1),
    )
    try:
        up = np.array(list(rig.sensor.pressures(100)))
        assert up.shape == (100, 12) and not up.any()  # z at the clearance: no contact
        tap = rig.taps_at(np.array([[0.0, 10.0]]), [np.random.default_rng(0)])
        assert tap.max() > 100
        assert rig.describe()["sensor"] == "sim"
    finally:
        rig.close()
        grbl.close()


def test_the_simulated_skin_presses_harder_when_z_presses_deeper() -> None:
    """`--sensor sim` rehearses the reflex: the simulated finger follows the depth the z
    axis reports, so a 4 mm press over the object fires it and the finger lifts."""
    from tactcli.errors import RunError

    grbl = FakeGrbl()
    taps = {}
    try:
        for depth in (1.0, 2.0, 4.0):
            rig = hardware_rig(
                GrblConfig(port=grbl.port, sensor=SensorKind.sim, press_depth_mm=depth),
                SimSkinConfig(Circle(10.0), run_seed=1),
            )
            try:
                inside = np.array([[0.0, 4.0]])  # 6 mm inside the edge: full contact
                if depth == 4.0:
                    with pytest.raises(RunError, match="the reflex fired"):
                        rig.taps_at(inside, [np.random.default_rng(0)])
                    assert grbl.position[2] > 0  # lifted at once
                else:
                    taps[depth] = rig.taps_at(inside, [np.random.default_rng(0)])[0]
            finally:
                rig.close()
    finally:
        grbl.close()
    assert taps[1.0].sum() < taps[2.0].sum()


def test_the_reflex_holds_a_4_mm_press_within_half_a_mm_of_where_it_first_fires() -> None:
    """The reflex watches the press on its way down: the z axis (an emulated Grbl whose
    moves take their time, 2 mm/s) is held at the first status report whose reading
    fires, then lifted. The hold comes within 0.5 mm of the shallowest depth whose
    reading fires (found on a 0.01 mm grid), not at the commanded 4 mm."""
    held: list[float] = []
    xy_board = FakeGrbl()
    z_board = FakeGrbl(seconds_per_mm=0.5)
    z_board.on_move = lambda old, new: held.append(new[2])  # each move's end, or a hold's
    rig = hardware_rig(
        GrblConfig(
            port=xy_board.port,
            z_port=z_board.port,
            sensor=SensorKind.sim,
            press_depth_mm=4.0,
            timeout_s=20.0,
        ),
        SimSkinConfig(Circle(10.0), run_seed=1),
    )
    inside = np.array([[0.0, 4.0]])  # 6 mm inside the edge: full contact
    try:
        fires = firing_depths(rig, inside[0])
        assert fires and 0.5 < fires[0] < 3.5  # the condition is met part way down
        with pytest.raises(RunError, match="the reflex fired during the press"):
            rig.taps_at(inside, [np.random.default_rng(0)])
        assert z_board.holds >= 1
        assert z_board.position[2] > 0  # lifted
    finally:
        rig.close()
        xy_board.close()
        z_board.close()
    stopped = min(held)  # the deepest z the finger reached: where the hold stopped it
    assert fires[0] - 1e-9 <= -stopped <= fires[0] + 0.5, (stopped, fires[0])


def test_the_simulated_skin_refuses_a_finger_left_pressed() -> None:
    from tactcli.sensor.sim_skin import SimSkin

    skin = SimSkin(SimSkinConfig(Circle(10.0), run_seed=1), lambda: (0.0, 0.0, -2.0))
    with pytest.raises(RunError, match="pressed at calibration"):
        skin.calibrate()


def test_sensor_sim_needs_a_simulated_object() -> None:
    from tactcli.errors import UsageError

    with pytest.raises(UsageError, match="--sensor sim needs a simulated object"):
        hardware_rig(GrblConfig(port="/dev/null", sensor=SensorKind.sim))


def test_a_grbl_position_query_waits_for_the_status_whichever_comes_first() -> None:
    """`?` is real-time: Grbl's status report and the `ok` to the line's end arrive in
    either order; a reply of `ok` first must not read as a status without MPos."""
    for ok_first in (False, True):
        grbl = FakeGrbl(ok_before_status=ok_first)
        try:
            robot = CartesianRobot(LineDevice(grbl.port, GrblDialect()))
            robot.move_to(12.5, 30.25)
            assert robot.position() == (12.5, 30.25, 0.0)
            robot.close()
        finally:
            grbl.close()


def test_the_emulated_grbl_reports_run_until_a_move_has_ended() -> None:
    grbl = FakeGrbl(seconds_per_mm=0.02)
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        dev.request("G1 X10.000 F600")  # answered when planned: 0.2 s of travel to go
        assert dev.request("?", query=True)[0].startswith("<Run|")
        dev.wait_until_still()
        assert dev.request("?", query=True)[0].startswith("<Idle|MPos:10.000,")
        dev.close()
    finally:
        grbl.close()


def _tactcli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tactcli", *args], capture_output=True, text=True, timeout=timeout
    )


def _readings_skipped(got: np.ndarray, want: np.ndarray) -> int:
    """How many of the simulator's readings a hardware tap skipped. Past its first k
    rows (a window may open a reading or two early, as on a real board) the tap must be
    the simulator's readings from its start, unaltered and in order, with the fewest
    left out; after the simulator's last, only as many rows as were skipped (the
    board's next). The test fails otherwise."""
    best: int | None = None
    for k in range(3):
        j, matched = -1, 0
        for row in got[k:]:
            if j == len(want) - 1:
                break  # the simulator's tap is over: the rest is what the board sent next
            j = next((m for m in range(j + 1, len(want)) if (want[m] == row).all()), -1)
            if j < 0 or (matched == 0 and j > 2):
                j = -1  # not the simulator's reading, or not its tap's start
                break
            matched += 1
        if j < 0:
            continue
        skipped = j + 1 - matched
        if len(got) - k - matched <= skipped:
            best = skipped if best is None else min(best, skipped)
    assert best is not None, "a tap is not the simulator's"
    return best


def _hint(proc: subprocess.Popen[str]) -> list[str]:
    """The rig options `tactcli emulate` prints for its ports."""
    assert proc.stdout is not None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("rehearse with: tactcli collect "):
            words = line.split()[4:]  # after 'rehearse with: tactcli collect'
            return words[: words.index("--sensor" if "--sensor" in words else "--seed")]
    raise AssertionError("the emulator printed no ports")


@pytest.mark.parametrize("controller", [["grbl"], ["rcx", "--z-axis", "nxt"]])
def test_the_shell_rehearses_a_hardware_collect_and_live_explore(
    tmp_path: Path, controller: list[str]
) -> None:
    """As a user would from two shells: `tactcli emulate` serves the controllers,
    `collect` and `explore --live` drive them with the simulated skin through the
    options it printed, and the emulator stops cleanly on SIGTERM, counting its moves."""
    emu = subprocess.Popen(
        [sys.executable, "-m", "tactcli", "emulate", *controller, "--seconds-per-mm", "0.0001"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        rig = [*_hint(emu), "--sensor", "sim"]
        assert rig[1] == controller[0]
        res = _tactcli("collect", "--out", str(tmp_path / "train.h5"),
                       "--angle-step", "90", "--n-angles", "4", *rig)  # fmt: skip
        assert res.returncode == 0, res.stderr
        res = _tactcli("train", str(tmp_path / "train.h5"), "--out", str(tmp_path / "m.h5"))
        assert res.returncode == 0, res.stderr
        live = ["--live", *rig[1:]]  # --robot R ... becomes --live R ...
        res = _tactcli("explore", "--model", str(tmp_path / "m.h5"), *live,
                       "--shape", "circle-2cm", "--max-decisions", "6",
                       "--out", str(tmp_path / "live.h5"))  # fmt: skip
        assert res.returncode == 0, res.stderr
        with h5py.File(tmp_path / "live.h5") as f:
            assert f.attrs["mode"] == f"live:{controller[0]}"
            assert int(f["runs/n_decisions"][0]) == 6
            assert np.all(f["runs/taps"][0, :6] >= 1)
        emu.send_signal(signal.SIGTERM)
        rest, err = emu.communicate(timeout=30)
        assert emu.returncode == 0, err
        moves = int(rest.split("stopped after ")[1].split()[0])
        assert moves > 4 * 90  # every tap's x-y move, or its press and retract
    finally:
        if emu.poll() is None:
            emu.kill()
        emu.communicate()  # reaps it and closes its pipes


def test_the_shell_rehearses_the_can_skin_through_an_slcan_adapter(tmp_path: Path) -> None:
    """`tactcli emulate grbl --can-skin` serves the gantry and the MTB behind an SLCAN
    adapter on a pty, streaming at 50 Hz in real time. From another process, python-can's
    slcan interface reads it: `sensor monitor` sees no load, and a collect's taps are the
    simulator's (a window may open a reading or two early, as on a real board)."""
    emu = subprocess.Popen(
        [sys.executable, "-m", "tactcli", "emulate", "grbl", "--can-skin", "--seed", "3"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        rig = _hint(emu)
        assert rig[rig.index("--can-interface") + 1] == "slcan"
        can = rig[rig.index("--can-interface") :]
        res = _tactcli("sensor", "monitor", *can, "--count", "3")
        assert res.returncode == 0, res.stderr
        assert res.stdout.split() == ["pressure"] + ["0"] * 12  # at rest: no load
        grid = ["--seed", "3", "--n-angles", "1", "--position-range", "0.4",
                "--position-step", "0.2", "--taps-per-class", "1"]  # fmt: skip
        res = _tactcli("collect", "--out", str(tmp_path / "hw.h5"), *grid, *rig)
        assert res.returncode == 0, res.stderr
        res = _tactcli("collect", "--out", str(tmp_path / "sim.h5"), *grid)
        assert res.returncode == 0, res.stderr
        hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
        assert hw.taps.shape == (2, 100, 12) and hw.taps.max() > 100
        with h5py.File(tmp_path / "hw.h5") as f:
            faults = json.loads(f.attrs["rig_end_json"])["frame_faults"]
        lost = 0
        for got, want in zip(hw.taps, sim.taps, strict=True):
            lost += _readings_skipped(got, want)
        # slcan stamps a frame when the host reads it: on a loaded host a reading's two
        # frames can fall more than half a period apart, and that reading is lost; each
        # one lost is counted in the file, never paired across periods or made up
        assert lost <= faults["missing_frame_b"] and lost <= faults["missing_frame_a"]
        emu.send_signal(signal.SIGTERM)
        rest, err = emu.communicate(timeout=30)
        assert emu.returncode == 0, err
        assert "stopped after 2 taps" in rest
    finally:
        if emu.poll() is None:
            emu.kill()
        emu.communicate()


def test_ctrl_c_mid_press_lifts_the_finger_first_then_stops_the_axes(tmp_path: Path) -> None:
    """Ctrl-C (SIGINT) to a hardware collect while its axes move: the press under way is
    dropped (feed hold, soft reset after the hold), the finger rises and the retract is
    awaited, and only then is the RCX servo switched off; the grid is kept for --resume."""
    sent = threading.Event()
    taps = [0]
    running: list[subprocess.Popen[str]] = []

    def on_move(old: list[float], new: list[float]) -> None:
        """The sixth press has reached its depth: Ctrl-C now, from the controller's own
        thread, before it acknowledges the move (the collect is then waiting on it, the
        finger down) - one defined moment however slowly either process is scheduled."""
        if new[2] < 0:
            taps[0] += 1
            if taps[0] == 6 and running:
                running[0].send_signal(signal.SIGINT)
                sent.set()

    rcx = FakeRCX()
    z = FakeGrbl(seconds_per_mm=0.02, on_move=on_move)  # a 7 mm press-and-lift: 0.14 s
    out = tmp_path / "x.h5"
    try:
        # The whole grid (6,480 taps, 15 min of presses): the run cannot end before the
        # interrupt.
        proc = subprocess.Popen(
            [sys.executable, "-m", "tactcli", "collect", "--out", str(out),
             "--robot", "rcx", "--port", rcx.port, "--z-port", z.port, "--sensor", "sim"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_heard,
        )  # fmt: skip
        running.append(proc)
        deadline = time.monotonic() + 300
        while not sent.wait(timeout=0.1) and proc.poll() is None:  # pressing, or ended
            assert time.monotonic() < deadline, "the collect never pressed"
        assert sent.is_set(), f"the collect ended before its sixth press: {proc.communicate()}"
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 130, stderr
        assert "interrupted" in stderr + stdout and "--resume" in stderr + stdout
        assert z.position[2] == pytest.approx(5.0)  # up, at the clearance (awaited)
        heard = [line for _, line in z.heard]
        hold = heard.index("! (feed hold)")  # the first: the lift's, before any retract
        reset = heard.index("Ctrl-X (soft reset)", hold)
        assert "G1 Z5.000 F600" in heard[reset:]  # the retract came after hold and reset
        assert "G1 Z-2.000 F600" not in heard[hold:]  # no press after the interrupt
        assert rcx.log[-1] == "@SERVO OFF"  # the axes stopped last
        assert out.with_name(out.name + ".partial").exists()
    finally:
        for p in running:  # a failed check leaves no collect running behind it
            if p.poll() is None:
                p.kill()
                p.communicate()
        rcx.close()
        z.close()

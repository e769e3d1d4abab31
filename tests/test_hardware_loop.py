"""Hardware in the loop: the real drivers against emulated devices give the simulator's data."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.formats import dataset
from tactcli.paper import CIRCLE_RADIUS_MM as PAPER_CIRCLE_RADIUS_MM
from tactcli.robot.emulated import EmulatedRig
from tactcli.robot.emulators import Faults
from tactcli.sensor import profiles
from tactcli.shapes import Circle
from tests.helpers import kill_at_random, wait_until

runner = CliRunner()
_channels = itertools.count()
GRID = ["--angle-step", "90", "--n-angles", "2"]
# The MTB's 8-bit pressure tops out at its no-load level (240), so a simulated finger
# goes through the CAN path unchanged only if its taps never exceed it: the default
# (calibrated) profile is fitted with that ceiling. Named here so the world and the
# simulated collection tap with the same finger.
FINGER = profiles.PROFILES[profiles.DEFAULT_PROFILE]
SIM = ["--sim-profile", profiles.DEFAULT_PROFILE]


def _collect_hil(world: EmulatedRig, out: Path, channel: str, *extra: str) -> object:
    args = [
        "collect",
        "--out",
        str(out),
        "--seed",
        "4",
        *GRID,
        "--robot",
        "rcx",
        "--port",
        world.port,
        "--z-port",
        str(world.z_port),
        "--can-interface",
        "virtual",
        "--can-channel",
        channel,
        *extra,
    ]
    return runner.invoke(app, args)


def test_collect_through_rcx_grbl_and_can_matches_the_simulator(tmp_path: Path) -> None:
    ch = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        res = _collect_hil(world, tmp_path / "hw.h5", ch)
        assert res.exit_code == 0, res.output
    res = runner.invoke(
        app, ["collect", "--out", str(tmp_path / "sim.h5"), "--seed", "4", *GRID, *SIM]
    )
    assert res.exit_code == 0
    hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
    assert hw.taps.shape == (180, 100, 12) and hw.source == "robot:rcx"
    np.testing.assert_array_equal(hw.taps, sim.taps)
    # Every frame went to a CAN log beside the dataset, readable by `sensor decode`.
    log = tmp_path / "hw.blf"
    res = runner.invoke(app, ["sensor", "decode", str(log), "--out", str(tmp_path / "raw.h5")])
    assert res.exit_code == 0 and "readings from board 14 triangle 0" in res.stdout


def test_robot_fault_mid_grid_keeps_the_taps_and_resumes(tmp_path: Path) -> None:
    ch = f"hil-{next(_channels)}"
    out = tmp_path / "hw.h5"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        world.xy.faults = Faults(disconnect_after_moves=100)  # the link drops in row 2
        res = _collect_hil(world, out, ch)
    assert res.exit_code == 1
    assert "disconnected" in res.stderr or "no reply" in res.stderr
    kept = dataset.read(out.with_name(out.name + ".partial"), partial_ok=True)
    # Every tap before the fault is kept, not only whole rows: the link dropped at the
    # command after the 100th move, the check of where that move ended, so its tap was
    # never made and 99 are kept.
    assert kept.taps.shape[0] == 99
    first_log = (tmp_path / "hw.blf").read_bytes()
    ch2 = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch2, sim=FINGER) as world:
        world.taps = 99  # the emulated world resumes its tap count with the grid
        res = _collect_hil(world, out, ch2, "--resume")
        assert res.exit_code == 0, res.output
    # The interrupted run's raw CAN log is kept as it was; the resumed part logs beside it.
    assert (tmp_path / "hw.blf").read_bytes() == first_log and (tmp_path / "hw.2.blf").exists()
    # A new run beside an earlier run's log does not clobber it without --force.
    ch3 = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch3, sim=FINGER) as world:
        res = _collect_hil(world, tmp_path / "new.h5", ch3, "--can-log", str(tmp_path / "hw.blf"))
    assert res.exit_code == 2 and "hw.blf exists" in res.stderr  # type: ignore[attr-defined]
    runner.invoke(app, ["collect", "--out", str(tmp_path / "sim.h5"), "--seed", "4", *GRID, *SIM])
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(tmp_path / "sim.h5").taps)


def test_hardware_options_errors(tmp_path: Path) -> None:
    res = runner.invoke(app, ["collect", "--out", str(tmp_path / "x.h5"), "--robot", "rcx"])
    assert res.exit_code == 2 and "--port" in res.stderr
    res = runner.invoke(
        app,
        [
            "collect",
            "--out",
            str(tmp_path / "x.h5"),
            "--robot",
            "rcx",
            "--port",
            str(tmp_path / "none"),
        ],
    )
    assert res.exit_code == 2 and "--z-port" in res.stderr


def test_explore_live_through_the_drivers_matches_live_sim(tmp_path: Path) -> None:
    """`explore --live rcx` on the emulated rig traces what `--live sim` traces."""

    runner.invoke(
        app,
        [
            "collect",
            "--out",
            str(tmp_path / "t.h5"),
            "--angle-step",
            "10",
            "--n-angles",
            "36",
            *SIM,
        ],
    )
    runner.invoke(app, ["train", str(tmp_path / "t.h5"), "--out", str(tmp_path / "m.h5")])
    common = [
        "explore",
        "--model",
        str(tmp_path / "m.h5"),
        "--shape",
        "circle-2cm",
        "--threshold",
        "0.8",
        "--seed",
        "5",
        "--max-decisions",
        "12",
    ]
    res = runner.invoke(app, [*common, "--live", "sim", "--out", str(tmp_path / "sim.h5")])
    assert res.exit_code == 0, res.output
    ch = f"hil-{next(_channels)}"
    from tactcli.shapes.library import load_shape

    with EmulatedRig(load_shape("circle-2cm"), run_seed=5 + 1000, channel=ch, sim=FINGER) as world:
        res = runner.invoke(
            app,
            [
                *common,
                "--live",
                "rcx",
                "--port",
                world.port,
                "--z-port",
                str(world.z_port),
                "--can-interface",
                "virtual",
                "--can-channel",
                ch,
                "--out",
                str(tmp_path / "hw.h5"),
            ],
        )
        assert res.exit_code == 0, res.output
    import h5py

    with h5py.File(tmp_path / "sim.h5") as a, h5py.File(tmp_path / "hw.h5") as b:
        np.testing.assert_array_equal(a["runs/angle_dec_deg"][()], b["runs/angle_dec_deg"][()])
        np.testing.assert_allclose(a["taps/log"][()], b["taps/log"][()], atol=1e-9)
        assert b.attrs["mode"] == "live:rcx"
    # The run's CAN log drives the same exploration again, on robots with no skin behind.
    from tactcli.robot.emulators import FakeGrbl, FakeRCX

    rcx, z = FakeRCX(), FakeGrbl()
    try:
        res = runner.invoke(
            app,
            [*common, "--live", "rcx", "--port", rcx.port, "--z-port", z.port,
             "--can-interface", "log", "--can-channel", str(tmp_path / "hw.blf"),
             "--out", str(tmp_path / "again.h5")],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
    finally:
        rcx.close()
        z.close()
    with h5py.File(tmp_path / "hw.h5") as b, h5py.File(tmp_path / "again.h5") as c:
        np.testing.assert_array_equal(b["runs/angle_dec_deg"][()], c["runs/angle_dec_deg"][()])
        np.testing.assert_array_equal(b["taps/log"][()], c["taps/log"][()])


def _rig(world: EmulatedRig, channel: str, **kw: object):  # type: ignore[no-untyped-def]
    from tactcli.robot.hardware import RcxConfig, hardware_rig
    from tactcli.sensor.can_sensor import CanConfig

    rig = hardware_rig(
        RcxConfig(port=world.port, z_port=world.z_port, can=CanConfig(channel=channel))
    )
    for k, v in kw.items():
        setattr(rig, k, v)
    return rig


def test_reflex_lifts_the_finger_and_drops_the_tap() -> None:
    from tactcli.collect.run import tap_generators
    from tactcli.errors import RunError
    from tactcli.robot.reflex import Reflex

    ch = f"hil-{next(_channels)}"
    circle = Circle(PAPER_CIRCLE_RADIUS_MM)
    with EmulatedRig(circle, run_seed=4, channel=ch, sim=FINGER) as world:
        rig = _rig(world, ch, reflex=Reflex(100, 1))  # full contact presses ~180 counts
        try:
            inside = circle.edge_point(0.0) + np.array([[0.0, 5.0]])  # over the object
            with pytest.raises(RunError, match=r"reflex fired: .* reached 100 counts"):
                rig.taps_at(inside, tap_generators(4, 0, 1))
            assert world.z.position[2] > 0  # lifted
        finally:
            rig.close()


def test_the_reflex_stops_an_over_press_and_not_the_nominal_press(tmp_path: Path) -> None:
    """At the default limits (5 taxels at 230 counts) a collect at the nominal 2 mm takes
    every tap, and one pressing 4 mm (the z limit) is stopped by the reflex: one line,
    the finger lifted, the grid kept for --resume."""
    ch = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        res = _collect_hil(world, tmp_path / "ok.h5", ch)
        assert res.exit_code == 0, res.output
    ch = f"hil-{next(_channels)}"
    out = tmp_path / "deep.h5"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        res = _collect_hil(world, out, ch, "--press-depth", "4")
        assert res.exit_code == 1
        assert "the reflex fired" in res.stderr and "reduce --press-depth" in res.stderr
        lines = res.stderr.strip().splitlines()
        assert lines[0].startswith("note: 180 taps")  # the run's cost, said as it started
        assert len(lines) == 2  # then the fault, in one line
        assert world.z.position[2] > 0  # lifted
        assert 0 < world.taps < 90  # stopped within the first row
    assert out.with_name(out.name + ".partial").exists() and not out.exists()


def test_a_dead_taxel_refuses_the_collect_unless_kept(tmp_path: Path) -> None:
    """A taxel the board flags below its window stops a collect at calibration with one
    line naming it; `--out-of-range keep` collects, and the file counts the readings."""
    import json

    for rule in ("refuse", "keep"):
        ch = f"hil-{next(_channels)}"
        out = tmp_path / f"{rule}.h5"
        with EmulatedRig(
            Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER
        ) as world:
            world.mtb.below_window = {7}
            res = _collect_hil(world, out, ch, "--out-of-range", rule, "--n-angles", "1")
        if rule == "refuse":
            assert res.exit_code == 1
            assert "taxel 7 read out of range below the window" in res.stderr
            assert "--out-of-range keep" in res.stderr
            assert world.taps == 0  # refused at calibration, before any press
        else:
            assert res.exit_code == 0, res.output
            d = dataset.read(out)
            assert (d.taps[:, :, 7] == 0).all() and d.taps.max() > 100
            end = json.loads(str(d.attrs["rig_end_json"]))
            assert end["out_of_range"] == "keep" and end["out_of_range_readings"] >= 90 * 100


def test_a_finger_left_pressed_is_lifted_before_the_baseline_is_read() -> None:
    """A run left the finger down: the rig lifts it before it calibrates, so the
    baseline is the skin's at no load (255 - the board's no-load level), not the press."""
    from tactcli.sensor import skin_can

    ch = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        world.z.position[2] = world.z._goal[2] = -2.0  # pressed into the object
        rig = _rig(world, ch)
        try:
            assert world.z.position[2] == 5.0  # lifted first
            np.testing.assert_allclose(rig.sensor.baseline, 255.0 - skin_can.NOLOAD)
        finally:
            rig.close()


def test_safe_stop_lifts_then_stops_the_axes() -> None:
    ch = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        rig = _rig(world, ch)
        rig.xy.move_to(300.0, 130.0)
        world.z.position[2] = -2.0  # as if interrupted mid-tap
        rig.close()
        wait_until(lambda: world.xy.log[-1] == "@SERVO OFF", what="the servo off")
        assert world.z.position[2] > 0


def test_hardware_collect_killed_at_random_points_resumes_bit_exact(tmp_path: Path) -> None:
    """kill -9 a hardware collect (robots on pseudo-terminals, the skin on CAN) at random
    points, resume each time: the grid ends as the plain simulator's, tap for tap."""
    import subprocess
    import sys

    out = tmp_path / "hw.h5"
    part = out.with_name(out.name + ".partial")
    script = Path(__file__).with_name("hil_collect.py")

    def committed() -> int:
        """Where the grid resumes: the taps the run's journal committed (the emulated
        skin keys each tap's noise by its index, so it starts its count there)."""
        from tactcli.formats import journal

        kept = journal.read(journal.journal_path(out))
        if kept is not None:
            return kept.n_taps
        return dataset.recover(part, 90) if part.exists() else 0

    def start() -> subprocess.Popen[bytes]:
        # resume what was committed; a kill before the first commit starts afresh over
        # the run's own CAN log (--force)
        from tactcli.formats import journal

        resumable = part.exists() or journal.journal_path(out).exists()
        extra = ["--resume"] if resumable else ["--force"]
        return subprocess.Popen(
            [sys.executable, str(script), str(out), str(committed()), *extra],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    rng = np.random.default_rng(11)
    kills = kill_at_random(start, 3, rng, (2.0, 3.5))
    while not out.exists():
        assert start().wait(timeout=300) == 0
    assert kills >= 2, kills
    from tests.hil_collect import GRID as HIL_GRID

    sim = tmp_path / "sim.h5"
    runner.invoke(app, ["collect", "--out", str(sim), "--seed", "4", *HIL_GRID, *SIM])
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(sim).taps)


@pytest.mark.parametrize("robot", ["rcx", "grbl"])
def test_taps_wait_for_moves_that_take_time(tmp_path: Path, robot: str) -> None:
    """Grbl answers `ok` to a move when it is planned, not when it ends. With axes that
    take time, the tap window must still open on a finger that is down (and XY must move
    only once z is up): the taps equal the simulator's."""
    ch = f"hil-{next(_channels)}"
    grid = ["--angle-step", "90", "--n-angles", "1"]
    out = tmp_path / "slow.h5"
    with EmulatedRig(
        Circle(PAPER_CIRCLE_RADIUS_MM),
        run_seed=4,
        channel=ch,
        robot=robot,
        sim=FINGER,
        seconds_per_mm=0.003,
    ) as world:
        rig = ["--robot", robot, "--port", world.port]
        if world.z_port:
            rig += ["--z-port", str(world.z_port)]
        args = ["collect", "--out", str(out), "--seed", "4", *grid, *rig]
        can = ["--can-interface", "virtual", "--can-channel", ch, *SIM]
        res = runner.invoke(app, [*args, *can])
        assert res.exit_code == 0, res.output
    sim = tmp_path / "sim.h5"
    runner.invoke(app, ["collect", "--out", str(sim), "--seed", "4", *grid, *SIM])
    np.testing.assert_array_equal(dataset.read(out).taps, dataset.read(sim).taps)


def test_a_rig_that_fails_to_open_lifts_and_stops_what_it_opened(tmp_path: Path) -> None:
    """The robot's ports open, then the skin's bus does not: the finger is lifted, the
    RCX's servo is switched off and the error is one line."""
    ch = f"hil-{next(_channels)}"
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        args = ["collect", "--out", str(tmp_path / "x.h5"), "--seed", "4", *GRID]
        rig = ["--robot", "rcx", "--port", world.port, "--z-port", str(world.z_port)]
        res = runner.invoke(app, [*args, *rig, "--can-interface", "no-such-adapter", *SIM])
        wait_until(lambda: world.xy.log[-1] == "@SERVO OFF", what="the servo off")
        assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1, res.output
        assert world.z.position[2] > 0  # lifted
        assert world.xy.log[-1] == "@SERVO OFF"
    assert not (tmp_path / "x.h5").exists()


def test_drift_compensation_tracks_a_drifting_skin_between_taps(tmp_path: Path) -> None:
    """A skin whose baseline drifts (here 0.002 counts a reading: 0.3 a tap with the idle
    readings between, 54 over the grid) reads ever more pressure without compensation;
    `--drift-rate` tracks the baseline on the unloaded readings between taps, as the
    iCub's skinManager does, and the taps stay the simulator's to within the drift
    inside one tap. (A taxel pressed to the skin's 8-bit ceiling cannot show the drift
    either way, so the comparison is over the taxels the finger loads below it.) The run
    records the skin's last baseline."""
    import json

    sim_out = tmp_path / "sim.h5"
    res = runner.invoke(app, ["collect", "--out", str(sim_out), "--seed", "4", *GRID, *SIM])
    assert res.exit_code == 0
    sim = dataset.read(sim_out).taps.astype(np.float64)
    err = {}
    for rate in ("0", "0.2"):
        ch = f"hil-{next(_channels)}"
        circle = Circle(PAPER_CIRCLE_RADIUS_MM)
        with EmulatedRig(circle, 4, ch, sim=FINGER, drift_per_reading=0.002) as world:
            out = tmp_path / f"hw-{rate}.h5"
            res = _collect_hil(world, out, ch, "--drift-rate", rate)  # type: ignore[assignment]
            assert res.exit_code == 0, res.output
        hw = dataset.read(out)
        loaded = (sim > 0) & (sim < 180)  # touched, and below the ceiling
        err[rate] = float(np.abs(hw.taps.astype(np.float64) - sim)[loaded].mean())
        end = json.loads(str(hw.attrs["rig_end_json"]))
        assert end["drift_rate"] == float(rate)
    assert err["0"] > 15.0  # the late taps read the drift as pressure
    assert err["0.2"] < 1.0
    assert (
        json.loads(str(dataset.read(tmp_path / "hw-0.2.h5").attrs["rig_end_json"]))["drift_updates"]
        > 100 * 180 / 4
    )


def test_a_collect_replays_tap_for_tap_from_its_own_can_log(tmp_path: Path) -> None:
    """The CAN log a hardware collect writes drives a second collect (`--can-interface
    log`) on robots with no skin behind them: the markers it holds where each tap began
    make the replay drop what the run dropped, so the taps are the run's, bit for bit."""
    from tactcli.robot.emulators import FakeGrbl, FakeRCX

    ch = f"hil-{next(_channels)}"
    # two taps a class 0.5 mm apart (72 taps, not 180): each replayed press takes its time
    few = ["--position-step", "0.5", "--taps-per-class", "2"]
    with EmulatedRig(Circle(PAPER_CIRCLE_RADIUS_MM), run_seed=4, channel=ch, sim=FINGER) as world:
        res = _collect_hil(world, tmp_path / "hw.h5", ch, *few)
        assert res.exit_code == 0, res.output
    # a press that takes time: the reflex looks at the skin while it descends
    rcx, z = FakeRCX(), FakeGrbl(seconds_per_mm=0.01)
    try:
        log = str(tmp_path / "hw.blf")
        res = runner.invoke(
            app,
            ["collect", "--out", str(tmp_path / "replay.h5"), "--seed", "4", *GRID,
             "--robot", "rcx", "--port", rcx.port, "--z-port", z.port,
             "--can-interface", "log", "--can-channel", log, *few],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
    finally:
        rcx.close()
        z.close()
    hw, replay = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "replay.h5")
    np.testing.assert_array_equal(replay.taps, hw.taps)
    # the same log without its markers (as `sensor record` writes) reads frames in order
    import can

    from tactcli.sensor.can_sensor import MARKER_ID, LogBus

    marked = LogBus(log)
    assert marked.marked
    marked.shutdown()
    with can.Logger(str(tmp_path / "plain.asc")) as out, can.LogReader(log) as frames:
        for msg in frames:
            if msg.arbitration_id != MARKER_ID:
                out(msg)
    plain = LogBus(tmp_path / "plain.asc")
    assert not plain.marked and plain.recv(timeout=0.0) is None  # nothing is "queued"
    plain.shutdown()

"""The paper's LEGO NXT z axis, driven through its direct commands against an emulated
brick on a pseudo-terminal (the bytes its Bluetooth serial port carries)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import RunError, UsageError
from tactcli.formats import dataset
from tactcli.robot import nxt
from tactcli.robot.emulators import FakeNxt, FakeRCX
from tactcli.robot.nxt import NxtConfig, NxtLink, NxtZ
from tests.helpers import firing_depths

runner = CliRunner()
CFG = NxtConfig(mm_per_degree=0.02, home_mm=5.0, timeout_s=5.0)
FAST = 2000.0  # emulated degrees a second per unit of power: tests need not wait


def _axis(brick: FakeNxt, cfg: NxtConfig = CFG) -> NxtZ:
    return NxtZ(NxtLink(brick.port), cfg, depth_mm=2.0)


def test_homing_drives_up_to_the_switch_and_counts_heights_from_it() -> None:
    brick = FakeNxt(switch_deg=400.0, deg_per_s_per_power=FAST)
    try:
        z = _axis(brick)
        z.home()
        assert brick.angle() >= 400.0  # stopped on the switch
        assert z.height() == pytest.approx(5.0, abs=3 * 0.02)
        assert not brick.powered
        z.close()
    finally:
        brick.close()


def test_a_press_and_a_retract_end_before_they_return() -> None:
    """Each move is a tacho-limited turn, awaited until the motor reports itself idle at
    its target: the tap window opens on a finger that is down."""
    brick = FakeNxt(deg_per_s_per_power=300.0)  # 9,000 deg/s at power 30: ~40 ms a move
    try:
        z = _axis(brick)
        z.home()
        z.press()
        assert not brick._running()
        assert z.height() == pytest.approx(-2.0, abs=3 * 0.02)
        z.retract()
        assert not brick._running()
        assert z.height() == pytest.approx(5.0, abs=3 * 0.02)
        assert brick.log.count(nxt.SET_OUTPUT_STATE) >= 3  # home, press, retract
        z.close()
        assert not brick.powered  # closing switched the motor off
    finally:
        brick.close()


def test_homing_without_the_switch_gives_up_with_the_motor_off() -> None:
    brick = FakeNxt(switch_deg=1e9, deg_per_s_per_power=FAST)
    try:
        z = _axis(brick, NxtConfig(0.02, 5.0, home_travel_mm=2.0, timeout_s=5.0))
        with pytest.raises(RunError, match="without closing the touch switch"):
            z.home()
        assert not brick.powered
        z.close()
    finally:
        brick.close()


def test_a_move_before_homing_is_refused() -> None:
    brick = FakeNxt(deg_per_s_per_power=FAST)
    try:
        z = _axis(brick)
        with pytest.raises(RunError, match="homed"):
            z.press()
        assert nxt.SET_OUTPUT_STATE not in brick.log  # nothing was sent to the motor
        z.close()
    finally:
        brick.close()


def test_a_silent_brick_is_one_line() -> None:
    brick = FakeNxt(silent=True)
    try:
        link = NxtLink(brick.port, timeout_s=0.3)
        with pytest.raises(RunError, match="no reply from the NXT brick"):
            link.request(nxt.GET_OUTPUT_STATE, bytes((0,)))
        link.close()
    finally:
        brick.close()


@pytest.mark.parametrize(
    ("cfg", "words"),
    [
        (NxtConfig(0.0, 5.0), "--nxt-mm-per-degree"),
        (NxtConfig(5.0, 5.0), "--nxt-mm-per-degree"),
        (NxtConfig(float("nan"), 5.0), "--nxt-mm-per-degree"),
        (NxtConfig(0.02, 0.0), "--nxt-home-height"),
        (NxtConfig(0.02, float("inf")), "--nxt-home-height"),
    ],
)
def test_the_build_measurements_are_checked(cfg: NxtConfig, words: str) -> None:
    with pytest.raises(UsageError, match=words):
        cfg.check()


def test_collect_on_an_rcx_with_the_nxt_z_axis_taps_what_the_simulator_taps(
    tmp_path: Path,
) -> None:
    """The paper's rig (RCX x-y, NXT z) through the real drivers, with the simulated skin
    reading the pose they report: the same taps as `--robot sim`, bit for bit."""
    rcx, brick = FakeRCX(), FakeNxt(deg_per_s_per_power=FAST)
    grid = ["--seed", "4", "--angle-step", "90", "--n-angles", "2"]
    try:
        res = runner.invoke(
            app,
            ["collect", "--out", str(tmp_path / "hw.h5"), *grid, "--robot", "rcx",
             "--port", rcx.port, "--z-axis", "nxt", "--z-port", brick.port,
             "--nxt-mm-per-degree", "0.02", "--nxt-home-height", "5", "--sensor", "sim"],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
        assert not brick.powered  # the run ended with the motor off
    finally:
        rcx.close()
        brick.close()
    res = runner.invoke(app, ["collect", "--out", str(tmp_path / "sim.h5"), *grid])
    assert res.exit_code == 0
    hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
    assert hw.taps.shape == (180, 100, 12)
    np.testing.assert_array_equal(hw.taps, sim.taps)
    assert brick.log.count(nxt.SET_OUTPUT_STATE) >= 2 * 180  # a press and a retract a tap


def test_the_nxt_axis_on_the_emulated_can_skin_taps_what_the_simulator_taps(
    tmp_path: Path,
) -> None:
    """The whole paper rig emulated: RCX x-y, the NXT z axis (its switch 5 mm above the
    object) and the MTB on CAN, which sends a tap when the NXT stops below the object's
    top. Through the real drivers, the taps are the simulator's, bit for bit."""
    from tactcli.paper import CIRCLE_RADIUS_MM
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.sensor import profiles
    from tactcli.shapes import Circle

    ch = "nxt-can"
    grid = ["--seed", "4", "--angle-step", "90", "--n-angles", "1"]
    finger = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    with EmulatedRig(Circle(CIRCLE_RADIUS_MM), 4, ch, sim=finger, nxt_home_mm=5.0) as world:
        res = runner.invoke(
            app,
            ["collect", "--out", str(tmp_path / "hw.h5"), *grid, "--robot", "rcx",
             "--port", world.port, "--z-axis", "nxt", "--z-port", str(world.z_port),
             "--nxt-mm-per-degree", "0.02", "--nxt-home-height", "5",
             "--can-interface", "virtual", "--can-channel", ch],
        )  # fmt: skip
        assert res.exit_code == 0, res.output
        assert world.taps == 90 and not world.z.powered
    res = runner.invoke(app, ["collect", "--out", str(tmp_path / "sim.h5"), *grid])
    assert res.exit_code == 0
    hw, sim = dataset.read(tmp_path / "hw.h5"), dataset.read(tmp_path / "sim.h5")
    assert hw.taps.max() > 100
    np.testing.assert_array_equal(hw.taps, sim.taps)


def _limited_turn(z: NxtZ, power: int, limit: int) -> None:
    """A tacho-limited turn as a driver that trusts the limit to be relative to where
    the motor stands would send it (no `_goal_here`)."""
    z._send_output(power, nxt.MOTOR_ON | nxt.BRAKE | nxt.REGULATED, nxt.RUN_RUNNING, limit)


def test_the_emulated_brick_adds_each_limit_to_its_last_goal_as_the_firmware_does() -> None:
    """d_output.c: a new tacho limit adds to the goal, so after homing stopped short at
    the switch (its 3,000-degree limit mostly unspent), a limited turn down from the
    position stops at once: the fault a driver that ignores the goal would have."""
    brick = FakeNxt(switch_deg=400.0, deg_per_s_per_power=FAST)
    try:
        z = _axis(brick)
        z.home()  # its limit ends far above the switch
        top = brick.angle()
        _limited_turn(z, -30, 350)  # 7 mm down, by the standing position's reckoning
        assert not brick._running() and brick.angle() == pytest.approx(top)
        z.close()
    finally:
        brick.close()


def test_every_move_lands_on_its_target_after_a_cut_short_homing_overshoots_and_reversals() -> None:
    """The driver puts the brick's goal where the motor stands before each limited turn:
    the first press after homing goes down, and ten press-and-lift reversals (each
    overshooting 2 degrees) land each time within the tolerance instead of drifting by
    twice the overshoot a reversal."""
    brick = FakeNxt(switch_deg=400.0, deg_per_s_per_power=FAST, overshoot_deg=2)
    try:
        z = _axis(brick)
        z.home()
        for _ in range(10):
            z.press()
            assert z.height() == pytest.approx(-2.0, abs=3 * 0.02)
            z.retract()
            assert z.height() == pytest.approx(5.0, abs=3 * 0.02)
        z.close()
    finally:
        brick.close()


def test_a_lift_after_a_press_cut_short_goes_up() -> None:
    """A downward turn stopped part way (a fault, Ctrl-C) leaves most of its limit in
    the brick's goal; the lift that follows goes up to the clearance, never further
    down."""
    brick = FakeNxt(switch_deg=400.0, deg_per_s_per_power=FAST)
    try:
        z = _axis(brick)
        z.home()
        z.move_to(0.5)  # just above contact
        start = brick.angle()
        _limited_turn(z, -30, 1000)  # a long way down ...
        z.off()  # ... stopped at once, most of it unspent
        stopped = brick.angle()
        assert stopped <= start
        z.lift_now()
        assert z.height() == pytest.approx(5.0, abs=3 * 0.02)
        assert brick.angle() > stopped
        z.close()
    finally:
        brick.close()


def test_the_reflex_holds_a_4_mm_nxt_press_part_way_down() -> None:
    """The reflex watches the NXT axis's descent as it watches a Grbl's: a 4 mm press
    (the z limit) in full contact is held at a poll whose reading fires, within 0.5 mm of
    the shallowest depth whose reading fires and short of 4 mm, then lifted."""
    from tactcli.robot.hardware import RcxConfig, SensorKind, ZAxisKind, hardware_rig
    from tactcli.sensor.sim_skin import SimSkinConfig
    from tactcli.shapes import Circle

    rcx, brick = FakeRCX(), FakeNxt()  # 10 degrees a second a unit of power: it takes time
    rig = hardware_rig(
        RcxConfig(
            port=rcx.port,
            z_port=brick.port,
            sensor=SensorKind.sim,
            z_axis=ZAxisKind.nxt,
            nxt=NxtConfig(mm_per_degree=0.02, home_mm=5.0, timeout_s=20.0),
            press_depth_mm=4.0,
        ),
        SimSkinConfig(Circle(10.0), run_seed=1),
    )
    inside = np.array([[0.0, 4.0]])  # 6 mm inside the edge: full contact
    try:
        fires = firing_depths(rig, inside[0])
        assert fires and 0.5 < fires[0] < 3.5  # the condition is met part way down
        with pytest.raises(RunError, match="the reflex fired during the press") as held:
            rig.taps_at(inside, [np.random.default_rng(0)])
        assert rig.z.height() > 0  # lifted
    finally:
        rig.close()
        rcx.close()
        brick.close()
    assert not brick.powered  # the run ended with the motor off
    z = float(str(held.value).split(" mm, z ")[1].split(" mm")[0])
    assert fires[0] - 1e-9 <= -z <= fires[0] + 0.5 < 4.0, (z, fires[0])

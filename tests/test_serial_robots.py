"""The serial robots against fake controllers on pseudo-terminals: moves, replies, faults."""

from __future__ import annotations

import pytest

from tactcli.errors import RunError, UsageError
from tactcli.robot.emulators import FakeGrbl, FakeRCX, Faults
from tactcli.robot.serial_line import CartesianRobot, GrblDialect, LineDevice, RCXDialect


def robot(fake, dialect, **kw) -> CartesianRobot:  # type: ignore[no-untyped-def]
    return CartesianRobot(LineDevice(fake.port, dialect, timeout_s=kw.pop("timeout", 1.0)), **kw)


@pytest.mark.parametrize(("fake_cls", "dialect"), [(FakeRCX, RCXDialect), (FakeGrbl, GrblDialect)])
def test_moves_and_position(fake_cls, dialect) -> None:  # type: ignore[no-untyped-def]
    fake = fake_cls()
    try:
        r = robot(fake, dialect())
        r.move_to(120.5, 80.25)
        x, y, _ = r.position()
        assert (x, y) == pytest.approx((120.5, 80.25))
        assert fake.moves == 1
        r.close()
    finally:
        fake.close()


def test_rcx_speaks_its_protocol() -> None:
    fake = FakeRCX()
    try:
        r = robot(fake, RCXDialect())
        r.move_to(10, 20)
        r.stop()
        r.close()
        assert fake.log[0] == "@SERVO ON"
        assert fake.log[1] == "@MOVE P, 10.000 20.000 0 0 0 0, S=20"
        assert RCXDialect.settings.baudrate == 9600 and RCXDialect.settings.parity == "O"
    finally:
        fake.close()


def test_workspace_limits_refuse_before_moving() -> None:
    fake = FakeRCX()
    try:
        r = robot(fake, RCXDialect())
        with pytest.raises(UsageError, match="outside the workspace"):
            r.move_to(700, 10)
        assert fake.moves == 0
        r.close()
    finally:
        fake.close()


@pytest.mark.parametrize(
    ("fake", "dialect", "words"),
    [
        (lambda: FakeRCX(Faults(refuse={"@MOVE"})), RCXDialect, r"refused .*NG \(4\.201:Soft"),
        (lambda: FakeGrbl(Faults(refuse={"G1"})), GrblDialect, "refused .*error:22"),
        (lambda: FakeGrbl(Faults(alarm_after_moves=2)), GrblDialect, "raised ALARM:1"),
        (lambda: FakeRCX(Faults(silent_after_moves=1)), RCXDialect, "no reply .* within"),
    ],
)
def test_controller_faults_are_clear_errors(fake, dialect, words) -> None:  # type: ignore[no-untyped-def]
    f = fake()
    try:
        r = robot(f, dialect(), timeout=0.3)
        with pytest.raises(RunError, match=words):
            for x in range(5):
                r.move_to(10 + x, 10)
        r.close()
    finally:
        f.close()


def test_disconnect_mid_run_is_a_clear_error() -> None:
    f = FakeRCX(Faults(disconnect_after_moves=2))
    try:
        r = robot(f, RCXDialect(), timeout=0.3)
        with pytest.raises(RunError, match=r"disconnected|no reply"):
            for x in range(5):
                r.move_to(10 + x, 10)
    finally:
        f.close()


def test_bad_port_is_a_usage_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(UsageError, match="cannot open the rcx port"):
        LineDevice(str(tmp_path / "no-such-tty"), RCXDialect())


def test_grbl_is_reset_and_heard_before_any_command() -> None:
    """Opening the port resets a Grbl board; tactcli sends a soft reset (Ctrl-X) and
    waits for the banner, so no command goes to a controller still booting."""
    fake = FakeGrbl()
    try:
        dev = LineDevice(fake.port, GrblDialect(), timeout_s=1.0)
        assert fake.resets == 1 and fake.log == []  # nothing sent before the banner
        dev.request("G21")
        assert fake.log == ["G21"]
        dev.port.close()
        LineDevice(fake.port, GrblDialect(), timeout_s=1.0).port.close()  # every open
        assert fake.resets == 2
    finally:
        fake.close()


def test_a_grbl_locked_at_start_or_silent_is_one_clear_line() -> None:
    locked = FakeGrbl(Faults(locked_at_start=True))
    silent = FakeRCX()  # answers no reset: no banner
    try:
        with pytest.raises(RunError, match=r"starts locked in alarm .*\$H.*\$X"):
            LineDevice(locked.port, GrblDialect(), timeout_s=1.0)
        with pytest.raises(RunError, match=r"no grbl banner .* within 0\.3 s of a reset"):
            LineDevice(silent.port, GrblDialect(), timeout_s=0.3)
    finally:
        locked.close()
        silent.close()


def test_a_wrong_controller_is_told_after_the_start_up_wait_not_the_reply_timeout() -> None:
    """A controller's first word (a Grbl's banner, an RCX's reply to @SERVO ON) is awaited
    STARTUP_TIMEOUT_S, under the 5 s reply timeout, so a wrong controller on --port is one
    line within 5 s of the command (benchmarks/bench_dry_run.py times it)."""
    from tactcli.robot.serial_line import STARTUP_TIMEOUT_S, RCXDialect

    assert STARTUP_TIMEOUT_S <= 4.0
    rcx, grbl = FakeRCX(), FakeGrbl()
    try:
        with pytest.raises(RunError, match=rf"no grbl banner .* within {STARTUP_TIMEOUT_S:g} s"):
            LineDevice(rcx.port, GrblDialect(), timeout_s=5.0)
        dev = LineDevice(grbl.port, RCXDialect(), timeout_s=5.0)
        try:
            with pytest.raises(RunError, match=rf"'@SERVO ON' within {STARTUP_TIMEOUT_S:g} s"):
                dev.set_up()
        finally:
            dev.close()
    finally:
        rcx.close()
        grbl.close()


def test_a_lift_mid_press_drops_the_press_and_retracts_at_once() -> None:
    """Ctrl-C or a fault while a press is still under way: the retract must not queue
    behind the press, and no feed hold may pause it. The lift holds (`!`), waits until
    the axes rest, soft-resets (dropping the planned press, keeping the position) and
    only then retracts, returning once z is up."""
    from tactcli.robot.hardware import GrblZ, _lift

    ended: list[list[float]] = []
    grbl = FakeGrbl(on_move=lambda old, new: ended.append(new), seconds_per_mm=0.3)
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        dev.request(dev.dialect.move_z(-2.0, 10.0))  # planned: 0.6 s of travel to go
        _lift(z)
        assert grbl.holds == 1 and grbl.resets == 2  # at the open, and after the hold
        # the press stopped where the hold caught it, a little way down; then the retract
        assert -2.0 < ended[0][2] <= 0.0 and all(p[2] == 5.0 for p in ended[1:])
        assert dev.request("?", query=True)[0].startswith("<Idle|MPos:0.000,0.000,5.000")
        dev.close()
    finally:
        grbl.close()


def test_a_soft_reset_while_moving_locks_grbl() -> None:
    """Why the lift holds first: Grbl reset mid-motion has lost its position and starts
    in alarm; tactcli says so in one line instead of moving on."""
    grbl = FakeGrbl(seconds_per_mm=0.3)
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        dev.request("G1 X10.000 F600")  # under way for 3 s
        with pytest.raises(RunError, match="locked in alarm"):
            dev._start_up()  # a soft reset without the hold
        dev.close()
    finally:
        grbl.close()


def test_grbl_positions_are_work_coordinates_whatever_the_report_gives() -> None:
    """Grbl reports MPos or WPos (its $10), and the work offset (WCO) only now and then;
    tactcli's heights are work coordinates (what G1 moves to), MPos - the last WCO."""
    d = GrblDialect()
    assert d.parse_position(["<Idle|MPos:10.000,5.000,-3.000|FS:0,0>"]) is None  # no WCO yet
    assert d.parse_position(["<Idle|MPos:10.000,5.000,-3.000|FS:0,0|WCO:1.000,0.000,-12.500>"]) == (
        pytest.approx((9.0, 5.0, 9.5))
    )
    assert d.parse_position(["<Run|MPos:10.000,5.000,-14.500|FS:0,0>"]) == pytest.approx(
        (9.0, 5.0, -2.0)  # the WCO kept from the last report that had it
    )
    assert d.parse_position(["<Idle|WPos:1.000,2.000,3.000|FS:0,0>"]) == (1.0, 2.0, 3.0)
    with pytest.raises(RunError, match="no MPos or WPos"):
        d.parse_position(["ok"])


@pytest.mark.parametrize("wpos", [False, True])
def test_a_work_zero_at_the_contact_height_is_honoured(wpos: bool) -> None:
    """A user who set z = 0 at the object's top with G10 L20 (as a G-code sender does):
    the press goes 2 mm below it in machine terms, and the driver reports heights above
    contact, whether Grbl reports MPos (with WCO every 10th report) or WPos."""
    from tactcli.robot.hardware import GrblZ

    grbl = FakeGrbl()
    grbl.report_wpos = wpos
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        z.move_to(-12.5)  # jogged down onto the object
        dev.request("G10 L20 P1 Z0")  # z = 0 here
        for _ in range(12):  # past the reports that carry no WCO
            assert z.height() == pytest.approx(0.0)
        z.press()
        assert grbl.position[2] == pytest.approx(-14.5) and z.height() == pytest.approx(-2.0)
        z.retract()
        assert grbl.position[2] == pytest.approx(-7.5) and z.height() == pytest.approx(5.0)
        dev.close()
    finally:
        grbl.close()


def test_a_grbl_that_never_reports_its_work_offset_is_one_line() -> None:
    grbl = FakeGrbl()
    grbl.sends_wco = False
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        with pytest.raises(RunError, match=r"no work offset \(WCO\) in 31 status reports"):
            dev.position()
        dev.close()
    finally:
        grbl.close()


def _grbl_with_soft_limits(**settings: float) -> FakeGrbl:
    """A homed-frame Grbl: soft limits on, 200 mm of travel an axis, the work zero at
    machine (-400?, ...) as a sender's G54 would put it."""
    fake = FakeGrbl()
    fake.settings.update({20: 1, 22: 1, **{int(k[1:]): v for k, v in settings.items()}})
    fake.wco = [-150.0, -100.0, -50.0]  # work (0, 0, 0) is machine (-150, -100, -50)
    return fake


def test_grbl_travel_and_soft_limits_are_read_and_a_move_past_them_is_never_sent() -> None:
    """Grbl's $130-$132 and $20 (read with `$$` at set-up): a move whose machine target
    leaves [-$13x, 0] is refused in one line naming the axis and setting, and the board
    sees nothing; sent anyway, the emulated Grbl would alarm (ALARM:2), as Grbl does."""
    fake = _grbl_with_soft_limits()
    try:
        dev = LineDevice(fake.port, GrblDialect(), timeout_s=1.0)
        r = CartesianRobot(dev)
        assert "$$" in fake.log
        travel = dev.dialect.travel  # type: ignore[attr-defined]
        assert travel.travel_mm == (200.0, 200.0, 200.0) and travel.soft_limits
        r.move_to(100.0, 50.0)  # machine (-50, -50): inside
        assert fake.moves == 1
        assert r.limits == (-50.0, 150.0, -100.0, 100.0)  # the travel, in work mm
        with pytest.raises(UsageError, match=r"x -50\.\.150, y -100\.\.100 mm \(grbl's travel"):
            r.move_to(160.0, 50.0)  # machine x +10: past the switch end
        with pytest.raises(UsageError, match=r"on y: machine y -210\.000 mm, outside -200\.\.0"):
            dev.check_travel(x=10.0, y=-110.0)  # the check behind the limits, per move
        assert fake.moves == 1 and fake.state == "Idle"
        with pytest.raises(RunError, match="ALARM:2"):  # what the check spares the board
            dev.request("G1 X160 Y50 F600")
        assert fake.state == "Alarm" and fake.moves == 1
        r.close()
    finally:
        fake.close()


def test_without_soft_limits_or_homing_grbl_travel_is_not_a_frame_and_moves_go() -> None:
    """$20=0 and $22=0: the machine position starts wherever the axes stood at power-on,
    so the travel bounds nothing; tactcli's own workspace limits apply."""
    fake = FakeGrbl()
    fake.wco = [-150.0, -100.0, -50.0]
    try:
        r = CartesianRobot(LineDevice(fake.port, GrblDialect(), timeout_s=1.0))
        r.move_to(160.0, 50.0)  # machine x +10
        assert fake.moves == 1
        r.close()
    finally:
        fake.close()


def test_a_grbl_z_lift_is_never_refused_and_a_travel_below_the_clearance_is() -> None:
    """A lift goes as high as the travel allows; a z travel whose top is below the
    clearance is refused before the opening lift moves anything."""
    from tactcli.robot.hardware import GrblZ

    fake = _grbl_with_soft_limits()
    fake.wco = [-150.0, -100.0, -3.0]  # the travel's top is 3 mm above contact
    try:
        dev = LineDevice(fake.port, GrblDialect(), timeout_s=1.0)
        dev.set_up()
        z = GrblZ(dev, depth_mm=2.0, clearance_mm=5.0)
        with pytest.raises(UsageError, match=r"ends 3\.000 mm above the contact height"):
            z.rise()
        assert fake.moves == 0
        z.press()
        z.retract()  # clearance 5 is past the top: up to the top, not refused
        assert z.height() == pytest.approx(3.0)
        with pytest.raises(UsageError, match="on z"):
            z.move_to(-210.0)  # a press past the bottom end is refused unsent
        assert fake.moves == 2
        dev.close()
    finally:
        fake.close()


def test_a_move_answered_as_done_that_ended_elsewhere_is_one_line() -> None:
    """After each x-y move the axes' reported position is checked against the target: a
    move that ended 0.5 mm short (an obstacle, a servo that lost its following) stops
    the run before any tap there; within 0.05 mm it is the robot's repeatability."""
    fake = FakeRCX(Faults(short_by_mm=0.5))
    try:
        r = robot(fake, RCXDialect())
        with pytest.raises(RunError, match=r"ended at \(119\.500, 80\.000\) mm, 0\.500 mm from"):
            r.move_to(120.0, 80.0)
        r.close()
    finally:
        fake.close()
    fake = FakeRCX(Faults(short_by_mm=0.02))
    try:
        r = robot(fake, RCXDialect())
        r.move_to(120.0, 80.0)
        assert fake.moves == 1
        r.close()
    finally:
        fake.close()

"""The bench's fault paths against a strict Grbl: the lift under a held move, holds and
alarms from outside, long moves, a lift that cannot rise, Ctrl-C during the lift."""

from __future__ import annotations

import signal
import threading

import pytest

from tactcli.errors import RunError
from tactcli.robot.emulators import FakeGrbl, Faults
from tactcli.robot.hardware import GrblZ, _lift
from tactcli.robot.serial_line import GrblDialect, LineDevice
from tactcli.robot.shield import REFUSED_PRESSES, shielded


def _when_heard(grbl: FakeGrbl, line: str, then: object) -> threading.Thread:
    """Call `then()` as soon as the emulated Grbl hears `line` from now on (a state, not
    a delay)."""
    seen = threading.Event()
    start = len(grbl.heard)

    def watch() -> None:
        while not seen.is_set():
            if any(h == line for _, h in list(grbl.heard)[start:]):
                seen.set()
                then()  # type: ignore[operator]
                return
            threading.Event().wait(0.005)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def test_the_lift_works_while_a_dwell_waits_on_the_press() -> None:
    """A `G4 P0` blocks Grbl's line protocol until the press ends; the lift's status
    polls are real-time bytes, so they are answered meanwhile, and the hold, the reset
    at rest and the retract follow without waiting for the dwell."""
    grbl = FakeGrbl(seconds_per_mm=0.3)  # a 2 mm press: 0.6 s
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        heard = _when_heard(grbl, "G4 P0", lambda: None)
        dev.port.write(b"G1 Z-2.000 F600\nG4 P0\n")  # the press, and the wait on it
        heard.join()
        _lift(z)
        assert grbl.state == "Idle" and grbl.holds == 1 and grbl.resets == 2
        assert grbl.position[2] == pytest.approx(5.0) and z.height() == pytest.approx(5.0)
        dev.close()
    finally:
        grbl.close()


def test_a_feed_hold_from_outside_ends_the_wait_in_one_line_and_the_finger_lifts() -> None:
    grbl = FakeGrbl(seconds_per_mm=0.3)
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        z.retract()
        _when_heard(grbl, "G4 P0", grbl.feed_hold)  # a pendant's hold, mid-press
        with pytest.raises(RunError, match=r"put on hold \(feed hold\).*release the hold"):
            z.press()
        assert grbl.state == "Hold:0" or grbl.state == "Hold:1"
        _lift(z)
        assert grbl.state == "Idle" and z.height() == pytest.approx(5.0)
        dev.close()
    finally:
        grbl.close()


def test_a_move_longer_than_the_reply_timeout_is_awaited() -> None:
    """The reply timeout is for a silent controller, not a long move: a move's wait
    allows its own travel time at the speed, with a margin."""
    grbl = FakeGrbl(seconds_per_mm=0.1)
    try:
        dev = LineDevice(grbl.port, GrblDialect(), timeout_s=0.3)
        z = GrblZ(dev, depth_mm=2.0, clearance_mm=8.0, speed=10.0)
        z.retract()  # 8 mm: 0.8 s, longer than the 0.3 s timeout
        assert grbl.position[2] == pytest.approx(8.0) and grbl.state == "Idle"
        dev.close()
    finally:
        grbl.close()


def test_an_alarm_mid_press_is_cleared_and_the_finger_lifts() -> None:
    """A hard limit (ALARM:1) kills motion and locks Grbl; the lift resets, unlocks
    ($X) and rises, and the press's failure is the alarm's one line."""
    grbl = FakeGrbl(Faults(alarm_after_moves=2), seconds_per_mm=0.01)
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        z.retract()
        with pytest.raises(RunError, match="raised ALARM:1"):
            z.press()
        assert grbl.state == "Alarm"
        grbl.faults = Faults()
        _lift(z)
        assert "$X" in grbl.log and grbl.state == "Idle"
        assert z.height() == pytest.approx(5.0)
        dev.close()
    finally:
        grbl.close()


def test_a_lift_that_cannot_rise_says_where_the_finger_was_left(
    capsys: pytest.CaptureFixture[str],
) -> None:
    grbl = FakeGrbl()
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, depth_mm=2.0)
        z.press()
        grbl.faults = Faults(refuse={"G1 Z5"})  # the retract refused (a soft limit, say)
        _lift(z)
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "could not be lifted" in err[0]
        assert "last at z -2.000 mm above contact" in err[0]
        dev.close()
    finally:
        grbl.close()


def test_ctrl_c_during_the_lift_is_refused_twice_then_abandons_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Ctrl-C as a terminal delivers it, even where the suite was started with SIGINT
    # ignored (a background job of a shell without job control).
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _refused_twice_then_abandoned(capsys)
    finally:
        signal.signal(signal.SIGINT, before)


def _refused_twice_then_abandoned(capsys: pytest.CaptureFixture[str]) -> None:
    finished = False
    with shielded("lifting the finger"):
        for _ in range(REFUSED_PRESSES):
            signal.raise_signal(signal.SIGINT)
        finished = True
    assert finished and "please wait" in capsys.readouterr().err
    with pytest.raises(KeyboardInterrupt), shielded("lifting the finger"):
        for _ in range(REFUSED_PRESSES + 1):
            signal.raise_signal(signal.SIGINT)
    assert "abandoned" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def _collect(port: str, out: str) -> object:
    from typer.testing import CliRunner

    from tactcli.cli import app

    grid = ["--seed", "4", "--angle-step", "90", "--n-angles", "1"]
    return CliRunner().invoke(
        app, ["collect", "--out", out, *grid, "--robot", "grbl", "--port", port, "--sensor", "sim"]
    )


def test_a_board_that_resets_when_its_port_opens_is_refused_before_anything_moves(
    tmp_path: object,
) -> None:
    """An Uno-class board resets when the port opens: its machine position restarts at
    0 wherever the axes are, so a touch-off's zero no longer marks the object. The
    collect says so in one line and sends no move; a touch-off or homing fixes it."""
    grbl = FakeGrbl(Faults(reset_on_open=True))
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev)
        z.move_to(-12.0)  # jogged down onto the object's top ...
        dev.request("G10 L20 P0 Z0")  # ... and touched off there
        z.move_to(5.0)
        dev.close()
        assert grbl.hard_resets == 1
        sent = len(grbl.log)
        res = _collect(grbl.port, f"{tmp_path}/x.h5")
        assert res.exit_code != 0  # type: ignore[attr-defined]
        err = res.stderr.strip().splitlines()  # type: ignore[attr-defined]
        assert len(err) == 1 and "has reset" in err[0] and "touch off again" in err[0]
        assert grbl.hard_resets == 2
        assert not [line for line in grbl.log[sent:] if line.startswith("G1")]  # nothing moved
        assert grbl.physical()[2] == pytest.approx(-7.0)  # still where it was lifted to
    finally:
        grbl.close()


def test_a_run_starts_by_rising_never_by_going_down() -> None:
    """The opening move is up to the clearance from below, and none from above it: a
    finger left high over the object is not driven down to the clearance first."""
    grbl = FakeGrbl()
    try:
        dev = LineDevice(grbl.port, GrblDialect())
        z = GrblZ(dev, clearance_mm=5.0)
        z.move_to(12.0)
        z.rise()
        assert grbl.position[2] == pytest.approx(12.0)
        z.move_to(-1.0)
        z.rise()
        assert grbl.position[2] == pytest.approx(5.0)
        assert [line for line in grbl.log if line.startswith("G1")] == [
            "G1 Z12.000 F600",
            "G1 Z-1.000 F600",
            "G1 Z5.000 F600",
        ]
        dev.close()
    finally:
        grbl.close()


def test_sigterm_to_a_live_exploration_lifts_the_finger_and_says_so(
    small_data: dict[str, object], tmp_path: object
) -> None:
    """SIGTERM (a kill, a batch system's stop) mid-press in `explore --live`: handled as
    Ctrl-C in every command, so the finger is lifted and the axes stopped, one line says
    so, and the exit code is 130."""
    import subprocess
    import sys

    from tactcli.robot.emulators import FakeRCX

    sent = threading.Event()
    presses = [0]
    running: list[subprocess.Popen[str]] = []

    def on_move(old: list[float], new: list[float]) -> None:
        if new[2] < 0 and old[2] >= 0:  # a press has reached its depth
            presses[0] += 1
            if presses[0] == 3 and running:
                running[0].send_signal(signal.SIGTERM)
                sent.set()

    rcx = FakeRCX()
    z = FakeGrbl(seconds_per_mm=0.02, on_move=on_move)
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "tactcli", "explore", "--model", str(small_data["model"]),
             "--live", "rcx", "--port", rcx.port, "--z-port", z.port, "--sensor", "sim",
             "--contours", "1", "--out", f"{tmp_path}/live.h5"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        running.append(proc)
        assert sent.wait(timeout=300), "the exploration never pressed three times"
        _, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 130, stderr
        assert "interrupted" in stderr and "lifted" in stderr
        assert z.position[2] == pytest.approx(5.0)  # up at the clearance
        assert rcx.log[-1] == "@SERVO OFF"
    finally:
        for p in running:
            if p.poll() is None:
                p.kill()
                p.communicate()
        rcx.close()
        z.close()

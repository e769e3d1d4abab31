"""The iCub skin over CAN, on python-can's in-process virtual bus: protocol, taps, logs, faults."""

from __future__ import annotations

import contextlib
import itertools
import threading
from collections.abc import Iterator
from pathlib import Path

import can
import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import RunError
from tactcli.sensor import skin_can
from tactcli.sensor.can_sensor import CanConfig, CanSensor, OutOfRange, VirtualMTB
from tests.helpers import wait_until

runner = CliRunner()
_channels = itertools.count()


@pytest.fixture
def rig() -> tuple[VirtualMTB, CanSensor]:
    """An emulated board and the real sensor code on one virtual channel."""
    ch = f"tactcli-test-{next(_channels)}"
    board = VirtualMTB(ch)
    sensor = CanSensor(
        CanConfig(channel=ch, stall_s=0.05), bus=can.Bus(interface="virtual", channel=ch)
    )
    yield board, sensor
    sensor.close()
    board.close()


def test_ids_and_frames_round_trip() -> None:
    assert skin_can.skin_id(14, 0) == 0x4E0 and skin_can.skin_id(14, 4) == 0x4E4
    assert skin_can.split_id(0x4E3) == (4, 14, 3)
    raw = list(range(240, 228, -1))
    a, b = skin_can.encode_reading(raw, out_of_range=0b1000_0000_0001, error_bits=2)
    assert a[0] == 0x40 and b[0] == 0xC0 and len(a) == len(b) == 8
    rs = skin_can.Reassembler()
    assert rs.feed(0x4E0, a, 1.0) is None
    got = rs.feed(0x4E0, b, 1.0002)
    assert got is not None and list(got.raw) == raw
    assert got.out_of_range == 0b1000_0000_0001 and got.error_bits == skin_can.ERR_NOT_CONNECTED
    assert got.out_of_range_mask()[[0, 11]].all() and got.board == 14
    # Without the diagnostics bytes, frame B is 6 bytes and carries no mask.
    a, b = skin_can.encode_reading(raw, diagnostics=False)
    rs.feed(0x4E1, a, 2.0)
    got = rs.feed(0x4E1, b, 2.0)
    assert got is not None and len(b) == 6 and got.out_of_range == 0 and got.triangle == 1


def test_the_board_is_set_up_by_default_as_the_icub_fingertip() -> None:
    ch = f"tactcli-test-{next(_channels)}"
    mtb = VirtualMTB(ch)
    bus = can.Bus(interface="virtual", channel=ch)
    sensor = CanSensor(CanConfig(channel=ch, stall_s=0.05), bus=bus)  # default set-up
    try:
        mtb.poll_commands()
        cfg = mtb.config
        assert cfg[hex(skin_can.SET_BRD_CFG)] == bytes([0x4D, 1, 20, skin_can.NOLOAD])
        triangle = cfg[hex(skin_can.SET_TRIANG_CFG)]
        assert triangle[3] == 0 and triangle[4] == 1  # no shift, enabled
        assert triangle[5] | (triangle[6] << 8) == 0x2000
        assert hex(skin_can.SET_TXMODE) in cfg
    finally:
        sensor.close()
        mtb.close()


def test_a_board_that_already_streams_is_left_as_it_is_unless_asked() -> None:
    """A running robot's board (already streaming the fingertip at 20 ms) gets no set-up
    by default, and the readings heard while listening are not lost; --can-configure
    sets it up all the same."""
    for configure in (None, True):
        ch = f"tactcli-test-{next(_channels)}"
        mtb = VirtualMTB(ch)
        bus = can.Bus(interface="virtual", channel=ch)
        mtb.publish(np.zeros((60, 12)))  # 60 readings, 20 ms apart, already on the bus
        sensor = CanSensor(CanConfig(channel=ch, stall_s=0.05, configure=configure), bus=bus)
        try:
            mtb.poll_commands()
            assert sensor.configured is (configure is True)
            assert (mtb.config == {}) is (configure is None)
            np.testing.assert_allclose(sensor.calibrate(50), 255 - skin_can.NOLOAD)
            assert sensor.describe()["board_configured"] is (configure is True)
        finally:
            sensor.close()
            mtb.close()


def test_frames_pair_in_either_order_but_never_across_periods() -> None:
    """The MTB's transmit buffer is a stack: B can leave before A. Frames of two periods
    (20 ms apart) never make one reading, whichever came first."""
    raw = list(range(100, 112))
    a, b = skin_can.encode_reading(raw)
    rs = skin_can.Reassembler()
    assert rs.feed(0x4E0, b, 5.0) is None
    got = rs.feed(0x4E0, a, 5.0003)
    assert got is not None and list(got.raw) == raw and got.timestamp == 5.0003  # A's time
    assert rs.feed(0x4E0, a, 6.0) is None  # its B lost ...
    assert rs.feed(0x4E0, b, 6.02) is None  # ... and the next period's B does not pair
    assert rs.faults["missing_frame_b"] == 1
    assert rs.feed(0x4E0, a, 6.0201) is not None  # the next period pairs
    rs.feed(0x4E0, b, 7.0)
    rs.finish()  # a frame left waiting at the end counts
    assert rs.faults == {"garbled": 0, "missing_frame_a": 1, "missing_frame_b": 1}


def test_partners_pair_within_half_the_period_as_an_slcan_host_stamps_them() -> None:
    """slcan stamps a frame when the host reads it: on a loaded host a reading's frames
    come several ms apart. Within half the period they pair; from half on they are the
    next period's and never do."""
    a, b = skin_can.encode_reading(list(range(100, 112)))
    rs = skin_can.Reassembler(max_gap_s=skin_can.pair_gap_s(0.020))
    rs.feed(0x4E0, a, 1.0)
    assert rs.feed(0x4E0, b, 1.0095) is not None  # 9.5 ms late: still this period's
    rs.feed(0x4E0, a, 2.0)
    assert rs.feed(0x4E0, b, 2.0105) is None  # 10.5 ms: half a period or more
    assert rs.faults["missing_frame_b"] == 1
    assert skin_can.Reassembler().max_gap_s == skin_can.pair_gap_s(0.020)  # logs: 50 Hz
    ch = f"tactcli-test-{next(_channels)}"
    cfg = CanConfig(channel=ch, period_s=0.010, configure=False)
    sensor = CanSensor(cfg, bus=can.Bus(interface="virtual", channel=ch))
    assert sensor.reassembler.max_gap_s == 0.005  # a 100 Hz board: 5 ms
    sensor.close()


def test_readings_sent_b_first_are_read_whole(rig) -> None:
    board, sensor = rig
    tap = np.tile(np.arange(12) * 10, (6, 1)) + np.arange(6)[:, None]
    board.publish(tap, b_first={1, 2, 4})
    got = [sensor.read_reading() for _ in range(6)]
    want = skin_can.raw_from_pressure(tap, skin_can.NOLOAD)
    assert [r.raw for r in got] == [tuple(int(v) for v in row) for row in want]
    assert sum(sensor.reassembler.faults.values()) == 0


def test_pressure_conversion_inverts_the_board() -> None:
    p = np.array([0, 10, 200, 255])
    raw = skin_can.raw_from_pressure(p, noload=240)
    assert raw.tolist() == [240, 230, 40, 0]  # saturates at 0
    back = skin_can.pressure_from_raw(raw, baseline=np.full(4, 15.0))
    assert back.tolist() == [0, 10, 200, 240]


def test_tap_through_the_virtual_bus_matches_the_simulated_pressure(rig) -> None:
    board, sensor = rig
    tap = np.random.default_rng(0).integers(0, 200, (100, 12))
    board.idle(50)
    board.publish(tap)
    base = sensor.calibrate(50)
    np.testing.assert_allclose(base, 255 - skin_can.NOLOAD)
    got = sensor.read_tap(100)
    assert got.dtype == np.uint8
    np.testing.assert_array_equal(got, tap)


def test_readings_the_reflex_saw_during_the_press_stay_the_taps_first(rig) -> None:
    """`during_press` takes the readings that have arrived, for the reflex; the tap then
    gives them first, so it is the same 100 readings in order."""
    board, sensor = rig
    tap = np.random.default_rng(1).integers(0, 200, (100, 12))
    board.idle(50)
    sensor.calibrate(50)
    sensor.start_tap()
    board.publish(tap[:30])  # the press is under way: 30 readings have come
    seen: list[np.ndarray] = []

    def all_arrived() -> bool:
        got = sensor.during_press(np.zeros(2), -1.0, 2.0)
        seen.extend([] if got is None else list(got))
        return len(seen) == 30

    wait_until(all_arrived, what="the press's 30 readings")
    np.testing.assert_array_equal(np.array(seen), tap[:30])
    assert sensor.during_press(np.zeros(2), -1.5, 2.0) is None  # nothing new: no waiting
    board.publish(tap[30:])
    np.testing.assert_array_equal(sensor.read_tap(100), tap)
    assert sum(sensor.reassembler.faults.values()) == 0


def test_a_look_between_a_readings_two_frames_waits_for_the_second() -> None:
    """The reflex looks every 20 ms; one that reads frame A before B has come waits for
    B (within the pairing window) instead of leaving A to be split from it."""
    ch = f"tactcli-test-{next(_channels)}"
    cfg = CanConfig(channel=ch, period_s=1.0, configure=False)  # a 0.5 s pairing window
    sensor = CanSensor(cfg, bus=can.Bus(interface="virtual", channel=ch))
    board = can.Bus(interface="virtual", channel=ch)
    a, b = skin_can.encode_reading(list(range(200, 188, -1)))
    cid = skin_can.skin_id(cfg.board, cfg.triangle)
    try:
        board.send(can.Message(arbitration_id=cid, data=a, is_extended_id=False))
        late = threading.Timer(
            0.05, board.send, [can.Message(arbitration_id=cid, data=b, is_extended_id=False)]
        )
        late.start()  # frame B, 50 ms after A
        got = sensor.during_press(np.zeros(2), -1.0, 2.0)
        late.join()
        assert got is not None and got.shape == (1, 12)
        assert sensor.reassembler.faults == {
            "garbled": 0,
            "missing_frame_a": 0,
            "missing_frame_b": 0,
        }
    finally:
        sensor.close()
        board.shutdown()


def test_board_set_up_commands_reach_the_board(rig) -> None:
    board, sensor = rig
    sensor.configure()
    board.poll_commands()
    assert board.config["0x4d"] == bytes([0x4D, 1, 20, skin_can.NOLOAD])
    assert board.config["0x50"][0] == 0x50 and board.config["0x7"] == bytes([0x07, 0])


def test_missing_frame_b_never_gives_half_a_reading(rig) -> None:
    board, sensor = rig
    tap = np.tile(np.arange(12) * 10, (6, 1))
    board.publish(tap, drop_frame_b={1, 3})
    got = [sensor.read_reading() for _ in range(4)]
    assert sensor.reassembler.faults["missing_frame_b"] == 2
    assert all(len(r.raw) == 12 for r in got)
    with pytest.raises(RunError, match="stalled"):
        sensor.read_reading()  # only 4 complete readings were sent


def test_garbled_frames_are_counted_and_dropped(rig) -> None:
    board, sensor = rig
    board.publish(np.full((5, 12), 50), garble={0, 2})
    got = [sensor.read_reading() for _ in range(3)]
    assert sensor.reassembler.faults["garbled"] == 2
    assert sensor.reassembler.faults["missing_frame_a"] == 2  # their B frames
    assert all(r.raw == (skin_can.NOLOAD - 50,) * 12 for r in got)


def test_stalled_bus_is_a_clear_error(rig) -> None:
    board, sensor = rig
    board.publish(np.zeros((100, 12)), stop_after=30)
    with pytest.raises(RunError, match="stalled: no reading from board 14 triangle 0"):
        sensor.read_tap(100)


@pytest.mark.parametrize(
    ("bits", "words"), [(0x2, "is not connected"), (0x1, "does not acknowledge")]
)
def test_a_triangle_the_board_reports_faulty_refuses_the_tap(rig, bits: int, words: str) -> None:
    board, sensor = rig
    board.publish(np.full((3, 12), 40))
    board.publish(np.zeros((3, 12)), error_bits=bits)
    got = [sensor.read_reading() for _ in range(3)]  # the good ones pass
    assert all(r.error_bits == 0 for r in got)
    with pytest.raises(RunError, match=f"board 14 triangle 0 {words}"):
        sensor.read_reading()


def test_a_taxel_out_of_range_below_its_window_refuses_the_tap_and_full_scale_is_kept(
    rig,
) -> None:
    """The out-of-range rule: a taxel flagged at the top of the scale (raw 0) is a full
    press and kept; one flagged below its window (raw 255: its capacitance under the
    CDC offset) cannot sense a press, so the tap is refused naming it."""
    board, sensor = rig
    full = np.zeros((2, 12))
    full[:, 4] = 240  # pressed past the 8-bit range: raw 0, bit set
    board.publish(full)
    got = [sensor.read_reading() for _ in range(2)]
    assert all(r.out_of_range == 1 << 4 and r.raw[4] == 0 for r in got)
    assert sensor.saturated_readings == 2
    board.publish(np.zeros((1, 12)), below_window={3, 9})
    with pytest.raises(RunError, match=r"board 14 triangle 0 taxels 3, 9 read out of range "):
        sensor.read_reading()


def test_the_keep_rule_keeps_and_counts_taps_with_a_dead_taxel() -> None:
    from dataclasses import replace

    ch = f"tactcli-test-{next(_channels)}"
    board = VirtualMTB(ch)
    cfg = CanConfig(channel=ch, stall_s=0.05, out_of_range=OutOfRange.keep)
    sensor = CanSensor(cfg, bus=can.Bus(interface="virtual", channel=ch))
    try:
        board.publish(np.full((5, 12), 30.0), below_window={0})
        tap = sensor.read_tap(5)
        assert tap[:, 0].tolist() == [0] * 5 and (tap[:, 1:] == 30).all()
        assert sensor.out_of_range_readings == 5
        assert sensor.describe()["out_of_range"] == "keep"
        # and drift tracking never takes a flagged reading for the baseline
        sensor.cfg = replace(cfg, drift_rate=0.5)
        board.publish(np.zeros((5, 12)), below_window={0})
        sensor.flush()
        assert sensor.drift_updates == 0
    finally:
        sensor.close()
        board.close()


def test_a_board_at_another_period_is_refused_at_calibration(rig) -> None:
    board, sensor = rig
    board.publish(np.zeros((50, 12)), period_s=0.04)  # 25 Hz, the files would say 50 Hz
    with pytest.raises(RunError, match=r"every 40\.0 ms, but the data would record 50 Hz"):
        sensor.calibrate(50)
    board.publish(np.zeros((50, 12)), period_s=0.021)  # within the tolerance
    assert sensor.calibrate(50).shape == (12,)


def test_other_boards_and_fingertips_are_ignored(rig) -> None:
    board, sensor = rig
    thumb = VirtualMTB(sensor.cfg.channel, triangle=4)
    try:
        thumb.publish(np.full((3, 12), 99))
        board.publish(np.full((1, 12), 7))
        r = sensor.read_reading()
        assert r.triangle == 0 and r.raw[0] == skin_can.NOLOAD - 7
    finally:
        thumb.close()


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_logs_written_by_python_can_decode(tmp_path: Path, suffix: str) -> None:
    log = tmp_path / f"skin{suffix}"
    raws = np.random.default_rng(1).integers(0, 256, (20, 12))
    with can.Logger(str(log)) as writer:
        t = 0.0
        for i, r in enumerate(raws):
            a, b = skin_can.encode_reading(r, out_of_range=1 << (i % 12), error_bits=i % 2)
            for data in (a, b):
                writer(
                    can.Message(timestamp=t, arbitration_id=0x4E2, data=data, is_extended_id=False)
                )
            t += 0.02
        # An orphan frame B (its A lost), and extended-ID traffic that is not skin data.
        writer(
            can.Message(
                timestamp=t,
                arbitration_id=0x4E2,
                data=bytes([0xC0, 1, 2, 3, 4, 5]),
                is_extended_id=False,
            )
        )
        writer(can.Message(timestamp=t, arbitration_id=0x4E2, data=bytes([0x40] * 8)))
    out = tmp_path / "readings.h5"
    res = runner.invoke(app, ["sensor", "decode", str(log), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert (
        "20 readings from board 14 triangle 2" in res.stdout and "missing_frame_a 1" in res.stdout
    )
    with h5py.File(out) as f:
        assert f.attrs["tactcli_format"] == "skin-readings"
        np.testing.assert_array_equal(f["readings"][()], raws)
        assert f["readings"].dtype == np.uint8 and f["out_of_range"].shape == (20, 12)
        assert f["out_of_range"][()][3, 3] and f["error_bits"][()].tolist()[:3] == [0, 1, 0]
        np.testing.assert_allclose(np.diff(f["timestamps"][()]), 0.02, atol=1e-6)
        assert (f["board"][()] == 14).all() and (f["triangle"][()] == 2).all()


def test_sensor_log_is_written_while_reading(tmp_path: Path) -> None:
    ch = f"tactcli-test-{next(_channels)}"
    board = VirtualMTB(ch)
    log = tmp_path / "run.blf"
    s = CanSensor(
        CanConfig(channel=ch, log=log, stall_s=0.05), bus=can.Bus(interface="virtual", channel=ch)
    )
    board.publish(np.full((10, 12), 30))
    s.read_tap(10)
    s.close()
    board.close()
    res = runner.invoke(app, ["sensor", "decode", str(log), "--out", str(tmp_path / "r.h5")])
    assert res.exit_code == 0 and "10 readings" in res.stdout


def test_decode_bad_input(tmp_path: Path) -> None:
    res = runner.invoke(
        app, ["sensor", "decode", str(tmp_path / "none.blf"), "--out", str(tmp_path / "o.h5")]
    )
    assert res.exit_code == 2 and "does not exist" in res.stderr
    bad = tmp_path / "bad.xyz"
    bad.write_text("not a log")
    res = runner.invoke(app, ["sensor", "decode", str(bad), "--out", str(tmp_path / "o.h5")])
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1


@contextlib.contextmanager
def _transmitting(channel: str) -> Iterator[None]:
    """A board sending 12 counts (a skin at rest a little off its no-load level) on
    `channel` at its own pace from a thread, as a real one would, until the block ends."""
    board = VirtualMTB(channel)
    stop = threading.Event()

    def transmit() -> None:
        while not stop.is_set():
            board.publish(np.full((1, 12), 12))
            stop.wait(0.002)

    t = threading.Thread(target=transmit, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join()
        board.close()


#: The board presses 12 counts from the start, so that is its baseline: 0 pressure.
AT_BASELINE = "pressure " + " ".join(["  0"] * 12)


def test_monitor_reads_a_virtual_board() -> None:
    ch = f"tactcli-test-{next(_channels)}"
    with _transmitting(ch):
        args = ["--can-interface", "virtual", "--can-channel", ch, "--count", "60"]
        res = runner.invoke(app, ["sensor", "monitor", *args])
        assert res.exit_code == 0, res.output
        assert res.stdout.strip() == AT_BASELINE


def test_monitor_as_documented_runs_until_stopped_and_count_0_is_refused() -> None:
    """`sensor monitor` with no --count reads until Ctrl-C: its default passes the
    checks (here the silent bus then stalls it, exit 1); --count 0 is one line, exit 2."""
    ch = f"tactcli-silent-{next(_channels)}"
    args = ["sensor", "monitor", "--can-interface", "virtual", "--can-channel", ch]
    res = runner.invoke(app, args)
    assert res.exit_code == 1 and "stalled" in res.stderr, res.output
    res = runner.invoke(app, [*args, "--count", "0"])
    assert res.exit_code == 2 and "--count must be at least 1" in res.stderr


def test_python_cans_own_configuration_is_used_when_no_can_flag_is_given(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ch = f"tactcli-env-{next(_channels)}"
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", ch)
    with _transmitting(ch):
        res = runner.invoke(app, ["sensor", "monitor", "--count", "60"])
        assert res.exit_code == 0, res.output
        assert res.stdout.strip() == AT_BASELINE
    # With neither flags nor a python-can configuration: one line naming both ways.
    for name in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["sensor", "monitor", "--count", "5"])
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1, res.output
    assert "python-can has no configuration" in res.stderr


def test_a_log_reads_back_as_the_sensor(tmp_path: Path) -> None:
    """A recorded session replays through the same sensor code (`--can-interface log`)."""
    ch = f"tactcli-test-{next(_channels)}"
    board = VirtualMTB(ch)
    log = tmp_path / "session.asc"
    live = CanSensor(
        CanConfig(channel=ch, log=log, stall_s=0.05), bus=can.Bus(interface="virtual", channel=ch)
    )
    tap = np.random.default_rng(3).integers(0, 200, (100, 12))
    board.idle(50)
    board.publish(tap)
    live.calibrate(50)
    got_live = live.read_tap(100)
    live.close()
    board.close()
    replay = CanSensor(CanConfig(interface="log", channel=str(log)))
    replay.calibrate(50)
    np.testing.assert_array_equal(replay.read_tap(100), got_live)
    with pytest.raises(RunError, match="stalled"):
        replay.read_reading()  # the end of the recording is a silent bus
    replay.close()
    res = runner.invoke(
        app,
        [
            "sensor",
            "monitor",
            "--can-interface",
            "log",
            "--can-channel",
            str(log),
            "--count",
            "100",
        ],
    )
    assert res.exit_code == 0, res.output
    # 50 readings set the baseline, then 100 are shown: the last is the tap's last.
    assert res.stdout.strip() == "pressure " + " ".join(f"{int(v):3d}" for v in tap[99])


def test_sensor_record_logs_every_frame_raw_for_decode(tmp_path: Path) -> None:
    """`sensor record` writes the bus's frames to a python-can log, sends nothing, and
    `sensor decode` reads the readings back."""
    from tactcli.sensor.record import record_frames

    ch = f"record-{next(_channels)}"
    mtb = VirtualMTB(ch)
    got: list[int] = []
    cfg = CanConfig(interface="virtual", channel=ch)
    rec = threading.Thread(
        target=lambda: got.append(record_frames(cfg, tmp_path / "r.blf", 10.0, 60))
    )
    try:
        rec.start()
        import can.interfaces.virtual as virtual

        # the recorder's bus is open: the channel has its bus beside the board's
        wait_until(lambda: len(virtual.channels.get(ch, [])) >= 2, what="the recorder's bus")
        mtb.publish(np.full((30, 12), 7.0), period_s=0.001)
        rec.join(timeout=20)
        mtb.poll_commands()
    finally:
        mtb.close()
    assert got == [60] and not rec.is_alive()
    assert mtb.config == {}  # a recording sends the board no set-up
    res = runner.invoke(
        app, ["sensor", "decode", str(tmp_path / "r.blf"), "--out", str(tmp_path / "r.h5")]
    )
    assert res.exit_code == 0 and "30 readings from board 14 triangle 0" in res.stdout
    assert not list(tmp_path.glob(".r.blf*"))  # the temporary name is gone


def test_sensor_record_stops_after_its_seconds_on_a_quiet_bus(tmp_path: Path) -> None:
    ch = f"record-{next(_channels)}"
    res = runner.invoke(
        app,
        ["sensor", "record", "--can-interface", "virtual", "--can-channel", ch,
         "--seconds", "0.3", "--out", str(tmp_path / "quiet.asc")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "0 frames" in res.stdout and (tmp_path / "quiet.asc").exists()


class _FailingBus:
    """An adapter that answers for a while, then fails as an unplugged one does."""

    def __init__(self, inner: can.BusABC, after: int) -> None:
        self.inner, self.left = inner, after

    def recv(self, timeout: float | None = None) -> can.Message | None:
        self.left -= 1
        if self.left < 0:
            raise can.CanOperationError("Failed to receive: device unplugged")
        return self.inner.recv(timeout=timeout)

    def send(self, msg: can.Message) -> None:
        self.inner.send(msg)

    def shutdown(self) -> None:
        self.inner.shutdown()


def test_an_adapter_that_fails_mid_read_is_one_line() -> None:
    ch = f"tactcli-test-{next(_channels)}"
    mtb = VirtualMTB(ch)
    try:
        inner = can.Bus(interface="virtual", channel=ch)
        sensor = CanSensor(CanConfig(channel=ch, configure=False), bus=_FailingBus(inner, 30))
        mtb.idle(40)
        with pytest.raises(RunError, match="the CAN adapter failed while reading board 14") as e:
            sensor.read_tap(40)
        assert "CanOperationError" in str(e.value) and "\n" not in str(e.value)
        sensor.close()
    finally:
        mtb.close()


def test_a_calibration_that_reads_a_load_is_refused() -> None:
    """A finger pressed at calibration would be taken for no load, blinding the reflex
    to every press: a baseline more than 20 counts under the no-load level is refused,
    naming the loaded taxels; one within it is the baseline."""
    ch = f"tactcli-pressed-{next(_channels)}"
    board = VirtualMTB(ch)
    s = CanSensor(CanConfig(channel=ch, stall_s=0.5))
    try:
        pressed = np.zeros((50, 12))
        pressed[:, [3, 4]] = 60.0  # two taxels pressed against the object
        board.publish(pressed)
        with pytest.raises(
            RunError, match=r"reads a load at calibration: taxel\(s\) 3, 4 up to 60"
        ):
            s.calibrate(50)
        board.publish(np.full((50, 12), 15.0))
        np.testing.assert_allclose(s.calibrate(50), 255.0 - (skin_can.NOLOAD - 15))
    finally:
        s.close()
        board.close()

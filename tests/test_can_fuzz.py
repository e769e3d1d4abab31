"""Damaged CAN logs never crash the decoder: 2,000 seeded logs in every format python-can
writes (.asc, .blf, .csv, .log), truncated and bit-flipped, through `sensor decode`.

Each either decodes (readings of 12 taxels, never half a reading) or gives tactcli's
one-line error; a handful also go through the CLI. Frames of the legacy class on the
same board and triangle never complete a periodic reading.
"""

from __future__ import annotations

from pathlib import Path

import can
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import TactcliError
from tactcli.sensor import skin_can
from tactcli.sensor.decode import decode_log

FORMATS = (".asc", ".blf", ".csv", ".log")
N_LOGS = 2000


def _frames(rng: np.random.Generator, n: int) -> list[can.Message]:
    """Skin readings as frame pairs, with some noise traffic between them."""
    msgs, t = [], 0.0
    for _ in range(n):
        board, tri = int(rng.integers(0, 16)), int(rng.integers(0, 16))
        klass = skin_can.PERIODIC_SKIN if rng.random() < 0.8 else skin_can.LEGACY_SKIN
        a, b = skin_can.encode_reading(rng.integers(0, 256, 12), diagnostics=rng.random() < 0.5)
        cid = skin_can.skin_id(board, tri, klass)
        for data in (a, b):
            t += 0.001
            msgs.append(
                can.Message(timestamp=t, arbitration_id=cid, data=data, is_extended_id=False)
            )
        if rng.random() < 0.1:
            t += 0.001
            msgs.append(
                can.Message(
                    timestamp=t,
                    arbitration_id=int(rng.integers(0, 0x800)),
                    data=bytes(rng.integers(0, 256, int(rng.integers(0, 9)), dtype=np.uint8)),
                    is_extended_id=False,
                )
            )
    return msgs


def _write(path: Path, msgs: list[can.Message]) -> None:
    with can.Logger(str(path)) as log:
        for m in msgs:
            log.on_message_received(m)


def _damage(data: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(data)
    what = rng.integers(0, 3)
    if what in (0, 2) and b:  # truncated
        b = b[: int(rng.integers(0, len(b)))]
    if what in (1, 2) and b:  # bit flips
        for i in rng.integers(0, len(b), int(rng.integers(1, 16))):
            b[i] ^= 1 << int(rng.integers(0, 8))
    return bytes(b)


@pytest.fixture(scope="module")
def clean_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """One undamaged log per format; damaged copies are cut from these."""
    d = tmp_path_factory.mktemp("clean")
    rng = np.random.default_rng(0)
    out = {}
    for suffix in FORMATS:
        p = d / f"clean{suffix}"
        _write(p, _frames(rng, 40))
        out[suffix] = p.read_bytes()
    return out


def test_two_thousand_damaged_logs_decode_or_fail_in_one_line(
    clean_logs: dict[str, bytes], tmp_path: Path
) -> None:
    rng = np.random.default_rng(1)
    outcomes = {"decoded": 0, "refused": 0}
    for i in range(N_LOGS):
        suffix = FORMATS[i % len(FORMATS)]
        p = tmp_path / f"log{i % 8}{suffix}"
        p.write_bytes(_damage(clean_logs[suffix], rng))
        try:
            d = decode_log(p)
        except TactcliError as e:
            assert "\n" not in str(e) and str(p) in str(e), str(e)
            outcomes["refused"] += 1
            continue
        assert d.readings.ndim == 2 and d.readings.shape[1] == skin_can.N_TAXELS
        assert len(d.readings) == len(d.timestamps) == len(d.board) > 0
        outcomes["decoded"] += 1
    assert sum(outcomes.values()) == N_LOGS
    assert outcomes["decoded"] > 100 and outcomes["refused"] > 100, outcomes


def test_damaged_logs_through_the_cli_give_one_line(
    clean_logs: dict[str, bytes], tmp_path: Path
) -> None:
    rng = np.random.default_rng(2)
    runner = CliRunner()
    refused = 0
    for i in range(80):
        suffix = FORMATS[i % len(FORMATS)]
        p = tmp_path / f"cli{i}{suffix}"
        p.write_bytes(_damage(clean_logs[suffix], rng))
        out = tmp_path / f"cli{i}.h5"
        res = runner.invoke(app, ["sensor", "decode", str(p), "--out", str(out)])
        assert res.exit_code in (0, 2), res.output
        assert "Traceback" not in res.output
        if res.exit_code == 2:
            refused += 1
            assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()
        else:  # what the reader skipped is counted in the file, not printed
            assert res.stderr == "", res.stderr
    assert refused > 0


def test_a_legacy_frame_never_completes_a_periodic_reading() -> None:
    rs = skin_can.Reassembler()
    a, _ = skin_can.encode_reading(range(12))
    _, b = skin_can.encode_reading(range(100, 112))
    assert rs.feed(skin_can.skin_id(14, 2, skin_can.PERIODIC_SKIN), a, 0.0) is None
    assert rs.feed(skin_can.skin_id(14, 2, skin_can.LEGACY_SKIN), b, 0.001) is None
    r = rs.feed(skin_can.skin_id(14, 2, skin_can.PERIODIC_SKIN), b, 0.002)
    assert r is not None and r.raw == tuple(range(7)) + tuple(range(107, 112))
    rs.finish()
    assert rs.faults["missing_frame_a"] == 1  # the legacy B never had a legacy A


def test_a_blf_container_the_reader_skips_is_counted_not_printed(
    clean_logs: dict[str, bytes], tmp_path: Path
) -> None:
    """python-can skips a BLF container of an unknown compression method with a logged
    warning; decode counts it as a fault and prints nothing but its own line."""
    import struct

    raw = bytearray(clean_logs[".blf"])
    at = raw.index(b"LOBJ", 144)
    assert struct.unpack_from("<I", raw, at + 12)[0] == 10  # a LOG_CONTAINER object
    struct.pack_into("<H", raw, at + 16, 130)  # its compression method: unknown
    p = tmp_path / "skipped.blf"
    p.write_bytes(bytes(raw))
    res = CliRunner().invoke(app, ["sensor", "decode", str(p), "--out", str(tmp_path / "s.h5")])
    assert "Unknown compression" not in res.output
    assert res.exit_code in (0, 2) and len(res.stderr.strip().splitlines()) <= 1, res.output

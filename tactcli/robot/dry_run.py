"""A hardware collect's commands, without the hardware: `collect --dry-run`.

The run goes through the real drivers, against emulated controllers (robot/emulators.py)
with the simulated skin (sensor/sim_skin.py) and into a file that is thrown away, so
what is printed is what a collect with these options would send, in order: each robot
and z-axis command with the port it goes to. Position queries and the NXT's state polls
are left out (`QUERIES`): the first come from the simulated skin, the second from how
long a move takes.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from tactcli.errors import UsageError
from tactcli.robot.emulators import FakeController, FakeNxt, controllers
from tactcli.robot.hardware import SensorKind, ZAxisKind
from tactcli.robot.rig import Robot

if TYPE_CHECKING:
    from tactcli.collect.run import CollectConfig


def collect_commands(cfg: CollectConfig, direct: bool = True) -> list[str]:
    """Every command the collect `cfg` would send, as `port-name: command` lines.
    `direct`: the emulated controllers on in-process ports (False: on ptys, as the tests'
    rigs are; the listing is the same, tested)."""
    from tactcli.collect.run import run

    hw = cfg.hardware
    if hw is None or cfg.robot == Robot.sim:
        raise UsageError("--dry-run shows a real robot's commands; give --robot rcx or grbl")
    # in-process ports (emulated://N): the same drivers and replies, no pty in between
    nxt = hw.z_axis is ZAxisKind.nxt
    emu = controllers(str(cfg.robot), nxt, own_z_port=bool(hw.z_port), direct=direct)
    names: dict[FakeController | FakeNxt, str] = {emu.xy: f"{cfg.robot} {hw.port or '(--port)'}"}
    if emu.z is not None:
        kind = "nxt" if isinstance(emu.z, FakeNxt) else "grbl z"
        names[emu.z] = f"{kind} {hw.z_port or '(--z-port)'}"
    try:
        rehearsal = replace(
            hw,
            port=emu.xy.port,
            z_port=None if emu.z is None else emu.z.port,
            sensor=SensorKind.sim,
        )
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "dry-run.h5"
            run(replace(cfg, out=out, hardware=rehearsal, resume=False, commit_rows=True))
    finally:
        emu.close()
    heard = [
        (t, f"{names[device]}: {line}")
        for device in names
        for t, line in device.heard
        if not _query(line)
    ]
    return [line for _, line in sorted(heard, key=lambda x: x[0])]


#: Left out of the listing: position queries (the simulated skin's, which a CAN skin
#: does not send) and the NXT's state polls (as many as a move takes to end).
QUERIES = ("@?WHRXY", "?", "GETOUTPUTSTATE", "GETINPUTVALUES")


def _query(line: str) -> bool:
    return line.split(" ", 1)[0] in QUERIES

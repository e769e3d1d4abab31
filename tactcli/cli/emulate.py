"""`tactcli emulate`: a Grbl or RCX controller on a pseudo-terminal, to rehearse a rig.

The emulators are the ones the tests drive (robot/emulators.py): Grbl answers `ok` once
a move is planned, reports Run until its time has passed, resets with its banner when a
port opens, and can start locked in alarm. With `--sensor sim` a real robot's commands
need no fingertip, so a whole hardware `collect` or `explore --live` runs from the shell.
"""

from __future__ import annotations

import signal
import threading
from enum import StrEnum
from typing import Annotated

import typer

from tactcli.cli.common import handle_errors, out
from tactcli.robot.emulators import NXT_HOME_MM, NXT_MM_PER_DEGREE, FakeNxt, controllers
from tactcli.robot.hardware import ZAxisKind


class Controller(StrEnum):
    """The controllers tactcli drives."""

    grbl = "grbl"  # a Grbl gantry: x, y and z on one port
    rcx = "rcx"  # the paper's Yamaha RCX x-y robot, with a Grbl z axis on a second port


@handle_errors
def emulate(
    controller: Annotated[
        Controller, typer.Argument(help="grbl (a gantry) or rcx (x-y, with a Grbl z axis).")
    ],
    seconds_per_mm: Annotated[
        float,
        typer.Option(
            help="How long the axes take per mm of travel, s (0: at once). Grbl says ok "
            "when a move is planned, not when it ends, as a real one does."
        ),
    ] = 0.0,
    locked: Annotated[
        bool, typer.Option(help="Start locked in alarm, as Grbl with homing enabled does.")
    ] = False,
    z_axis: Annotated[
        ZAxisKind,
        typer.Option(
            help="The z axis: grbl, or nxt (an NXT brick on its own port, homed on a switch)."
        ),
    ] = ZAxisKind.grbl,
) -> None:
    """Run an emulated controller on a pseudo-terminal until Ctrl-C, printing its port.

    Example: tactcli emulate grbl, then in another shell:
    tactcli collect --robot grbl --port PORT --sensor sim --out rehearsal.h5
    """
    emu = controllers(
        controller.value, z_axis is ZAxisKind.nxt, seconds_per_mm=seconds_per_mm, locked=locked
    )
    try:
        out.print(f"{controller} on {emu.xy.port}")
        hint = f"--robot {controller} --port {emu.xy.port}"
        if isinstance(emu.z, FakeNxt):
            out.print(f"nxt z axis on {emu.z.port}")
            hint += (
                f" --z-axis nxt --z-port {emu.z.port} --nxt-mm-per-degree {NXT_MM_PER_DEGREE}"
                f" --nxt-home-height {NXT_HOME_MM}"
            )
        elif emu.z is not None:
            out.print(f"grbl z axis on {emu.z.port}")
            hint += f" --z-port {emu.z.port}"
        out.print(f"rehearse with: tactcli collect {hint} --sensor sim --out rehearsal.h5")
        out.print("Ctrl-C stops the emulator")
        _wait_for_stop()
    finally:
        moves = sum(c.moves for c in emu.all())
        emu.close()
    out.print(f"stopped after {moves} moves")


def _wait_for_stop() -> None:
    """Block until Ctrl-C or SIGTERM."""
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)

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
from tactcli.robot.emulators import FakeController, FakeGrbl, FakeNxt, FakeRCX, Faults
from tactcli.robot.hardware import ZAxisKind

#: The emulated NXT build: 0.02 mm a motor degree, its switch 5 mm above the object.
NXT_MM_PER_DEGREE = 0.02
NXT_HOME_MM = 5.0
NXT_SWITCH_DEG = 400.0  # how far up from where the brick starts the switch closes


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
    running: list[FakeController | FakeNxt] = []
    try:
        if controller is Controller.rcx:
            xy: FakeController = FakeRCX()
            out.print(f"rcx on {xy.port}")
        else:
            xy = FakeGrbl(Faults(locked_at_start=locked), seconds_per_mm=seconds_per_mm)
            out.print(f"grbl on {xy.port}")
        running.append(xy)
        hint = f"--robot {controller} --port {xy.port}"
        if z_axis is ZAxisKind.nxt:
            # the same travel time per mm at the driver's 30 % power (0: near at once)
            rate = 1.0 / (seconds_per_mm * NXT_MM_PER_DEGREE * 30) if seconds_per_mm else 2000.0
            nxt = FakeNxt(switch_deg=NXT_SWITCH_DEG, deg_per_s_per_power=rate)
            running.append(nxt)
            out.print(f"nxt z axis on {nxt.port}")
            hint += (
                f" --z-axis nxt --z-port {nxt.port} --nxt-mm-per-degree {NXT_MM_PER_DEGREE}"
                f" --nxt-home-height {NXT_HOME_MM}"
            )
        elif controller is Controller.rcx:
            z = FakeGrbl(Faults(locked_at_start=locked), seconds_per_mm=seconds_per_mm)
            running.append(z)
            out.print(f"grbl z axis on {z.port}")
            hint += f" --z-port {z.port}"
        out.print(f"rehearse with: tactcli collect {hint} --sensor sim --out rehearsal.h5")
        out.print("Ctrl-C stops the emulator")
        _wait_for_stop()
    finally:
        moves = sum(c.moves for c in running)
        for c in running:
            c.close()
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

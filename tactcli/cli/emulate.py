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
from tactcli.words import count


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
    can_skin: Annotated[
        bool,
        typer.Option(
            help="Emulate the skin too: the MTB board on an SLCAN USB-CAN adapter (a pty "
            "python-can's slcan interface opens), streaming at 50 Hz in real time what the "
            "fingertip feels on the simulated object (the paper's circle at 300, 150 mm)."
        ),
    ] = False,
    seed: Annotated[
        int, typer.Option(help="With --can-skin: the simulated run's seed (collect's --seed).")
    ] = 1,
) -> None:
    """Run an emulated controller on a pseudo-terminal until Ctrl-C, printing its port.

    Example: tactcli emulate grbl, then in another shell:
    tactcli collect --robot grbl --port PORT --sensor sim --out rehearsal.h5
    """
    if can_skin:
        _emulate_rig(controller, seconds_per_mm, locked, z_axis, seed)
        return
    emu = controllers(
        controller.value, z_axis is ZAxisKind.nxt, seconds_per_mm=seconds_per_mm, locked=locked
    )
    try:
        out.print(f"{controller} on {emu.xy.port}")
        hint = _hint(controller, emu.xy.port, emu.z.port if emu.z is not None else None, z_axis)
        if isinstance(emu.z, FakeNxt):
            out.print(f"nxt z axis on {emu.z.port}")
        elif emu.z is not None:
            out.print(f"grbl z axis on {emu.z.port}")
        out.print(f"rehearse with: tactcli collect {hint} --sensor sim --out rehearsal.h5")
        out.print("Ctrl-C stops the emulator")
        _wait_for_stop()
    finally:
        moves = sum(c.moves for c in emu.all())
        emu.close()
    out.print(f"stopped after {count(moves, 'move')}")


def _hint(controller: Controller, port: str, z_port: str | None, z_axis: ZAxisKind) -> str:
    """The robot options that reach the emulated controllers."""
    hint = f"--robot {controller} --port {port}"
    if z_axis is ZAxisKind.nxt:
        hint += (
            f" --z-axis nxt --z-port {z_port} --nxt-mm-per-degree {NXT_MM_PER_DEGREE}"
            f" --nxt-home-height {NXT_HOME_MM}"
        )
    elif z_port is not None:
        hint += f" --z-port {z_port}"
    return hint


def _emulate_rig(
    controller: Controller, seconds_per_mm: float, locked: bool, z_axis: ZAxisKind, seed: int
) -> None:
    """The whole rig: the controllers, and the skin on an SLCAN adapter, joined to the
    simulated object as the tests' emulated rig joins them (robot/emulated.py)."""
    import os

    from tactcli.paper import CIRCLE_RADIUS_MM
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.robot.emulators import FakeGrbl, Faults
    from tactcli.sensor.slcan_adapter import SlcanAdapter
    from tactcli.shapes.outline import Circle

    channel = f"tactcli-emulate-{os.getpid()}"
    nxt = NXT_HOME_MM if z_axis is ZAxisKind.nxt else None
    with EmulatedRig(
        Circle(CIRCLE_RADIUS_MM), seed, channel, robot=controller.value,
        seconds_per_mm=seconds_per_mm, nxt_home_mm=nxt,
    ) as world:  # fmt: skip
        if locked and isinstance(world.xy, FakeGrbl):
            world.xy.faults = Faults(locked_at_start=True)
        adapter = SlcanAdapter(world.mtb, period_s=0.02)
        try:
            out.print(f"{controller} on {world.port}")
            if world.z_port is not None:
                out.print(f"{'nxt' if nxt else 'grbl'} z axis on {world.z_port}")
            out.print(f"skin (MTB board 14, fingertip 0) on the SLCAN adapter {adapter.port}")
            hint = _hint(controller, world.port, world.z_port, z_axis)
            can = f"--can-interface slcan --can-channel {adapter.port}"
            out.print(
                f"rehearse with: tactcli collect {hint} {can} --seed {seed} --out rehearsal.h5"
            )
            out.print("Ctrl-C stops the emulator")
            _wait_for_stop()
        finally:
            adapter.close()
        out.print(
            f"stopped after {count(world.taps, 'tap')} and "
            f"{count(adapter.sent_readings, 'skin reading')}"
        )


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

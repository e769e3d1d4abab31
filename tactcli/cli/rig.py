"""`tactcli rig`: set a real rig up before a run: home its axes, jog them.

The same drivers and checks as `collect` (robot/hardware.py): limits are checked
before a command is sent, a move completes before the command returns, and a failure
lifts the finger and stops the axes. A jog that succeeds leaves the axes where it put
them (that is what a jog is for); the motors are stopped and the ports closed.
"""

from __future__ import annotations

import contextlib
from typing import Annotated

import typer

from tactcli.cli import hardware_options as hw
from tactcli.cli.checks import CheckedCommand
from tactcli.cli.common import handle_errors, out
from tactcli.errors import UsageError
from tactcli.robot.hardware import HardwareConfig, ZAxisKind, open_axes, release
from tactcli.robot.nxt import NxtLink, NxtZ
from tactcli.robot.rig import Robot

app = typer.Typer(help="Set a real rig up: home its axes, jog them.", no_args_is_help=True)

#: What each controller calls its homing cycle.
HOME_COMMANDS = {Robot.grbl: "$H", Robot.rcx: "@ORIGIN"}
#: A homing cycle may take this long before its controller answers, s.
HOME_TIMEOUT_S = 120.0


def _axes(robot: Robot, axes: hw.AxesArgs) -> HardwareConfig:
    cfg = axes.axes(robot)
    if cfg is None:
        raise UsageError("the sim robot has no axes to set up; give --robot rcx or grbl")
    cfg.check()
    return cfg


@app.command("home", cls=CheckedCommand)
@handle_errors
@hw.axes_options
def home(
    robot: Annotated[Robot, typer.Option(help="The robot: rcx or grbl.")] = Robot.grbl,
    axes: hw.AxesArgs = hw.AxesArgs(),  # the shared robot options, added by @hw.axes_options
) -> None:
    """Run the robot's homing cycle ($H on Grbl, @ORIGIN on an RCX; an NXT z axis homes
    on its touch switch), then stop the axes.

    Example: tactcli rig home --robot grbl --port /dev/ttyACM0
    """
    from tactcli.robot.serial_line import DIALECTS, LineDevice

    cfg = _axes(robot, axes)
    with contextlib.ExitStack() as undo:
        dev = LineDevice(cfg.port, DIALECTS[robot.value](), timeout_s=HOME_TIMEOUT_S)
        undo.callback(dev.close)
        dev.request(HOME_COMMANDS[robot])
        dev.wait_until_still()
        if cfg.z_axis is ZAxisKind.nxt:
            assert cfg.nxt is not None and cfg.z_port
            z = NxtZ(NxtLink(cfg.z_port), cfg.nxt)
            undo.callback(z.close)  # motor off
            z.home()
        out.print(f"homed the {robot} axes" + (" and the NXT z axis" if cfg.nxt else ""))


@app.command("jog", cls=CheckedCommand)
@handle_errors
@hw.axes_options
def jog(
    robot: Annotated[Robot, typer.Option(help="The robot: rcx or grbl.")] = Robot.grbl,
    dx: Annotated[float, typer.Option(help="Move in x, mm (robot frame).")] = 0.0,
    dy: Annotated[float, typer.Option(help="Move in y, mm (robot frame).")] = 0.0,
    dz: Annotated[float, typer.Option(help="Move in z, mm (negative: down).")] = 0.0,
    axes: hw.AxesArgs = hw.AxesArgs(),  # the shared robot options, added by @hw.axes_options
) -> None:
    """Move the axes by (dx, dy, dz) mm and print where they are. Z may go no deeper than
    the press limit below the contact height; x-y stay in the workspace. An NXT z axis
    homes first (its heights are known only from its switch).

    Example: tactcli rig jog --robot grbl --port /dev/ttyACM0 --dz -0.5
    """
    cfg = _axes(robot, axes)
    with contextlib.ExitStack() as undo:  # a failure lifts the finger and stops the axes
        xy, z = open_axes(cfg, undo)
        x, y, _ = xy.position()
        target = z.height() + dz
        if target < -cfg.max_press_mm:
            raise UsageError(
                f"--dz {dz:g} would take z to {target:.2f} mm, past the press limit of "
                f"{cfg.max_press_mm:g} mm below contact; jog less"
            )
        # Up before across, across before down: the finger never crosses lower than it was.
        if dz > 0:
            z.move_to(target)
        if dx or dy:
            xy.move_to(x + dx, y + dy)
        if dz < 0:
            z.move_to(target)
        x, y, _ = xy.position()
        height = z.height()
        undo.pop_all()  # the jog succeeded: the axes stay where it put them
        xy.stop()
        xy.close()
        release(z, xy)  # an NXT's motor off
    out.print(f"at x {x:.3f} y {y:.3f} mm, z {height:.3f} mm above contact")

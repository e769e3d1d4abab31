"""`tactcli rig`: set a real rig up before a run: home its axes, jog them, find the
object's top with the fingertip (touch-off), print a collect's commands (dry-run).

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
from tactcli.cli.collect import collect, dry_run_command
from tactcli.cli.common import handle_errors, out
from tactcli.errors import UsageError
from tactcli.robot.hardware import HardwareConfig, ZAxisKind, open_axes, open_skin, release
from tactcli.robot.nxt import NxtLink, NxtZ
from tactcli.robot.rig import Robot
from tactcli.robot.touch_off import TouchOff, find_contact

app = typer.Typer(
    help="Set a real rig up: home its axes, jog them, find the contact height, rehearse a "
    "collect's commands.",
    no_args_is_help=True,
)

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
        # a Grbl with homing enabled starts locked until it is homed: that is what this is for
        dev = LineDevice(
            cfg.port, DIALECTS[robot.value](), timeout_s=HOME_TIMEOUT_S, locked_ok=True
        )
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
    the press limit below the contact height; x-y stay in the workspace and never move
    with the finger below the contact height (it would drag). An NXT z axis homes first
    (its heights are known only from its switch).

    Example: tactcli rig jog --robot grbl --port /dev/ttyACM0 --dz -0.5
    """
    cfg = _axes(robot, axes)
    with contextlib.ExitStack() as undo:  # a failure lifts the finger and stops the axes
        xy, z = open_axes(cfg, undo, trust_zero=True)
        x, y, _ = xy.position()
        target = z.height() + dz
        if target < -cfg.max_press_mm:
            raise UsageError(
                f"--dz {dz:g} would take z to {target:.2f} mm, past the press limit of "
                f"{cfg.max_press_mm:g} mm below contact; jog less"
            )
        across = target if dz > 0 else z.height()  # the height an x-y move would run at
        if (dx or dy) and across < 0.0:
            raise UsageError(
                f"--dx/--dy with the finger at z {across:.3f} mm, below the contact height, "
                f"would drag it across the object; lift it first (--dz {-across:g} or more "
                "in the same jog) or jog z alone"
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


@app.command("touch-off", cls=CheckedCommand)
@handle_errors
@hw.rig_options
def touch_off(
    robot: Annotated[Robot, typer.Option(help="The robot: rcx or grbl.")] = Robot.grbl,
    step: Annotated[
        float, typer.Option(help="Fine step, mm: the resolution of the contact height.")
    ] = TouchOff.step_mm,
    seek: Annotated[float, typer.Option(help="Coarse step while seeking contact, mm.")] = (
        TouchOff.seek_mm
    ),
    travel: Annotated[
        float, typer.Option(help="The farthest below the start the search goes, mm.")
    ] = TouchOff.travel_mm,
    rig: hw.RigArgs = hw.RigArgs(),  # the shared rig options, added by @hw.rig_options
) -> None:
    """Find the object's top with the fingertip and make it z = 0 (Grbl: the work offset
    of its active coordinate system, G54 unless set otherwise, which Grbl keeps; an NXT
    axis: prints its --nxt-home-height). Start with the
    finger over the object's flat top, a few mm above it: z rises 5 mm (an NXT starts
    from its switch), steps down until the skin reads a touch, then rises to 5 mm
    above it.

    Example: tactcli rig touch-off --robot grbl --port /dev/ttyACM0 --can-channel can0
    """
    from tactcli.paper import CIRCLE_RADIUS_MM
    from tactcli.sensor.sim_skin import SimSkinConfig
    from tactcli.shapes.outline import Circle

    cfg = rig.hardware(robot, None, None)
    if cfg is None:
        raise UsageError("the sim robot has no axes to set up; give --robot rcx or grbl")
    cfg.check()
    # An NXT axis starts homed, at the top of its travel: clear of the object already.
    nxt = cfg.nxt if cfg.z_axis is ZAxisKind.nxt else None
    lift = 0.0 if nxt is not None else TouchOff.lift_mm
    search = TouchOff(step_mm=step, seek_mm=seek, travel_mm=travel, lift_mm=lift)
    search.check(nxt)
    skin = SimSkinConfig(Circle(CIRCLE_RADIUS_MM), run_seed=0)  # for --sensor sim
    with contextlib.ExitStack() as undo:  # a failure lifts the finger and stops the axes
        xy, z = open_axes(cfg, undo, trust_zero=True)
        sensor = open_skin(cfg, xy, z, skin, undo)
        contact = find_contact(z, sensor, search, cfg.reflex)
        z.zero_here()
        z.retract()
        undo.pop_all()  # found: the axes stay up, over the object
        sensor.close()
        xy.stop()
        xy.close()
        release(z, xy)  # an NXT's motor off
    out.print(
        f"touch at z {contact.height_mm:.3f} mm ({contact.start_mm - contact.height_mm:.3f} "
        f"mm below the start, {contact.steps} steps); z = 0 there now, the finger "
        f"{z.clearance_mm:g} mm above it"
    )
    if isinstance(z, NxtZ):
        out.print(
            f"the NXT's touch switch is {z.cfg.home_mm:.3f} mm above contact: give "
            f"--nxt-home-height {z.cfg.home_mm:.3f} to collect and explore"
        )
    else:
        out.print(
            "Grbl keeps it as its active work offset (G54 unless set otherwise): collect "
            "and explore press from it"
        )


app.command("dry-run", cls=CheckedCommand)(dry_run_command(collect))

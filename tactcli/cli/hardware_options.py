"""The options that name a real rig, shared by `collect` and `explore --live`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from tactcli.robot.hardware import HardwareOptions
from tactcli.sensor.can_sensor import CanConfig

Port = Annotated[str, typer.Option("--port", help="Robot serial port (rcx, grbl).")]
ZPort = Annotated[str | None, typer.Option("--z-port", help="Grbl z-axis port (with rcx).")]
ObjectX = Annotated[float, typer.Option(help="Object centre in the robot frame, x mm.")]
ObjectY = Annotated[float, typer.Option(help="Object centre in the robot frame, y mm.")]
CanInterface = Annotated[str, typer.Option(help="python-can interface of the skin.")]
CanChannel = Annotated[str, typer.Option(help="python-can channel of the skin.")]
CanBitrate = Annotated[int, typer.Option(help="CAN bitrate, bit/s.")]
CanBoard = Annotated[int, typer.Option(help="MTB board address (hand boards: 14).")]
CanTriangle = Annotated[int, typer.Option(help="Fingertip: 0 index .. 4 thumb.")]
CanConfigure = Annotated[bool, typer.Option(help="Send the board set-up commands first.")]
CanLog = Annotated[
    Path | None, typer.Option(help="CAN log of every frame (default: beside the output, .blf).")
]


def build(
    robot: str,
    out: Path,
    port: str,
    z_port: str | None,
    object_x: float,
    object_y: float,
    can_interface: str,
    can_channel: str,
    can_bitrate: int,
    can_board: int,
    can_triangle: int,
    can_configure: bool,
    can_log: Path | None,
    press_depth: float | None,
) -> HardwareOptions | None:
    """HardwareOptions for a real robot, or None for the simulator."""
    if robot == "sim":
        return None
    log = can_log if can_log is not None else out.with_suffix(".blf")
    can = CanConfig(
        interface=can_interface,
        channel=can_channel,
        bitrate=can_bitrate,
        board=can_board,
        triangle=can_triangle,
        configure=can_configure,
        log=log,
    )
    return HardwareOptions(
        robot=robot,
        port=port,
        z_port=z_port,
        object_xy=(object_x, object_y),
        press_depth_mm=2.0 if press_depth is None else press_depth,
        can=can,
    )

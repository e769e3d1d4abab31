"""The options that name a real rig, declared once and shared by `collect`, `explore
--live`, `sensor monitor|record` and `rig home|jog`.

`rig_options` adds the robot and skin options to a command and hands it one `RigArgs`;
`can_options` adds the skin's alone (`CanArgs`), `axes_options` the robot's and its z
axis's alone (`AxesArgs`). Each option's name, help and default stand here only, so the
commands cannot drift apart.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Annotated, Any, TypeVar, get_type_hints

import typer

from tactcli.robot.hardware import HardwareConfig, SensorKind, ZAxisKind
from tactcli.robot.nxt import NxtConfig
from tactcli.robot.reflex import REFLEX_COUNTS, REFLEX_TAXELS, Reflex
from tactcli.robot.rig import Robot, config_type
from tactcli.sensor import skin_can
from tactcli.sensor.can_sensor import CanConfig, OutOfRange

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class CanArgs:
    """The skin on its CAN bus (python-can's interface and channel, the MTB's address)."""

    can_interface: Annotated[
        str | None,
        typer.Option(
            help="python-can interface of the skin, e.g. socketcan (default: python-can's "
            "own configuration, CAN_INTERFACE or can.ini)."
        ),
    ] = None
    can_channel: Annotated[
        str | None,
        typer.Option(help="python-can channel of the skin, e.g. can0 (default: as above)."),
    ] = None
    can_bitrate: Annotated[
        int | None, typer.Option(help="CAN bitrate, bit/s; the skin runs at 1000000.")
    ] = None
    can_board: Annotated[
        int, typer.Option("--can-board", help="MTB board address (hand boards: 14).")
    ] = skin_can.HAND_BOARD
    can_triangle: Annotated[
        int, typer.Option("--can-triangle", help="Fingertip: 0 index .. 4 thumb.")
    ] = 0
    can_configure: Annotated[
        bool | None,
        typer.Option(
            "--can-configure/--no-can-configure",
            help="Set the board up first (the iCub fingertip's period, shift and CDC offset). "
            "Default: only if it does not already stream the fingertip at 20 ms (a running "
            "robot's board is left as it is).",
            show_default=False,
        ),
    ] = None

    def config(self, log: Path | None = None) -> CanConfig:
        return CanConfig(
            interface=self.can_interface,
            channel=self.can_channel,
            bitrate=self.can_bitrate,
            board=self.can_board,
            triangle=self.can_triangle,
            configure=self.can_configure,
            log=log,
        )


@dataclass(frozen=True)
class AxesArgs:
    """A Cartesian robot on its serial port and the z axis that taps."""

    port: Annotated[str, typer.Option("--port", help="Robot serial port (rcx, grbl).")] = ""
    z_port: Annotated[
        str | None, typer.Option("--z-port", help="z-axis port: a Grbl board, or the NXT brick.")
    ] = None
    z_axis: Annotated[
        ZAxisKind,
        typer.Option(help="The z axis that taps: grbl, or nxt (the paper's LEGO NXT on --z-port)."),
    ] = ZAxisKind.grbl
    nxt_mm_per_degree: Annotated[
        float | None,
        typer.Option(
            help="NXT z axis: travel per motor degree, mm (negative if it turns the other way up)."
        ),
    ] = None
    nxt_home_height: Annotated[
        float | None,
        typer.Option(help="NXT z axis: its touch switch's height above the object, mm."),
    ] = None

    def nxt(self) -> NxtConfig | None:
        """The NXT build's config, once both of its measurements are given."""
        if self.nxt_mm_per_degree is None or self.nxt_home_height is None:
            return None
        return NxtConfig(mm_per_degree=self.nxt_mm_per_degree, home_mm=self.nxt_home_height)

    def axes(self, robot: Robot | str) -> HardwareConfig | None:
        """The config registered with a real robot's backend (no skin), or None for the
        simulator."""
        cls = config_type(robot)
        if cls is None:
            return None
        cfg: HardwareConfig = cls(
            port=self.port, z_port=self.z_port, z_axis=self.z_axis, nxt=self.nxt()
        )
        return cfg


@dataclass(frozen=True)
class RigArgs(CanArgs, AxesArgs):
    """The robot and its z axis, the skin on CAN, where the object sits, and the CAN log."""

    object_x: Annotated[float, typer.Option(help="Object centre in the robot frame, x mm.")] = 300.0
    object_y: Annotated[float, typer.Option(help="Object centre in the robot frame, y mm.")] = 150.0
    can_log: Annotated[
        Path | None,
        typer.Option(help="CAN log of every frame (default: beside the output, .blf)."),
    ] = None
    drift_rate: Annotated[
        float,
        typer.Option(
            help="Track the skin's baseline drift between taps, as the iCub's skinManager "
            "does: each unloaded reading moves it this fraction of the way (0: off; e.g. 0.05)."
        ),
    ] = 0.0
    out_of_range: Annotated[
        OutOfRange,
        typer.Option(
            help="A taxel the board flags out of range below its window (it cannot sense a "
            "press): refuse the tap, naming the taxel, or keep it (a known dead taxel). "
            "Full-scale taxels are always kept."
        ),
    ] = OutOfRange.refuse
    reflex_counts: Annotated[
        int,
        typer.Option(
            help="The protective reflex lifts the finger at once when --reflex-taxels taxels "
            "read this many counts or more in one reading (the skin decodes to at most 240)."
        ),
    ] = REFLEX_COUNTS
    reflex_taxels: Annotated[
        int,
        typer.Option(
            help="How many taxels at --reflex-counts fire the reflex (an edge tap presses up "
            "to 4 to the ceiling; an over-press, more)."
        ),
    ] = REFLEX_TAXELS
    sensor: Annotated[
        SensorKind,
        typer.Option(
            help="The skin on a real robot: can (the fingertip on its bus) or sim (the "
            "simulator at the pose the robot reports: rehearses a rig with no fingertip)."
        ),
    ] = SensorKind.can

    def hardware(
        self, robot: Robot | str, out: Path | None, press_depth: float | None
    ) -> HardwareConfig | None:
        """The config registered with a real robot's backend, or None for the simulator;
        the CAN log goes beside `out` unless --can-log names one (no `out`: no log unless
        it does)."""
        axes = self.axes(robot)
        if axes is None:
            return None
        log = self.can_log
        if log is None and out is not None:
            log = out.with_suffix(".blf")
        return replace(
            axes,
            object_xy=(self.object_x, self.object_y),
            press_depth_mm=axes.press_depth_mm if press_depth is None else press_depth,
            can=replace(
                self.config(log), drift_rate=self.drift_rate, out_of_range=self.out_of_range
            ),
            sensor=self.sensor,
            reflex=Reflex(self.reflex_counts, self.reflex_taxels),
        )


def _adding(cls: type[Any], name: str) -> Callable[[F], F]:
    """A decorator that adds `cls`'s fields as options and passes them as one `name`."""
    hints = get_type_hints(cls, include_extras=True)  # the Annotated options, bases included
    own = [
        inspect.Parameter(
            f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=hints[f.name]
        )
        for f in fields(cls)
    ]

    def decorate(fn: F) -> F:
        sig = inspect.signature(fn, eval_str=True)
        kept = [p for p in sig.parameters.values() if p.name != name]

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            kwargs[name] = cls(**{p.name: kwargs.pop(p.name) for p in own})
            return fn(*args, **kwargs)

        wrapper.__signature__ = sig.replace(parameters=[*kept, *own])  # type: ignore[attr-defined]
        return wrapper  # type: ignore[return-value]

    return decorate


rig_options = _adding(RigArgs, "rig")
can_options = _adding(CanArgs, "can")
axes_options = _adding(AxesArgs, "axes")

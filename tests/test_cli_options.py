"""The rig options are declared once: collect, explore and sensor monitor take the same."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import typer

from tactcli.cli import app
from tactcli.cli import hardware_options as hw
from tactcli.robot.hardware import GrblConfig, RcxConfig
from tactcli.robot.rig import Robot, config_type


def _options(*path: str) -> dict[str, Any]:
    """A command's options by parameter name, as the real CLI builds them."""
    cmd: Any = typer.main.get_command(app)
    for name in path:
        cmd = cmd.get_command(None, name)  # the root group loads a subcommand on demand
    return {p.name: p for p in cmd.params if p.param_type_name == "option"}


def test_collect_and_explore_take_one_set_of_rig_options_and_monitor_its_can_part() -> None:
    rig = {f for f in hw.RigArgs.__dataclass_fields__}
    can = {f for f in hw.CanArgs.__dataclass_fields__}
    robot = {"port", "z_port", "z_axis", "nxt_mm_per_degree", "nxt_home_height"}
    skin = {"can_log", "sensor", "drift_rate", "reflex_counts", "reflex_taxels", "out_of_range"}
    assert can < rig and {*robot, *skin, "object_x", "object_y"} == rig - can
    collect, explore, monitor = (
        _options("collect"),
        _options("explore"),
        _options("sensor", "monitor"),
    )
    for name in rig:
        a, b = collect[name], explore[name]
        assert (a.opts, a.default, a.help) == (b.opts, b.default, b.help), name
    for name in can:
        assert (
            monitor[name].opts == collect[name].opts
            and monitor[name].default == collect[name].default
        )
    assert monitor["can_board"].opts == ["--can-board"]  # one name, which fits 80 columns
    assert not (rig - can) & set(monitor)


def test_rig_args_build_the_hardware_options_a_robot_needs(tmp_path: Path) -> None:
    args = hw.RigArgs(port="/dev/ttyUSB0", z_port="/dev/ttyACM0", object_x=10.0, can_board=13)
    assert args.hardware("sim", tmp_path / "d.h5", None) is None
    opts = args.hardware("rcx", tmp_path / "d.h5", 1.5)
    assert opts is not None
    assert (opts.robot, opts.port, opts.z_port, opts.object_xy) == (
        "rcx",
        "/dev/ttyUSB0",
        "/dev/ttyACM0",
        (10.0, 150.0),
    )
    assert opts.press_depth_mm == 1.5 and opts.can.board == 13
    assert opts.can.log == tmp_path / "d.blf"  # the CAN log lands beside the output
    assert type(opts) is RcxConfig and type(args.hardware("grbl", tmp_path / "d.h5", 1.0)) is (
        GrblConfig
    )


def test_every_hardware_backend_registers_its_own_config() -> None:
    """Each robot's config names that robot, and checks its own ports before a device opens."""
    from tactcli.errors import UsageError

    for robot in Robot:
        cls = config_type(robot)
        if robot is Robot.sim:
            assert cls is None
            continue
        assert cls is not None and cls.robot is robot
        with pytest.raises(UsageError, match="--port"):
            cls().check()
    with pytest.raises(UsageError, match="--z-port"):
        RcxConfig(port="/dev/ttyUSB0").check()
    GrblConfig(port="/dev/ttyUSB0").check()  # a gantry drives its own z axis
    with pytest.raises(UsageError, match="past the z limit of 4 mm"):
        GrblConfig(port="/dev/ttyUSB0", press_depth_mm=40.0).check()
    with pytest.raises(UsageError, match="choose one of: sim, rcx, grbl"):
        config_type("kuka")


def test_failures_from_outside_tactcli_map_to_one_line() -> None:
    """The classes a stage can meet from the OS and python-can become one line naming
    what failed; anything else stays a bug with its traceback (None)."""
    import can

    from tactcli.cli.common import one_line

    cases = [
        (IsADirectoryError(21, "Is a directory", "data"), "data is a folder"),
        (NotADirectoryError(20, "Not a directory", "f/x.h5"), "part of the path is a file"),
        (FileNotFoundError(2, "No such file", "m.h5"), "m.h5 does not exist"),
        (PermissionError(13, "Permission denied", "/root/x"), "permission denied"),
        (can.CanOperationError("Cannot operate on a closed bus"), "the CAN bus failed"),
        (MemoryError(), "out of memory"),
        (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), "not text"),
    ]  # fmt: skip
    for e, words in cases:
        line = one_line(e)
        assert line is not None and words in line and "\n" not in line, (e, line)
    assert one_line(ZeroDivisionError()) is None


@pytest.mark.parametrize(
    "command",
    [
        ["collect"], ["train"], ["evaluate"], ["explore"], ["benchmark"], ["plot"], ["pipeline"],
        ["info"], ["sensor", "decode"], ["sensor", "monitor"], ["sim", "calibrate"],
        ["sim", "profiles"],
    ],
)  # fmt: skip
def test_every_command_shows_an_example_and_its_choices(command: list[str]) -> None:
    from typer.testing import CliRunner

    from tactcli.cli import app

    res = CliRunner().invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert res.exit_code == 0
    assert f"Example: tactcli {' '.join(command)}" in res.stdout
    if command == ["collect"]:
        assert "sim|rcx|grbl" in res.stdout and "22.92" in res.stdout
        assert "22.9183" not in res.stdout  # defaults print rounded

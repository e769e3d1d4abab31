"""`rig dry-run` of the paper's grid, and a wrong controller's one line.

Bars: <= 5 s for the default grid's dry-run (6,480 taps), the command as a user runs it
(a fresh process, median of 3). The drivers run against emulated controllers on
in-process ports (emulated://N); beside it, the plain reference: the same listing with
the controllers on ptys, as the tests' rigs run (once, in-process), and the ratio.
And <= 5 s from the command to the one line when --robot names the wrong controller
(Grbl's driver on an RCX, the RCX's on a Grbl): the start-up wait, not the reply timeout.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from _common import median_seconds, report

from tactcli.collect.run import CollectConfig
from tactcli.robot.dry_run import collect_commands
from tactcli.robot.hardware import GrblConfig, RcxConfig
from tactcli.robot.rig import Robot

RIGS = {
    "grbl": ["--robot", "grbl", "--port", "/dev/ttyUSB0"],
    "rcx": ["--robot", "rcx", "--port", "/dev/ttyUSB0", "--z-port", "/dev/ttyACM0"],
}


def cli_seconds(args: list[str]) -> float:
    cmd = [sys.executable, "-m", "tactcli", "rig", "dry-run", *args]
    return median_seconds(
        lambda: subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL), repeats=3
    )


def main() -> None:
    for name, args in RIGS.items():
        t = cli_seconds(args)
        report(f"rig dry-run, paper grid, {name} (fresh process, median of 3)", t, bar=5.0)
        hw = (
            GrblConfig(port="/dev/ttyUSB0")
            if name == "grbl"
            else RcxConfig(port="/dev/ttyUSB0", z_port="/dev/ttyACM0")
        )
        cfg = CollectConfig(out=Path("unused.h5"), robot=Robot(name), hardware=hw)
        start = time.perf_counter()
        lines = collect_commands(cfg)
        direct = time.perf_counter() - start
        start = time.perf_counter()
        assert collect_commands(cfg, direct=False) == lines  # the same listing
        pty = time.perf_counter() - start
        report(f"  in-process ports, in-process ({len(lines)} lines)", direct)
        report("  the controllers on ptys (reference)", pty)
        print(f"{'  ratio (ptys / in-process ports)':<58} {pty / direct:10.1f} x")
    wrong_controller()


def wrong_controller() -> None:
    from tactcli.robot.emulators import FakeGrbl, FakeRCX

    rcx, grbl, z = FakeRCX(), FakeGrbl(), FakeGrbl()
    try:
        rigs = {
            "grbl's driver on an RCX": ["--robot", "grbl", "--port", rcx.port],
            "the RCX's on a Grbl": ["--robot", "rcx", "--port", grbl.port, "--z-port", z.port],
        }
        for name, args in rigs.items():
            cmd = [sys.executable, "-m", "tactcli", "collect", *args, "--sensor", "sim"]
            cmd += ["--n-angles", "1", "--out", "/tmp/tactcli-wrong.h5", "--force"]
            t = median_seconds(lambda cmd=cmd: subprocess.run(cmd, capture_output=True), 3)
            report(f"wrong controller, one line: {name}", t, bar=5.0)
    finally:
        rcx.close()
        grbl.close()
        z.close()


if __name__ == "__main__":
    main()

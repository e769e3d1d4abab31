"""A hardware collect in a process of its own, for kill -9 tests: the emulated rig
(pseudo-terminal robots, python-can's in-process virtual bus) and `tactcli collect
--robot rcx` share the process, so killing it kills the rig with the run.

    python tests/hil_collect.py OUT TAPS_DONE [--resume]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tactcli.cli import app
from tactcli.paper import CIRCLE_RADIUS_MM
from tactcli.robot.emulated import EmulatedRig
from tactcli.sensor import profiles
from tactcli.shapes import Circle

GRID = ["--angle-step", "90", "--n-angles", "4"]  # 360 taps: long enough to kill thrice
SEED = "4"


def main() -> None:
    out, done, *extra = sys.argv[1:]
    finger = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    with EmulatedRig(Circle(CIRCLE_RADIUS_MM), run_seed=4, channel="hil-kill", sim=finger) as w:
        w.taps = int(done)  # the world's tap count resumes with the grid
        rig = ["--robot", "rcx", "--port", w.port, "--z-port", str(w.z_port)]
        can = ["--can-interface", "virtual", "--can-channel", "hil-kill"]
        sim = ["--sim-profile", profiles.DEFAULT_PROFILE]
        args = ["collect", "--out", str(Path(out)), "--seed", SEED, *GRID, *rig, *can, *sim, *extra]
        app(args)


if __name__ == "__main__":
    main()

"""One candidate of the paper-sec41 calibration objective (bar: 10 s): two collects of the
paper's grid, train, and evaluate at 2,000 trials a threshold, as `tactcli sim calibrate`
measures every candidate; beside it, the same candidate's collects on the previous
(sample-by-sample) simulator, as a ratio. Then how soon a running search stops (bar:
5 s) after SIGTERM and after a terminal's Ctrl-C (SIGINT to the whole process group),
its two workers busy, and that none outlives it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

from _common import median_seconds, report

from tactcli.calibrate import candidate
from tactcli.calibrate.objective import load
from tactcli.collect.run import CollectConfig
from tactcli.collect.run import run as collect
from tactcli.sensor import profiles
from tactcli.sensor.reference import ReferenceTapSimulator

OBJECTIVE = Path(candidate.__file__).parent / "objectives" / "paper-sec41.toml"


def main() -> None:
    obj = load(OBJECTIVE)
    values = obj.start
    candidate.measure(obj, values)  # kernels loaded
    whole = median_seconds(lambda: candidate.measure(obj, values), repeats=3)
    report("one paper-sec41 candidate (2 collects, train, evaluate)", whole, bar=10.0)
    sim = obj.candidate(values)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "g.h5"
        new = median_seconds(lambda: collect(CollectConfig(out=out, sim=sim, force=True)), 3)
        with mock.patch.object(profiles, "TapSimulator", ReferenceTapSimulator):
            old = median_seconds(lambda: collect(CollectConfig(out=out, sim=sim, force=True)), 1)
    report("  of which one collect, compiled tap", new)
    report("  one collect, previous tap (sample by sample)", old)
    print(f"{'  ratio previous / compiled':<58} {old / new:10.1f} x")
    stop_times()


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True)
    return [int(x) for x in out.stdout.split()]


def stop_times() -> None:
    """A search with two workers, stopped a few seconds in: the seconds to its exit."""
    with tempfile.TemporaryDirectory() as d:
        obj = Path(d) / "o.toml"
        obj.write_text(
            "[objective]\nseeds = [1, 2]\ntrials = 50\n"
            '[simulator]\nbase = "geometric"\n[search]\nedge_gain = [0.5, 8.0]\n'
            "[optimiser]\nmaxiter = 30\npopsize = 4\nworkers = 2\n"
        )
        stops = (("SIGTERM", signal.SIGTERM, False), ("Ctrl-C", signal.SIGINT, True))
        for name, sig, group in stops:
            cmd = [sys.executable, "-m", "tactcli", "sim", "calibrate", str(obj)]
            cmd += ["--out", str(Path(d) / "p.toml"), "--force"]
            quiet = subprocess.DEVNULL
            proc = subprocess.Popen(cmd, stdout=quiet, stderr=quiet, start_new_session=True)
            while proc.poll() is None and len(_children(proc.pid)) < 2:
                time.sleep(0.02)  # the workers are up
            time.sleep(3.0)  # candidates under way
            workers = _children(proc.pid)
            t = time.perf_counter()
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
            proc.wait(timeout=300)
            took = time.perf_counter() - t
            left = [w for w in workers if Path(f"/proc/{w}").exists()]
            report(f"sim calibrate stops after {name} (workers left: {len(left)})", took, bar=5.0)


if __name__ == "__main__":
    main()

"""The stage launcher: a stage forked from it is the stage a fresh process runs, bit for
bit, with the same signals, streams and exit code; it ends with the pipeline, and one
that cannot load leaves the stages to start fresh."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from tactcli.pipeline import launcher, progress, runner, spec

pytestmark = pytest.mark.skipif(not launcher.available(), reason="stages fork only on Linux")

ENV = {**os.environ, progress.ENV: progress.LINES}


def _study(tmp: Path, name: str, first: int = 5) -> spec.Study:
    """A small study, its `first` stages of: collect, train, evaluate, replay, live."""
    grid = "'--angle-step', '90', '--n-angles', '4'"
    stages = [
        ("a", f"'collect', '--out', '{{data}}/a.h5', '--seed', '1', {grid}", "", "a.h5"),
        ("m", "'train', '{data}/a.h5', '--out', '{data}/m.h5'", "'{data}/a.h5'", "m.h5"),
        (
            "e",
            "'evaluate', '{data}/a.h5', '--model', '{data}/m.h5', '--out', '{data}/e.h5', "
            "'--trials', '50'",
            "'{data}/a.h5', '{data}/m.h5'",
            "e.h5",
        ),
        (
            "r",
            "'explore', '--model', '{data}/m.h5', '--replay', '{data}/a.h5', "
            "'--max-decisions', '20', '--out', '{data}/r.h5'",
            "'{data}/a.h5', '{data}/m.h5'",
            "r.h5",
        ),
        (
            "l",
            "'explore', '--model', '{data}/m.h5', '--live', 'sim', '--shape', 'circle', "
            "'--strategy', 'weighted-posterior', '--alpha', '0.5', '--max-decisions', '20', "
            "'--out', '{data}/l.h5'",
            "'{data}/m.h5'",
            "l.h5",
        ),
    ]
    toml = f"[study]\nname = '{name}'\ndata = '{tmp}/{name}'\nreports = '{tmp}/{name}-r'\n"
    for stage, run, deps, out in stages[:first]:
        toml += (
            f"[[stage]]\nname = '{stage}'\nrun = [{run}]\ndeps = [{deps}]\n"
            f"outs = ['{{data}}/{out}']\n"
        )
    (tmp / f"{name}.toml").write_text(toml)
    return spec.load(tmp / f"{name}.toml", root=tmp)


def _contents(h5: Path) -> dict[str, object]:
    """Every dataset's bytes, and the command each file says made it."""
    found: dict[str, object] = {}
    with h5py.File(h5) as f:
        found["command"] = f.attrs.get("command")

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset):
                found[name] = np.asarray(obj[()]).tobytes()

        f.visititems(visit)
    return found


def test_forked_stages_write_what_fresh_ones_write(tmp_path: Path) -> None:
    """The same study forked and fresh: every dataset of every file equal bit for bit,
    and each file records the same command line (`tactcli ...`)."""
    log: list[str] = []
    for name, fork in (("forked", True), ("fresh", False)):
        results = runner.run(_study(tmp_path, name), log=log.append, fork=fork)
        assert all(r.ran for r in results), log
    assert not [line for line in log if "start fresh" in line]  # the launcher loaded
    files = sorted(p.name for p in (tmp_path / "fresh").glob("*.h5"))
    assert files == ["a.h5", "e.h5", "l.h5", "m.h5", "r.h5"]
    for name in files:
        forked, fresh = _contents(tmp_path / "forked" / name), _contents(tmp_path / "fresh" / name)
        assert forked.keys() == fresh.keys(), name
        assert str(fresh["command"]).startswith("tactcli "), fresh["command"]
        for key in fresh:
            if key != "command":
                assert forked[key] == fresh[key], (name, key)
        assert str(forked["command"]).replace("/forked/", "/fresh/") == fresh["command"]


def _signals(pid: int) -> dict[str, str]:
    """The signal masks /proc shows for a process: ignored, caught, blocked."""
    status = Path(f"/proc/{pid}/status").read_text().splitlines()
    fields = (line.split(":", 1) for line in status)
    return {k: v.strip() for k, v in fields if k in ("SigIgn", "SigCgt", "SigBlk")}


def test_a_forked_stage_has_a_fresh_processs_signals_streams_and_exit(tmp_path: Path) -> None:
    """`tactcli emulate grbl` (it runs until Ctrl-C) forked and fresh: the same signals
    ignored, caught and blocked once it is up, and Ctrl-C ends both alike."""
    forks = launcher.Launcher(ENV)
    started: list[launcher.Stage | subprocess.Popen[str]] = []
    try:
        assert forks.ready(), forks.failed
        forked = forks.start(["emulate", "grbl"])
        started.append(forked)
        fresh = subprocess.Popen(
            [sys.executable, "-m", "tactcli", "emulate", "grbl"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        started.append(fresh)
        ends = []
        for stage in (forked, fresh):
            assert stage.stdout is not None and stage.stderr is not None
            assert stage.stdout.readline().startswith("grbl on /dev/pts/")
            ends.append(_signals(stage.pid))
        assert ends[0] == ends[1]
        assert int(ends[0]["SigIgn"], 16) & (1 << (signal.SIGINT - 1)) == 0  # Ctrl-C heard
        codes, tails = [], []
        for stage in (forked, fresh):
            os.kill(stage.pid, signal.SIGINT)
            codes.append(stage.wait())
            assert stage.stdout is not None
            tails.append(stage.stdout.read().strip().splitlines()[-1])
            stage.stdout.close()
            stage.stderr.close()  # type: ignore[union-attr]
        assert codes[0] == codes[1] and tails[0] == tails[1] == "stopped after 0 moves"
    finally:
        for stage in started:
            if stage.returncode is None:  # a failed assertion: the emulators stop anyway
                os.kill(stage.pid, signal.SIGKILL)
                stage.wait()
        forks.close()
    assert forks._proc.returncode == 0  # it ended on its own once the pipeline's side closed


def test_a_launcher_that_cannot_load_leaves_the_stages_fresh(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A launcher killed while it loads: said once, and the stages after the first (which
    runs fresh while the launcher loads) still run, fresh."""
    real = launcher.Launcher

    def killed(env: dict[str, str]) -> launcher.Launcher:
        started = real(env)
        started._proc.kill()
        return started

    monkeypatch.setattr(launcher, "Launcher", killed)
    log: list[str] = []
    results = runner.run(_study(tmp_path, "s", first=2), log=log.append)
    assert all(r.ran for r in results)
    said = [line for line in log if "start fresh" in line]
    assert len(said) == 1 and "the stage launcher did not load" in said[0], log
    assert (tmp_path / "s" / "m.h5").exists()


def _comm_children(name: str) -> list[int]:
    """Processes whose short name (/proc/PID/comm) is `name`."""
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if (proc / "comm").read_text().strip() == name:
                    found.append(int(proc.name))
            except OSError:
                continue
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_ctrl_c_stops_a_forked_stage_keeps_its_partial_file_and_leaves_no_process(
    tmp_path: Path,
) -> None:
    """Ctrl-C (SIGINT to the pipeline's process group, as a terminal sends it) while a
    forked collect runs: the collect stops and keeps its resumable file, the pipeline
    ends non-zero, and neither the stage nor the launcher outlives it."""
    from tests.helpers import ctrl_c_heard, wait_until

    slow = "'--angle-step', '90', '--n-angles', '4', '--sim-tap-seconds', '0.05'"
    quick = "'--angle-step', '90', '--n-angles', '4'"
    toml = (
        f"[study]\nname = 'c'\ndata = '{tmp_path}/d'\nreports = '{tmp_path}/r'\n"
        f"[[stage]]\nname = 'a'\nrun = ['collect', '--out', '{{data}}/a.h5', {quick}]\n"
        "deps = []\nouts = ['{data}/a.h5']\n"
        f"[[stage]]\nname = 'b'\nrun = ['collect', '--out', '{{data}}/b.h5', {slow}]\n"
        "deps = ['{data}/a.h5']\nouts = ['{data}/b.h5']\n"
    )
    (tmp_path / "c.toml").write_text(toml)
    before = set(_comm_children("tactcli collect"))
    pipe = subprocess.Popen(
        [sys.executable, "-m", "tactcli", "pipeline", str(tmp_path / "c.toml")],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # its own process group, for the Ctrl-C below
        preexec_fn=ctrl_c_heard,
    )
    try:
        wait_until(
            lambda: bool(set(_comm_children("tactcli collect")) - before),
            timeout_s=120,
            what="stage b forked from the launcher",
        )
        (stage,) = set(_comm_children("tactcli collect")) - before
        wait_until(lambda: (tmp_path / "d" / "b.h5.partial").exists(), what="b's partial file")
        os.killpg(pipe.pid, signal.SIGINT)
        out, _ = pipe.communicate(timeout=120)
    finally:
        if pipe.poll() is None:
            os.killpg(pipe.pid, signal.SIGKILL)
            pipe.wait()
    assert pipe.returncode != 0, out
    assert "[a] done" in out and "[b] done" not in out, out
    assert (tmp_path / "d" / "b.h5.partial").exists() and not (tmp_path / "d" / "b.h5").exists()
    wait_until(lambda: not _alive(stage), what="the forked stage to end")
    group = [p for p in Path("/proc").iterdir() if p.name.isdigit()]
    left = []
    for proc in group:
        try:
            if os.getpgid(int(proc.name)) == pipe.pid and _alive(int(proc.name)):
                left.append((proc / "cmdline").read_bytes())
        except (OSError, ProcessLookupError):
            continue
    assert not left, left


def test_what_the_launcher_loads_is_there() -> None:
    """Its preload passes over a module that fails to import: a renamed one is caught here."""
    import importlib

    from tactcli.cli import COMMANDS

    for module in launcher.PRELOAD:
        importlib.import_module(module)
    assert set(launcher.COMMANDS) <= set(COMMANDS)


def test_a_launcher_killed_between_stages_or_under_one_is_said_in_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Killed from outside once loaded: the stages after it start fresh, said once; a
    stage it had forked ends the pipeline's wait in one line naming that stage's pid."""
    forks = launcher.Launcher(ENV)
    try:
        assert forks.ready(), forks.failed
        stage = forks.start(["emulate", "grbl"])
        assert stage.stdout is not None and stage.stdout.readline().startswith("grbl on")
        forks._proc.kill()
        with pytest.raises(launcher.LauncherGone, match=f"process {stage.pid}"):
            stage.wait()
        os.kill(stage.pid, signal.SIGKILL)  # the orphan: no one is left to reap it
        stage.stdout.close()
        stage.stderr.close()  # type: ignore[union-attr]
    finally:
        forks.close()
    made: list[launcher.Launcher] = []
    real = launcher.Launcher

    def recorded(env: dict[str, str]) -> launcher.Launcher:
        made.append(real(env))
        return made[-1]

    monkeypatch.setattr(launcher, "Launcher", recorded)
    log: list[str] = []

    def kill_after_train(line: str) -> None:
        log.append(line)
        if line.startswith("[m] done"):  # loaded, and has forked train: now gone
            assert made[0].ready()
            made[0]._proc.kill()
            made[0]._proc.wait()

    results = runner.run(_study(tmp_path, "k", first=3), log=kill_after_train)
    assert all(r.ran for r in results)
    said = [line for line in log if "start fresh" in line]
    assert len(said) == 1 and "the stage launcher ended" in said[0], log

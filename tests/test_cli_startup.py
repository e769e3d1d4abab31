"""Start-up: help and version answer without numba, scipy or matplotlib, the root
listing names every subcommand with its own help line, and compiled functions load on
first use."""

from __future__ import annotations

import subprocess
import sys

import typer

from tactcli.cli import COMMANDS, GROUPS, load_command

HEAVY = ("numba", "scipy", "matplotlib")


def test_help_and_version_import_no_numba_scipy_or_matplotlib() -> None:
    """In a fresh interpreter: `tactcli --help`, `--version` and every subcommand's
    `--help` leave numba, scipy and matplotlib unimported."""
    code = f"""
import sys
from typer.testing import CliRunner
from tactcli.cli import app, COMMANDS
runner = CliRunner()
for args in [["--help"], ["--version"]] + [[name, "--help"] for name in COMMANDS]:
    r = runner.invoke(app, args)
    assert r.exit_code == 0, (args, r.output)
    heavy = [m for m in {HEAVY!r} if m in sys.modules]
    assert not heavy, (args, heavy)
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def _first_paragraph(text: str) -> str:
    return " ".join(text.strip().split("\n\n")[0].split())


def test_the_root_listing_is_each_commands_own_help_line() -> None:
    for name, (_, line) in COMMANDS.items():
        cmd = load_command(name)
        own = _first_paragraph(cmd.help or "")
        said = " ".join(line.split()).removesuffix("; and beyond it.").rstrip(".")
        assert own.startswith(said), (name, own)
        assert cmd.name == name
        assert isinstance(cmd, typer.core.TyperGroup) == (name in GROUPS)


def test_the_root_help_lists_every_subcommand_and_an_unknown_one_is_refused() -> None:
    from typer.testing import CliRunner

    from tactcli.cli import app

    r = CliRunner().invoke(app, ["--help"])
    assert r.exit_code == 0
    for name in COMMANDS:
        assert name in r.output
    bad = CliRunner().invoke(app, ["colect"])
    assert bad.exit_code == 2


def test_a_compiled_function_runs_from_python_and_from_compiled_callers() -> None:
    """A deferred function answers from Python, keeps its plain `.py_func`, and compiled
    callers that imported it by name call its dispatcher."""
    import numpy as np

    from tactcli import angles
    from tactcli.perception import kernel

    assert angles.wrap.py_func(190.0) == -170.0
    assert angles.wrap(190.0) == -170.0
    assert kernel.angle_distance(350.0, 10.0) == 20.0
    assert type(angles.wrap).__name__ != "Deferred"  # swapped for its dispatcher
    np.testing.assert_allclose(angles.wrap_deg(np.array([540.0, -190.0])), [-180.0, 170.0])


def test_numba_starts_without_importing_scipy_and_a_blas_kernel_still_compiles() -> None:
    """numba's start-up BLAS probe would import scipy.linalg (0.35-0.5 s of every command
    that computes); tactcli answers it "none" while the registries load. A kernel that
    calls np.dot still finds scipy when it compiles, and scipy imports as usual after."""
    code = """
import sys
import numpy as np
from tactcli import angles, jit
assert angles.wrap(190.0) == -170.0  # the first compiled call: numba and its registries
assert "scipy.linalg" not in sys.modules and "scipy.linalg.cython_blas" not in sys.modules
dot = jit.njit(cache=False)(lambda a, b: np.dot(a, b))
assert dot(np.arange(3.0), np.arange(3.0)) == 5.0
import scipy.linalg
print(scipy.linalg.norm(np.array([3.0, 4.0])))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["5.0"]


def test_the_first_compile_is_announced_once(
    tmp_path: object, monkeypatch: object, capsys: object
) -> None:
    """With no kernels cached for this source, the first compiled call says so on stderr,
    naming the cache; once that process has marked the cache, the notice is gone."""
    import pytest

    from tactcli import numba_cache

    mp: pytest.MonkeyPatch = monkeypatch  # type: ignore[assignment]
    cap: pytest.CaptureFixture[str] = capsys  # type: ignore[assignment]
    mp.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    mp.delenv(numba_cache.QUIET, raising=False)
    hooks: list[object] = []
    mp.setattr(numba_cache.atexit, "register", hooks.append)
    numba_cache.announce()
    err = cap.readouterr().err
    assert "compiling kernels, once" in err and str(tmp_path) in err
    assert len(hooks) == 1
    hooks[0]()  # type: ignore[operator]  # the process ends: the cache is marked
    numba_cache.announce()
    assert cap.readouterr().err == ""
    mp.setenv(numba_cache.QUIET, "0")
    mp.setenv("NUMBA_CACHE_DIR", str(tmp_path / "other"))
    numba_cache.announce()
    assert cap.readouterr().err == ""


def test_a_read_only_package_keeps_its_kernels_in_a_writable_cache(
    tmp_path: object, monkeypatch: object
) -> None:
    """Where the package folder cannot be written (a read-only install), numba's cache
    goes to the user's cache folder instead of failing."""
    import os
    from pathlib import Path

    import pytest

    from tactcli import numba_cache

    mp: pytest.MonkeyPatch = monkeypatch  # type: ignore[assignment]
    home = Path(str(tmp_path))
    mp.setenv("NUMBA_CACHE_DIR", "")  # unset for prepare(), restored after the test
    mp.setenv("XDG_CACHE_HOME", str(home / "cache"))
    real = os.access
    mp.setattr(
        numba_cache.os,
        "access",
        lambda p, m: False if Path(p) == numba_cache.PACKAGE else real(p, m),
    )
    where = numba_cache.prepare()
    assert where == home / "cache" / "tactcli" / "numba"
    assert os.environ["NUMBA_CACHE_DIR"] == str(where) and where.is_dir()


def test_a_compiled_function_pickles_by_name() -> None:
    """A compiled function pickled before numba has loaded (sent to a worker process)
    arrives as its module's own object, and runs."""
    code = """
import pickle, sys
from tactcli.perception import kernel
blob = pickle.dumps(kernel.angle_distance)
assert "numba" not in sys.modules
again = pickle.loads(blob)
assert again is kernel.angle_distance
assert again(350.0, 10.0) == 20.0
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def _as_nobody() -> list[str] | None:
    """The command prefix that runs a process as the unprivileged `nobody`, where this
    process is root and `nobody` can run tactcli from this checkout; else None."""
    import os
    import shutil
    import subprocess
    import sys

    setpriv = shutil.which("setpriv")
    if os.geteuid() != 0 or setpriv is None:
        return None
    prefix = [setpriv, "--reuid=65534", "--regid=65534", "--clear-groups"]
    probe = subprocess.run(
        [*prefix, sys.executable, "-c", "import tactcli"], capture_output=True, timeout=60
    )
    return prefix if probe.returncode == 0 else None


def test_a_read_only_install_for_an_unprivileged_user_collects_and_names_its_cache() -> None:
    """A read-only install, for real: an unprivileged user who cannot write the package
    folder, with a home that does not exist. The collect runs; the compile notice names the
    temporary cache it fell back to, once."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    import pytest

    prefix = _as_nobody()
    if prefix is None:
        pytest.skip("needs root (to run as nobody) and a checkout nobody can read")
    work = Path(tempfile.mkdtemp(prefix="tactcli-ro-"))  # not under pytest's 0700 tmp
    try:
        work.chmod(0o777)
        env = {
            k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")
        }
        env.update(HOME="/nonexistent", TMPDIR=str(work), TACTCLI_COMPILE_NOTICE="1")
        p = subprocess.run(
            [*prefix, sys.executable, "-m", "tactcli", "collect", "--out", str(work / "t.h5"),
             "--angle-step", "90", "--n-angles", "1"],
            capture_output=True, text=True, env=env, timeout=600,
        )  # fmt: skip
        assert p.returncode == 0, p.stderr
        notice = [ln for ln in p.stderr.splitlines() if "compiling kernels" in ln]
        assert len(notice) == 1 and str(work / "tactcli-numba") in notice[0], p.stderr
        assert (work / "t.h5").stat().st_uid == 65534
        assert any((work / "tactcli-numba").rglob("*.nbi"))  # numba's index, where it said
    finally:
        import shutil

        shutil.rmtree(work, ignore_errors=True)

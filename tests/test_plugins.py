"""Plug-ins: the example package installed for real, run everywhere a built-in runs.

The example (examples/gated-prior) is pip-installed into a folder of its own, found
through its entry points; each test compares it with the built-ins on the same draws.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "gated-prior"
runner = CliRunner()


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The example package, installed (no network, no build isolation) into its own
    folder, which this process and its subprocesses put on their paths."""
    site = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    src = build / "gated-prior"  # a copy, so the build leaves nothing in the checkout
    import shutil

    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    p = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
         "--no-build-isolation", "--target", str(site), str(src)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    sys.path.insert(0, str(site))
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(site), *([old] if old else [])])
    yield site
    sys.path.remove(str(site))
    if old is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = old
    for name in [m for m in sys.modules if m.startswith("tactcli_gated")]:
        del sys.modules[name]


def _cli(*args: object) -> str:
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, (args, res.output, res.exception)
    return res.output


def _metrics(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path) as f:
        return {k: f["metrics"][k][()] for k in f["metrics"]}


def test_the_entry_points_are_found_and_listed(installed: Path) -> None:
    from tactcli.explore import forward_models, strategies
    from tactcli.robot import plugins as rigs

    assert "gated-prior" in strategies.available()
    assert "dead-taxel" in rigs.available()
    s = strategies.load("gated-prior", {"gate": 0.3})
    assert isinstance(s, strategies.StrategyPlugin)
    d = strategies.describe(s)
    assert d == {
        "name": "gated-prior",
        "class": "tactcli_gated.strategy:GatedPrior",
        "version": "0.1.0",
        "params": {"gate": 0.3},
    }
    f = forward_models.from_cli("last-turn", {"memory": 0.2})
    assert forward_models.is_plugin(f) and f.name == "last-turn"


def test_the_built_ins_are_objects_of_the_same_protocol() -> None:
    from tactcli.explore import strategies
    from tactcli.explore.control import Strategy

    for member in Strategy:
        s = strategies.resolve(member)
        assert isinstance(s, strategies.StrategyPlugin) and s.name == member.value
        assert strategies.is_builtin(s)
    p_fwd = np.array([[0.7, 0.1, 0.1, 0.1], [0.25, 0.25, 0.25, 0.25]])
    post = np.array([[0.1, 0.6, 0.2, 0.1], [0.4, 0.2, 0.2, 0.2]])
    has = np.array([True, False])
    a = np.array([0.5, 0.5])
    wp = strategies.resolve(Strategy.weighted_prior).prior(p_fwd, has, a, 0.25)
    np.testing.assert_allclose(wp[0], 0.5 * p_fwd[0] + 0.5 * 0.25)  # eq. 11
    np.testing.assert_allclose(wp[1], 0.25)  # no prediction yet: the flat prior
    wpost = strategies.resolve(Strategy.weighted_posterior).belief(post, p_fwd, has, a)
    np.testing.assert_allclose(wpost[0], 0.5 * p_fwd[0] + 0.5 * post[0])  # eq. 13
    np.testing.assert_allclose(wpost[1], post[1])


def test_a_plugin_strategy_replays_on_the_built_ins_draws(
    installed: Path, small_data: dict[str, Path], tmp_path: Path
) -> None:
    """gate 0 makes the gated prior eq. 11 itself: on the same draws it must equal the
    compiled weighted prior bit for bit, through the plug-in's Python path."""
    m, t = small_data["model"], small_data["test"]
    base = ["explore", "--model", m, "--replay", t, "--alpha", "0.7", "--contours", "6"]
    _cli(*base, "--strategy", "weighted-prior", "--out", tmp_path / "wp.h5")
    _cli(*base, "--strategy", "gated-prior", "--strategy-option", "gate=0",
         "--out", tmp_path / "g0.h5")  # fmt: skip
    _cli(*base, "--strategy", "tactcli_gated.strategy:GatedPrior", "--strategy-option",
         "gate=0.999", "--out", tmp_path / "g1.h5")  # fmt: skip
    wp, g0, g1 = (_metrics(tmp_path / f"{n}.h5") for n in ("wp", "g0", "g1"))
    for k in wp:
        np.testing.assert_array_equal(wp[k], g0[k])
    assert not np.array_equal(wp["angle_error_deg"], g1["angle_error_deg"])
    with h5py.File(tmp_path / "g1.h5") as f:
        rec = json.loads(f.attrs["strategy_json"])
        opts = json.loads(f.attrs["options_json"])
    assert rec["params"] == {"gate": 0.999} and rec["version"] == "0.1.0"
    assert opts["strategy"] == "gated-prior"
    assert "strategy_json" in _cli("info", tmp_path / "g1.h5")


def test_a_plugin_strategy_runs_live_and_with_a_plugin_sensor(
    installed: Path, small_data: dict[str, Path], tmp_path: Path
) -> None:
    m = small_data["model"]
    live = ["explore", "--model", m, "--live", "sim", "--shape", "circle-2cm", "--alpha", "0.7"]
    _cli(*live, "--strategy", "weighted-prior", "--out", tmp_path / "wp.h5")
    _cli(*live, "--strategy", "gated-prior", "--strategy-option", "gate=0",
         "--out", tmp_path / "g0.h5")  # fmt: skip
    wp, g0 = _metrics(tmp_path / "wp.h5"), _metrics(tmp_path / "g0.h5")
    for k in wp:
        np.testing.assert_array_equal(wp[k], g0[k])  # the same live taps, the same loop
    # The dead-taxel fingertip: its taxel reads a constant, and files say which sensor.
    _cli("collect", "--angle-step", "30", "--n-angles", "12", "--rig-plugin", "dead-taxel",
         "--rig-option", "taxel=6", "--rig-option", "level=0",
         "--out", tmp_path / "d.h5")  # fmt: skip
    with h5py.File(tmp_path / "d.h5") as f:
        taps = f["taps"][()]
        assert f.attrs["sensor"] == "icub-fingertip-sim, one dead taxel"
        assert f.attrs["source"] == "plugin:dead-taxel"
        rig = json.loads(f.attrs["rig_json"])
    assert np.all(taps[:, :, 6] == 0) and taps[:, :, 5].max() > 100
    assert rig["plugin"]["class"] == "tactcli_gated.sensor:DeadTaxelRig"
    assert rig["plugin"]["options"] == {"taxel": 6, "level": 0}
    with h5py.File(small_data["train"]) as f:  # everything else is the simulator's taps
        intact = f["taps"][()]
    keep = [i for i in range(12) if i != 6]
    assert np.abs(intact[..., keep].astype(int) - taps[..., keep]).mean() < 1.0
    _cli(*live, "--strategy", "gated-prior", "--rig-plugin", "dead-taxel",
         "--out", tmp_path / "dl.h5")  # fmt: skip
    with h5py.File(tmp_path / "dl.h5") as f:
        assert json.loads(f.attrs["rig_json"])["plugin"]["spec"] == "dead-taxel"


def test_a_plugin_forward_model_that_shifts_by_delta_is_the_fixed_model(
    installed: Path, small_data: dict[str, Path], tmp_path: Path
) -> None:
    """last-turn with memory 0.999... keeps its first turn, Delta: eq. 12 itself."""
    m = small_data["model"]
    base = ["explore", "--model", m, "--live", "sim", "--shape", "circle", "--strategy",
            "weighted-posterior", "--alpha", "0.7", "--contours", "2"]  # fmt: skip
    _cli(*base, "--forward", "fixed", "--delta", "30", "--out", tmp_path / "f.h5")
    _cli(*base, "--forward", "last-turn", "--forward-option", "memory=0.9999999",
         "--delta", "30", "--out", tmp_path / "l.h5")  # fmt: skip
    f, lt = _metrics(tmp_path / "f.h5"), _metrics(tmp_path / "l.h5")
    for k in f:
        np.testing.assert_array_equal(f[k], lt[k])
    with h5py.File(tmp_path / "l.h5") as h:
        assert json.loads(h.attrs["forward_json"])["params"] == {"memory": 0.9999999}


def test_a_plugin_gets_sweep_rows_paired_with_the_built_ins(
    installed: Path, small_data: dict[str, Path], tmp_path: Path
) -> None:
    m, t = small_data["model"], small_data["test"]
    _cli("explore", "--model", m, "--replay", t, "--sweep", "--contours", "4", "--alphas",
         "0,0.7", "--thresholds", "0.5,0.9", "--strategy", "gated-prior",
         "--strategy-option", "gate=0", "--executor", "processes:2",
         "--out", tmp_path / "s.h5")  # fmt: skip
    with h5py.File(tmp_path / "s.h5") as f:
        g, wp = f["sweep/gated-prior"], f["sweep/weighted-prior"]
        for k in ("angle_error_deg", "position_error_mm", "taps_per_decision"):
            np.testing.assert_array_equal(g[k][()], wp[k][()])
        assert json.loads(f.attrs["strategy_json"])["name"] == "gated-prior"


def test_a_plugin_that_raises_mid_sweep_is_one_line_and_keeps_the_checkpoint(
    installed: Path, small_data: dict[str, Path], tmp_path: Path
) -> None:
    (tmp_path / "tactcli_flaky.py").write_text(
        "import numpy as np\n"
        "class Flaky:\n"
        "    name = 'flaky'\n"
        "    decides_on_prior = False\n"
        "    reads_forward_while_tapping = False\n"
        "    calls = 0\n"
        "    def params(self):\n        return {}\n"
        "    def prior(self, p_fwd, has_fwd, alpha, flat):\n"
        "        return np.full(p_fwd.shape, flat)\n"
        "    def belief(self, posterior, p_fwd, has_fwd, alpha):\n"
        "        Flaky.calls += 1\n"
        "        if Flaky.calls > 40:\n            raise KeyError('lost its table')\n"
        "        return posterior\n"
    )
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ['PYTHONPATH']}"}
    out = tmp_path / "s.h5"
    p = subprocess.run(
        [sys.executable, "-m", "tactcli", "explore", "--model", str(small_data["model"]),
         "--replay", str(small_data["test"]), "--sweep", "--contours", "3", "--alphas", "0.5",
         "--thresholds", "0.9", "--strategy", "tactcli_flaky:Flaky", "--out", str(out)],
        capture_output=True, text=True, timeout=300, env=env,
    )  # fmt: skip
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert lines == [
        "error: plug-in 'flaky' raised KeyError in belief(): 'lost its table'; fix the plug-in"
    ]
    assert not out.exists() and out.with_name("s.h5.partial").exists()


def test_benchmark_and_a_pipeline_carry_the_plugins_into_the_report(
    installed: Path, tmp_path: Path
) -> None:
    """The example's own pipeline, as a user runs it: a subprocess from a project folder."""
    p = subprocess.run(
        [sys.executable, "-m", "tactcli", "pipeline", str(EXAMPLE / "pipeline.toml")],
        capture_output=True, text=True, timeout=900, cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    report = (tmp_path / "reports" / "gated-prior" / "REPORT.md").read_text()
    section = report[report.index("## Plug-in strategies") :]
    rows = [r for r in section.splitlines() if r.startswith("| gated-prior |")]
    assert len(rows) == 2  # its best sweep cell and its live run
    assert "| weighted-prior | replay sweep" in section
    assert "| circle-2cm | gated-prior 0.7 fixed |" in report
    from tactcli.formats.exploration import read_benchmark

    opts, bench = read_benchmark(tmp_path / "data" / "gated-prior" / "benchmark.h5")
    cells = {r["setting"]: r for r in bench}
    assert {"gated-prior 0.7 fixed", "gated-prior 0.7 adaptive", "gated-prior 0.7 oracle"} <= set(
        cells
    )
    assert opts["strategy_plugins"]["gated-prior 0.7 fixed"]["strategy"]["params"] == {"gate": 0.6}
    # The forward-model plug-in: under both strategies and the plug-in strategy.
    assert {"prior 0.7 last-turn", "posterior 0.7 last-turn", "gated-prior 0.7 last-turn"} <= set(
        cells
    )
    assert "Last-turn against fixed" in report


def test_a_plugin_strategy_runs_on_the_paper_rig_as_on_the_simulator(
    installed: Path, tmp_path: Path
) -> None:
    """`--live rcx` through the real drivers (emulated RCX, Grbl z and MTB on a virtual CAN
    bus): the gated prior decides there exactly as it does on `--live sim`."""
    from tactcli.robot.emulated import EmulatedRig
    from tactcli.sensor import profiles
    from tactcli.shapes.library import load_shape

    _cli("collect", "--out", tmp_path / "t.h5", "--angle-step", "10", "--n-angles", "36")
    _cli("train", tmp_path / "t.h5", "--out", tmp_path / "m.h5")
    common = ["explore", "--model", tmp_path / "m.h5", "--shape", "circle-2cm", "--threshold",
              "0.8", "--seed", "5", "--max-decisions", "12", "--strategy", "gated-prior",
              "--strategy-option", "gate=0.3", "--alpha", "0.7"]  # fmt: skip
    _cli(*common, "--live", "sim", "--out", tmp_path / "sim.h5")
    finger = profiles.PROFILES[profiles.DEFAULT_PROFILE]
    with EmulatedRig(
        load_shape("circle-2cm"), run_seed=5 + 1000, channel="plugins-rcx", sim=finger
    ) as world:
        _cli(*common, "--live", "rcx", "--port", world.port, "--z-port", world.z_port,
             "--can-interface", "virtual", "--can-channel", "plugins-rcx",
             "--out", tmp_path / "hw.h5")  # fmt: skip
    with h5py.File(tmp_path / "sim.h5") as a, h5py.File(tmp_path / "hw.h5") as b:
        np.testing.assert_array_equal(a["runs/angle_dec_deg"][()], b["runs/angle_dec_deg"][()])
        assert b.attrs["mode"] == "live:rcx"
        assert json.loads(b.attrs["strategy_json"])["params"] == {"gate": 0.3}

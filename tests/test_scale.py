"""Scale-out on loopback: process pools and Dask give the numbers of a local run."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import UsageError
from tactcli.evaluate.run import EvaluateConfig, run
from tactcli.explore.sweep import SweepConfig
from tactcli.explore.sweep import run as explore
from tactcli.formats import exploration
from tactcli.formats import model as model_file
from tactcli.scale import executor as ex

runner = CliRunner()


def _evaluate(data: dict[str, Path], tmp: Path, name: str, executor: str) -> dict:
    cfg = EvaluateConfig(
        data["test"],
        data["model"],
        tmp / f"{name}.h5",
        thresholds=(0.2, 0.9),
        trials=300,
        chunk=40,
        executor=executor,
    )
    f = run(cfg).file
    return {m: r.summary for m, r in f.modes.items()}


def _same(a: dict, b: dict) -> None:
    for mode in a:
        for k, v in a[mode].items():
            np.testing.assert_array_equal(v, b[mode][k])


def test_processes_and_dask_equal_local(small_data: dict[str, Path], tmp_path: Path) -> None:
    local = _evaluate(small_data, tmp_path, "local", "local")
    _same(local, _evaluate(small_data, tmp_path, "proc", "processes:2"))
    _same(local, _evaluate(small_data, tmp_path, "dask", "dask"))


def _sweep_tables(data: dict[str, Path], out: Path, executor: str) -> dict:
    """A small sweep's tables on the executor given."""
    explore(
        SweepConfig(
            model=data["model"],
            out=out,
            replay=data["test"],
            contours=3,
            alphas=(0.0, 0.5),
            thresholds=(0.2, 0.9),
            delta_deg=30,
            max_decisions=15,
            chunk_cells=1,
            executor=executor,
        )
    )
    return exploration.read(out)[1]


def _same_tables(a: dict, b: dict) -> None:
    assert set(a) == set(b) and a
    for group in a:
        for k in a[group]:
            np.testing.assert_array_equal(a[group][k], b[group][k], err_msg=f"{group}/{k}")


def test_dask_at_an_address_and_the_sweep(small_data: dict[str, Path], tmp_path: Path) -> None:
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")

        a = _sweep_tables(small_data, tmp_path / "local.h5", "local")
        b = _sweep_tables(small_data, tmp_path / "dask.h5", f"dask:{address}")
        _same_tables(a, b)


def test_a_killed_worker_does_not_change_the_result(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    from tactcli.evaluate.run import TrialTask, _trial_chunk
    from tactcli.evidence.bank import build_bank
    from tactcli.formats import dataset

    bank = build_bank(model_file.load(small_data["model"]), dataset.read(small_data["test"]))
    th = np.array([0.5, 0.9])
    chunks = [
        TrialTask(np.arange(s, s + 30), th, "active", 30, 9, 1234, 30) for s in range(0, 600, 30)
    ]
    want = ex.LocalExecutor().map(_trial_chunk, bank, chunks)
    with ex.DaskExecutor(workers=2) as d:
        pids = d.client.run(os.getpid)  # worker address -> process id
        killed = []

        def kill_one(i: int, _: object) -> None:
            if not killed:  # after the first chunk: SIGKILL one worker process
                killed.append(next(iter(pids.values())))
                os.kill(killed[0], signal.SIGKILL)

        got = d.map(_trial_chunk, bank, chunks, on_result=kill_one)
    assert killed
    for w, g in zip(want, got, strict=True):
        np.testing.assert_array_equal(w.angle_error_deg, g.angle_error_deg)
        np.testing.assert_array_equal(w.decision_taps, g.decision_taps)


def test_missing_dask_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(UsageError, match=r"pip install 'tactcli\[dask\]'"):
        ex.parse("dask")


def test_bad_executor_specs(small_data: dict[str, Path], tmp_path: Path) -> None:
    for spec, words in (
        ("gpu", "unknown --executor"),
        ("processes:x", "processes:N"),
        ("processes:0", ">= 1"),
    ):
        res = runner.invoke(
            app,
            [
                "evaluate",
                str(small_data["test"]),
                "--model",
                str(small_data["model"]),
                "--out",
                str(tmp_path / "e.h5"),
                "--trials",
                "10",
                "--executor",
                spec,
            ],
        )
        assert res.exit_code == 2 and words in res.stderr, (spec, res.stderr)
    assert not (tmp_path / "e.h5").exists()


def test_sweep_and_benchmark_on_two_processes_equal_local(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """The paper pipeline runs both on processes:2; each table must equal a local run's."""
    from tactcli.explore import benchmark

    a = _sweep_tables(small_data, tmp_path / "local.h5", "local")
    _same_tables(a, _sweep_tables(small_data, tmp_path / "proc.h5", "processes:2"))

    def bench(name: str, executor: str) -> list[dict]:
        cfg = benchmark.BenchmarkConfig(
            model=small_data["model"],
            out=tmp_path / name,
            shapes=("circle-2cm", "square"),
            settings=benchmark.DEFAULT_SETTINGS[:3],
            contours=2,
            max_taps=8,
            executor=executor,
        )
        return benchmark.run(cfg).rows

    rows_l, rows_p = bench("bl.h5", "local"), bench("bp.h5", "processes:2")
    assert len(rows_l) == len(rows_p) == 6
    for rl, rp in zip(rows_l, rows_p, strict=True):
        assert rl.keys() == rp.keys()
        for k in rl:
            if k != "seconds":
                np.testing.assert_array_equal(rl[k], rp[k], err_msg=k)

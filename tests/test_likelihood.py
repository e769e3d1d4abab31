"""The histogram model (eqs. 1-2) against plain loops, its file, and `train`'s errors."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.formats import dataset
from tactcli.formats import model as model_file
from tactcli.perception import likelihood as lk

runner = CliRunner()


def plain_log_likelihood(tap: np.ndarray, log_p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Eq. 2 written from its definition: loop over classes, taxels and samples."""
    n_cls, n_tax, n_bins = log_p.shape
    out = np.zeros(n_cls)
    s_n = tap.shape[0]
    for c in range(n_cls):
        total = 0.0
        for k in range(n_tax):
            for j in range(s_n):
                b = int(np.searchsorted(edges, tap[j, k], side="right")) - 1
                b = min(max(b, 0), n_bins - 1)
                total += log_p[c, k, b]
        out[c] = total / (s_n * n_tax)
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vectorised_equals_plain_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    taps = rng.integers(0, 60, (12, 7, 3)).astype(np.uint8)
    cls = rng.integers(0, 4, 12)
    edges = lk.uniform_bin_edges(5, 50, 9)  # data overflow both ends
    log_p = lk.log_probabilities(lk.class_histograms(taps, cls, 4, edges), 0.5)
    test = rng.integers(0, 60, (3, 7, 3)).astype(np.uint8)
    fast = lk.log_likelihood(test, log_p, edges)
    few = lk.log_likelihood_few(test, np.ascontiguousarray(log_p.reshape(4, -1).T), edges)
    for i in range(3):
        plain = plain_log_likelihood(test[i], log_p, edges)
        np.testing.assert_allclose(fast[i], plain, rtol=1e-12)
        np.testing.assert_allclose(few[i], plain, rtol=1e-12)


def test_counts_sum_to_samples_and_probabilities_normalise() -> None:
    rng = np.random.default_rng(3)
    taps = rng.integers(0, 255, (20, 10, 4)).astype(np.uint8)
    cls = np.repeat(np.arange(5), 4)
    edges = lk.uniform_bin_edges(taps.min(), taps.max(), 16)
    h = lk.class_histograms(taps, cls, 5, edges)
    assert h.shape == (5, 4, 16)
    assert np.all(h.sum(axis=2) == 4 * 10)
    p = np.exp(lk.log_probabilities(h, 0.1))
    np.testing.assert_allclose(p.sum(axis=2), 1.0)


def test_out_of_range_samples_go_to_end_bins() -> None:
    edges = lk.uniform_bin_edges(10.0, 20.0, 5)
    idx = lk.bin_index(np.array([-5.0, 10.0, 12.1, 19.99, 20.0, 300.0]), edges)
    assert idx.tolist() == [0, 0, 1, 4, 4, 4]


def test_model_file_round_trip(small_data: dict[str, Path], tmp_path: Path) -> None:
    m = model_file.load(small_data["model"])
    model_file.save(m, tmp_path / "m2.h5")
    m2 = model_file.load(tmp_path / "m2.h5")
    np.testing.assert_array_equal(m.log_p, m2.log_p)
    np.testing.assert_array_equal(m.edges, m2.edges)
    with h5py.File(small_data["model"]) as f:
        assert f.attrs["tactcli_format"] == "model" and f.attrs["format_version"] == 1
        assert f["log_likelihood"].shape == (12, 18, 12, 100)
        assert f.attrs["input_dataset_sha256"]
    ds = dataset.read(small_data["train"])
    ll = m.log_likelihood(ds.taps[:50])
    np.testing.assert_allclose(ll, m2.log_likelihood(ds.taps[:50]))


def test_evidence_normalisations_differ_exactly_by_their_scale(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """Eq. 2 as printed (mean), taxels summed, and everything summed: one log table, and
    log-likelihoods in the ratio 1 : N_taxels : N_samples * N_taxels; the file keeps it."""
    ds = dataset.read(small_data["train"])
    lls = {}
    for ev in lk.Evidence:
        res = runner.invoke(
            app,
            [
                "train",
                str(small_data["train"]),
                "--out",
                str(tmp_path / f"{ev.value}.h5"),
                "--evidence",
                ev.value,
            ],
        )
        assert res.exit_code == 0, res.output
        assert "evidence (eq. 2)" in res.stdout and f" {ev.value} " in res.stdout
        m = model_file.load(tmp_path / f"{ev.value}.h5")
        assert m.evidence is ev
        with h5py.File(tmp_path / f"{ev.value}.h5") as f:
            assert f.attrs["evidence"] == ev.value
        lls[ev] = (m.log_likelihood(ds.taps[:40]), m.log_likelihood(ds.taps[:3]))
    s_n, k_n = ds.taps.shape[1], ds.taps.shape[2]
    for few in (0, 1):  # the batched product and the few-tap path alike
        mean = lls[lk.Evidence.mean][few]
        np.testing.assert_allclose(lls[lk.Evidence.taxel_sum][few], k_n * mean, rtol=1e-12)
        np.testing.assert_allclose(lls[lk.Evidence.sum][few], s_n * k_n * mean, rtol=1e-12)
    # A tap's own class wins in the same place under every normalisation.
    assert (lls[lk.Evidence.mean][0].argmax(1) == lls[lk.Evidence.sum][0].argmax(1)).all()
    res = runner.invoke(
        app,
        [
            "train",
            str(small_data["train"]),
            "--out",
            str(tmp_path / "x.h5"),
            "--evidence",
            "median",
        ],
    )
    assert res.exit_code == 2 and "median" in res.output


def test_model_without_an_evidence_attribute_reads_as_printed(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """Files written before the normalisation was stored use eq. 2 as printed; a file
    with an unknown one is refused on open, the field named."""
    old = _copy_and(
        small_data["model"], tmp_path / "old.h5", lambda f: f.attrs.__delitem__("evidence")
    )
    assert model_file.load(old).evidence is lk.Evidence.mean
    bad = _copy_and(
        small_data["model"], tmp_path / "bad.h5", lambda f: f.attrs.__setitem__("evidence", "x")
    )
    res = runner.invoke(
        app,
        [
            "evaluate",
            str(small_data["test"]),
            "--model",
            str(bad),
            "--trials",
            "5",
            "--out",
            str(tmp_path / "ev.h5"),
        ],
    )
    assert res.exit_code == 2 and "attribute evidence" in res.stderr, res.output


def test_train_on_another_grid_and_sensor_shape(tmp_path: Path) -> None:
    """Any schema-conforming file works: 2 angles x 3 positions, 4 taxels, 10 samples."""
    from .helpers import toy

    dataset.write(tmp_path / "toy.h5", toy())
    res = runner.invoke(
        app, ["train", str(tmp_path / "toy.h5"), "--out", str(tmp_path / "m.h5"), "--bins", "8"]
    )
    assert res.exit_code == 0, res.output
    m = model_file.load(tmp_path / "m.h5")
    assert m.log_p.shape == (2, 3, 4, 8)


def test_train_cli_summary(small_data: dict[str, Path], tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        [
            "train",
            str(small_data["train"]),
            "--out",
            str(tmp_path / "m.h5"),
            "--test",
            str(small_data["test"]),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "216" in res.stdout and "single-tap MAP accuracy (test)" in res.stdout


def _copy_and(path: Path, dst: Path, fn: object) -> Path:
    import shutil

    shutil.copy(path, dst)
    with h5py.File(dst, "a") as f:
        fn(f)  # type: ignore[operator]
    return dst


def _drop_class(f: h5py.File) -> None:
    ac = f["angle_class"][()]
    keep = ~((ac == 0) & (f["position_class"][()] == 0))
    for name in ("taps", "angle_deg", "position_mm", "angle_class", "position_class"):
        data = f[name][()][keep]
        del f[name]
        f[name] = data


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda f: f.__delitem__("taps"), "'taps' is missing"),
        (_drop_class, "has no taps"),
        (lambda f: f.attrs.__setitem__("format_version", 2), "newer"),
        (lambda f: f.attrs.__setitem__("tactcli_format", "evaluation"), "'evaluation' file"),
    ],
)
def test_train_bad_input_one_line_exit_2(
    small_data: dict[str, Path], tmp_path: Path, mutate: object, words: str
) -> None:
    bad = _copy_and(small_data["train"], tmp_path / "bad.h5", mutate)
    out = tmp_path / "m.h5"
    res = runner.invoke(app, ["train", str(bad), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert len(res.stderr.strip().splitlines()) == 1 and words in res.stderr
    assert not out.exists() and not list(tmp_path.glob(".m.h5*"))


def test_train_nan_taps(tmp_path: Path) -> None:
    from .helpers import toy

    dataset.write(tmp_path / "nan.h5", toy())
    with h5py.File(tmp_path / "nan.h5", "a") as f:  # another sensor's float taps, one NaN
        taps = f["taps"][()].astype(np.float64)
        taps[0, 0, 0] = np.nan
        del f["taps"]
        f["taps"] = taps
    res = runner.invoke(app, ["train", str(tmp_path / "nan.h5"), "--out", str(tmp_path / "m.h5")])
    assert res.exit_code == 2 and "NaN" in res.stderr


def test_binning_8_bit_taps_by_table_equals_the_search_and_counts_equal_bincount() -> None:
    rng = np.random.default_rng(8)
    taps = rng.integers(0, 256, (50, 100, 12), dtype=np.uint8)
    for lo, hi, n_bins in ((0.0, 255.0, 100), (10.5, 200.25, 37), (300.0, 400.0, 5)):
        edges = lk.uniform_bin_edges(lo, hi, n_bins)
        want = np.clip(
            np.searchsorted(edges, taps.astype(np.float64), side="right") - 1, 0, n_bins - 1
        )
        np.testing.assert_array_equal(lk.bin_index(taps, edges), want)
        counts = lk.tap_bin_counts(taps, edges)
        n, _, k = taps.shape
        flat = (np.arange(n)[:, None, None] * k + np.arange(k)[None, None, :]) * n_bins + want
        ref = np.bincount(flat.ravel(), minlength=n * k * n_bins).reshape(n, k, n_bins)
        np.testing.assert_array_equal(counts, ref)
        assert counts.sum() == taps.size

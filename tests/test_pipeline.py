"""Plots from small real result files, and the quick study end to end through the pipeline."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli.cli import app
from tactcli.errors import UsageError
from tactcli.pipeline import fingerprint, spec

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def results(small_data: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    d = tmp_path_factory.mktemp("results")
    m, t = str(small_data["model"]), str(small_data["test"])
    cmds = {
        "ev": ["evaluate", t, "--model", m, "--trials", "200", "--thresholds", "0,0.2,0.9"],
        "sweep": [
            "explore",
            "--model",
            m,
            "--replay",
            t,
            "--sweep",
            "--contours",
            "3",
            "--alphas",
            "0,0.5",
            "--thresholds",
            "0.2,0.9",
            "--delta",
            "30",
        ],
        "run": ["explore", "--model", m, "--replay", t, "--delta", "30", "--max-decisions", "20"],
        "live": [
            "explore",
            "--model",
            m,
            "--live",
            "sim",
            "--shape",
            "circle-2cm",
            "--delta",
            "30",
            "--max-decisions",
            "15",
        ],
        "bench": [
            "benchmark",
            "--model",
            m,
            "--shapes",
            "circle-2cm,square",
            "--contours",
            "2",
            "--max-taps",
            "6",
            "--delta",
            "30",
        ],
    }
    out = {}
    for k, args in cmds.items():
        out[k] = d / f"{k}.h5"
        res = runner.invoke(app, [*args, "--out", str(out[k])])
        assert res.exit_code == 0, res.output
    out.update(small_data)
    return out


@pytest.mark.parametrize(
    ("kind", "inputs"),
    [
        ("data", ["train"]),
        ("taps", ["train"]),
        ("ring", ["ev"]),
        ("acuity", ["ev"]),
        ("acuity", ["sweep"]),
        ("strategies", ["sweep"]),
        ("sweep-maps", ["sweep"]),
        ("contours", ["run", "live"]),
        ("shapes", ["live"]),
        ("benchmark", ["bench"]),
        ("forward", ["bench"]),
    ],
)
def test_each_plot_kind_writes_an_image(
    results: dict, tmp_path: Path, kind: str, inputs: list[str]
) -> None:
    for suffix in (".png", ".svg"):
        out = tmp_path / f"{kind}{suffix}"
        res = runner.invoke(
            app, ["plot", kind, *(str(results[i]) for i in inputs), "--out", str(out)]
        )
        assert res.exit_code == 0, res.output
        head = out.read_bytes()[:8]
        assert out.stat().st_size > 5000
        assert (
            head.startswith(b"\x89PNG") if suffix == ".png" else b"<?xml" in head or b"<svg" in head
        )
        if suffix == ".svg":  # labels stay text, not glyph paths
            svg = out.read_text()
            assert "<text" in svg and '<use xlink:href="#DejaVu' not in svg


def _drawn(monkeypatch: pytest.MonkeyPatch, kind: str, inputs: list[Path], out: Path) -> Any:
    """The figure a plot kind draws, caught before it is written."""
    from tactcli.plot import figures

    caught: list[Any] = []
    real = figures.save

    def keep(fig: Any, path: Path) -> Path:
        caught.append(fig)
        fig.canvas.draw()  # lay it out while it is still open
        return real(fig, path)

    monkeypatch.setattr(figures, "save", keep)
    getattr(figures, kind)(inputs, out)
    assert len(caught) == 1
    return caught[0]


@pytest.mark.parametrize(
    ("kind", "inputs"),
    [
        ("data_overview", ["train"]),
        ("single_taps", ["train"]),
        ("ring", ["ev"]),
        ("acuity", ["ev"]),
        ("strategies", ["sweep"]),
        ("sweep_maps", ["sweep"]),
        ("contours", ["run", "live"]),
        ("benchmark", ["bench"]),
    ],
)
def test_every_plotted_axis_is_labelled(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str, inputs: list[str]
) -> None:
    fig = _drawn(monkeypatch, kind, [results[i] for i in inputs], tmp_path / "f.png")
    plotted = [ax for ax in fig.axes if ax.lines or ax.collections or ax.images or ax.patches]
    assert plotted
    for ax in plotted:
        if ax.get_label() == "<colorbar>":
            continue
        has_text = ax.get_xlabel() or ax.get_ylabel() or ax.get_title()
        assert has_text, f"{kind}: an axis with data but no label or title"


def test_acuity_plots_the_evaluation_files_numbers(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactcli.formats import evaluation

    fig = _drawn(monkeypatch, "acuity", [results["ev"]], tmp_path / "a.png")
    ev = evaluation.read(results["ev"])
    for ax, key, unit in zip(fig.axes[:2], ("angle", "position"), ("deg", "mm"), strict=True):
        assert ax.get_xlabel() == "mean decision time (taps)"
        assert ax.get_ylabel() == f"{key} error ({unit})"
        for mode, r in ev.modes.items():
            (line,) = [ln for ln in ax.lines if ln.get_label() == mode]
            field = "angle_error_deg" if key == "angle" else "position_error_mm"
            np.testing.assert_array_equal(line.get_xdata(), r.summary["decision_taps"])
            np.testing.assert_array_equal(line.get_ydata(), r.summary[field])
        # one standard-error band per mode, spanning mean - se .. mean + se
        assert len(ax.collections) == len(ev.modes)
        for band, r in zip(ax.collections, ev.modes.values(), strict=True):
            field = "angle_error" if key == "angle" else "position_error"
            y = band.get_paths()[0].vertices[:, 1]
            mean, se = r.summary[f"{field}_{unit}"], r.summary[f"{field}_se"]
            assert y.min() == pytest.approx((mean - se).min()) and y.max() == pytest.approx(
                (mean + se).max()
            )


def _sweep_figure(
    monkeypatch: pytest.MonkeyPatch,
    kind: str,
    results: dict,
    out: Path,  # type: ignore[type-arg]
) -> tuple[dict, list[str], list]:  # type: ignore[type-arg]
    """A figure of the sweep drawn for real: the file's sweep groups, the strategies it
    holds, and the figure's panels (colour bars aside)."""
    from tactcli.formats import exploration

    fig = _drawn(monkeypatch, kind, [results["sweep"]], out)
    groups = exploration.read(results["sweep"])[1]
    names = [n for n in ("weighted-prior", "weighted-posterior") if f"sweep/{n}" in groups]
    return groups, names, [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def test_strategies_plots_one_line_per_alpha_from_the_sweep(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    groups, names, panels = _sweep_figure(monkeypatch, "strategies", results, tmp_path / "s.png")
    assert len(panels) == 2 * len(names)
    for r, name in enumerate(names):
        g = groups[f"sweep/{name}"]
        for c, key in enumerate(("angle_error_deg", "position_error_mm")):
            ax = panels[2 * r + c]
            assert ax.get_title().startswith(name)
            curves = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
            marks = [ln for ln in ax.lines if ln.get_linestyle() == "None"]
            assert len(curves) == len(g["alphas"])  # a few alphas: every one is drawn
            for i, line in enumerate(curves):
                np.testing.assert_array_equal(line.get_xdata(), g["taps_per_decision"][i])
                np.testing.assert_array_equal(line.get_ydata(), g[key][i])
            for th, m in ((0.2, "s"), (0.9, "^")):  # the paper's thresholds, marked per line
                if np.any(np.isclose(g["thresholds"], th)):
                    j = int(np.argmin(np.abs(g["thresholds"] - th)))
                    on = [ln for ln in marks if ln.get_marker() == m]
                    assert len(on) == len(g["alphas"])
                    assert [float(ln.get_xdata()[0]) for ln in on] == list(
                        g["taps_per_decision"][:, j]
                    )


def test_plot_bad_input(results: dict, tmp_path: Path) -> None:
    cases = [
        (["plot", "strategies", str(results["run"])], "no strategy sweep"),
        (["plot", "acuity", str(results["run"])], "holds runs"),
        (["plot", "contours", str(results["sweep"])], "holds a sweep"),
        (["plot", "benchmark", str(results["run"])], "not a shape benchmark"),
        (["plot", "forward", str(results["bench"]), str(results["bench"])], "one shape benchmark"),
        (["plot", "ring", str(tmp_path / "none.h5")], "does not exist"),
        (["plot", "ring", str(results["ev"]), "--out", str(tmp_path / "x.gif")], ".png, .svg"),
    ]
    for args, words in cases:
        if "--out" not in args:
            args = [*args, "--out", str(tmp_path / "x.png")]
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert words in res.stderr, res.stderr


def test_pipeline_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[study]\nname = 'x'\n")
    res = runner.invoke(app, ["pipeline", str(bad)])
    assert res.exit_code == 2 and "no [[stage]]" in res.stderr
    bad.write_text("[[stage]\n")
    res = runner.invoke(app, ["pipeline", str(bad)])
    assert res.exit_code == 2 and "not valid TOML" in res.stderr
    study = spec.load(ROOT / "pipelines" / "paper.toml")
    assert [s.name for s in study.stages][:4] == [
        "collect-train",
        "collect-test",
        "train",
        "evaluate",
    ]
    assert all("{" not in arg for s in study.stages for arg in s.run)


def test_pipeline_params_are_filled_in_and_overridden(tmp_path: Path) -> None:
    paper = ROOT / "pipelines" / "paper.toml"
    sweep = {s.name: s for s in spec.load(paper).stages}["explore-sweep"]
    assert sweep.run[sweep.run.index("--contours") + 1] == "1500"
    full = spec.load(paper, {"contours": "5000"})
    sweep = {s.name: s for s in full.stages}["explore-sweep"]
    assert sweep.run[sweep.run.index("--contours") + 1] == "5000"
    assert full.params["contours"] == "5000" and full.params["trials"] == "10000"
    for args, words in [
        (
            ["--set", "countours=5000"],
            "no parameter 'countours' to set (it defines: alphas, angle_step, contours,",
        ),
        (["--set", "contours"], "is not NAME=VALUE"),
    ]:
        res = runner.invoke(app, ["pipeline", str(paper), *args])
        assert res.exit_code == 2, res.output
        assert words in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[[stage]]\nname = 'a'\nrun = ['info', '{nope}']\n")
    res = runner.invoke(app, ["pipeline", str(bad)])
    assert res.exit_code == 2 and "unknown {name}" in res.stderr, res.stderr


def test_source_hash_changes_with_any_module(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sensor").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sensor" / "simulator.py").write_text("GAIN = 1.0\n")
    before = fingerprint.source_hash(pkg)
    assert fingerprint.source_hash(pkg) == before
    (pkg / "sensor" / "simulator.py").write_text("GAIN = 2.0\n")
    changed = fingerprint.source_hash(pkg)
    assert changed != before
    (pkg / "sensor" / "simulator.py").rename(pkg / "sensor" / "sim.py")
    assert fingerprint.source_hash(pkg) not in (before, changed)  # a rename counts too
    assert (
        fingerprint.source_hash(fingerprint.PACKAGE_ROOT)
        == (fingerprint.code_fingerprint()["source_sha256"])
    )


def _dataset_names(f: Any) -> list[str]:
    import h5py

    names: list[str] = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return names


def undocumented(files: list[Path]) -> list[str]:
    """Datasets of `files` whose names docs/formats.md does not give under their format's
    section (a leaf may be documented within a list, and `_se` goes with its mean)."""
    import re

    import h5py

    doc = (ROOT / "docs" / "formats.md").read_text()
    sections = {
        m.group(1): doc[m.end() : (doc.find("\n## ", m.end()) + 1 or len(doc))]
        for m in re.finditer(r"^## `([\w-]+)`", doc, flags=re.M)
    }
    missing = []
    for path in files:
        with h5py.File(path) as f:
            fmt = f.attrs["tactcli_format"]
            fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
            names = _dataset_names(f)
        text = sections.get(fmt, "")
        for name in names:
            leaf = name.rsplit("/", 1)[-1]
            found = f"`{name}`" in text or any(
                re.search(rf"`[^`]*\b{re.escape(word)}\b[^`]*`", text)
                for word in {leaf, leaf.removesuffix("_se")}
            )
            if not found:
                missing.append(f"{path.name}:{name}")
    return missing


def test_quick_study_end_to_end_and_skips_unchanged_stages(tmp_path: Path) -> None:
    """`make reproduce QUICK=1`'s pipeline, run as a subprocess in a scratch copy."""
    work = tmp_path / "w"
    (work / "pipelines").mkdir(parents=True)
    for name in ("quick.toml", "paper.toml"):  # quick derives from paper
        shutil.copy(ROOT / "pipelines" / name, work / "pipelines" / name)
    cmd = [sys.executable, "-m", "tactcli", "pipeline", "pipelines/quick.toml"]
    first = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]
    # Each stage with a progress bar reports it through the pipeline (plain lines here,
    # as stdout is not a terminal), ending at its total.
    import re

    done = r"^\[([\w-]+)\] [\d,]+ of [\d,]+ \(100 %\), \d+ s$"
    ended = set(re.findall(done, first.stdout, re.M))
    barred = {"collect-train", "collect-test", "evaluate", "explore-sweep", "explore-benchmark"}
    assert barred <= ended, first.stdout[-3000:]
    report = (work / "reports" / "quick" / "REPORT.md").read_text()
    # Every numeric dataset of every file the study wrote says its units.
    import h5py

    def bare_datasets(h5: Path) -> list[str]:
        found: list[str] = []

        def visit(name: str, obj: object) -> None:
            numeric = isinstance(obj, h5py.Dataset) and obj.dtype.kind in "biuf"
            if numeric and "units" not in obj.attrs:  # type: ignore[union-attr]
                found.append(name)

        with h5py.File(h5) as f:
            f.visititems(visit)
        return found

    for h5 in sorted((work / "data" / "quick").glob("*.h5")):
        assert not bare_datasets(h5), (h5.name, bare_datasets(h5))
    # ... and every dataset is documented in docs/formats.md, under its own format.
    assert not undocumented(sorted((work / "data" / "quick").glob("*.h5")))
    for key in [f"| P{i} |" for i in range(1, 12)]:
        assert key in report
    # Each headline row has a verdict, and the quick study says its counts are too small.
    rows = [line for line in report.splitlines() if re.match(r"\| P\d+ \| ", line)]
    assert len(rows) == 11
    for line in rows:
        cell = line.rstrip(" |").rsplit("| ", 1)[1]
        # the quick study's counts are too small to judge: no bold verdict in it
        assert cell.startswith(("close (", "differs: ", "holds", "differs", "-")), line
        assert "**" not in cell, line
    assert "**Counts too small to judge.**" in report and "10 contours a sweep cell" in report
    assert "![Fig. 9" in report and (work / "reports" / "quick" / "fig09_ring.png").exists()
    # The paper's qualitative conclusions that the quick study's files can test, judged.
    assert "## The paper's qualitative conclusions" in report
    judged = [line for line in report.splitlines() if line.startswith("| both strategies")]
    assert len(judged) == 1 and any(
        v in judged[0] for v in ("| holds |", "| partly |", "| does not hold |")
    )
    assert "of 4 hold on this run." in report  # no live circle or alpha = 1 run in it
    # Which finger and which eq. 2 made the numbers, and Sec. 4.1's targets judged.
    assert "Simulator profile: **calibrated**; eq. 2's normalisation: **taxel-sum**" in report
    assert "## The simulator against Sec. 4.1" in report
    targets = [line for line in report.splitlines() if line.startswith("| P3 position |")]
    assert len(targets) == 1 and targets[0].endswith(("| met |", "| **not met** |"))
    again = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0
    assert "[train] up to date" in again.stdout and "runs:" not in again.stdout
    # A run with nothing to do leaves the report as it was.
    assert "is unchanged" in again.stdout
    assert (work / "reports" / "quick" / "REPORT.md").read_text() == report
    # An output edited after its stage wrote it sends the stage round again.
    csv = work / "data" / "quick" / "evaluation.csv"
    kept_csv = csv.read_bytes()
    csv.write_bytes(kept_csv + b"# edited by hand\n")
    dry = subprocess.run([*cmd, "--dry-run"], cwd=work, capture_output=True, text=True, timeout=300)
    assert (
        "[evaluate] would run: output data/quick/evaluation.csv changed since the stage wrote it"
        in dry.stdout
    ), dry.stdout
    csv.write_bytes(kept_csv)
    # A lock written by other code (another source hash, or another version) is stale:
    # the stages it covers run again, whatever their commands and inputs say.
    lock_file = work / "reports" / "quick" / "pipeline.lock.json"
    lock = json.loads(lock_file.read_text())
    assert lock["train"]["code"] == fingerprint.code_fingerprint()
    lock["train"]["code"]["source_sha256"] = "0" * 64
    lock["evaluate"]["code"]["version"] = "0.0.1"
    lock_file.write_text(json.dumps(lock))
    stale = subprocess.run([*cmd, "--dry-run"], cwd=work, capture_output=True, text=True)
    assert "[train] would run: tactcli's code changed" in stale.stdout, stale.stdout
    assert "[evaluate] would run: input data/quick/model.h5 is remade by train" in stale.stdout
    assert "[collect-train] up to date" in stale.stdout
    lock["evaluate"]["code"] = fingerprint.code_fingerprint()
    lock["train"]["code"] = {**fingerprint.code_fingerprint(), "version": "0.0.1"}
    lock_file.write_text(json.dumps(lock))
    stale = subprocess.run([*cmd, "--dry-run"], cwd=work, capture_output=True, text=True)
    assert "[train] would run: tactcli's version changed (0.0.1 -> " in stale.stdout
    lock["train"]["code"] = fingerprint.code_fingerprint()
    lock_file.write_text(json.dumps(lock))
    (work / "data" / "quick" / "evaluation.h5").unlink()
    third = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=300)
    assert "[evaluate] runs: output data/quick/evaluation.h5 is missing" in third.stdout
    assert "[plot-fig09_ring] runs: input data/quick/evaluation.h5 changed" in third.stdout
    # --dry-run says what a parameter change would re-run, and runs nothing.
    sweep = work / "data" / "quick" / "sweep.h5"
    before = sweep.stat().st_mtime_ns
    dry = subprocess.run(
        [*cmd, "--set", "contours=4", "--dry-run"],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert dry.returncode == 0, dry.stderr[-2000:]
    assert "[explore-sweep] would run: its command changed" in dry.stdout
    assert (
        "[plot-fig12_contour_acuity] would run: input data/quick/sweep.h5 is remade by "
        "explore-sweep" in dry.stdout
    )
    assert "[train] up to date" in dry.stdout and "[evaluate] up to date" in dry.stdout
    assert sweep.stat().st_mtime_ns == before
    # A parameter set on the command line re-runs only the stages that use it (and those
    # downstream of their outputs), and the report names the value used.
    fourth = subprocess.run(
        [*cmd, "--set", "contours=4"], cwd=work, capture_output=True, text=True, timeout=300
    )
    assert fourth.returncode == 0, fourth.stderr[-2000:]
    assert "[explore-sweep] runs: its command changed" in fourth.stdout
    assert "[train] up to date" in fourth.stdout and "[evaluate] up to date" in fourth.stdout
    report = (work / "reports" / "quick" / "REPORT.md").read_text()
    assert "x 4 contours per cell" in report and "contours = 4" in report


def test_benchmark_file_holds_every_cell_with_standard_errors(results: dict) -> None:
    from tactcli.explore.benchmark import DEFAULT_SETTINGS
    from tactcli.formats.exploration import read_benchmark

    opts, rows = read_benchmark(results["bench"])
    assert opts["contours"] == 2
    assert [(r["shape"], r["setting"]) for r in rows] == [
        (sh, s.label) for sh in ("circle-2cm", "square") for s in DEFAULT_SETTINGS
    ]
    for r in rows:
        assert 0.0 <= r["closed"] <= 1.0 and r["angle_error_deg_se"] >= 0.0
        assert r["taps_per_decision"] <= 6.0  # the cap given
        assert len(r["trace"]) > 0 and r["outline"].shape == (360, 2)
    square = [r for r in rows if r["shape"] == "square"]
    assert all(r["corners_true"] == 4 for r in square)
    assert all(r["corners_true"] == 0 for r in rows if r["shape"] == "circle-2cm")
    # a 2 mm step turns a 2 cm circle by 360 * 2 / (20 pi) = 11.46 deg, the square by 0
    # along its sides and 90 at its corners
    small = [r for r in rows if r["shape"] == "circle-2cm"]
    assert all(abs(r["turn_mean_deg"] - 11.459) < 0.05 and r["turn_sd_deg"] < 0.01 for r in small)
    assert all(abs(r["fixed_misfit_deg"] - (30.0 - 11.459)) < 0.05 for r in small)  # --delta 30
    assert all(abs(r["turn_mean_deg"] - 4.5) < 0.05 and r["turn_sd_deg"] > 15 for r in square)


def test_step_turns_of_the_papers_circle_are_one_class() -> None:
    from tactcli.explore.benchmark import step_turns
    from tactcli.shapes.library import load_shape

    turn = step_turns(load_shape("circle"), 2.0)
    np.testing.assert_allclose(turn, 5.0, atol=0.01)
    sq = step_turns(load_shape("square"), 2.0)
    assert np.mean(np.abs(sq) < 0.01) > 0.9 and np.abs(sq).max() == pytest.approx(90, abs=1)


def test_benchmark_bad_input_one_line_exit_2(small_data: dict[str, Path], tmp_path: Path) -> None:
    m = [
        "benchmark",
        "--model",
        str(small_data["model"]),
        "--out",
        str(tmp_path / "b.h5"),
    ]
    cases = [
        ([*m, "--contours", "1"], "2 or more"),
        ([*m, "--contours", "2", "--shapes", "circle,hexagon"], "unknown shape"),
        ([*m, "--contours", "2", "--shapes", " , "], "--shapes is empty"),
    ]
    for args, words in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert len(res.stderr.strip().splitlines()) == 1 and words in res.stderr, res.stderr
    assert not (tmp_path / "b.h5").exists()


def test_the_data_figure_tells_the_twelve_taxels_apart(
    small_data: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fig. 5: one categorical colour per taxel, named in a legend (not a colour scale),
    and no panel title over another panel's tick labels."""
    fig = _drawn(monkeypatch, "data_overview", [small_data["train"]], tmp_path / "d.png")
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [str(k) for k in range(12)]
    colours = {tuple(h.get_color()) for h in legend.legend_handles}
    assert len(colours) == 12
    assert not [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the figure was closed when saved: lay it out again
    canvas.draw()
    renderer = canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
    for ax in panels:
        title = ax.title.get_window_extent(renderer)
        for other in panels:
            if other is not ax:
                for label in other.get_xticklabels():
                    if label.get_text():
                        assert not title.overlaps(label.get_window_extent(renderer))


def test_progress_lines_round_trip_and_other_lines_pass() -> None:
    from tactcli.pipeline import progress

    assert progress.parse_line(progress.format_line(37, 90)) == (37, 90)
    for other in ("error: no such file", "@tactcli-progress 3", "@tactcli-progress a b", ""):
        assert progress.parse_line(other) is None


def test_a_command_under_a_pipeline_writes_its_progress_as_lines(tmp_path: Path) -> None:
    """The child side: with the pipeline's variable set, collect's bar becomes lines on
    stderr, the last at the total; without it, none."""
    from tactcli.pipeline import progress

    args = ["collect", "--out", str(tmp_path / "a.h5"), "--n-angles", "4", "--angle-step", "90"]
    res = CliRunner().invoke(app, args, env={progress.ENV: progress.LINES})
    assert res.exit_code == 0, res.output
    got = [progress.parse_line(line) for line in res.stderr.splitlines()]
    assert got and all(g is not None for g in got) and got[-1] == (4, 4)
    res = CliRunner().invoke(app, [*args[:2], str(tmp_path / "b.h5"), *args[3:]])
    assert "@tactcli-progress" not in res.stderr


def test_verdicts_are_close_within_the_band_and_give_the_ratios() -> None:
    from tactcli.pipeline.report import CLOSE_FACTOR, verdict

    assert verdict("P2", (12.2, 0.8)) == "close (1× / 1×)"
    assert verdict("P2", (12.2 * CLOSE_FACTOR * 1.01, 0.8)) == (
        "**differs**: 1.5× (worse) the paper's; all 1.5× / 1×"
    )
    assert verdict("P5", (6.0, 0.53)) == (
        "**differs**: 0.22× (better), 0.088× (better) the paper's; all 0.22× / 0.088×"
    )
    assert verdict("P8", (1.1, 0.33)) == "**differs**: 8.2× (worse) the paper's; all 0.79× / 8.2×"
    assert verdict("P4", (2.5,)).endswith("0.5× (fewer taps) the paper's; all 0.5×")
    assert verdict("P9", True) == "holds" and verdict("P9", False) == "**differs**"
    assert verdict("P9", False, bold=False) == "differs"  # under the small-counts banner
    assert "**" not in verdict("P5", (6.0, 0.53), bold=False)
    assert verdict("P1", None) == "-"


def test_sweep_maps_draw_the_files_grid_cell_by_cell(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    groups, names, panels = _sweep_figure(monkeypatch, "sweep_maps", results, tmp_path / "m.png")
    assert len(panels) == 3 * len(names)
    keys = ("angle_error_deg", "position_error_mm", "taps_per_decision")
    for r, name in enumerate(names):
        g = groups[f"sweep/{name}"]
        for c, key in enumerate(keys):
            ax = panels[3 * r + c]
            assert ax.get_title().startswith(name)
            drawn = ax.collections[0].get_array()
            np.testing.assert_array_equal(np.ma.filled(drawn, np.nan).ravel(), g[key].ravel())
            labels = [t.get_text() for t in ax.get_yticklabels()]
            assert labels[0] == f"{g['alphas'][0]:g}"
            if c < 2:  # the star sits on the lowest error
                (star,) = ax.lines
                i, j = np.unravel_index(np.nanargmin(g[key]), g[key].shape)
                assert (star.get_xdata()[0], star.get_ydata()[0]) == (j + 0.5, i + 0.5)


def test_a_derived_study_keeps_replaces_and_sets_the_bases_stages(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text(
        "[study]\nname = 'base'\n[params]\nn = 3\n"
        "[[stage]]\nname = 'a'\nrun = ['collect', '--out', '{data}/a.h5', '--n-angles', '{n}']\n"
        "outs = ['{data}/a.h5']\n"
        "[[stage]]\nname = 'b'\nrun = ['train', '{data}/a.h5', '--out', '{data}/b.h5']\n"
        "deps = ['{data}/a.h5']\nouts = ['{data}/b.h5']\n"
        "[[stage]]\nname = 'c'\nrun = ['plot', 'data', '{data}/a.h5', '--out', '{reports}/c.png']\n"
        "deps = ['{data}/a.h5']\nouts = ['{reports}/c.png']\n"
        "[report]\nmodel = '{data}/b.h5'\n"
        "figures = [{file = '{reports}/c.png', caption = 'c'}]\n"
    )
    small = tmp_path / "small.toml"
    small.write_text(
        "[study]\nname = 'small'\nextends = 'base.toml'\ndata = 'd2'\nkeep = ['a', 'c']\n"
        "[params]\nn = 2\n"
        "[[stage]]\nname = 'c'\nrun = ['plot', 'taps', '{data}/a.h5', '--out', '{reports}/c.png']\n"
        "deps = ['{data}/a.h5']\nouts = ['{reports}/c.png']\n"
    )
    study = spec.load(small)
    assert study.name == "small" and [s.name for s in study.stages] == ["a", "c"]
    assert study.stages[0].run == ["collect", "--out", "d2/a.h5", "--n-angles", "2"]
    assert study.stages[1].run[:2] == ["plot", "taps"]
    assert "model" not in study.report  # b is not kept, so its model is not reported
    assert [f["file"] for f in study.report["figures"]] == ["reports/c.png"]
    for text, words in (
        ("keep = ['zz']", "keep names 'zz'"),
        ("keep = ['a']\n[params]\nm = 1", "sets 'm', which"),
    ):
        bad = tmp_path / "bad.toml"
        bad.write_text(f"[study]\nextends = 'base.toml'\n{text}\n")
        with pytest.raises(UsageError, match=words):
            spec.load(bad)


def test_jobs_run_independent_stages_side_by_side_and_wait_for_inputs(tmp_path: Path) -> None:
    """Two collects run at once; train waits for both, and the lock records every stage.
    A stage that fails stops new ones from starting and the failure is raised."""
    import time as _time

    from tactcli.errors import StageError
    from tactcli.pipeline import runner as pipeline_runner

    grid = ["--angle-step", "90", "--n-angles", "4", "--sim-tap-seconds", "0.01"]
    stage = "[[stage]]\nname = '{}'\nrun = [{}]\ndeps = [{}]\nouts = ['{{data}}/{}.h5']\n"
    collect = "'collect', '--out', '{{data}}/{}.h5', '--seed', '{}', " + ", ".join(
        f"'{g}'" for g in grid
    )
    fit = "'train', '{data}/a.h5', '--test', '{data}/b.h5', '--out', '{data}/m.h5'"
    toml = (
        f"[study]\nname = 'j'\ndata = '{tmp_path}/d'\nreports = '{tmp_path}/r'\n"
        + stage.format("a", collect.format("a", 1), "", "a")
        + stage.format("b", collect.format("b", 2), "", "b")
        + stage.format("m", fit, "'{data}/a.h5', '{data}/b.h5'", "m")
    )
    (tmp_path / "j.toml").write_text(toml)
    study = spec.load(tmp_path / "j.toml", root=tmp_path)
    assert pipeline_runner.needs(study) == {"a": set(), "b": set(), "m": {"a", "b"}}
    spans: dict[str, list[float]] = {}

    def seen(stage: str, done: int | None, total: int | None) -> None:
        spans.setdefault(stage, []).append(_time.monotonic())

    results = pipeline_runner.run(study, log=lambda m: None, on_progress=seen, jobs=2)
    assert [r.name for r in results] == ["a", "b", "m"] and all(r.ran for r in results)
    a0, a1 = spans["a"][0], spans["a"][-1]
    b0, b1 = spans["b"][0], spans["b"][-1]
    assert a0 < b1 and b0 < a1  # the collects overlapped
    assert spans["m"][0] >= max(a1, b1)  # train started after both ended
    lock = pipeline_runner.read_lock(study)
    assert set(lock) == {"a", "b", "m"}
    # A failing stage: its partner still finishes, the one after it never starts.
    (tmp_path / "d" / "a.h5").unlink()
    bad = toml.replace("'--seed', '2'", "'--seed', '-1'")
    (tmp_path / "j.toml").write_text(bad)
    study = spec.load(tmp_path / "j.toml", root=tmp_path)
    with pytest.raises(StageError, match="stage b"):
        pipeline_runner.run(study, log=lambda m: None, jobs=2)
    assert (tmp_path / "d" / "a.h5").exists()
    assert "m" in pipeline_runner.read_lock(study)  # only from the first run


def test_the_report_sets_each_seed_pair_beside_the_mean_and_spread(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """Two evaluations of the same pair: every figure's spread is 0, the mean is the
    pair's, and the verdicts are taken at it; one pair alone gives no section."""
    from tactcli.calibrate import sec41
    from tactcli.evaluate.run import EvaluateConfig
    from tactcli.evaluate.run import run as evaluate
    from tactcli.formats import evaluation
    from tactcli.pipeline.report import seed_pairs_section

    ev = tmp_path / "ev.h5"
    evaluate(EvaluateConfig(small_data["test"], small_data["model"], ev, trials=200))
    pairs = [{"label": "1 / 2", "evaluation": str(ev)}, {"label": "again", "evaluation": str(ev)}]
    lines = seed_pairs_section(pairs)
    assert seed_pairs_section(pairs[:1]) == []
    got = sec41.statistics(evaluation.read(ev))
    row = next(x for x in lines if x.startswith("| P3 position (mm)"))
    assert f"{got.p3_position_mm:.2f} ± 0.00" in row
    ratio = next(x for x in lines if x.startswith("| P2 / P3 position"))
    assert ("**not met**" in ratio) == (got.position_ratio < sec41.RATIO_AT_LEAST)
    assert f"{sum(sec41.verdicts(got).values())} of 8 targets met at the mean." in lines


def test_a_damaged_lock_file_counts_as_never_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A lock holding a JSON list, or an entry that is not a table, is no reason to
    fail: those stages simply count as never run and are run again."""
    import json as _json

    from tactcli.pipeline import runner, spec

    (tmp_path / "p.toml").write_text(
        '[study]\ndata = "d"\nreports = "r"\n[[stage]]\nname = "a"\nrun = ["info", "x.h5"]\n'
    )
    monkeypatch.chdir(tmp_path)
    study = spec.load(tmp_path / "p.toml")
    lock = runner.lock_path(study)
    lock.parent.mkdir(parents=True)
    lock.write_text(_json.dumps([1, 2]))
    assert runner.read_lock(study) == {}
    lock.write_text(_json.dumps({"a": 5, "b": {"cmd": "x"}}))
    assert runner.read_lock(study) == {"b": {"cmd": "x"}}


def test_the_run_says_stage_k_of_n_and_the_time_left_by_the_last_runs_costs() -> None:
    from types import SimpleNamespace

    from tactcli.pipeline.runner import Overall

    study = SimpleNamespace(stages=[SimpleNamespace(name=n) for n in ("a", "b", "c", "d")])
    lock = {"a": {"seconds": 10.0}, "b": {"seconds": 200.0}, "c": {"seconds": 30.0}}
    o = Overall(study, lock)  # type: ignore[arg-type]
    assert o.end("a") == (
        "1 of 4 stages; about 4 min left by the last run's times and 1 stage not timed yet"
    )
    assert (
        o.end("b")
        == "2 of 4 stages; about 30 s left by the last run's times and 1 stage not timed yet"
    )
    assert o.end("d") == "3 of 4 stages; about 30 s left by the last run's times"
    assert o.end("c").startswith("4 of 4 stages, ") and o.end("c").endswith(" s in all")
    first = Overall(study, {})  # type: ignore[arg-type]
    assert first.end("a") == "1 of 4 stages; 3 stages not timed yet"


def test_the_ring_profile_has_standard_errors_over_the_angle_classes(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactcli.formats import evaluation
    from tactcli.plot.figures import _spread_over_angles

    fig = _drawn(monkeypatch, "ring", [results["ev"]], tmp_path / "r.png")
    profile = fig.axes[-1]
    bars = [c for c in profile.containers if type(c).__name__ == "ErrorbarContainer"]
    assert len(bars) == 1
    res = evaluation.read(results["ev"]).modes["passive"]
    err, n, _ = res.pooled_angle_error(0.5)
    se = _spread_over_angles(err, n)
    np.testing.assert_allclose(bars[0].lines[0].get_ydata(), res.angle_error_by_position(0.5)[0])
    # One angle class alone at a position has no spread; two equal classes have none either.
    assert np.all(se >= 0) and np.isfinite(se).all()
    np.testing.assert_allclose(
        _spread_over_angles(np.array([[2.0], [4.0]]), np.array([[1], [1]])), [np.sqrt(1.0 / 2)]
    )


def test_replayed_contours_show_the_data_range_where_replay_clamps(
    results: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactcli.formats import exploration

    attrs = exploration.read(results["run"])[0]
    assert attrs["mode"] == "replay"
    lo, hi = json.loads(attrs["position_range_mm"])
    assert lo == pytest.approx(-8.5) and hi == pytest.approx(8.5)
    fig = _drawn(monkeypatch, "contours", [results["run"], results["live"]], tmp_path / "c.png")
    replay, live = fig.axes[0], fig.axes[1]
    dashed = [ln for ln in replay.lines if ln.get_linestyle() == "--"]
    assert len(dashed) == 2  # the outline offset to both ends of the range
    radii = sorted(float(np.hypot(ln.get_xdata(), ln.get_ydata()).mean()) for ln in dashed)
    r = float(np.hypot(*np.asarray(json.loads(attrs["outline_json"])).T).mean())
    assert radii == pytest.approx([r + lo, r + hi], abs=0.05)
    assert not [ln for ln in live.lines if ln.get_linestyle() == "--"]  # live: not clamped


def test_a_second_pipeline_on_the_same_data_folder_is_refused_while_one_runs(
    tmp_path: Path,
) -> None:
    """One pipeline holds its data folder's lock while it runs: another started beside it
    is one line naming the first's process, and runs nothing; once the first ends, it
    runs."""
    (tmp_path / "p.toml").write_text(
        f"[study]\ndata = '{tmp_path}/d'\nreports = '{tmp_path}/r'\n"
        "[[stage]]\nname = 'c'\nrun = ['collect', '--out', '{data}/c.h5', '--angle-step', "
        "'90', '--n-angles', '1']\nouts = ['{data}/c.h5']\n"
    )
    (tmp_path / "d").mkdir()
    holder = subprocess.Popen(  # another pipeline's hold on the folder, from its own process
        [sys.executable, "-c",
         "import sys; from tactcli.formats import lock; from tactcli.pipeline import runner\n"
         f"with lock.writing('{tmp_path}/d/' + runner.STUDY_LOCK):\n"
         "    print('held', flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        res = runner.invoke(app, ["pipeline", str(tmp_path / "p.toml"), "--root", str(tmp_path)])
        assert res.exit_code == 2, res.output
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and f"process {holder.pid}" in lines[0], lines
        assert "another pipeline" in lines[0]
        assert not (tmp_path / "d" / "c.h5").exists()
    finally:
        holder.communicate(timeout=60)  # closes its stdin: the holder ends and lets go
    res = runner.invoke(app, ["pipeline", str(tmp_path / "p.toml"), "--root", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "d" / "c.h5").exists()
    assert not (tmp_path / "d" / ".pipeline.lock").exists()  # removed as the run ended


def test_stages_in_a_cycle_are_named_and_refused(tmp_path: Path) -> None:
    stage = "[[stage]]\nname = '{}'\nrun = ['train', '{{data}}/{}.h5', '--out', '{{data}}/{}.h5']\n"
    stage += "deps = ['{{data}}/{}.h5']\nouts = ['{{data}}/{}.h5']\n"
    (tmp_path / "c.toml").write_text(
        f"[study]\ndata = '{tmp_path}/d'\nreports = '{tmp_path}/r'\n"
        + stage.format("fit", "b", "a", "b", "a")
        + stage.format("refit", "c", "b", "c", "b")
        + stage.format("again", "a", "c", "a", "c")
    )
    with pytest.raises(UsageError, match="cycle: fit -> refit -> again -> fit"):
        spec.load(tmp_path / "c.toml", root=tmp_path)

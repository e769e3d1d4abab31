"""The bad-input table: every subcommand, every kind of bad option and file.

Each case must end with exit code 2, exactly one line on stderr, no traceback and
every file in the sandbox unchanged (nothing written, nothing truncated). Most run
in-process through typer's CliRunner; `SUBPROCESS` run the installed entry point.
New options join the table.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tactcli import calibrate
from tactcli.cli import app

runner = CliRunner()


def _write_sandbox(d: Path, small: dict[str, Path]) -> None:
    """Real inputs (a dataset, a model, results) and broken ones, in one folder."""
    for k in ("train", "test", "model"):
        shutil.copy(small[k], d / f"{k}.h5")
    r = runner.invoke(
        app,
        ["evaluate", str(d / "test.h5"), "--model", str(d / "model.h5"), "--out",
         str(d / "ev.h5"), "--trials", "50", "--thresholds", "0.5,0.9"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    (d / "existing.h5").write_bytes(b"keep me")
    (d / "existing.csv").write_text("keep,me\n")
    (d / "existing.png").write_bytes(b"keep me")
    (d / "folder").mkdir()
    (d / "afile").write_text("a file, not a folder\n")
    (d / "text.h5").write_text("not hdf5\n")
    (d / "empty.h5").write_bytes(b"")
    good = (d / "test.h5").read_bytes()
    (d / "truncated.h5").write_bytes(good[: len(good) // 3])
    bad = bytearray(good)  # a valid superblock over corrupted internals
    rng = np.random.default_rng(0)
    for i in rng.integers(2048, len(bad), 400):
        bad[i] ^= 0xFF
    (d / "corrupt.h5").write_bytes(bytes(bad))
    with h5py.File(d / "foreign.h5", "w") as f:  # HDF5, but not a tactcli file
        f["x"] = np.arange(3)
    (d / "broken.svg").write_text("<svg><path d='M 0 0 L 10")
    (d / "laughs.svg").write_text(
        '<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
        '<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">'
        '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>'
        "<svg><text>&lol3;</text></svg>"
    )
    (d / "nopath.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'></svg>")
    (d / "huge.json").write_text('{"vertices": [[0, 0], [1e300, 0], [0, 1e300]]}')
    (d / "nan.csv").write_text("x,y\n0,0\nnan,1\n1,1\n")
    (d / "two.csv").write_text("x,y\n0,0\n1,1\n")
    (d / "binary.toml").write_bytes(bytes(range(256)))
    (d / "bad.toml").write_text("[[stage]\nname = 'x'\n")
    (d / "empty.asc").write_text("")
    (d / "garbage.blf").write_bytes(b"LOGG" + bytes(rng.integers(0, 256, 300, dtype=np.uint8)))
    (d / "garbage.asc").write_text("date Mon Dec 15\nbase hex\n  0.1 1 zz# Rx d 8 01\n")
    (d / "trace.xyz").write_text("what is this")
    with open(d / "trunc.blf", "wb") as f:
        f.write(b"LOGG" + struct.pack("<I", 144) + b"\x00" * 20)
    (d / "escape.toml").write_text(
        '[study]\ndata = "../victim"\n[[stage]]\nname = "a"\n'
        'run = ["collect", "--out", "{data}/x.h5"]\nouts = ["{data}/x.h5"]\n'
    )
    (d / "undeclared.toml").write_text(
        '[[stage]]\nname = "a"\nrun = ["collect", "--out", "elsewhere.h5"]\nouts = []\n'
    )
    (d / "attr.toml").write_text('[[stage]]\nname = "a"\nrun = ["info", "{data.real}"]\n')
    (d / "string_run.toml").write_text('[[stage]]\nname = "a"\nrun = "info x.h5"\n')
    (d / "unknown_cmd.toml").write_text('[[stage]]\nname = "a"\nrun = ["frobnicate"]\n')
    (d / "recurse.toml").write_text(
        '[[stage]]\nname = "a"\nrun = ["pipeline", "recurse.toml", "--force"]\n'
    )
    (d / "no_stages.toml").write_text('name = "x"\n')
    os.mkfifo(d / "pipe")  # a named pipe: reading it blocks until a writer comes
    for name, body in (
        ("p_model", 'model = "wax"'),
        ("p_press", 'press_control = "hope"'),
        ("p_samples", "n_samples = 0"),
        ("p_spacing", "surface_spacing_mm = 0.0"),
        ("p_noise", "sample_noise_counts = -1.0"),
        ("p_nan", "sample_noise_counts = nan"),
        ("p_depth", "press_depth_mm = inf"),
        ("p_centre", "centre_mm = [1.0, 2.0, 3.0]"),
        ("p_rate", "sample_rate_hz = 0.0"),
        ("p_ceiling", "output_max_counts = 1e300"),
        ("p_jerk", "jerk_probability = 7.0"),
        ("p_repeat", "xy_repeatability_mm = -0.1"),
        ("p_empty", ""),
        # the other values, each accepted silently or a traceback when it was filed
        ("p_samples_neg", "n_samples = -5"),
        ("p_depth_neg", "press_depth_mm = -1.0"),
        ("p_centre_text", 'centre_mm = ["a", "b"]'),
        ("p_z_repeat", "z_repeatability_mm = -0.2"),
        ("p_noise_inf", "sample_noise_counts = inf"),
        ("p_jerk_neg", "jerk_probability = -0.1"),
        ("p_rate_neg", "sample_rate_hz = -50.0"),
        ("p_ceiling_neg", "output_max_counts = -1.0"),
        ("p_repeat_nan", "xy_repeatability_mm = nan"),
        ("p_noise_text", 'sample_noise_counts = "x"'),
    ):
        (d / f"{name}.toml").write_text(body + "\n")
    for name, run in (
        ("out_equals", '["train", "t.h5", "--out=/tmp/elsewhere/m.h5"]'),
        ("short_o", '["train", "t.h5", "-o/tmp/elsewhere/m.h5"]'),
        ("csv_equals", '["evaluate", "t.h5", "--csv=/tmp/elsewhere/e.csv"]'),
        ("undeclared_equals", '["train", "t.h5", "--out=model.h5"]'),
        ("recurse_debug", '["--debug", "pipeline", "recurse_debug.toml"]'),
        ("empty_run", "[]"),
        # more of the forms the issue found escaping: a relative climb, other commands
        ("out_equals_up", '["train", "t.h5", "--out=../elsewhere/m.h5"]'),
        ("short_o_up", '["train", "t.h5", "-o../elsewhere/m.h5"]'),
        ("csv_equals_up", '["evaluate", "t.h5", "--csv=../e.csv"]'),
        ("export_out_equals", '["export", "t.h5", "--to", "csv", "--out=/tmp/elsewhere/t.csv"]'),
        ("undeclared_short", '["train", "t.h5", "-omodel.h5"]'),
        ("recurse_forced", '["pipeline", "--force", "recurse_forced.toml"]'),
    ):
        (d / f"{name}.toml").write_text(f'[[stage]]\nname = "a"\nrun = {run}\nouts = []\n')
    two = '[[stage]]\nname = "{}"\nrun = ["info", "{}"]\ndeps = ["{}"]\nouts = ["{}"]\n'
    (d / "cycle.toml").write_text(two.format("a", "b.h5", "b.h5", "a.h5") + two.format(
        "b", "a.h5", "a.h5", "b.h5"))  # fmt: skip
    (d / "self_cycle.toml").write_text(two.format("a", "a.h5", "a.h5", "a.h5"))
    (d / "late.toml").write_text(two.format("a", "b.h5", "b.h5", "a.h5") + two.format(
        "b", "c.h5", "c.h5", "b.h5"))  # fmt: skip
    (d / "two_writers.toml").write_text(two.format("a", "c.h5", "c.h5", "a.h5") + two.format(
        "b", "c.h5", "c.h5", "a.h5"))  # fmt: skip
    (d / "outs_int.toml").write_text('[[stage]]\nname = "a"\nrun = ["info", "x.h5"]\nouts = [5]\n')
    (d / "deps_int.toml").write_text('[[stage]]\nname = "a"\nrun = ["info", "x.h5"]\ndeps = [5]\n')
    (d / "study_str.toml").write_text('study = "oops"\n[[stage]]\nname = "a"\nrun = ["info"]\n')
    (d / "data_int.toml").write_text('[study]\ndata = 5\n[[stage]]\nname = "a"\nrun = ["info"]\n')
    for name, data, reports in (  # a study folder's name, or its parent's, taken by a file
        ("data_file", d / "train.h5", d / "r"),
        ("reports_under_file", d / "data", d / "train.h5" / "r"),
    ):
        (d / f"{name}.toml").write_text(
            f'[study]\ndata = "{data}"\nreports = "{reports}"\n'
            '[[stage]]\nname = "a"\nrun = ["sim", "profiles"]\n'
        )
    (d / "reports_file.toml").write_text(  # the reports folder's name taken by a file
        f'[study]\ndata = "{d / "data"}"\nreports = "{d / "train.h5"}"\n'
        '[[stage]]\nname = "a"\nrun = ["sim", "profiles"]\n'
    )
    (d / "bad_objective.toml").write_text("[target]\nnope = 1\n")
    (d / "m[").mkdir()  # so that a path reads m[/]x.h5: rich markup's closing tag
    (d / "m[" / "]x.h5").write_text("not hdf5\n")
    (d / "bad.npz").write_bytes(b"PK not a zip")
    (d / "data.log").write_text(
        "".join(f"{i} {i * 0.02:.2f} " + "0 " * 12 + "\n" for i in range(3))
    )
    (d / "poses.csv").write_text("angle_deg,position_mm\n0,0\n")
    (d / "word.csv").write_text("angle_deg,position_mm\n0,zero\n")
    (d / "words.log").write_text("0 0.00 " + "a " * 12 + "\n")
    (d / "blank.log").write_text("\n\n")
    np.savez(d / "lacking.npz", angle_deg=np.zeros(2), position_mm=np.zeros(2))
    np.savez(d / "big.npz", taps=np.full((2, 3, 4), 300), angle_deg=np.zeros(2),
             position_mm=np.zeros(2))  # fmt: skip
    _write_odd_datasets(d)
    (d / "tiny.json").write_text('{"vertices": [[0, 0], [1e-6, 0], [0, 1e-6]]}')
    partial = d / "stub.h5.partial"
    with h5py.File(partial, "w") as f:
        f.attrs["tactcli_format"] = "dataset"


def _write_odd_datasets(d: Path) -> None:
    """Datasets that read as HDF5 and hold readings or classes no tap can have."""

    def variant(name: str, edit: Callable[[h5py.File], None]) -> None:
        shutil.copy(d / "train.h5", d / f"{name}.h5")
        with h5py.File(d / f"{name}.h5", "r+") as f:
            edit(f)

    def float_taps(value: float) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            taps = f["taps"][...].astype(np.float64)
            taps[0, 0, 0] = value
            del f["taps"]
            f["taps"] = taps

        return edit

    def eleven_taxels(f: h5py.File) -> None:
        taps = f["taps"][:, :, :11]
        del f["taps"]
        f["taps"] = taps

    def reversed_centres(f: h5py.File) -> None:
        centres = f["classes/position_mm"][...]
        f["classes/position_mm"][...] = centres[::-1]

    variant("huge_taps", float_taps(1e300))
    variant("negative_taps", float_taps(-3.0))
    variant("eleven_taxels", eleven_taxels)
    variant("reversed_centres", reversed_centres)
    variant("unfinished", lambda f: f.attrs.__setitem__("complete", False))


#: Plug-ins that are wrong in each way a plug-in can be (docs/extending.md).
BAD_PLUGINS = """
import numpy as np
from tactcli.robot.sim import SimRig


class Fine:
    name = "fine"
    decides_on_prior = False
    reads_forward_while_tapping = False

    def __init__(self, after=10**9):
        self.after, self.calls = after, 0

    def params(self):
        return {"after": self.after}

    def prior(self, p_fwd, has_fwd, alpha, flat):
        return np.full(p_fwd.shape, flat)

    def belief(self, posterior, p_fwd, has_fwd, alpha):
        self.calls += 1
        if self.calls > self.after:
            raise ZeroDivisionError("tap budget spent")
        return posterior


class NoBelief:
    name = "no-belief"
    decides_on_prior = False
    reads_forward_while_tapping = False

    def params(self):
        return {}

    def prior(self, p_fwd, has_fwd, alpha, flat):
        return p_fwd


class WrongShape(Fine):
    name = "wrong-shape"

    def prior(self, p_fwd, has_fwd, alpha, flat):
        return p_fwd[:, :1]


class Builtin(Fine):
    name = "weighted-prior"


class BadParams(Fine):
    name = "bad-params"

    def params(self):
        return {"f": object()}


class Starts:
    def __init__(self):
        raise OSError("no licence server")


class Forward:
    name = "fwd"

    def __init__(self, bad=False):
        self.bad = bad

    def params(self):
        return {}

    def start(self, n, n_angles, n_positions, step, shift):
        self.n = n

    def predict(self, rows, belief, decided, seen):
        return belief[:, :-1] if self.bad and seen.all() and len(rows) < 2 else belief


class NotARig:
    def __init__(self, **kw):
        pass


class RigStarts(SimRig):
    def __init__(self, **kw):
        raise OSError("the sensor's firmware is missing")


class DeadRig(SimRig):
    def __init__(self, taxel=0, **kw):
        super().__init__(**kw)
"""
M = ["--model", "{d}/model.h5"]
R = ["--replay", "{d}/test.h5"]
EXP = ["explore", *M, *R, "--out", "{d}/out.h5"]
LIVE = ["explore", *M, "--live", "sim", "--out", "{d}/out.h5"]
SWEEP = [*EXP, "--sweep", "--contours", "2"]
BENCH = ["benchmark", *M, "--out", "{d}/out.h5", "--contours", "2", "--shapes", "circle-2cm"]
COL = ["collect", "--out", "{d}/out.h5", "--n-angles", "2"]
#: the project's own calibration objective, a valid one
CALIBRATE = [
    "sim",
    "calibrate",
    str(Path(calibrate.__file__).parent / "objectives/paper-sec41.toml"),
]
#: The paper's rig with its NXT z axis, on ports that do not exist.
NXT = [*COL, "--robot", "rcx", "--port", "{d}/none", "--z-axis", "nxt", "--z-port", "{d}/none"]
TRAIN = ["train", "{d}/train.h5", "--out", "{d}/out.h5"]
EVAL = ["evaluate", "{d}/test.h5", *M, "--out", "{d}/out.h5", "--trials", "20"]
PLOT = ["plot", "ring", "{d}/ev.h5"]
PLOT_OUT = [*PLOT, "--out", "{d}/out.png"]
DEC = ["sensor", "decode"]
MON = ["sensor", "monitor", "--can-interface", "virtual", "--can-channel", "bad-inputs"]

#: (argv, words the one line must contain, or "" to check only its shape)
CASES: list[tuple[list[str], str]] = [
    # -- the command line itself
    (["frobnicate"], "No such command"),
    (["collect", "--bogus"], "No such option"),
    (["train"], "Missing argument"),
    (["evaluate", "{d}/test.h5"], "Missing option"),
    # -- collect: numbers
    ([*COL, "--seed", "-1"], "--seed"),
    ([*COL, "--seed", "x"], "--seed"),
    ([*COL, "--angle-start", "nan"], "--angle-start"),
    ([*COL, "--angle-start", "inf"], "--angle-start"),
    ([*COL, "--angle-step", "nan"], "--angle-step"),
    ([*COL, "--angle-step", "0"], "--angle-step"),
    ([*COL, "--angle-step", "-5"], "--angle-step"),
    ([*COL, "--angle-step", "inf"], "--angle-step"),
    ([*COL, "--n-angles", "-1"], "--n-angles"),
    ([*COL, "--n-angles", "0"], ""),
    ([*COL, "--n-angles", "100000000"], "360"),
    ([*COL, "--position-step", "nan"], "--position-step"),
    ([*COL, "--position-step", "0"], "--position-step"),
    ([*COL, "--position-step", "-1"], "--position-step"),
    ([*COL, "--position-step", "0.001", "--angle-step", "0.1", "--n-angles", "3600"], "--yes"),
    ([*COL, "--position-range", "inf"], "--position-range"),
    ([*COL, "--position-range", "-1"], "--position-range"),
    ([*COL, "--position-range", "nan"], "--position-range"),
    ([*COL, "--taps-per-class", "0"], "--taps-per-class"),
    ([*COL, "--taps-per-class", "-3"], "--taps-per-class"),
    ([*COL, "--taps-per-class", "7"], "split"),
    ([*COL, "--taps-per-class", "1e12"], "--taps-per-class"),
    ([*COL, "--object-radius", "0"], "--object-radius"),
    ([*COL, "--object-radius", "nan"], "--object-radius"),
    ([*COL, "--object-radius", "-1"], "--object-radius"),
    ([*COL, "--press-depth", "-5"], "--press-depth"),
    ([*COL, "--press-depth", "nan"], "--press-depth"),
    ([*COL, "--press-depth", "0"], "--press-depth"),
    ([*COL, "--sensor-seed", "-1"], "--sensor-seed"),
    ([*COL, "--sim-tap-seconds", "-1"], "--sim-tap-seconds"),
    ([*COL, "--sim-tap-seconds", "nan"], "--sim-tap-seconds"),
    ([*COL, "--object-x", "nan"], "--object-x"),
    ([*COL, "--can-bitrate", "-1"], "--can-bitrate"),
    ([*COL, "--can-board", "99"], "--can-board"),
    ([*COL, "--can-triangle", "-1"], "--can-triangle"),
    # -- collect: files and rigs
    ([*COL, "--sim-profile", "nope"], "profile"),
    ([*COL, "--sim-profile", "{d}/folder"], ""),
    ([*COL, "--sim-profile", "{d}/binary.toml"], ""),
    ([*COL, "--sim-profile", "{d}/bad.toml"], ""),
    ([*COL, "--sim-profile", "{d}/p_model.toml"], "model 'wax'"),
    (["info", "{d}/p_model.toml"], "model 'wax'"),
    (["info", "--json", "{d}/p_empty.toml"], ""),
    (["info", "{d}/missing.toml"], ""),
    ([*COL, "--sim-profile", "{d}/p_press.toml"], "press_control 'hope'"),
    ([*COL, "--sim-profile", "{d}/p_samples.toml"], "n_samples"),
    ([*COL, "--sim-profile", "{d}/p_spacing.toml"], "surface_spacing_mm"),
    ([*COL, "--sim-profile", "{d}/p_noise.toml"], "sample_noise_counts must be 0 or more"),
    ([*COL, "--sim-profile", "{d}/p_nan.toml"], "finite"),
    ([*COL, "--sim-profile", "{d}/p_depth.toml"], "finite"),
    ([*COL, "--sim-profile", "{d}/p_centre.toml"], "centre_mm"),
    ([*COL, "--sim-profile", "{d}/p_rate.toml"], "sample_rate_hz"),
    ([*COL, "--sim-profile", "{d}/p_ceiling.toml"], "output_max_counts"),
    ([*COL, "--sim-profile", "{d}/p_jerk.toml"], "jerk_probability"),
    ([*COL, "--sim-profile", "{d}/p_repeat.toml"], "xy_repeatability_mm"),
    ([*COL, "--sim-profile", "{d}/p_empty.toml"], "sets no simulator parameter"),
    ([*COL, "--sim-profile", "{d}/p_samples_neg.toml"], "n_samples"),
    ([*COL, "--sim-profile", "{d}/p_depth_neg.toml"], "press_depth_mm"),
    ([*COL, "--sim-profile", "{d}/p_centre_text.toml"], "centre_mm"),
    ([*COL, "--sim-profile", "{d}/p_z_repeat.toml"], "z_repeatability_mm"),
    ([*COL, "--sim-profile", "{d}/p_noise_inf.toml"], "finite"),
    ([*COL, "--sim-profile", "{d}/p_jerk_neg.toml"], "jerk_probability"),
    ([*COL, "--sim-profile", "{d}/p_rate_neg.toml"], "sample_rate_hz"),
    ([*COL, "--sim-profile", "{d}/p_ceiling_neg.toml"], "output_max_counts"),
    ([*COL, "--sim-profile", "{d}/p_repeat_nan.toml"], "finite"),
    ([*COL, "--sim-profile", "{d}/p_noise_text.toml"], "must be a number"),
    (["collect", "--out", "{d}/folder"], "folder"),
    (["collect", "--out", "{d}/folder", "--force"], "folder"),
    (["collect", "--out", "{d}/afile/x.h5"], ""),
    (["collect", "--out", "{d}/existing.h5"], "--force"),
    ([*COL, "--resume"], "no interrupted run"),
    (["collect", "--out", "{d}/stub.h5", "--resume"], ""),
    ([*COL, "--robot", "nope"], "not one of"),
    ([*COL, "--robot", "rcx"], "--port"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none"], "--z-port"),
    ([*COL, "--robot", "grbl", "--port", "{d}/none"], ""),
    ([*COL, "--robot", "grbl", "--port", "{d}/folder"], ""),
    ([*COL, "--robot", "grbl", "--port", "{d}/afile"], ""),
    ([*COL, "--robot", "grbl", "--port", "{d}/none", "--sensor", "nope"], "not one of"),
    ([*COL, "--robot", "grbl", "--port", "{d}/none", "--sensor", "sim"], "--port"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--z-axis", "nope"], "not one of"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--z-axis", "nxt"], "--z-port"),
    (NXT, "--nxt-mm-per-degree"),
    ([*NXT, "--nxt-mm-per-degree", "0", "--nxt-home-height", "5"], "--nxt-mm-per-degree"),
    ([*NXT, "--nxt-mm-per-degree", "0.02", "--nxt-home-height", "-1"], "--nxt-home-height"),
    ([*NXT, "--nxt-mm-per-degree", "0.02", "--nxt-home-height", "5"], ""),
    ([*COL, "--robot", "grbl", "--port", "{d}/none", "--nxt-mm-per-degree", "x"], "--nxt-mm"),
    # -- train
    (["train", "{d}/missing.h5", "--out", "{d}/out.h5"], "does not exist"),
    (["train", "{d}/text.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/empty.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/truncated.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/corrupt.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/foreign.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/folder", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/model.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/ev.h5", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/huge_taps.h5", "--out", "{d}/out.h5"], "32-bit"),
    (["train", "{d}/negative_taps.h5", "--out", "{d}/out.h5"], "negative readings"),
    (["train", "{d}/eleven_taxels.h5", "--out", "{d}/out.h5"], "has 11 taxels"),
    (["train", "{d}/reversed_centres.h5", "--out", "{d}/out.h5"], "strictly increasing"),
    (["train", "{d}/unfinished.h5", "--out", "{d}/out.h5"], "--resume"),
    (["evaluate", "{d}/unfinished.h5", "--model", "{d}/model.h5", "--out", "{d}/o.h5"], "--resume"),
    ([*COL, "--angle-step", "1e-300"], "--angle-step"),
    ([*COL, "--position-step", "1e-300"], "--position-step"),
    ([*COL, "--press-depth", "1e-300"], "--press-depth"),
    # just under each bound: a grid the robot cannot tell apart, a press it cannot make
    ([*COL, "--angle-step", "0.001"], "--angle-step"),
    ([*COL, "--position-step", "0.0001"], "--position-step"),
    ([*COL, "--press-depth", "0.01"], "--press-depth"),
    ([*COL, "--press-depth", "0.01"], "--press-depth"),
    (["train", "{d}/stub.h5.partial", "--out", "{d}/out.h5"], ""),
    (["train", "{d}/m[/]x.h5", "--out", "{d}/out.h5"], ""),
    ([*TRAIN, "--bins", "0"], "--bins"),
    ([*TRAIN, "--bins", "-1"], "--bins"),
    ([*TRAIN, "--bins", "1e12"], "--bins"),
    ([*TRAIN, "--bins", "1000000000"], "--bins"),
    ([*TRAIN, "--epsilon", "nan"], "--epsilon"),
    ([*TRAIN, "--epsilon", "-1"], "--epsilon"),
    ([*TRAIN, "--epsilon", "1e308"], "--epsilon"),
    ([*TRAIN, "--min", "nan"], "--min"),
    ([*TRAIN, "--max", "inf"], "--max"),
    ([*TRAIN, "--min", "10", "--max", "5"], ""),
    ([*TRAIN, "--test", "{d}/missing.h5"], "does not exist"),
    ([*TRAIN, "--test", "{d}/corrupt.h5"], ""),
    ([*TRAIN, "--test", "{d}/model.h5"], ""),
    ([*TRAIN, "--evidence", "bogus"], ""),
    (["train", "{d}/train.h5", "--out", "{d}/folder"], "folder"),
    (["train", "{d}/train.h5", "--out", "{d}/folder", "--force"], "folder"),
    (["train", "{d}/train.h5", "--out", "{d}/existing.h5"], "--force"),
    (["train", "{d}/train.h5", "--out", "{d}/afile/x.h5"], ""),
    # -- evaluate
    (["evaluate", "{d}/missing.h5", *M, "--out", "{d}/out.h5"], "does not exist"),
    (["evaluate", "{d}/corrupt.h5", *M, "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/text.h5", *M, "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/model.h5", *M, "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/test.h5", "--model", "{d}/missing.h5", "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/test.h5", "--model", "{d}/test.h5", "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/test.h5", "--model", "{d}/corrupt.h5", "--out", "{d}/out.h5"], ""),
    (["evaluate", "{d}/test.h5", "--model", "{d}/folder", "--out", "{d}/out.h5"], ""),
    ([*EVAL, "--thresholds", ""], "--thresholds"),
    ([*EVAL, "--belief-on-move", "nope"], "not one of"),
    ([*EVAL, "--thresholds", "a,b"], "--thresholds"),
    ([*EVAL, "--thresholds", "1.5"], "--thresholds"),
    ([*EVAL, "--thresholds", "nan"], "--thresholds"),
    ([*EVAL, "--thresholds", "-0.1"], "--thresholds"),
    ([*EVAL, "--thresholds", "0.5,,0.6"], "empty entry"),
    ([*EVAL, "--thresholds", ",0.5"], "empty entry"),
    ([*SWEEP, "--alphas", "0.5,"], "empty entry"),
    ([*SWEEP, "--alphas", "0.5,,0.6"], "empty entry"),
    ([*EVAL, "--trials", "0"], "--trials"),
    ([*EVAL, "--trials", "-1"], "--trials"),
    ([*EVAL, "--trials", "1e12"], "--trials"),
    ([*EVAL, "--trials", "10000000000"], "--trials"),
    ([*EVAL, "--max-taps", "0"], "--max-taps"),
    ([*EVAL, "--max-taps", "100000000"], "--max-taps"),
    ([*EVAL, "--fixation", "nan"], "--fixation"),
    ([*EVAL, "--fixation", "100"], "--fixation"),
    ([*EVAL, "--seed", "-1"], "--seed"),
    ([*EVAL, "--csv", "{d}/folder"], ""),
    ([*EVAL, "--csv", "{d}/out.h5"], "same file"),
    ([*EVAL, "--csv", "{d}/existing.csv"], "--force"),
    ([*EVAL, "--csv", "{d}/afile/x.csv"], ""),
    ([*EVAL, "--executor", "bogus"], "--executor"),
    ([*EVAL, "--executor", "processes:0"], "--executor"),
    ([*EVAL, "--executor", "processes:x"], "--executor"),
    ([*EVAL, "--executor", "processes:100000"], "or fewer"),
    ([*EVAL, "--chunk", "0"], "--chunk"),
    (["evaluate", "{d}/test.h5", *M, "--out", "{d}/folder"], "folder"),
    (["evaluate", "{d}/test.h5", *M, "--out", "{d}/existing.h5"], "--force"),
    # -- explore: modes and files
    (["explore", *M, "--out", "{d}/out.h5"], "--replay"),
    ([*EXP, "--live", "sim"], "--replay"),
    (["explore", *M, "--live", "nope", "--out", "{d}/out.h5"], "not one of"),
    (["explore", *M, "--live", "rcx", "--out", "{d}/out.h5"], "--port"),
    (["explore", *M, "--live", "grbl", "--sensor", "nope", "--out", "{d}/out.h5"], "not one of"),
    (["explore", *M, "--live", "grbl", "--sensor", "sim", "--out", "{d}/out.h5"], "--port"),
    (["explore", *M, "--replay", "{d}/missing.h5", "--out", "{d}/out.h5"], "does not exist"),
    (["explore", *M, "--replay", "{d}/corrupt.h5", "--out", "{d}/out.h5"], ""),
    (["explore", *M, "--replay", "{d}/model.h5", "--out", "{d}/out.h5"], ""),
    (["explore", "--model", "{d}/test.h5", *R, "--out", "{d}/out.h5"], ""),
    (["explore", "--model", "{d}/missing.h5", *R, "--out", "{d}/out.h5"], ""),
    ([*EXP, "--shape", "nope"], "shape"),
    ([*EXP, "--shape", "{d}/folder"], ""),
    ([*EXP, "--shape", "{d}/broken.svg"], ""),
    ([*EXP, "--shape", "{d}/laughs.svg"], ""),
    ([*EXP, "--shape", "{d}/nopath.svg"], ""),
    ([*EXP, "--shape", "{d}/huge.json"], ""),
    ([*EXP, "--shape", "{d}/tiny.json"], "spans 1e-06 mm"),
    ([*EXP, "--shape", "{d}/nan.csv"], ""),
    ([*EXP, "--shape", "{d}/two.csv"], ""),
    ([*EXP, "--shape", "{d}/trace.xyz"], ""),
    ([*EXP, "--shape", "{d}/missing.svg"], ""),
    # -- explore: numbers
    ([*EXP, "--strategy", "nope"], "choose one of none, weighted-prior"),
    ([*EXP, "--belief-on-move", "nope"], "not one of"),
    ([*SWEEP, "--belief-on-move", "shifted"], "not one of"),
    ([*EXP, "--alpha", "nan"], "--alpha"),
    ([*EXP, "--alpha", "1.5"], "--alpha"),
    ([*EXP, "--alpha", "-0.1"], "--alpha"),
    ([*EXP, "--threshold", "1"], "--threshold"),
    ([*EXP, "--threshold", "nan"], "--threshold"),
    ([*EXP, "--fixation", "nan"], "--fixation"),
    ([*EXP, "--fixation", "100"], "--fixation"),
    ([*EXP, "--step", "nan"], "--step"),
    ([*EXP, "--step", "inf"], "--step"),
    ([*EXP, "--step", "0"], "--step"),
    ([*EXP, "--step", "-2"], "--step"),
    ([*EXP, "--delta", "nan"], "--delta"),
    ([*EXP, "--delta", "inf"], "--delta"),
    ([*EXP, "--forward", "nope"], "choose one of fixed, adaptive, oracle"),
    ([*EXP, "--max-taps", "0"], "--max-taps"),
    ([*EXP, "--max-taps", "-1"], "--max-taps"),
    ([*EXP, "--max-decisions", "-1"], "--max-decisions"),
    ([*EXP, "--max-decisions", "0"], "--max-decisions"),
    ([*EXP, "--max-decisions", "100000000"], "--max-decisions"),
    ([*EXP, "--contours", "0"], "--contours"),
    ([*EXP, "--contours", "-1"], "--contours"),
    ([*EXP, "--contours", "100000000"], "--contours"),
    ([*EXP, "--seed", "-1"], "--seed"),
    ([*EXP, "--prediction", "nope"], "not one of"),
    ([*EXP, "--sim-profile", "calibrated"], "--sim-profile"),
    ([*LIVE, "--sim-profile", "nope"], "profile"),
    ([*LIVE, "--forward", "oracle", "--shape", "{d}/broken.svg"], ""),
    ([*EXP, "--resume"], "--sweep"),
    ([*EXP, "--alphas", "0.5"], ""),
    (["explore", *M, *R, "--out", "{d}/folder"], "folder"),
    (["explore", *M, *R, "--out", "{d}/existing.h5"], "--force"),
    (["explore", *M, *R, "--out", "{d}/afile/x.h5"], ""),
    # -- explore --sweep
    ([*SWEEP, "--alphas", ""], "alpha"),
    ([*SWEEP, "--alphas", "nan"], "--alphas"),
    ([*SWEEP, "--alphas", "2"], "--alphas"),
    ([*SWEEP, "--alphas", "a"], "--alphas"),
    ([*SWEEP, "--thresholds", "1"], "--thresholds"),
    ([*SWEEP, "--thresholds", ""], "threshold"),
    ([*SWEEP, "--executor", "bogus"], "--executor"),
    ([*SWEEP, "--executor", "processes:100000"], "or fewer"),
    # a scheduler on loopback that is not there: refused at once, before any data load
    ([*SWEEP, "--executor", "dask:tcp://127.0.0.1:9"], "cannot reach the dask scheduler"),
    ([*SWEEP, "--executor", "dask:tcp://:8786"], "tcp://HOST:PORT"),
    ([*EVAL, "--executor", "dask:127.0.0.1:9"], "cannot reach the dask scheduler"),
    ([*EVAL, "--executor", "dask:tcp://localhost:1"], "cannot reach the dask scheduler"),
    ([*SWEEP, "--executor", "dask:tls://127.0.0.1:9"], "cannot reach the dask scheduler"),
    ([*SWEEP, "--executor", "dask:tcp://127.0.0.1:port"], "tcp://HOST:PORT"),
    ([*BENCH, "--executor", "dask:tcp://127.0.0.1:9"], "cannot reach the dask scheduler"),
    ([*SWEEP, "--chunk-cells", "0"], "--chunk-cells"),
    ([*SWEEP, "--resume"], "no interrupted"),
    # -- benchmark
    ([*BENCH[:-4], "--contours", "1"], "2 or more"),
    ([*BENCH[:-2], "--shapes", ""], "--shapes"),
    ([*BENCH[:-2], "--shapes", "hexagon"], "unknown shape"),
    ([*BENCH[:-2], "--shapes", "{d}/broken.svg"], ""),
    ([*BENCH, "--threshold", "1.5"], "--threshold"),
    ([*BENCH, "--threshold", "nan"], "--threshold"),
    ([*BENCH, "--max-taps", "0"], "--max-taps"),
    ([*BENCH, "--executor", "bogus"], "--executor"),
    ([*BENCH, "--executor", "processes:100000"], "or fewer"),
    ([*BENCH, "--delta", "nan"], "--delta"),
    ([*BENCH, "--seed", "-1"], "--seed"),
    (["benchmark", "--model", "{d}/missing.h5", "--out", "{d}/out.h5"], ""),
    (["benchmark", *M, "--out", "{d}/existing.h5"], "--force"),
    (["benchmark", *M, "--out", "{d}/folder", "--force"], "folder"),
    # -- plot
    (["plot", "nope", "{d}/ev.h5", "--out", "{d}/out.png"], ""),
    (["plot", "ring", "{d}/missing.h5", "--out", "{d}/out.png"], ""),
    (["plot", "ring", "{d}/model.h5", "--out", "{d}/out.png"], ""),
    (["plot", "ring", "{d}/corrupt.h5", "--out", "{d}/out.png"], ""),
    (["plot", "ring", "{d}/text.h5", "--out", "{d}/out.png"], ""),
    (["plot", "ring", "{d}/folder", "--out", "{d}/out.png"], ""),
    (["plot", "strategies", "{d}/ev.h5", "--out", "{d}/out.png"], ""),
    (["plot", "benchmark", "{d}/ev.h5", "--out", "{d}/out.png"], ""),
    ([*PLOT, "--out", "{d}/folder"], "folder"),
    ([*PLOT, "--out", "{d}/folder", "--force"], "folder"),
    ([*PLOT, "--out", "{d}/existing.png"], "--force"),
    ([*PLOT, "--out", "{d}/afile/x.png"], ""),
    ([*PLOT, "--out", "{d}/out.xyz"], ""),
    # -- pipeline
    (["pipeline", "{d}/missing.toml"], ""),
    (["pipeline", "{d}/binary.toml"], ""),
    (["pipeline", "{d}/bad.toml"], ""),
    (["pipeline", "{d}/folder"], ""),
    (["pipeline", "{d}/escape.toml"], ".."),
    (["pipeline", "{d}/cycle.toml"], "cycle: a -> b -> a"),
    (["pipeline", "{d}/cycle.toml", "--dry-run"], "cycle: a -> b -> a"),
    (["pipeline", "{d}/self_cycle.toml"], "cycle: a -> a"),
    (["pipeline", "{d}/late.toml"], "put 'b' before 'a'"),
    (["pipeline", "{d}/two_writers.toml"], "both write a.h5"),
    (["info", "{d}/cycle.toml"], "cycle: a -> b -> a"),
    (["info", "--json", "{d}/outs_int.toml"], "outs must be a list of paths"),
    (["pipeline", "{d}/attr.toml"], "{data.real}"),
    (["pipeline", "{d}/undeclared.toml"], "does not declare"),
    (["pipeline", "{d}/string_run.toml"], "list"),
    (["pipeline", "{d}/unknown_cmd.toml"], "frobnicate"),
    (["pipeline", "{d}/recurse.toml"], ""),
    (["pipeline", "{d}/no_stages.toml"], ""),
    (["pipeline", "{d}/out_equals.toml"], "outside the project folder"),
    (["pipeline", "{d}/short_o.toml"], "outside the project folder"),
    (["pipeline", "{d}/csv_equals.toml"], "outside the project folder"),
    (["pipeline", "{d}/undeclared_equals.toml"], "does not declare"),
    (["pipeline", "{d}/out_equals_up.toml"], "outside the project folder"),
    (["pipeline", "{d}/short_o_up.toml"], "outside the project folder"),
    (["pipeline", "{d}/csv_equals_up.toml"], "outside the project folder"),
    (["pipeline", "{d}/export_out_equals.toml"], "outside the project folder"),
    (["pipeline", "{d}/undeclared_short.toml"], "does not declare"),
    (["pipeline", "{d}/recurse_forced.toml"], "runs a pipeline"),
    (["pipeline", "{d}/recurse_debug.toml"], "runs a pipeline"),
    (["pipeline", "{d}/empty_run.toml"], "runs no command"),
    (["pipeline", "{d}/outs_int.toml"], "outs must be a list of paths"),
    (["pipeline", "{d}/deps_int.toml"], "deps must be a list of paths"),
    (["pipeline", "{d}/study_str.toml"], "[study] must be a table"),
    (["pipeline", "{d}/data_int.toml"], "data must be a string"),
    (["pipeline", "{d}/reports_file.toml", "--root", "{d}"], "is a file, not a folder"),
    (["pipeline", "{d}/reports_file.toml", "--root", "{d}", "--dry-run"], "is a file, not a"),
    (["pipeline", "{d}/data_file.toml", "--root", "{d}"], "data folder"),
    (["pipeline", "{d}/reports_under_file.toml", "--root", "{d}"], "is a file, not a folder"),
    (["pipeline", "{d}/reports_under_file.toml", "--root", "{d}", "--dry-run"], "reports folder"),
    (["pipeline", "{d}/escape.toml", "--set", "nonsense"], "--set"),
    (["pipeline", "{d}/no_stages.toml", "--jobs", "0"], "--jobs"),
    (["pipeline", "{d}/no_stages.toml", "--jobs", "many"], "--jobs"),
    (["pipeline", "{d}/no_stages.toml", "--start", "spawn"], "--start"),
    # -- info
    (["info", "{d}/missing.h5"], "does not exist"),
    (["info", "{d}/folder"], ""),
    (["info", "{d}/pipe"], "not a regular file"),
    (["info", "--json", "{d}/pipe"], "not a regular file"),
    (["train", "{d}/pipe", "--out", "{d}/out.h5"], "not a regular file"),
    (["pipeline", "{d}/pipe"], "not a regular file"),
    (["sensor", "decode", "{d}/pipe", "--out", "{d}/out.csv"], "not a regular file"),
    (["info", "{d}/text.h5"], ""),
    (["info", "{d}/empty.h5"], ""),
    (["info", "{d}/truncated.h5"], ""),
    (["info", "{d}/m[/]x.h5"], ""),
    # -- sensor decode / monitor
    ([*DEC, "{d}/missing.blf", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/empty.asc", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/garbage.blf", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/trunc.blf", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/garbage.asc", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/trace.xyz", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/folder", "--out", "{d}/out.h5"], ""),
    ([*DEC, "{d}/empty.asc", "--out", "{d}/existing.h5"], "--force"),
    ([*MON, "--count", "0"], "--count"),
    ([*MON, "--count", "-1"], "--count"),
    ([*MON, "--can-bitrate", "0"], "--can-bitrate"),
    (["sensor", "monitor", "--can-interface", "nope"], ""),
    (["sensor", "record", "--out", "{d}/rec.xyz"], "--out"),
    (["sensor", "record", "--out", "{d}/existing.h5"], ""),
    (["sensor", "record", "--out", "{d}/folder"], ""),
    (["sensor", "record", "--out", "{d}/r.blf", "--seconds", "-1"], "--seconds"),
    (["sensor", "record", "--out", "{d}/r.blf", "--seconds", "inf"], "--seconds"),
    (["sensor", "record", "--out", "{d}/r.blf", "--frames", "-5"], "--frames"),
    (["sensor", "record", "--out", "{d}/r.blf", "--can-interface", "nope"], ""),
    (["emulate", "grbl", "--seconds-per-mm", "11"], "--seconds-per-mm"),
    (["emulate", "grbl", "--can-skin", "--seed", "-1"], "--seed"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--nxt-home-height", "0"], "--nxt-home-height"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--drift-rate", "-0.1"], "--drift-rate"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--drift-rate", "2"], "--drift-rate"),
    (["explore", *M, "--live", "rcx", "--drift-rate", "nan", "--out", "{d}/o.h5"], "--drift-rate"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--nxt-mm-per-degree", "2"], "--nxt-mm"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--reflex-counts", "250"], "--reflex-counts"),
    ([*COL, "--robot", "rcx", "--port", "{d}/none", "--out-of-range", "drop"], "--out-of-range"),
    ([*COL, "--robot", "grbl", "--port", "{d}/none", "--reflex-counts", "0"], "--reflex-counts"),
    ([*COL, "--robot", "grbl", "--port", "{d}/none", "--reflex-taxels", "13"], "--reflex-taxels"),
    (["explore", *M, "--live", "grbl", "--reflex-taxels", "0", "--out", "{d}/o.h5"], "--reflex-t"),
    # -- sim
    (["sim", "calibrate", "{d}/missing.toml", "--out", "{d}/out.toml"], ""),
    (["sim", "calibrate", "{d}/binary.toml", "--out", "{d}/out.toml"], ""),
    (["sim", "calibrate", "{d}/bad_objective.toml", "--out", "{d}/out.toml"], ""),
    (["sim", "calibrate", "{d}/folder", "--out", "{d}/out.toml"], ""),
    # --log a folder or a pipe: named as such, not "exists; pass --resume"
    (
        [*CALIBRATE, "--log", "{d}/folder", "--out", "{d}/out.toml"],
        "is a folder; give a file in it",
    ),
    ([*CALIBRATE, "--log", "{d}/pipe", "--out", "{d}/out.toml"], "not a regular file"),
    ([*CALIBRATE, "--log", "{d}/folder", "--resume", "--out", "{d}/out.toml"], "is a folder"),
    (["sim", "profiles", "extra"], ""),
    ([*COL, "--dry-run"], "--robot rcx or grbl"),
    ([*COL, "--robot", "grbl", "--dry-run", "--press-depth", "9"], "--press-depth"),
    # -- rig
    (["rig", "home", "--robot", "sim"], "sim robot"),
    (["rig", "home", "--robot", "grbl"], "--port"),
    (["rig", "home", "--robot", "grbl", "--port", "{d}/none"], ""),
    (["rig", "home", "--robot", "rcx", "--port", "{d}/none", "--z-axis", "nxt"], "--z-port"),
    (["rig", "jog", "--robot", "grbl", "--port", "{d}/none", "--dx", "nan"], "--dx"),
    (["rig", "jog", "--robot", "grbl", "--port", "{d}/none", "--dy", "5000"], "--dy"),
    (["rig", "jog", "--robot", "grbl", "--port", "{d}/none", "--dz", "-101"], "--dz"),
    (["rig", "jog", "--robot", "nope"], "not one of"),
    (["rig", "touch-off", "--robot", "sim"], "sim robot"),
    (["rig", "dry-run"], "--robot rcx or grbl"),
    (["rig", "dry-run", "--robot", "grbl", "--port", "p", "--press-depth", "9"], "--press-depth"),
    (["rig", "dry-run", "--robot", "grbl", "--port", "p", "--n-angles", "0"], "--n-angles"),
    (["rig", "touch-off", "--robot", "grbl"], "--port"),
    (["rig", "touch-off", "--robot", "grbl", "--port", "{d}/none", "--step", "0"], "--step"),
    (["rig", "touch-off", "--robot", "grbl", "--port", "{d}/none", "--step", "1"], "--seek"),
    (["rig", "touch-off", "--robot", "grbl", "--port", "{d}/none", "--seek", "-1"], "--seek"),
    (
        [
            "rig",
            "touch-off",
            "--robot",
            "grbl",
            "--port",
            "{d}/none",
            "--seek",
            "5",
            "--travel",
            "2",
        ],
        "--travel",
    ),
    (["rig", "touch-off", "--robot", "grbl", "--port", "{d}/none", "--travel", "inf"], "--travel"),
    (
        ["rig", "touch-off", "--robot", "grbl", "--port", "{d}/none", "--reflex-taxels", "0"],
        "--reflex-taxels",
    ),
    (
        [
            "rig",
            "touch-off",
            "--robot",
            "rcx",
            "--port",
            "{d}/none",
            "--z-port",
            "{d}/none",
            "--z-axis",
            "nxt",
            "--nxt-mm-per-degree",
            "0.05",
            "--nxt-home-height",
            "9",
        ],
        "--step",
    ),
    # -- emulate
    (["emulate"], "controller"),
    (["emulate", "nope"], "not one of"),
    (["emulate", "grbl", "--seconds-per-mm", "-1"], "--seconds-per-mm"),
    (["emulate", "grbl", "--seconds-per-mm", "nan"], "--seconds-per-mm"),
    (["emulate", "rcx", "--seconds-per-mm", "1e9"], "--seconds-per-mm"),
    (["emulate", "rcx", "--z-axis", "nope"], "not one of"),
    (["plot", "animate", "{d}/ev.h5", "--out", "{d}/a.gif"], "is an 'evaluation' file"),
    (
        ["explore", "--model", "{d}/ev.h5", "--live", "sim", "--out", "{d}/x.h5"],
        "needs a 'model' file",
    ),
    (["plot", "animate", "{d}/train.h5", "--out", "{d}/a.png"], ".gif or an .mp4"),
    (["plot", "ring", "{d}/ev.h5", "--out", "{d}/a.gif"], ".png, .svg or .pdf"),
    # -- export and import
    (["export", "{d}/train.h5", "--to", "xls"], "not one of"),
    (["export", "{d}/train.h5", "--to", "csv", "--table", "nope"], "has taps"),
    (["export", "{d}/train.h5", "--to", "npz", "--table", "taps"], "npz holds every array"),
    (["export", "{d}/model.h5", "--to", "csv", "--out", "{d}/m.csv"], "--to npz"),
    (["export", "{d}/train.h5", "--to", "csv", "--out", "{d}/existing.csv"], "--force"),
    (["export", "{d}/train.h5", "--to", "csv", "--out", "{d}/train.h5"], "its own path"),
    (["export", "{d}/broken.h5", "--to", "csv"], ""),
    (["export", "{d}/missing.h5", "--to", "csv"], "does not exist"),
    (["import", "{d}/missing.npz", "--out", "{d}/out.h5"], "does not exist"),
    (["import", "{d}/existing.csv", "--out", "{d}/out.h5"], "a header and at least one tap"),
    (["import", "{d}/train.h5", "--out", "{d}/out.h5"], ".npz, .csv or YARP"),
    (["import", "{d}/nan.csv", "--out", "{d}/out.h5"], ""),
    (["import", "{d}/bad.npz", "--out", "{d}/out.h5"], "give one numpy.savez wrote"),
    (["import", "{d}/word.csv", "--out", "{d}/out.h5"], "every column below the header"),
    (["import", "{d}/words.log", "--poses", "{d}/poses.csv", "--out", "{d}/out.h5"], "skin log"),
    (["import", "{d}/blank.log", "--poses", "{d}/poses.csv", "--out", "{d}/out.h5"], "streamed"),
    (["import", "{d}/lacking.npz", "--out", "{d}/out.h5"], "'taps' is missing"),
    (["import", "{d}/big.npz", "--out", "{d}/out.h5"], "0..255"),
    (["import", "{d}/lacking.npz", "--out", "{d}/out.h5", "--sample-rate", "0"], "--sample-rate"),
    (["import", "{d}/data.log", "--out", "{d}/out.h5"], "needs --poses"),
    (["import", "{d}/lacking.npz", "--poses", "{d}/poses.csv", "--out", "{d}/out.h5"], "goes with"),
    (["import", "{d}/data.log", "--poses", "{d}/none.csv", "--out", "{d}/out.h5"], "--poses"),
    (
        [
            "import",
            "{d}/data.log",
            "--poses",
            "{d}/poses.csv",
            "--yarp-stamps",
            "3",
            "--out",
            "{d}/out.h5",
        ],
        "--yarp-stamps",
    ),
    (
        [
            "import",
            "{d}/data.log",
            "--poses",
            "{d}/poses.csv",
            "--first-taxel",
            "-1",
            "--out",
            "{d}/out.h5",
        ],
        "--first-taxel",
    ),
    (
        [
            "import",
            "{d}/data.log",
            "--poses",
            "{d}/poses.csv",
            "--first-taxel",
            "5",
            "--out",
            "{d}/out.h5",
        ],
        "check --first-taxel",
    ),
    (
        ["import", "{d}/data.log", "--poses", "{d}/poses.csv", "--out", "{d}/out.h5"],
        "holds 0 taps",
    ),
    # -- plug-ins: strategies, forward models, rigs (docs/extending.md)
    ([*EXP, "--strategy", "tactcli_nosuchplug:X"], "cannot import"),
    ([*EXP, "--strategy", "tactcli_brokenplug:X"], "importing 'tactcli_brokenplug' failed"),
    ([*EXP, "--strategy", "tactcli_badplug:Nope"], "has no 'Nope'"),
    ([*EXP, "--strategy", "tactcli_badplug:NoBelief"], "lacks belief"),
    ([*EXP, "--strategy", "tactcli_badplug:WrongShape"], "prior() must return"),
    ([*EXP, "--strategy", "tactcli_badplug:Builtin"], "not a built-in's"),
    ([*EXP, "--strategy", "tactcli_badplug:BadParams"], "JSON values"),
    ([*EXP, "--strategy", "tactcli_badplug:Starts"], "failed to start (OSError"),
    ([*EXP, "--strategy", "tactcli_badplug:Fine", "--strategy-option", "colour=1"], "do not fit"),
    ([*EXP, "--strategy", "tactcli_badplug:Fine", "--strategy-option", "after"], "KEY=VALUE"),
    ([*EXP, "--strategy", "weighted-prior", "--strategy-option", "after=1"], "takes no"),
    ([*EXP, "--strategy", "tactcli_badplug:Fine", "--strategy-option", "after=3"], "ZeroDivision"),
    ([*LIVE, "--strategy", "tactcli_badplug:Fine", "--strategy-option", "after=3"], "raised"),
    ([*EXP, "--forward", "tactcli_badplug:Fine"], "lacks start, predict"),
    ([*EXP, "--forward", "tactcli_badplug:Forward", "--forward-option", "x=1"], "do not fit"),
    ([*EXP, "--forward", "fixed", "--forward-option", "x=1"], "takes no"),
    ([*EXP, "--forward", "tactcli_badplug:Forward", "--forward-option", "bad=true"], "predicted"),
    ([*COL, "--rig-plugin", "tactcli_badplug:NotARig"], "not a tactcli Rig"),
    ([*COL, "--rig-plugin", "tactcli_badplug:DeadRig", "--rig-option", "colour=1"], "--rig-option"),
    ([*COL, "--rig-plugin", "nope"], "no such plug-in"),
    ([*COL, "--rig-option", "taxel=1"], "add --rig-plugin"),
    (
        [*COL, "--rig-plugin", "tactcli_badplug:DeadRig", "--robot", "grbl", "--port", "{d}/x"],
        "simulator's place",
    ),
    ([*EXP, "--rig-plugin", "tactcli_badplug:DeadRig"], "--live sim"),
    ([*LIVE, "--rig-plugin", "tactcli_badplug:RigStarts"], "failed to start (OSError"),
    ([*BENCH, "--strategy", "weighted-prior"], "benchmarked already"),
    ([*BENCH, "--forward", "adaptive"], "benchmarked already"),
    ([*BENCH, "--strategy-option", "a=1"], "add --strategy"),
    ([*BENCH, "--forward-option", "a=1"], "add --forward"),
    ([*BENCH, "--alpha", "0.5"], "--alpha"),
    ([*BENCH, "--strategy", "tactcli_badplug:Fine", "--alpha", "2"], "--alpha"),
]
#: Run as real processes through the installed entry point, not in-process.
SUBPROCESS = {0, 5, 60, 120, 200}


@pytest.fixture(scope="module")
def sandbox(
    small_data: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Path]:
    d = tmp_path_factory.mktemp("bad")
    _write_sandbox(d, small_data)
    plug = tmp_path_factory.mktemp("bad_plugins")  # beside it: imports leave .pyc files
    (plug / "tactcli_badplug.py").write_text(BAD_PLUGINS)
    (plug / "tactcli_brokenplug.py").write_text("raise RuntimeError('half-written module')\n")
    sys.path.insert(0, str(plug))  # the plug-ins import as module:Class
    yield d
    sys.path.remove(str(plug))


def _snapshot(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(("i", "argv", "words"), [(i, a, w) for i, (a, w) in enumerate(CASES)])
def test_bad_input_gives_one_line_and_exit_2(
    sandbox: Path, i: int, argv: list[str], words: str
) -> None:
    args = [a.replace("{d}", str(sandbox)) for a in argv]
    before = _snapshot(sandbox)
    try:
        if i in SUBPROCESS:
            p = subprocess.run(
                [sys.executable, "-m", "tactcli", *args],
                capture_output=True,
                text=True,
                timeout=120,
            )
            code, err = p.returncode, p.stderr
        else:
            res = runner.invoke(app, args)
            code, err = res.exit_code, res.stderr
            assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
        after = _snapshot(sandbox)
    finally:  # leave the sandbox as it was for the next case
        for name in set(_snapshot(sandbox)) - set(before):
            (sandbox / name).unlink()
    lines = err.strip().splitlines()
    assert code == 2, (args, code, err)
    assert len(lines) == 1, (args, err)
    assert "Traceback" not in err
    assert lines[0].startswith("error: "), lines
    assert words in lines[0], (words, lines[0])
    assert after == before, "a bad input changed the files"


def test_the_table_is_large_and_covers_every_subcommand() -> None:
    assert len(CASES) >= 150
    top = {a[0] for a, _ in CASES}
    assert {"collect", "train", "evaluate", "explore", "benchmark", "plot", "pipeline"} <= top
    assert {"info", "sensor", "sim", "emulate", "rig"} <= top


def test_a_full_disk_is_one_line_and_leaves_no_half_file(
    small_data: dict[str, Path], tmp_path: Path
) -> None:
    """A write that the system refuses part way (here the process's file-size limit,
    as a full disk refuses it): one line and exit 2, no crash at exit, no output and no
    temporary file left, for HDF5 results (train) and a streamed collect alike."""
    import resource
    import signal

    def limited() -> None:  # a 64 KiB limit on every file this process writes
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    for args in (
        ["train", str(small_data["train"]), "--out", str(tmp_path / "m.h5")],
        ["collect", "--out", str(tmp_path / "c.h5"), "--n-angles", "4"],
    ):
        res = subprocess.run(
            [sys.executable, "-m", "tactcli", *args],
            capture_output=True, text=True, preexec_fn=limited, timeout=300,
        )  # fmt: skip
        lines = [x for x in res.stderr.splitlines() if not x.startswith("tactcli: compiling")]
        assert res.returncode == 2, res.stderr
        assert len(lines) == 1 and "free some space" in lines[0], res.stderr
    assert not (tmp_path / "m.h5").exists() and not list(tmp_path.glob(".m.h5.*"))
    assert not (tmp_path / "c.h5").exists()

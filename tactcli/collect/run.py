"""Run a tapping grid on a rig and write it to a dataset file, row by row."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from tactcli import paper
from tactcli.collect.grid import GridConfig
from tactcli.errors import OutputExistsError, UsageError
from tactcli.formats import dataset, journal
from tactcli.formats.common import check_output, provenance_attrs, utc_now
from tactcli.formats.lock import refuse_if_written, writing
from tactcli.robot import plugins
from tactcli.robot.hardware import HardwareConfig
from tactcli.robot.plugins import RigPlugin
from tactcli.robot.rig import Rig, Robot, make_rig, robot_named
from tactcli.scale.stop import interrupt_on_sigterm
from tactcli.sensor import fingertip, profiles
from tactcli.sensor.sim_skin import SimSkinConfig
from tactcli.sensor.simulator import SimConfig
from tactcli.shapes.outline import Circle

#: Radius of the paper's circle: one 2 mm step along it turns one 5 deg class.


@dataclass
class CollectConfig:
    out: Path
    grid: GridConfig = field(default_factory=GridConfig)
    seed: int = 1
    robot: Robot = Robot.sim
    object_radius_mm: float = paper.CIRCLE_RADIUS_MM
    sim: SimConfig = field(default_factory=lambda: profiles.PROFILES[profiles.DEFAULT_PROFILE])
    force: bool = False
    resume: bool = False
    sim_tap_seconds: float = 0.0
    yes: bool = False  # collect a grid larger than LARGE_GRID_TAPS
    hardware: HardwareConfig | None = None  # for --robot rcx | grbl
    rig_plugin: RigPlugin | None = None  # a rig or sensor plug-in in the simulator's place
    #: commit a row of taps at a time even on a rig that taps one pose at a time: the
    #: dry-run, whose file is thrown away (the commands sent are the same)
    commit_rows: bool = False

    def options(self) -> dict[str, Any]:
        """What must match for `--resume` to continue a file (ports may change)."""
        hw = None
        if self.hardware is not None:
            h = self.hardware
            hw = {
                "object_xy": list(h.object_xy),
                "press_depth_mm": h.press_depth_mm,
                "board": h.can.board,
                "triangle": h.can.triangle,
            }
        return {
            "grid": self.grid.to_dict(),
            "seed": self.seed,
            "robot": str(self.robot),
            "object_radius_mm": self.object_radius_mm,
            "sim": self.sim.to_dict() if self.robot == "sim" else None,
            "hardware": hw,
            **(
                {"rig_plugin": {"spec": self.rig_plugin.spec, "options": self.rig_plugin.options}}
                if self.rig_plugin is not None
                else {}
            ),
        }


#: A grid with more taps than this (the paper's has 6,480) needs --yes.
LARGE_GRID_TAPS = 10_000_000


@dataclass
class CollectResult:
    path: Path
    n_taps: int
    rows_resumed: int
    seconds: float


def tap_generators(seed: int, first: int, n: int) -> list[np.random.Generator]:
    """Each tap's own random stream, keyed by the run seed and the tap's index in the run."""
    return [np.random.default_rng([seed, 2, first + j]) for j in range(n)]


def partial_path(out: Path) -> Path:
    return out.with_name(out.name + ".partial")


def _rig(cfg: CollectConfig) -> Rig:
    if cfg.rig_plugin is not None:  # a plug-in taps the simulator's circle, with its keywords
        return cfg.rig_plugin.make(
            outline=Circle(cfg.object_radius_mm), run_seed=cfg.seed, sim=cfg.sim
        )
    if cfg.robot == "sim":
        return make_rig(
            "sim",
            outline=Circle(cfg.object_radius_mm),
            run_seed=cfg.seed,
            sim=cfg.sim,
            tap_seconds=cfg.sim_tap_seconds,
        )
    if cfg.hardware is None:
        raise UsageError(f"--robot {cfg.robot} needs --port (and --z-port for an RCX robot)")
    skin = SimSkinConfig(Circle(cfg.object_radius_mm), cfg.seed, cfg.sim)  # for --sensor sim
    return make_rig(cfg.robot, opts=cfg.hardware, skin=skin)


def _rig_json(rig: Rig, plugin: RigPlugin | None = None) -> str:
    d = rig.describe()
    if plugin is not None:
        d = {**d, "plugin": plugin.describe(rig)}
    return json.dumps(d, default=str)


def _sensor(cfg: CollectConfig, rig: Rig) -> str:
    """The dataset's `sensor`: the simulated or real iCub fingertip, or a plug-in's own."""
    if cfg.rig_plugin is not None:
        return plugins.sensor_name(rig)
    return "icub-fingertip-sim" if cfg.robot == "sim" else "icub-fingertip"


def _diff(stored: dict[str, Any], wanted: dict[str, Any], prefix: str = "") -> str | None:
    for key in sorted(set(stored) | set(wanted)):
        a, b = stored.get(key), wanted.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            d = _diff(a, b, f"{prefix}{key}.")
            if d:
                return d
        elif a != b and not (isinstance(a, list) and tuple(a) == b):
            return f"{prefix}{key} (file {a!r}, now {b!r})"
    return None


def _write_taxels(writer: dataset.DatasetWriter) -> None:
    """The fingertip's taxel geometry, a group every dataset carries."""
    g = writer.f.create_group("taxels")
    g.create_dataset("position_mm", data=fingertip.TAXEL_POSITIONS_MM).attrs["units"] = "mm"
    g.create_dataset("normal", data=fingertip.TAXEL_NORMALS).attrs["units"] = "1"
    g.attrs["frame"] = "fingertip frame (FTX2): x along the fingertip, pad faces +y"
    writer.f.flush()


def next_free(path: Path) -> Path:
    """`path`, or the first of NAME.2.SUFFIX, NAME.3.SUFFIX, ... that does not exist."""
    k = 1
    candidate = path
    while candidate.exists():
        k += 1
        candidate = path.with_name(f"{path.stem}.{k}{path.suffix}")
    return candidate


def _source_name(cfg: CollectConfig, rig: Rig) -> str:
    if cfg.rig_plugin is not None:
        return f"plugin:{cfg.rig_plugin.spec}"
    return "simulator" if cfg.robot == "sim" else f"robot:{cfg.robot}"


def check(cfg: CollectConfig) -> None:
    """Everything that can be said about the options before any tap is made."""
    cfg.grid.validate()
    robot_named(str(cfg.robot))
    if cfg.rig_plugin is not None:
        if cfg.robot != "sim":
            raise UsageError(
                f"--rig-plugin takes the simulator's place; drop --robot {cfg.robot} or the plug-in"
            )
        plugins.find(cfg.rig_plugin.spec)
    n = cfg.grid.n_taps
    if n > LARGE_GRID_TAPS and not cfg.yes:
        days = n * paper.SECONDS_PER_TAP / 86_400
        raise UsageError(
            f"the grid is {n:,} taps (about {days:,.0f} days on a rig at "
            f"{paper.SECONDS_PER_TAP:g} s a tap); coarsen it or pass --yes to collect it"
        )
    if cfg.object_radius_mm <= 0:
        raise UsageError("--object-radius must be positive (mm)")
    out = Path(cfg.out)
    part = partial_path(out)
    refuse_if_written(out)
    if cfg.resume:
        if not part.exists() and out.exists():
            journal.journal_path(out).unlink(missing_ok=True)  # a run stopped as it finished
            raise UsageError(f"{out} is already complete; nothing to resume")
        if not part.exists() and not journal.journal_path(out).exists():
            raise UsageError(f"no interrupted run to resume ({part} not found); drop --resume")
    else:
        check_output(out, cfg.force)
        if part.exists() and not cfg.force:
            raise OutputExistsError(
                f"{part} holds an interrupted run; pass --resume to continue it "
                "or --force to restart"
            )
    hw = cfg.hardware
    if hw is not None and hw.can.log is not None:
        if cfg.resume:  # the interrupted run's log is kept: this run logs beside it
            cfg.hardware = replace(hw, can=replace(hw.can, log=next_free(Path(hw.can.log))))
        else:
            check_output(hw.can.log, cfg.force)


def run(
    cfg: CollectConfig,
    progress: Callable[[int, int], None] | None = None,
    stop_after_rows: int | None = None,
) -> CollectResult:
    """Collect the grid into `cfg.out`; `progress(rows_done, rows_total)` once the rig
    is up and after each row.

    `stop_after_rows` ends the run early, leaving a resumable partial file (tests).
    """
    check(cfg)
    # One writer: a second run is refused before it truncates anything. SIGTERM stops it
    # as Ctrl-C does: the committed taps stay, the finger lifts, the devices close.
    with writing(cfg.out), interrupt_on_sigterm():
        return _collect(cfg, progress, stop_after_rows)


def _check_resume_options(cfg: CollectConfig, part: Path, options: dict[str, Any]) -> None:
    """Refuse a --resume whose options differ from the interrupted run's, reading the
    journal's head (or, from before journals, the partial file) without changing
    either, and before any device opens: a refused resume moves nothing and loses
    nothing."""
    kept = journal.read(journal.journal_path(Path(cfg.out)))
    if kept is not None:
        stored_json = kept.head.attrs.get("options_json", "{}")
    elif part.exists():
        import h5py

        try:
            with h5py.File(part, "r") as f:
                stored_json = f.attrs.get("options_json", "{}")
        except OSError:
            return  # unreadable: the recovery that follows says what it can keep
    else:
        return  # nothing committed: the resume starts afresh
    if isinstance(stored_json, bytes):
        stored_json = stored_json.decode()
    mismatch = _diff(json.loads(str(stored_json)), json.loads(json.dumps(options, default=str)))
    if mismatch:
        raise UsageError(
            f"cannot resume {part}: option {mismatch} differs; rerun with the original "
            "options or use --force to restart"
        )


def _collect(
    cfg: CollectConfig,
    progress: Callable[[int, int], None] | None,
    stop_after_rows: int | None,
) -> CollectResult:
    import time

    grid = cfg.grid
    out = Path(cfg.out)
    part = partial_path(out)
    t0 = time.perf_counter()
    options = cfg.options()
    if cfg.resume:  # before the rig opens and before the journal rebuilds the file
        _check_resume_options(cfg, part, options)
    rig = _rig(cfg)
    angles = grid.angles_deg()
    positions = grid.tap_positions_mm()
    pclass = grid.tap_position_class()
    outline = Circle(cfg.object_radius_mm)
    try:
        jpath = journal.journal_path(out)
        kept = journal.read(jpath) if cfg.resume else None
        # A run killed before it committed anything (no file, a journal without its
        # head) resumes by starting afresh.
        if cfg.resume and (kept is not None or part.exists()):
            if kept is not None:  # the journal holds every committed tap, whatever the file
                dataset.rebuild(part, kept.head, kept.arrays)
                done = kept.n_taps
            else:  # a run from before journals: what the file itself keeps
                done = dataset.recover(part, grid.taps_per_row)  # a torn chunk is re-tapped
            writer = dataset.DatasetWriter.reopen(part, grid.taps_per_row)
            stored = json.loads(str(writer.f.attrs.get("options_json", "{}")))
            mismatch = _diff(stored, json.loads(json.dumps(options, default=str)))
            if mismatch:
                writer.close()
                raise UsageError(
                    f"cannot resume {part}: option {mismatch} differs; rerun with the original "
                    "options or use --force to restart"
                )
            writer.truncate(done)  # taps past the last commit were cut short by the stop
            writer.f.attrs["taps_complete"] = done
            writer.f.attrs["rows_complete"] = done // grid.taps_per_row
            if cfg.hardware is not None and cfg.hardware.can.log is not None:
                logs = json.loads(str(writer.f.attrs.get("can_logs_json", "[]")))
                writer.f.attrs["can_logs_json"] = json.dumps([*logs, str(cfg.hardware.can.log)])
            if "taxels" not in writer.f:  # stopped before the geometry was written
                _write_taxels(writer)
            writer.f.flush()
            jr = journal.Journal.rewrite(
                jpath, dataset.head_of(writer.f, grid.taps_per_row), writer.committed()
            )
        else:
            attrs = {
                "sample_rate_hz": rig.sample_rate_hz,
                "sensor": _sensor(cfg, rig),
                "can_log": str(cfg.hardware.can.log)
                if cfg.hardware is not None and cfg.hardware.can.log is not None
                else "",
                "source": _source_name(cfg, rig),
                "seed": cfg.seed,
                "rig_json": _rig_json(rig, cfg.rig_plugin),
                "started_utc": utc_now(),
                "object": f"circle radius {cfg.object_radius_mm:.4f} mm",
                "position_convention": "signed distance of the fingertip centre from the edge "
                "along the outward normal; negative = over the object (full contact), "
                "positive = off it (air)",
                "angle_convention": "edge tangent direction, deg counter-clockwise from +x, "
                "object on the left",
                **provenance_attrs(options),
            }
            jr = journal.Journal.create(
                jpath,
                journal.Head(
                    rig.n_samples,
                    rig.n_taxels,
                    grid.taps_per_row,
                    np.asarray(angles, dtype=np.float64),
                    grid.class_positions_mm(),
                    attrs,
                ),
            )
            writer = dataset.DatasetWriter.create(
                part,
                n_samples=rig.n_samples,
                n_taxels=rig.n_taxels,
                class_angle_deg=angles,
                class_position_mm=grid.class_positions_mm(),
                attrs=attrs,
                taps_per_row=grid.taps_per_row,
            )
            _write_taxels(writer)
            done = 0
        tpr = grid.taps_per_row
        start = done // tpr  # rows already complete
        block = tpr if rig.taps_per_call is None or cfg.commit_rows else rig.taps_per_call
        if progress:
            progress(start, grid.n_angles)  # the rig is up and the file open: the run starts
        try:
            for row in range(start, grid.n_angles):
                if stop_after_rows is not None and row - start >= stop_after_rows:
                    return CollectResult(part, writer.n_taps, start, time.perf_counter() - t0)
                ang = angles[row]
                edge = outline.edge_point(float(ang))
                nrm = np.radians(ang - 90.0)
                xy = edge + positions[:, None] * np.array([np.cos(nrm), np.sin(nrm)])
                first = row * tpr
                # Commit in blocks: a fault on a rig loses at most the tap in flight.
                for j in range(max(done - first, 0), tpr, block):
                    k = slice(j, min(j + block, tpr))
                    n = k.stop - k.start
                    taps = rig.taps_at(xy[k], tap_generators(cfg.seed, first + j, n))
                    block_arrays = (
                        taps,
                        np.full(n, ang),
                        positions[k].copy(),
                        np.full(n, row, dtype=np.int64),
                        pclass[k],
                    )
                    jr.append(first + j, block_arrays)  # committed once in the journal
                    writer.append(*block_arrays)
                if progress:
                    progress(row + 1, grid.n_angles)
            # the rig as the run left it (a drift-tracked skin's last baseline)
            writer.finish(
                {"finished_utc": utc_now(), "rig_end_json": _rig_json(rig, cfg.rig_plugin)}
            )
            n_taps = writer.n_taps
        finally:
            writer.close()
            jr.close()
    finally:
        rig.close()
    os.replace(part, out)
    jpath.unlink(missing_ok=True)
    return CollectResult(out, n_taps, start, time.perf_counter() - t0)

"""`tactcli export` and `tactcli import`: tactcli's files as CSV, Parquet or NPZ, and a
grid recorded elsewhere as a dataset (docs/formats.md)."""

from __future__ import annotations

import csv
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from tactcli.cli.common import handle_errors, out
from tactcli.errors import FormatError, UsageError
from tactcli.formats.common import atomic_path, check_output


class To(StrEnum):
    csv = "csv"
    parquet = "parquet"
    npz = "npz"


@handle_errors
def export(
    path: Annotated[
        Path, typer.Argument(help="A dataset, evaluation, runs, sweep or benchmark file.")
    ],
    to: Annotated[To, typer.Option(help="csv or parquet (one table), npz (every array).")],
    out_path: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="File to write; default: PATH with the new suffix."),
    ] = None,
    table: Annotated[
        str | None,
        typer.Option(
            help="Which table (csv, parquet): default the file's main one; see docs/formats.md."
        ),
    ] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Write a tactcli file as a table pandas reads in one line, or as NPZ arrays.

    Example: tactcli export data/test.h5 --to csv --out test.csv
    """
    from tactcli.formats import tables

    dest = out_path or path.with_suffix(f".{to.value}")
    if dest.resolve() == path.resolve():
        raise UsageError("--out names the input file; give the export its own path")
    if to is To.npz and table is not None:
        raise UsageError("--table picks one table for csv or parquet; npz holds every array")
    if to is To.parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise UsageError(
                "--to parquet needs pyarrow: pip install 'tactcli[export]', or use --to csv"
            ) from None
    check_output(dest, force)
    if to is To.npz:
        arrays = tables.arrays(path)
        with atomic_path(dest, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
        out.print(f"wrote {dest}: {len(arrays)} arrays")
        return
    found = tables.tables(path)
    name = table or next(iter(found))
    if name not in found:
        raise UsageError(f"--table {name}: {path} has {', '.join(found)}; pick one of them")
    t = found[name]
    if to is To.csv:
        with atomic_path(dest) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(t)
            cols = [_cells(v) for v in t.values()]
            w.writerows(zip(*cols, strict=True))
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        with atomic_path(dest, suffix=".parquet") as tmp:
            pq.write_table(pa.table({k: np.asarray(v) for k, v in t.items()}), tmp)
    rows = len(next(iter(t.values()))) if t else 0
    out.print(f"wrote {dest}: table {name}, {rows:,} rows x {len(t)} columns")


def _cells(v: np.ndarray) -> list[str]:
    if v.dtype.kind == "f":
        return [f"{x:.10g}" for x in v.tolist()]
    if v.dtype.kind == "b":
        return ["1" if x else "0" for x in v.tolist()]
    return [str(x) for x in v.tolist()]


@handle_errors
def import_(
    path: Annotated[
        Path,
        typer.Argument(help="A grid recorded elsewhere: .npz, .csv, or a yarpdatadumper data.log."),
    ],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="Dataset file to write (.h5).")],
    sensor: Annotated[str, typer.Option(help="What tapped, recorded in the dataset.")] = "imported",
    sample_rate: Annotated[
        float | None,
        typer.Option(help="Samples a second of each tap, Hz. [default: 50; a YARP log's own]"),
    ] = None,
    poses: Annotated[
        Path | None,
        typer.Option(help="data.log: the taps' poses in order, a CSV of angle_deg, position_mm."),
    ] = None,
    first_taxel: Annotated[
        int, typer.Option(help="data.log: the fingertip's first value on the port (index 0).")
    ] = 0,
    yarp_stamps: Annotated[
        int, typer.Option(help="data.log: time stamps a line (2 when dumped with --txTime).")
    ] = 1,
    contact_counts: Annotated[
        float, typer.Option(help="data.log: a tap starts where a taxel reaches this, counts.")
    ] = 10.0,
    n_samples: Annotated[int, typer.Option(help="data.log: samples a tap.")] = 100,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Turn a grid recorded elsewhere (NPZ arrays, CSV as export writes it, or a YARP
    skin log with the poses it tapped) into a dataset that train, evaluate and explore read.

    Example: tactcli import lab_grid.npz --out data/train.h5 --sensor my-fingertip
    """
    from tactcli.formats import dataset, tables
    from tactcli.formats.common import provenance_attrs

    if not path.is_file():
        raise UsageError(f"{path} does not exist or is not a file; check the path")
    if sample_rate is not None and (not np.isfinite(sample_rate) or sample_rate <= 0):
        raise UsageError("--sample-rate must be a positive number of Hz")
    is_log = path.suffix == ".log"
    if poses is not None and not poses.is_file():
        raise UsageError(f"--poses {poses} does not exist or is not a file; check the path")
    if is_log and poses is None:
        raise UsageError("a YARP data.log needs --poses POSES.csv: the grid's poses, tap by tap")
    if not is_log and poses is not None:
        raise UsageError("--poses goes with a YARP data.log; an NPZ or CSV grid holds its poses")
    if first_taxel < 0 or yarp_stamps not in (1, 2) or n_samples < 2 or contact_counts <= 0:
        raise UsageError(
            "--first-taxel must be 0 or more, --yarp-stamps 1 or 2, --n-samples 2 or more and "
            "--contact-counts positive"
        )
    check_output(out_path, force)
    where = str(path)
    rate = sample_rate or 50.0
    if is_log:
        assert poses is not None
        ds, rate = _from_yarp(path, poses, first_taxel, yarp_stamps, contact_counts, n_samples)
        rate = sample_rate or rate
    elif path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                ds = tables.from_arrays({k: z[k] for k in z.files}, where)
        except (OSError, ValueError) as e:
            raise FormatError(
                f"{path} is not a readable NPZ file ({e}); give one numpy.savez wrote"
            ) from e
    elif path.suffix == ".csv":
        ds = tables.from_table(_read_csv(path), where)
    else:
        raise UsageError(f"{path}: give a .npz, .csv or YARP data.log file (docs/formats.md)")
    ds.sensor, ds.source, ds.sample_rate_hz = sensor, f"import:{path.name}", rate
    inputs: dict[str, str | Path] = {"grid": path, **({"poses": poses} if poses else {})}
    ds.attrs = provenance_attrs({"sensor": sensor, "sample_rate_hz": rate}, inputs)
    dataset.write(out_path, ds)
    out.print(
        f"wrote {out_path}: {len(ds.taps):,} taps, {ds.n_angles} angles x {ds.n_positions} "
        f"positions, {ds.taps.shape[1]} samples x {ds.taps.shape[2]} taxels"
    )


def _from_yarp(
    log: Path, poses: Path, first: int, stamps: int, contact: float, n_samples: int
) -> tuple[Any, float]:
    """The taps a YARP skin log holds, paired in order with the poses' rows."""
    from tactcli.formats import tables
    from tactcli.sensor import yarp_log

    times, values = yarp_log.read_log(log, first, stamps)
    cut = yarp_log.taps(times, values, n_samples, contact)
    table = _read_csv(poses)
    rows = len(next(iter(table.values())))
    if rows != len(cut.taps):
        raise FormatError(
            f"{log} holds {len(cut.taps)} taps (a taxel at {contact:g} counts or more) but "
            f"{poses} {rows} poses; check --contact-counts or the poses file"
        )
    grid = {**table, "taps": cut.taps}
    return tables.from_arrays(grid, str(log)), cut.sample_rate_hz


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as e:
        raise FormatError(f"{path} is not a readable CSV file ({e}); give a text CSV") from e
    if len(rows) < 2:
        raise FormatError(f"{path}: a header and at least one tap are needed")
    head, body = rows[0], rows[1:]
    if any(len(r) != len(head) for r in body):
        raise FormatError(f"{path}: every row needs {len(head)} columns, as the header has")
    try:
        return {h: np.array([float(r[i]) for r in body]) for i, h in enumerate(head)}
    except ValueError as e:
        raise FormatError(
            f"{path}: a cell is not a number ({e}); every column below the header holds numbers"
        ) from e

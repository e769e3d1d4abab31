"""`tactcli sensor`: decode CAN logs of the iCub skin, and watch taxels live."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.live import Live
from rich.table import Table

from tactcli.cli import hardware_options as hw
from tactcli.cli.checks import CheckedCommand
from tactcli.cli.common import console, handle_errors, out
from tactcli.errors import UsageError
from tactcli.formats.common import check_output

app = typer.Typer(
    help="The iCub fingertip over CAN: decode logs, monitor taxels.", no_args_is_help=True
)


@app.command("decode", cls=CheckedCommand)
@handle_errors
def decode(
    log: Annotated[Path, typer.Argument(help="CAN log written by python-can (.blf, .asc, ...).")],
    out_path: Annotated[Path, typer.Option("--out", "-o", help="HDF5 file of readings.")],
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Reassemble the skin frames of a CAN log into readings.

    Example: tactcli sensor decode data/train.blf --out data/train_raw.h5
    """
    from tactcli.sensor.decode import decode_log, write

    check_output(out_path, force)
    d = decode_log(log)
    write(out_path, d, log)
    pairs = sorted({(int(b), int(t)) for b, t in zip(d.board, d.triangle, strict=True)})
    faults = ", ".join(f"{k} {v}" for k, v in d.faults.items() if v) or "none"
    out.print(
        f"wrote {out_path}: {len(d.readings)} readings from "
        f"{', '.join(f'board {b} triangle {t}' for b, t in pairs) or 'no board'}; "
        f"frames not assembled: {faults}"
    )


@app.command("monitor", cls=CheckedCommand)
@handle_errors
@hw.can_options
def monitor(
    can: hw.CanArgs = hw.CanArgs(),  # the shared skin options, added by @hw.can_options
    count: Annotated[
        int | None,
        typer.Option(help="Stop after this many readings (default: until Ctrl-C)."),
    ] = None,
) -> None:
    """Show live taxel pressures (baseline measured over the first 50 readings).

    Example: tactcli sensor monitor --can-interface socketcan --can-channel can0
    """
    from tactcli.sensor.can_sensor import CanSensor

    s = CanSensor(can.config())
    try:
        s.calibrate(min(50, count) if count is not None else 50)
        last = np.zeros(12, dtype=np.uint8)
        with Live(console=console, refresh_per_second=10, transient=True) as live:
            for n, last in enumerate(s.pressures(count)):
                t = Table(
                    title=f"board {can.can_board} triangle {can.can_triangle}: reading {n + 1}"
                )
                for k in range(12):
                    t.add_column(str(k), justify="right")
                t.add_row(*(str(int(v)) for v in last))
                live.update(t)
        out.print("pressure " + " ".join(f"{int(v):3d}" for v in last))
    except KeyboardInterrupt:
        pass
    finally:
        s.close()


#: The log formats python-can writes, by suffix (`can.Logger`).
LOG_SUFFIXES = (".asc", ".blf", ".csv", ".db", ".log", ".trc")


@app.command("record", cls=CheckedCommand)
@handle_errors
@hw.can_options
def record(
    out_path: Annotated[
        Path,
        typer.Option("--out", "-o", help="CAN log to write: .blf, .asc, .csv, .db, .log, .trc."),
    ],
    can: hw.CanArgs = hw.CanArgs(),  # the shared skin options, added by @hw.can_options
    seconds: Annotated[float, typer.Option(help="Stop after this long, s (0: Ctrl-C).")] = 0.0,
    frames: Annotated[int, typer.Option(help="Stop after this many frames (0: Ctrl-C).")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing output.")] = False,
) -> None:
    """Record every frame on the skin's bus, raw, to a python-can log (no set-up sent, no
    decoding: `sensor decode` and `--can-interface log` read it back).

    Example: tactcli sensor record --can-interface socketcan --can-channel can0 --out skin.blf
    """
    from tactcli.sensor.record import record_frames

    if out_path.suffix.lower() not in LOG_SUFFIXES:
        raise UsageError(
            f"--out {out_path}: python-can writes logs ending {', '.join(LOG_SUFFIXES)}; "
            "pick one (.blf keeps every frame compactly)"
        )
    check_output(out_path, force)
    n = record_frames(can.config(), out_path, seconds, frames)
    out.print(f"wrote {out_path}: {n} frames")

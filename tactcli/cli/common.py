"""What every subcommand shares: the error handler, the console, progress bars."""

from __future__ import annotations

import errno
import functools
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import typer
from rich.console import Console
from typer.core import TyperGroup

from tactcli.errors import TactcliError, UsageError
from tactcli.pipeline import progress as progress_lines

if TYPE_CHECKING:  # rich.progress loads with the first bar, not with --help
    from rich.progress import Progress, ProgressColumn

F = TypeVar("F", bound=Callable[..., Any])


@dataclass
class _State:
    debug: bool = False


state = _State()
# No markup: file names and attributes print as they are, brackets and all; no wrapping,
# so a path in a message stays one piece to copy.
console = Console(stderr=True, highlight=False, soft_wrap=True, markup=False)


class _Stdout(Console):
    """stdout's console: a reader that closes the pipe (`tactcli info FILE | head`) has
    all it wanted, which is no error (rich itself exits 1 there)."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        quiet_stdout()
        raise SystemExit(0)


out = _Stdout(highlight=False, soft_wrap=True, markup=False)


def _os_line(e: OSError) -> str:
    """One line for an operating-system error, naming the file where there is one."""
    where = e.filename if e.filename is not None else ""
    if isinstance(e, IsADirectoryError):
        return f"{where} is a folder; give a file"
    if isinstance(e, NotADirectoryError):
        return f"{where}: part of the path is a file, not a folder; fix the path"
    if isinstance(e, FileNotFoundError):
        return f"{where} does not exist; check the path"
    if isinstance(e, PermissionError):
        return f"{where}: permission denied; choose a path you may read and write"
    if e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        what = {
            errno.ENOSPC: "no space left on the device",
            errno.EDQUOT: "the disk quota is used up",
            errno.EFBIG: "the file is larger than this process may write (ulimit -f)",
        }[e.errno]
        return (
            f"{where + ': ' if where else ''}{what}; free some space or write the output "
            "elsewhere (no existing file was replaced; an interrupted collect keeps its "
            "taps for --resume)"
        )
    why = e.strerror or " ".join(str(e).split())[:200]
    return f"{where + ': ' if where else ''}{why}; check the file (it may be damaged)"


def one_line(e: BaseException) -> str | None:
    """The one line a failure from outside tactcli's own checks prints as, or None for a
    bug (which keeps its traceback)."""
    if isinstance(e, OSError):
        return _os_line(e)
    if isinstance(e, MemoryError):
        return "out of memory; make the grid or the run smaller"
    if isinstance(e, UnicodeDecodeError):
        return f"a file is not text ({e.reason}); give the right file"
    import can

    if isinstance(e, can.CanError):  # a bus adapter that fails mid-run
        why = " ".join(str(e).split())[:200]
        return f"the CAN bus failed ({why}); check the adapter, cable and bitrate"
    return None


#: What an interrupted command says, once its clean-up (lift, devices closed) has run.
INTERRUPTED = (
    "interrupted: any finger was lifted and the devices were stopped and closed; the "
    "files already written are kept"
)


def quiet_stdout() -> None:
    """Point stdout at /dev/null once its reader has gone, so that the flush at exit
    does not fail on the closed pipe as well."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass  # stdout is not a real file (a test's capture): nothing to silence
    finally:
        os.close(devnull)


def handle_errors(fn: F) -> F:
    """Turn tactcli errors into one line on stderr and their exit code."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except TactcliError as e:
            if state.debug:
                raise
            print(f"error: {e}", file=sys.stderr)
            raise typer.Exit(e.exit_code) from None
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (the root command's handler)
            print(INTERRUPTED, file=sys.stderr)
            raise typer.Exit(130) from None
        except BrokenPipeError:  # `tactcli info FILE | head`: the reader has all it wants
            quiet_stdout()
            raise typer.Exit(0) from None
        except Exception as e:  # one line for what `one_line` knows; a bug keeps its traceback
            line = one_line(e)
            if state.debug or line is None:
                raise
            print(f"error: {line}", file=sys.stderr)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


def _click_class(name: str) -> type[Exception]:
    """click's exception class `name`, from whichever click typer runs on (its own copy
    in newer typer, the click package in older)."""
    return next(c for c in typer.BadParameter.__mro__ if c.__name__ == name)


_ClickException = _click_class("ClickException")
_UsageError = _click_class("UsageError")


class OneLineGroup(TyperGroup):
    """The `tactcli` command group: click's and typer's own usage errors (an unknown
    option, a value of the wrong type or outside its choices) print as one line with
    exit code 2, like tactcli's errors, instead of a usage box."""

    def main(  # type: ignore[override]  # the same call on every typer version
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        from tactcli.scale.stop import interrupt_on_sigterm

        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            # SIGTERM (a kill, a batch system) stops every command as Ctrl-C does: the
            # finger lifted, the devices closed, what is written kept.
            with interrupt_on_sigterm():
                rv = super().main(args, prog_name, complete_var, False, **extra)
        except _ClickException as e:
            if type(e).__name__ == "NoArgsIsHelpError":  # a bare command: its help
                e.show()  # type: ignore[attr-defined]
                sys.exit(2)
            msg = " ".join(e.format_message().replace("Value error, ", "").split())  # type: ignore[attr-defined]
            ctx = getattr(e, "ctx", None)
            hint = f"; see '{ctx.command_path} --help'" if ctx is not None else ""
            print(f"error: {msg.rstrip('.')}{hint}", file=sys.stderr)
            sys.exit(2 if isinstance(e, _UsageError) else e.exit_code)  # type: ignore[attr-defined]
        except TactcliError as e:  # raised before a command's own handler (cli/checks.py)
            print(f"error: {e}", file=sys.stderr)
            sys.exit(e.exit_code)
        except typer.Abort as e:
            if isinstance(e.__cause__, KeyboardInterrupt):  # click's wrapping of Ctrl-C
                print(INTERRUPTED, file=sys.stderr)
                sys.exit(130)
            print("error: aborted", file=sys.stderr)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


def bar_columns() -> tuple[ProgressColumn, ...]:
    """A progress bar's columns: what, the bar, done of total, elapsed and ETA."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return (
        TextColumn("{task.description}", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )


class LazyBar:
    """A rich progress bar with ETA that appears on the first update, so errors found
    while a stage checks its inputs stay alone on stderr."""

    def __init__(self, description: str) -> None:
        self.description = description
        self._progress: Progress | None = None
        self._task: Any = None
        self._last = -1e9  # when the last progress line was written

    def __enter__(self) -> LazyBar:
        return self

    def update(self, done: int, total: int) -> None:
        if os.environ.get(progress_lines.ENV) == progress_lines.LINES:  # under a pipeline
            now = time.monotonic()
            if done >= total or now - self._last >= 0.25:
                sys.stderr.write(progress_lines.format_line(done, total))
                sys.stderr.flush()
                self._last = now
            return
        if self._progress is None:
            if done == 0:  # a run's start: the bar waits for its first work done
                return
            from rich.progress import Progress

            self._progress = Progress(*bar_columns(), console=console)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=total)
        self._progress.update(self._task, completed=done, total=total)

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            if exc[0] is not None:  # a failure's one line stands alone: the bar goes
                self._progress.live.transient = True
            self._progress.stop()


R = TypeVar("R")


def run_resumable(
    label: str, fn: Callable[[Callable[[int, int], None]], R], partial: object, kept: str
) -> R:
    """fn(progress) under a progress bar; on Ctrl-C say what `partial` keeps and how to go
    on (the same command with --resume), and exit 130."""
    with LazyBar(label) as bar:
        try:
            return fn(bar.update)
        except KeyboardInterrupt:
            console.print(
                f"interrupted: {kept} are kept in {partial}; run the same command with "
                "--resume to continue"
            )
            raise typer.Exit(130) from None


def parse_floats(text: str, what: str) -> tuple[float, ...]:
    """A comma-separated list of numbers from the command line (--thresholds, --alphas)."""
    items = text.split(",")
    if len(items) > 1 and not all(x.strip() for x in items):
        raise UsageError(f"{what} has an empty entry in {text!r}; give numbers separated by commas")
    try:
        return tuple(float(x) for x in items if x.strip())
    except ValueError:
        raise UsageError(f"{what} must be numbers separated by commas, got {text!r}") from None

"""What every command shares: consoles, error reporting, logging set-up."""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable
from typing import ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.logging import RichHandler
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from kitchenact_cli.errors import KitchenactError
from kitchenact_cli.user_files import printable

# Results go to stdout; progress, warnings and errors to stderr, so stdout can be piped.
out = Console()
err = Console(stderr=True)

P = ParamSpec("P")
R = TypeVar("R")

_state = {"debug": False}


def set_debug(debug: bool) -> None:
    """Let errors keep their traceback (``--debug``)."""
    _state["debug"] = debug


def debugging() -> bool:
    """Whether ``--debug`` asked for tracebacks."""
    return _state["debug"]


def _printable_record(record: logging.LogRecord) -> bool:
    """Escape what no console can encode (the bytes of a non-UTF-8 file name)."""
    record.msg, record.args = printable(record.getMessage()), None
    return True


def setup_logging(verbose: bool) -> None:
    """Send the ``kitchenact`` logger to stderr through Rich."""
    logger = logging.getLogger("kitchenact")
    logger.handlers.clear()
    handler = RichHandler(console=err, show_time=False, show_path=False, markup=False)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler.addFilter(_printable_record)
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG if verbose else logging.INFO)
    logger.propagate = True
    # the ROS 1 decoder (genpy, inside mcap_ros1) logs a damaged text field on "rosout",
    # which no one configures: Python would print it raw; it becomes a warning of ours
    rosout = logging.getLogger("rosout")
    rosout.handlers.clear()
    rosout.addHandler(handler)
    rosout.addFilter(_from_the_ros_decoder)
    rosout.propagate = False


def _from_the_ros_decoder(record: logging.LogRecord) -> bool:
    """A record of the ROS 1 message decoder as a warning of ours."""
    record.levelno, record.levelname = logging.WARNING, "WARNING"
    record.msg, record.args = f"the ROS 1 message decoder reports: {record.getMessage()}", None
    return True


def task_progress(label: str) -> Progress:
    """A transient stderr bar for one long step: ``label``, bar, done/total, current item."""
    # off when stderr is no terminal: erased at the end, it would leave an empty line
    return Progress(
        TextColumn(label), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
        console=err, transient=True, disable=not err.is_terminal,
    )


def finite(value: float | None) -> float | None:
    """Option callback: refuse NaN and infinities (NaN passes every ``min``/``max`` check)."""
    if value is not None and not math.isfinite(value):
        raise typer.BadParameter(f"{value} is not a finite number")
    return value


def check_time_range(start: float | None, end: float | None) -> None:
    """Refuse ``--end`` before ``--start`` as a usage error."""
    if start is not None and end is not None and end < start:
        raise typer.BadParameter(f"--end {end} is before --start {start}", param_hint="'--end'")


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print one error line to stderr and return the exit to raise."""
    # escaped: a path or a hint such as 'kitchenact[cluster]' is text, not markup
    err.print(f"[bold red]error:[/] {escape(printable(message))}", highlight=False,
              soft_wrap=True)
    return typer.Exit(code=code)


def reports_errors(command: Callable[P, R]) -> Callable[P, R]:
    """Turn a :class:`KitchenactError` into one stderr line and exit code 2."""

    @functools.wraps(command)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return command(*args, **kwargs)
        except KitchenactError as exc:
            if _state["debug"]:
                raise
            raise fail(str(exc)) from None

    return wrapper

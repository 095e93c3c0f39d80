"""The ``kitchenact`` command line (Typer)."""

from __future__ import annotations

from typing import Annotated

import typer

from kitchenact_cli import __version__
from kitchenact_cli.cli import breakfast as import_cli
from kitchenact_cli.cli import calibrate, config_cmd, enroll, info, rescore, run, tune
from kitchenact_cli.cli import evaluate as evaluate_cli
from kitchenact_cli.cli import functional as functional_cli
from kitchenact_cli.cli import report as report_cli
from kitchenact_cli.cli import synth as synth_cli
from kitchenact_cli.cli.common import out, set_debug, setup_logging

app = typer.Typer(
    name="kitchenact",
    help="Analyse recorded kitchen-counter sessions: objects, actions, breakfast activities.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        out.print(f"kitchenact {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log more.")] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="Show the traceback of an input error.")
    ] = False,
) -> None:
    setup_logging(verbose)
    set_debug(debug)


app.command(name="info")(info.info)
app.command(name="run")(run.run)
app.command(name="report")(report_cli.report)
app.command(name="evaluate")(evaluate_cli.evaluate)
app.command(name="enroll")(enroll.enroll)
app.command(name="calibrate")(calibrate.calibrate)
app.add_typer(synth_cli.app, name="synth")
app.add_typer(functional_cli.app, name="functional")
app.command(name="rescore")(rescore.rescore)
app.command(name="tune")(tune.tune)
app.add_typer(config_cmd.app, name="config")
app.add_typer(import_cli.app, name="import")


def main() -> None:
    """Entry point of the ``kitchenact`` console script."""
    app()

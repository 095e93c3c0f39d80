"""``kitchenact config``: every setting with its value and meaning."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from kitchenact_cli.cli.common import out, reports_errors

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.config import AnalysisConfig

app = typer.Typer(
    name="config",
    help="Show the analysis settings (defaults, or those of a config file).",
    no_args_is_help=True,
    rich_markup_mode="rich",
)


def _scalar(value: Any) -> str:
    """A value as it stands in YAML (``true``, ``0.5``, ``"text"``, ``null``)."""
    import yaml

    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def config_yaml(config: AnalysisConfig) -> str:
    """A complete, commented config file that ``load_config`` reads back unchanged."""
    lines = [
        "# kitchenact analysis settings (kitchenact config show --yaml).",
        "# Any subset may be kept; what is left out takes its default.",
    ]

    def walk(obj: Any, indent: int) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            pad = "  " * indent
            if dataclasses.is_dataclass(value):
                doc = (type(value).__doc__ or "").strip().splitlines()
                lines.append(f"{pad}{f.name}:" + (f"  # {doc[0]}" if doc else ""))
                walk(value, indent + 1)
            else:
                meaning = f.metadata.get("doc", "")
                lines.append(
                    f"{pad}{f.name}: {_scalar(value)}" + (f"  # {meaning}" if meaning else "")
                )

    walk(config, 0)
    return "\n".join(lines) + "\n"


@app.command(name="show")
@reports_errors
def show(
    config: Annotated[
        Path | None, typer.Option(help="Config YAML to show (default: the defaults).")
    ] = None,
    as_yaml: Annotated[
        bool, typer.Option("--yaml", help="Print a complete config file instead of a table.")
    ] = False,
) -> None:
    """Print every setting with its value and meaning.

    Examples:

        kitchenact config show

        kitchenact config show --config tuned.yaml

        kitchenact config show --yaml > my_config.yaml
    """
    from kitchenact_cli.config import describe, load_config

    settings = load_config(config)
    if as_yaml:
        out.print(config_yaml(settings), end="", markup=False, highlight=False, soft_wrap=True)
        return
    table = Table(title=f"settings ({config or 'defaults'})", title_justify="left")
    table.add_column("setting")
    table.add_column("value", justify="right")
    table.add_column("meaning")
    for name, value, meaning in describe(settings):
        table.add_row(name, str(value), meaning)
    out.print(table)

"""`flexarm export`: write the scenario's controller as C99 or Python source into a directory.

Self-contained (its own one-line errors) so that it stays independent of the other commands'
error handling."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer


def _die(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(2)


def _read_scenario(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        _die(f"{path}: no such file")
    except IsADirectoryError:
        _die(f"{path}: is a directory, not a scenario JSON file")
    except OSError as e:
        _die(f"{path}: cannot read ({e.strerror})")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        _die(f"{path}: malformed JSON ({e})")


def export_command(
    scenario: Annotated[Path, typer.Argument(help="scenario JSON (every field optional)")],
    lang: Annotated[str, typer.Option("--lang", "-l", help="c (C99) or python")] = "c",
    output: Annotated[Path, typer.Option("-o", "--output", help="directory to write into (created "
                                         "if missing; existing files of the export are replaced)")]
    = Path("."),
) -> None:
    """Export the scenario's controller (C99 flexarm_controller.h/.c, or pure-Python
    flexarm_controller.py) with a replay check, the scenario and a README."""
    from flexarm_core import EXPORT_LANGUAGES, ScenarioError, export_controller

    if lang not in EXPORT_LANGUAGES:
        _die(f"--lang: must be one of {', '.join(EXPORT_LANGUAGES)}, got {lang!r}")
    data = _read_scenario(scenario)
    try:
        ex = export_controller(data, lang)
    except ScenarioError as e:
        _die(str(e))
    if output.exists() and not output.is_dir():
        _die(f"-o {output}: exists and is not a directory")
    try:
        output.mkdir(parents=True, exist_ok=True)
        for name, text in ex.files.items():
            (output / name).write_text(text)
    except OSError as e:
        _die(f"-o {output}: cannot write ({e.strerror or e})")
    typer.echo(f"{lang} controller ({ex.constants.digest}) -> {output}: "
               f"{', '.join(ex.files)}", err=True)

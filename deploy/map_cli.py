"""``circumnav map ...``: generate, check, list bitangents of and draw map files."""

from __future__ import annotations

import typer

app = typer.Typer(help="Map files: generate, check, bitangents, show.", no_args_is_help=True)

"""The processes ``circumnav run`` starts are parsed without typer (deploy/cli.py, _LAUNCHED),
and exactly as typer would parse them; every other command line still goes through typer."""

from __future__ import annotations

import functools
import inspect
from typing import Any

import pytest
import typer

from circumnav.deploy import cli

LAUNCHER_LINES = [
    ["oracle", "--config", "RUN/run.yaml"],
    ["oracle", "--config", "RUN/run.yaml", "--no-picture"],
    ["oracle", "--config", "RUN/run.yaml", "--no-picture", "--view-rate", "2.5"],
    ["oracle", "--view-rate", "10", "--config", "RUN/run.yaml"],
    ["agents", "--config", "RUN/run.yaml", "--process", "0"],
    ["agents", "--process", "3", "--config", "RUN/run.yaml"],
]


@pytest.mark.parametrize("args", LAUNCHER_LINES)
def test_the_fast_path_calls_the_command_as_typer_would(args: list[str]) -> None:
    launched = cli._launched(args)
    assert launched is not None
    command, kwargs = launched
    fast = inspect.signature(command).bind(**kwargs)
    fast.apply_defaults()

    seen: dict[str, Any] = {}

    @functools.wraps(command)
    def record(**kw: Any) -> None:
        seen.update(kw)

    app = typer.Typer()
    app.command(args[0])(record)
    app.command("other")(lambda: None)  # two commands: typer then wants the command's name
    app(args=args, standalone_mode=False)
    assert dict(fast.arguments) == seen


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["run", "--config", "RUN/run.yaml"],
        ["oracle"],  # no --config: typer's error or its scenario path
        ["oracle", "--config"],
        ["oracle", "--config", "a.yaml", "--config", "b.yaml"],
        ["oracle", "--config", "RUN/run.yaml", "--view-rate", "fast"],
        ["oracle", "--config", "RUN/run.yaml", "--verbose"],
        ["agents", "--config", "RUN/run.yaml", "--process", "-1"],
        ["agents", "--ids", "0-3", "--run-id", "r1"],
        ["agents", "--config", "RUN/run.yaml", "--process", "0", "--help"],
    ],
)
def test_anything_else_goes_through_typer(args: list[str]) -> None:
    assert cli._launched(args) is None


def test_an_option_set_from_the_environment_goes_through_typer(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The oracle's --watchdog reads CIRCUMNAV_WATCHDOG: typer must see it.
    line = ["oracle", "--config", "RUN/run.yaml"]
    assert cli._launched(line) is not None
    monkeypatch.setenv("CIRCUMNAV_WATCHDOG", "5")
    assert cli._launched(line) is None

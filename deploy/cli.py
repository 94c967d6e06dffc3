"""The ``circumnav`` console script: the project's one entry point.

Sub-commands live in their own modules and are attached here. Every :class:`UserError` that
escapes a command is printed as one line on stderr with exit status 2 and no traceback; an
:class:`Incomplete` run (``circumnav run``, see :mod:`circumnav.deploy.outcome`) exits 3 with
one line, an interrupted one 130.
"""

from __future__ import annotations

import os
import sys
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from circumnav.protocol.errors import Incomplete, Interrupted, UserError

app = typer.Typer(
    name="circumnav",
    help="Distributed multi-robot exploration by circumnavigating obstacles.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


#: The commands that need only run_cli: the launcher starts ``oracle`` and ``agents`` in every
#: process of a run, and ``run`` is the launcher; a run's start waits for them (the other
#: sub-command modules cost each process about 0.15 s of CPU on the critical path).
_RUN_PROCESSES = ("run", "oracle", "agents")


def _attach(command: str | None = None) -> None:
    # Imported here so that `circumnav --help` stays cheap and a broken optional part
    # cannot stop the others from loading.
    from circumnav.deploy import run_cli

    if command in _RUN_PROCESSES:
        run_cli.register(app)
        return
    from circumnav.deploy import deploy_cli, map_cli, sweep_cli

    app.add_typer(map_cli.app, name="map")
    app.add_typer(deploy_cli.app, name="deploy")
    run_cli.register(app)
    from circumnav.deploy import replay_cli

    replay_cli.register(app)
    sweep_cli.register(app)
    from circumnav.deploy import view_cli

    view_cli.register(app)
    from circumnav.deploy import baselines_cli

    baselines_cli.register(app)
    try:
        from circumnav.deploy import log_cli
    except ImportError:  # pragma: no cover - only while the recording module is being written
        pass
    else:
        app.add_typer(log_cli.app, name="log")


#: The command lines ``circumnav run`` gives the processes it starts (deploy/launch.py), parsed
#: here without typer: typer 0.29 imports pydantic and builds an adapter for every option of a
#: command on every parse, 0.12-0.15 s of CPU in each process, and a run starts an oracle and
#: up to cores + 1 agent processes on a machine of 2 cores. Flag -> (parameter, type; ``False``
#: for a switch that sets the parameter off). Anything else goes through typer.
_LAUNCHED: dict[str, dict[str, tuple[str, Any]]] = {
    "oracle": {
        "--config": ("config", Path),
        "--no-picture": ("picture", False),
        "--view-rate": ("view_rate", float),
    },
    "agents": {"--config": ("config", Path), "--process": ("process", int)},
}


def _launched(args: list[str]) -> tuple[Callable[..., None], dict[str, Any]] | None:
    """The command and its arguments if ``args`` is exactly a launcher's process command line
    (and no option of the command is set from the environment), else ``None``."""
    spec = _LAUNCHED.get(args[0]) if args else None
    if spec is None:
        return None
    kwargs: dict[str, Any] = {}
    rest = list(args[1:])
    while rest:
        flag = rest.pop(0)
        if flag not in spec or spec[flag][0] in kwargs:
            return None
        name, kind = spec[flag]
        if kind is False:
            kwargs[name] = False
            continue
        if not rest:
            return None
        try:
            kwargs[name] = kind(rest.pop(0))
        except ValueError:
            return None  # typer says what is wrong with it
        if kind is int and kwargs[name] < 0:
            return None
    if "config" not in kwargs:
        return None
    from circumnav.deploy import run_cli

    command = run_cli.oracle_cmd if args[0] == "oracle" else run_cli.agents_cmd
    if any(var in os.environ for var in _envvars(command)):
        return None
    return command, kwargs


def _envvars(command: Callable[..., None]) -> list[str]:
    """The environment variables typer reads for ``command``'s options."""
    hints = typing.get_type_hints(command, include_extras=True)
    found: list[str] = []
    for hint in hints.values():
        for meta in getattr(hint, "__metadata__", ()):
            var = getattr(meta, "envvar", None)
            found += [var] if isinstance(var, str) else list(var or ())
    return found


def main(argv: list[str] | None = None) -> None:
    """Run the command line; user errors exit with status 2 and one line on stderr."""
    # Zenoh's threads and the asyncio thread hand the GIL back and forth on every message; with
    # CPython's default 5 ms switch interval a waiting thread can sit idle for whole milliseconds
    # (the convoy effect), which the virtual clock's barrier pays on every batch.
    sys.setswitchinterval(float(os.environ.get("CIRCUMNAV_SWITCH_INTERVAL", "0.0002")))
    args = sys.argv[1:] if argv is None else argv
    launched = _launched(args)
    if launched is None:
        _attach(args[0] if args else None)
    try:
        if launched is not None:
            command, kwargs = launched
            command(**kwargs)
        else:
            app(args=argv, standalone_mode=False)
    except UserError as exc:
        print(f"circumnav: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as exc:
        print(f"circumnav: interrupted; {exc}", file=sys.stderr)
        sys.exit(130)
    except Incomplete as exc:
        print(f"circumnav: {exc}", file=sys.stderr)
        sys.exit(3)
    except KeyboardInterrupt:
        print("circumnav: interrupted", file=sys.stderr)
        sys.exit(130)
    except SystemExit:
        raise
    except Exception as exc:
        # Typer vendors its own click; recognise its exceptions by shape, not by import path.
        code = getattr(exc, "exit_code", None)
        if code == 2 and hasattr(exc, "format_message"):  # usage errors: bad flag, bad value
            message = exc.format_message()
            if message:  # an empty message means click already printed the help
                print(f"circumnav: error: {message}", file=sys.stderr)
            sys.exit(2)
        if type(exc).__name__ in ("Abort",):
            if isinstance(exc.__context__, KeyboardInterrupt):  # click's wrapping of Ctrl-C
                print("circumnav: interrupted", file=sys.stderr)
                sys.exit(130)
            sys.exit(1)
        if isinstance(code, int):  # click's Exit
            sys.exit(code)
        raise


if __name__ == "__main__":
    main()

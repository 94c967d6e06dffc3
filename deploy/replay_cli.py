"""``circumnav replay RUN_DIR``: recompute a run's metrics from its recording and check them;
``--agent ID`` replays one robot, ``--verify`` reruns the whole run, ``--render`` animates it."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from circumnav.protocol.errors import UserError


def _short(v: Any, width: int = 48) -> str:
    text = f"{v:.6g}" if isinstance(v, float) else str(v)
    return text if len(text) <= width else text[: width - 1] + "…"


def _metrics_table(checks: list[Any]) -> Table:
    t = Table(title="replayed metrics vs metrics.json")
    t.add_column("measure", style="bold")
    t.add_column("recorded", justify="right")
    t.add_column("replayed", justify="right")
    t.add_column("", justify="center")
    for c in checks:
        mark = "[green]match[/green]" if c.ok else "[red]MISMATCH[/red]"
        t.add_row(c.key, _short(c.recorded), _short(c.replayed), mark)
    return t


def replay_cmd(
    run_dir: Annotated[Path, typer.Argument(help="Run folder written by `circumnav run`.")],
    agent: Annotated[
        int | None,
        typer.Option("--agent", help="Replay robot ID alone against its recorded replies."),
    ] = None,
    verify: Annotated[
        bool,
        typer.Option("--verify", help="Rerun the whole run and compare the recordings."),
    ] = False,
    render: Annotated[
        Path | None, typer.Option("--render", help="Animate the run into FILE.gif or .mp4.")
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Frames of the animation.", min=2)] = 120,
    fps: Annotated[int, typer.Option("--fps", help="Frames per second.", min=1)] = 12,
    verify_out: Annotated[
        Path | None, typer.Option("--verify-out", help="Run folder of the --verify rerun.")
    ] = None,
) -> None:
    """Check a recorded run: its metrics (default), one agent, or a full rerun."""
    from circumnav.deploy.replay import (
        check_agent,
        compare_metrics,
        load_run,
        replay_metrics,
        verify_run,
    )

    if render is not None and render.suffix.lower() not in (".gif", ".mp4"):
        raise UserError(f"--render: {render.name} must end in .gif or .mp4")
    if render is not None:
        from circumnav.deploy.render import check_writer

        check_writer(render)
    # The replayed oracle repeats the original's warnings (robots lost...): not news here.
    logging.getLogger("circumnav").setLevel(logging.ERROR)
    console = Console()
    run = load_run(run_dir)
    if run.damage is not None:
        console.print(f"[yellow]{run.damage}; replaying up to there[/yellow]")
    failed = False
    if agent is not None:
        check = check_agent(run, agent)
        d = check.divergence
        if d is None:
            console.print(
                f"robot {agent}: the fresh agent sent exactly the {check.commands} recorded "
                "commands"
            )
        else:
            failed = True
            console.print(
                f"[red]robot {agent} diverges at seq {d.seq}[/red]: expected {d.expected!r}, "
                f"got {d.got!r} ({check.matched} commands matched before)"
            )
    elif verify:
        out = verify_out or Path(tempfile.mkdtemp(prefix="circumnav-verify-"))
        if run.faults is not None and run.faults.kill:
            console.print(
                "[yellow]this run killed a process at a wall time: its rerun may differ[/yellow]"
            )
        res = verify_run(run, out)
        if res.first_difference is None:
            console.print(
                f"rerun in {res.rerun_dir}: all {res.messages} commands and replies match"
            )
        else:
            failed = True
            console.print(
                f"[red]the rerun differs at message {res.first_difference}[/red] "
                f"(of {res.messages} recorded, {res.rerun_messages} rerun): "
                f"recorded {_short(res.recorded, 120)}, rerun {_short(res.rerun, 120)}"
            )
    else:
        replayed = replay_metrics(run)
        if run.metrics is None:
            console.print("no metrics.json to check against (the oracle did not finish)")
            for key in ("obstacles_circumnavigated", "cumulative_distance", "execution_time"):
                console.print(f"  {key}: {_short(replayed.get(key))}")
        else:
            checks = compare_metrics(run.metrics, replayed)
            console.print(_metrics_table(checks))
            bad = [c.key for c in checks if not c.ok]
            if bad:
                failed = True
                console.print(f"[red]{len(bad)} mismatch(es): {', '.join(bad)}[/red]")
            else:
                console.print(f"all {len(checks)} measures match")
    if render is not None:
        from circumnav.deploy.render import render_run

        render_run(run, render, frames=frames, fps=fps)
        console.print(f"wrote {render}")
    if failed:
        raise SystemExit(1)


def register(app: typer.Typer) -> None:
    """Attach ``replay`` to the main app."""
    app.command("replay")(replay_cmd)

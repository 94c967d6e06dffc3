"""``circumnav baselines``: run the baselines comparison and write its report."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated, Any, cast

import typer

from circumnav.deploy import baselines_sweep as bs
from circumnav.protocol.errors import UserError


def _ints(text: str, name: str) -> tuple[int, ...]:
    try:
        out = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise UserError(f"--{name}: give integers, e.g. 5,20,100") from None
    if not out or min(out) < 1:
        raise UserError(f"--{name}: give positive integers")
    return out


def baselines_cmd(
    out: Annotated[Path, typer.Option("-o", "--out", help="Folder of the runs.")] = Path(
        "baselines"
    ),
    report: Annotated[
        Path | None, typer.Option("--report", help="Report file (default OUT/report.md).")
    ] = None,
    robots: Annotated[str, typer.Option("--robots", help="Robot counts.")] = "5,20,100",
    frontier_robots: Annotated[
        str | None,
        typer.Option("--frontier-robots", help="Robot counts of the frontier runs (default all)."),
    ] = None,
    maps: Annotated[str, typer.Option("--maps", help="Maps, KIND[:N].")] = ",".join(bs.MAPS),
    seeds: Annotated[int, typer.Option("--seeds", help="Seeds per point.", min=1)] = 1,
    jobs: Annotated[int, typer.Option("--jobs", help="Runs at a time.", min=1)] = 2,
    quick: Annotated[
        bool, typer.Option("--quick", help="Small maps and teams (a few minutes).")
    ] = False,
    report_only: Annotated[
        bool, typer.Option("--report-only", help="Write the report from the runs in OUT.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    run_point: Annotated[
        Path | None, typer.Option("--run-point", hidden=True, help="Worker: run one point.")
    ] = None,
    in_process: Annotated[
        bool,
        typer.Option(
            "--in-process",
            help="Run each point in one worker process (same oracle core and clock, no Zenoh).",
        ),
    ] = False,
) -> None:
    """The paper's strategies against the centralised reference, the frontier baseline and the
    lower bounds: runs through the distributed path, then OUT/report.md with figures."""
    from circumnav.deploy.baselines_report import write_report

    if run_point is not None:  # a worker of --in-process: one point, written into its folder
        bs.simulate_point(bs.point_from(run_point), run_point)
        return
    from circumnav.deploy.sweep import SweepSpec, run_sweep

    if quick:
        robots, maps = "5,20", "grid:36,chain:6"
    map_list = tuple(m.strip() for m in maps.split(",") if m.strip())
    fr = _ints(frontier_robots, "frontier-robots") if frontier_robots else None
    points = bs.points(map_list, _ints(robots, "robots"), tuple(range(seeds)), fr)
    runner = bs.run_baseline_point_in_process if in_process else bs.run_baseline_point
    if not report_only:
        import asyncio

        from circumnav.deploy.sweep_cli import run_with_progress

        spec = SweepSpec(timeout=3600.0)
        if quiet:
            asyncio.run(run_sweep(spec, out, jobs=jobs, points=cast(Any, points), runner=runner))
        else:
            run_with_progress(
                spec,
                out,
                jobs=jobs,
                retry_failed=False,
                points=cast(Any, points),
                runner=runner,
            )
    load = f"machine load {os.getloadavg()[0]:.1f} at the end" if hasattr(os, "getloadavg") else ""
    command = (
        "circumnav baselines " + " ".join(sys.argv[2:])
        if len(sys.argv) > 2
        else "circumnav baselines"
    )
    path = write_report(
        out, report or out / "report.md", command=command, load=load, in_process=in_process
    )
    typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    """Attach ``baselines`` to the main app."""
    app.command("baselines")(baselines_cmd)

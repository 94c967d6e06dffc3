"""``circumnav sweep``, ``circumnav plot`` and ``circumnav paper``."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer

from circumnav.deploy.sweep import Point, PointResult, SweepSpec, run_sweep
from circumnav.protocol.errors import UserError


def run_with_progress(
    spec: SweepSpec,
    out: Path,
    *,
    jobs: int,
    retry_failed: bool,
    quiet: bool = False,
    points: Sequence[Point] | None = None,
    runner: Any = None,
) -> list[PointResult]:
    """Run a sweep with a rich progress bar (points done / to do, failures so far)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True)
    total = len(spec.points() if points is None else points)
    if quiet:
        return asyncio.run(
            run_sweep(spec, out, jobs=jobs, retry_failed=retry_failed, points=points, runner=runner)
        )
    with Progress(
        TextColumn("[bold]sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed, {task.fields[incomplete]} incomplete"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("sweep", total=0, failed=0, incomplete=0)
        counts = {"failed": 0, "incomplete": 0}

        def on_start(todo: list[Any]) -> None:
            bar.update(task, total=len(todo))
            if len(todo) < total:
                console.print(f"resuming: {total - len(todo)} of {total} points already in {out}")

        def on_done(r: PointResult) -> None:
            if r.status in counts:
                counts[r.status] += 1
            bar.update(task, advance=1, failed=counts["failed"], incomplete=counts["incomplete"])
            if r.status == "failed":
                console.print(f"[red]failed[/red] {r.point.key}: {r.row.get('error')}")

        return asyncio.run(
            run_sweep(
                spec,
                out,
                jobs=jobs,
                retry_failed=retry_failed,
                on_start=on_start,
                on_done=on_done,
                points=points,
                runner=runner,
            )
        )


def sweep_cmd(
    sweep_file: Annotated[
        Path | None, typer.Argument(help="YAML sweep file (flags override its keys).")
    ] = None,
    robots: Annotated[
        str | None, typer.Option("--robots", help="Robot counts, e.g. 5,10,20.")
    ] = None,
    backtrack: Annotated[
        str | None, typer.Option("--backtrack", help="Backtracking heights, e.g. 0,1,2,3.")
    ] = None,
    strategy: Annotated[
        str | None,
        typer.Option("--strategy", help="Strategies, e.g. distinguishable,indistinguishable."),
    ] = None,
    maps: Annotated[
        str | None,
        typer.Option(
            "--map",
            help="Maps KIND:OBSTACLES@MAPSEED (last two optional), e.g. grid:144,few:30,world.",
        ),
    ] = None,
    seeds: Annotated[
        str | None, typer.Option("--seeds", help="Number of seeds (3) or a list (0,4,7).")
    ] = None,
    robots_per_process: Annotated[
        int | None,
        typer.Option("--robots-per-process", min=1, help="Robots per agent process."),
    ] = None,
    timeout: Annotated[
        float | None,
        typer.Option("--timeout", help="Wall seconds allowed per run, start-up included."),
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Runs at a time.")] = 2,
    pictures: Annotated[
        bool | None,
        typer.Option("--pictures/--no-pictures", help="Draw each run's final.png (off)."),
    ] = None,
    robot_radius: Annotated[
        str | None,
        typer.Option("--robot-radius", help="Robot radii, e.g. 0,0.3 (0: points; Sec 5)."),
    ] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="Run failed points again.")
    ] = False,
    out: Annotated[Path, typer.Option("--out", "-o", help="Sweep folder.")] = Path("sweep"),
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
) -> None:
    """Run the distributed system once per point of robots × h × strategy × map × seed;
    append one row per run to OUT/results.csv (resumable: finished points are skipped)."""
    spec = SweepSpec.load(sweep_file) if sweep_file is not None else SweepSpec()
    flags: dict[str, Any] = {
        "robots": robots,
        "backtrack": backtrack,
        "strategy": strategy,
        "maps": maps,
        "robots_per_process": robots_per_process,
        "timeout": timeout,
        "pictures": pictures,
        "robot_radius": robot_radius,
    }
    if seeds is not None:
        flags["seeds"] = int(seeds) if seeds.strip().isdigit() else seeds
    overrides = SweepSpec.from_mapping({k: v for k, v in flags.items() if v is not None})
    spec = _merge(spec, overrides, {k for k, v in flags.items() if v is not None})
    results = run_with_progress(spec, out, jobs=jobs, retry_failed=retry_failed, quiet=quiet)
    failed = sum(1 for r in results if r.status == "failed")
    typer.echo(f"{len(results)} runs, {failed} failed -> {out / 'results.csv'}")


def plot_cmd(
    table: Annotated[Path, typer.Argument(help="Results table (results.csv of a sweep).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the PNGs.")] = Path(
        "figures"
    ),
) -> None:
    """Draw the paper's figure types (Figs 9-12, 14-17, 20, 22) from a sweep's table."""
    from circumnav.deploy.plot import plot_all
    from circumnav.deploy.plot_discs import plot_discs
    from circumnav.deploy.plot_range import plot_range
    from circumnav.deploy.table import read_rows

    if not table.exists():
        raise UserError(f"{table}: no such file")
    rows = read_rows(table)
    figures = plot_all(rows, out) + plot_range(rows, out) + plot_discs(rows, out)
    for f in figures:
        typer.echo(str(f.path))
    if not figures:
        typer.echo("no figure: the table has no finished runs of the paper's kinds")


def paper_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="Report folder.")] = Path("paper"),
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="Seeds per point.")] = 3,
    quick: Annotated[
        bool, typer.Option("--quick", help="Small subset (robots 5,10,20; small maps).")
    ] = False,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1)] = 2,
    timeout: Annotated[
        float | None,
        typer.Option("--timeout", help="Wall seconds allowed per run, start-up included."),
    ] = None,
    report_only: Annotated[
        bool,
        typer.Option("--report-only", help="Run nothing; draw and report what OUT holds."),
    ] = False,
) -> None:
    """Run the paper's experiments (resumable), draw every figure, write OUT/report.md."""
    from circumnav.deploy.paper import paper_plan, run_paper, write_report

    if report_only:
        plan = paper_plan(seeds=seeds, quick=quick, timeout=timeout)
        report = write_report(out, plan=plan, quick=quick)
    else:
        report = run_paper(out, seeds=seeds, quick=quick, jobs=jobs, timeout=timeout)
    typer.echo(str(report))


def register(app: typer.Typer) -> None:
    """Attach ``sweep``, ``plot`` and ``paper`` to the main app."""
    app.command("sweep")(sweep_cmd)
    app.command("plot")(plot_cmd)
    app.command("paper")(paper_cmd)


def _merge(base: SweepSpec, over: SweepSpec, keys: set[str]) -> SweepSpec:
    from dataclasses import replace

    return replace(base, **{k: getattr(over, k) for k in keys})

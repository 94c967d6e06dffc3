"""``circumnav paper``: rerun the paper's Sec 6 experiments, draw them, and report.

The plan is a set of sweeps into one folder (one results table): distinguishable obstacles with
every backtracking height on the four map families (Figs 9-12), indistinguishable obstacles on
the grid and few-bitangents maps (Figs 14-17), and experiments in their own ``group`` (the
video's experiments 1 and 2, Fig 22's bounded sensor). The report states what each figure
shows and whether each of the paper's qualitative findings holds, computed from the table by
:mod:`circumnav.deploy.findings`. The sweep is resumable, so rerunning only draws and reports.
"""

from __future__ import annotations

import platform
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from circumnav.deploy.findings import RULES_TEXT, Finding, check_findings
from circumnav.deploy.paper_experiments import experiment_sections
from circumnav.deploy.plot import ERROR_BARS, Figure, plot_all
from circumnav.deploy.plot_discs import plot_discs
from circumnav.deploy.plot_range import plot_range
from circumnav.deploy.sweep import PAPER_BACKTRACK, PAPER_ROBOTS, MapSpec, SweepSpec
from circumnav.deploy.table import latest_by_key, read_rows

#: Map sizes of the full plan: grid 144 is Fig 8a/13's; the paper does not give the others'.
PAPER_MAPS = ("grid:144", "few:30", "chain:20", "world")
QUICK_MAPS = ("grid:36", "few:12", "chain:8", "world:6")
QUICK_ROBOTS = (5, 10, 20)
#: Sensor ranges of Fig 22 (grid obstacles are 2 wide, 4 apart; ``None``: unbounded).
PAPER_RANGES: tuple[float | None, ...] = (None, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)
QUICK_RANGES: tuple[float | None, ...] = (None, 2.0, 4.0, 8.0)


def paper_plan(
    *, seeds: int = 3, quick: bool = False, timeout: float | None = None
) -> list[SweepSpec]:
    """The sweeps of the paper's experiments (``quick``: a CI-sized subset): the main sweeps
    of Figs 9-17, then the experiments with their own ``group``: the videos' experiments 1
    (200 robots, 225 obstacles, h = 1) and 2 (576 robots, 144 obstacles, both kinds of
    obstacles), each drawing its final.png, and Fig 22's bounded sensor ranges."""
    maps = tuple(MapSpec.parse(m) for m in (QUICK_MAPS if quick else PAPER_MAPS))
    robots = QUICK_ROBOTS if quick else PAPER_ROBOTS
    limit = timeout if timeout is not None else (300.0 if quick else 1800.0)
    common: dict[str, Any] = {
        "seeds": tuple(range(seeds)),
        "timeout": limit,
        "robots_per_process": None,
    }
    dist = SweepSpec(
        strategy=("distinguishable",), backtrack=PAPER_BACKTRACK, maps=maps, robots=robots, **common
    )
    indist = SweepSpec(
        strategy=("indistinguishable",),
        backtrack=(0,),
        maps=tuple(m for m in maps if m.kind in ("grid", "few")),
        robots=robots,
        **common,
    )
    both = ("distinguishable", "indistinguishable")
    small = MapSpec.parse("grid:36")
    video1 = SweepSpec(
        group="video1",
        maps=(small if quick else MapSpec.parse("grid:225"),),
        robots=(20 if quick else 200,),
        strategy=("distinguishable",),
        backtrack=(1,),
        pictures=True,
        **common,
    )
    video2 = SweepSpec(
        group="video2",
        maps=(small if quick else MapSpec.parse("grid:144"),),
        robots=(40 if quick else 576,),
        strategy=both,
        backtrack=(1,),
        pictures=True,
        **common,
    )
    ranged = SweepSpec(
        group="range",
        maps=(small if quick else MapSpec.parse("grid:144"),),
        robots=(10 if quick else 20,),
        strategy=both,
        backtrack=(1,),
        sensor_range=QUICK_RANGES if quick else PAPER_RANGES,
        **common,
    )
    return [
        dist,
        indist,
        video1,
        video2,
        ranged,
        *ablations(maps, quick=quick, common=common),
        *disc_experiments(quick=quick, common=common),
    ]


#: Disc robots' radius in the disc experiments: grid obstacles are 2 wide and 2 apart, so a
#: corridor holds three discs side by side (the paper gives no radius for Figs 20-21).
DISC_RADIUS = 0.3
#: Fig 20's team sizes (the paper's plot runs to 50 robots on 81 obstacles).
FIG20_ROBOTS = (1, 2, 5, 10, 20, 30, 40, 50)
QUICK_FIG20_ROBOTS = (1, 2, 4, 8)


def disc_experiments(*, quick: bool, common: Mapping[str, Any]) -> list[SweepSpec]:
    """The disc-robot experiments (Sec 6.3): Fig 20 (time against team size on 81 squares,
    discs beside points), Fig 21 (an outer boundary with convex corners, 5 obstacles, 3 robots)
    and the video's experiment 5 (16 non-convex obstacles, 40 robots), each distinguishable
    with h = 1; Fig 21 and experiment 5 draw their final.png."""
    one = {"strategy": ("distinguishable",), "backtrack": (1,), **common}
    fig20 = SweepSpec(
        group="fig20",
        maps=(MapSpec.parse("grid:16" if quick else "grid:81"),),
        robots=QUICK_FIG20_ROBOTS if quick else FIG20_ROBOTS,
        robot_radius=(0.0, DISC_RADIUS),
        **one,
    )
    fig21 = SweepSpec(
        group="fig21",
        maps=(MapSpec.parse("room:5"),),
        robots=(3,),
        robot_radius=(DISC_RADIUS,),
        pictures=True,
        **one,
    )
    video5 = SweepSpec(
        group="video5",
        maps=(MapSpec.parse("random:6" if quick else "random:16"),),
        robots=(8 if quick else 40,),
        robot_radius=(DISC_RADIUS,),
        pictures=True,
        **one,
    )
    return [fig20, fig21, video5]


#: The switchable readings measured against the default (agents/strategies/options.py):
#: (group, strategy, map kinds, heights, parameters).
ABLATIONS: tuple[tuple[str, str, tuple[str, ...], tuple[int, ...], dict[str, Any]], ...] = (
    (
        "gather-subtree",
        "distinguishable",
        ("chain", "grid", "world"),
        (1, 2, 3),
        {"gather": "subtree"},
    ),
    (
        "share-off",
        "distinguishable",
        ("grid", "few", "chain", "world"),
        (0, 1),
        {"share_met": False},
    ),
    ("return-always", "indistinguishable", ("grid", "few"), (0,), {"return_when_needed": False}),
)
ABLATION_ROBOTS = (5, 20, 100)


def ablations(
    maps: Sequence[MapSpec], *, quick: bool, common: Mapping[str, Any]
) -> list[SweepSpec]:
    """One sweep per switchable reading, with the other setting, on the main plan's maps (robots
    5, 20, 100; quick: 5, 20): the default's runs are the main sweep's."""
    robots = QUICK_ROBOTS[:2] if quick else ABLATION_ROBOTS
    return [
        SweepSpec(
            group=group,
            strategy=(strategy,),
            maps=tuple(m for m in maps if m.kind in kinds),
            robots=robots,
            backtrack=hs,
            strategy_params=(params,),
            **common,
        )
        for group, strategy, kinds, hs, params in ABLATIONS
    ]


def run_paper(
    out: Path,
    *,
    seeds: int = 3,
    quick: bool = False,
    jobs: int = 2,
    timeout: float | None = None,
    progress: bool = True,
) -> Path:
    """Run (or resume) the plan into ``out``, draw every figure, write ``out/report.md``."""
    from circumnav.deploy.sweep_cli import run_with_progress

    out.mkdir(parents=True, exist_ok=True)
    plan = paper_plan(seeds=seeds, quick=quick, timeout=timeout)
    (out / "plan.yaml").write_text(yaml.safe_dump([s.as_dict() for s in plan], sort_keys=False))
    # One sweep over every point, small teams first: a partial run already covers every figure.
    points = sorted((p for s in plan for p in s.points()), key=lambda p: p.robots)
    t0 = time.perf_counter()
    ran = len(
        run_with_progress(
            plan[0], out, jobs=jobs, retry_failed=False, quiet=not progress, points=points
        )
    )
    wall = time.perf_counter() - t0
    return write_report(out, plan=plan, quick=quick, sweep_wall=wall, runs_this_call=ran)


def write_report(
    out: Path,
    *,
    plan: Sequence[SweepSpec],
    quick: bool,
    sweep_wall: float | None = None,
    runs_this_call: int | None = None,
) -> Path:
    """Draw the figures and write ``report.md`` from ``out/results.csv``."""
    rows = read_rows(out / "results.csv")
    keys = {p.key for s in plan for p in s.points()}
    rows = [r for r in rows if r.get("key") in keys]
    figures = plot_all(rows, out) + plot_range(rows, out) + plot_discs(rows, out)
    findings = check_findings(rows)
    experiments = experiment_sections(rows, out)
    text = render_report(
        rows,
        figures,
        findings,
        plan=plan,
        quick=quick,
        sweep_wall=sweep_wall,
        runs_this_call=runs_this_call,
        base=out,
        experiments=experiments,
    )
    path = out / "report.md"
    path.write_text(text)
    return path


def _plan_lines(plan: Sequence[SweepSpec]) -> list[str]:
    lines = []
    for s in plan:
        extra = ""
        if s.sensor_range != (None,):
            extra += "; sensor range " + ", ".join(
                "∞" if r is None else f"{r:g}" for r in s.sensor_range
            )
        if s.robot_radius != (0.0,):
            extra += "; robot radius " + ", ".join(
                "0 (points)" if r == 0 else f"{r:g}" for r in s.robot_radius
            )
        if s.strategy_params != ({},):
            extra += "; params " + " | ".join(
                ", ".join(f"{k}={v}" for k, v in p.items()) or "defaults" for p in s.strategy_params
            )
        lines.append(
            f"- {s.group or 'main'}: {', '.join(s.strategy)}; maps "
            f"{', '.join(m.label for m in s.maps)}; robots {', '.join(map(str, s.robots))}; "
            f"h ∈ {{{', '.join(map(str, s.backtrack))}}}{extra}; seeds "
            f"{', '.join(map(str, s.seeds))} ({len(s.points())} runs)"
        )
    return lines


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def findings_section(findings: Sequence[Finding]) -> list[str]:
    """The findings table (one row per claim) and each finding's evidence, as markdown lines."""
    tally = Counter(f.verdict for f in findings)
    lines = [
        "## Findings",
        "",
        f"{len(findings)} claims: "
        + ", ".join(
            f"{k} {tally[k]}" for k in ("holds", "partly", "differs", "not enough data") if tally[k]
        )
        + ". "
        + RULES_TEXT,
        "",
        "| finding | paper | here | verdict |",
        "|---|---|---|---|",
    ]
    for f in findings:
        lines.append(
            f"| {f.code} ({f.ref}) | {_cell(f.claim)} | {_cell(f.here)} | **{f.verdict}** |"
        )
    lines.append("")
    for f in findings:
        lines += [f"### {f.code}: {f.verdict}", "", f"{f.ref}. {f.claim}", ""]
        if f.evidence:
            lines += [f"Evidence: {f.evidence.rstrip('.')}.", ""]
        if f.verdict != "holds" and f.why:
            lines += [f"Measured about why: {f.why.rstrip('.')}.", ""]
    return lines


def render_report(
    rows: Sequence[Mapping[str, Any]],
    figures: Sequence[Figure],
    findings: Sequence[Finding],
    *,
    plan: Sequence[SweepSpec],
    quick: bool,
    sweep_wall: float | None,
    runs_this_call: int | None,
    base: Path,
    experiments: Sequence[str] = (),
) -> str:
    """The markdown report (pure: everything it says comes from its arguments)."""
    latest = latest_by_key(rows)
    status = Counter(str(r.get("status")) for r in latest)
    total = sum(len(s.points()) for s in plan)
    lines = [
        "# circumnav: the paper's experiments (Sec 6)",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} on {platform.node() or 'this machine'} "
        f"({'quick subset' if quick else 'full plan'}). Every run went through the distributed "
        "path: one oracle process and agent processes over Zenoh on loopback.",
        "",
        "## Plan",
        "",
        *_plan_lines(plan),
        "",
        f"Runs in the table: {len(latest)} of {total} planned — "
        + ", ".join(f"{k} {v}" for k, v in sorted(status.items()))
        + ". Only completed runs (`ok`) enter the figures and the findings.",
    ]
    if sweep_wall is not None:
        lines.append(
            f"This invocation ran {runs_this_call} runs in {sweep_wall:.0f} s of wall time "
            "(finished points from earlier invocations were not run again)."
        )
    lines += [
        "",
        "Maps are generated (`KIND:OBSTACLES`); without a pinned map seed each run seed draws "
        "its own realisation of the family (and its own obstacle colours), so the error bars "
        "cover both. The paper gives the obstacle count only for the grid (144, Fig 13).",
        "",
        f"Error bars: {ERROR_BARS}.",
        "",
    ]
    failed = [r for r in latest if r.get("status") != "ok"]
    if failed:
        lines += ["### Runs that did not complete", ""]
        for r in failed[:30]:
            err = r.get("error") or "the run ended without exploring every obstacle"
            lines.append(f"- `{r.get('key')}` ({r.get('status')}): {err}")
        if len(failed) > 30:
            lines.append(f"- … and {len(failed) - 30} more (see results.csv)")
        lines.append("")
    lines += findings_section(findings)
    lines += list(experiments)
    lines += [
        "## Figures",
        "",
    ]
    if not figures:
        lines.append("No figure: the table has no completed runs.")
    for fig in figures:
        rel = fig.path.relative_to(base) if fig.path.is_relative_to(base) else fig.path
        lines += [
            f"### {fig.title}",
            "",
            f"Shows the {fig.shows}.",
            "",
            f"![{fig.paper}]({rel})",
            "",
        ]
    return "\n".join(lines) + "\n"

"""``final.png``: the map, each robot's true path in its own colour, and the markers left."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from circumnav.world.maps.draw import draw_map


def draw_run(
    session: Any,
    path: Path,
    *,
    title: str | None = None,
    metrics: dict[str, Any] | None = None,
) -> None:
    """Draw a finished (or stopped) run of ``session`` (a WorldSession) into ``path``.

    ``metrics`` (the run's, if already computed) gives the title; otherwise they are computed.
    """
    env = session.env
    core = session.core
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    draw_map(ax, session.map, env=env, bitangents=False)
    n = len(core.robots)
    cmap = plt.get_cmap("hsv" if n > 10 else "tab10")
    # Offsets keep the paths of robots that share an edge apart, so every colour stays visible.
    span = _span(env)
    bodies = getattr(getattr(session, "motion", None), "bodies", None)
    if bodies:
        _draw_discs(ax, bodies, float(env.radius), n, cmap)
    else:
        _draw_paths(ax, core, env, n, cmap, span)
    _draw_markers(ax, core, env)
    if not bodies:
        # Where each robot ended: one artist for all (an artist per robot is most of the
        # drawing time with hundreds of robots, for the same pixels).
        ends = [env.position(robot.vertex) for robot in core.robots.values()]
        ax.plot([p[0] for p in ends], [p[1] for p in ends], "o", ms=3, color="k", zorder=5)
    sx, sy = env.position(env.start_vertex)
    ax.plot(sx, sy, "s", ms=9, mfc="none", mec="red", mew=1.5, zorder=6, label="start")
    m = metrics if metrics is not None else session.metrics(wall_seconds=0.0)
    if title is None:
        title = (
            f"{m.get('strategy')} - {m.get('robots')} robots - h={m.get('backtrack')} - "
            f"{m['obstacles_circumnavigated']}/{m['obstacles']} obstacles - "
            f"distance {m['cumulative_distance']:.1f} - time {m['execution_time']:.1f}"
        )
    ax.set_title(title or "", fontsize=9)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    # Laid out once: without this, savefig lays it out again, by drawing everything once more.
    fig.set_layout_engine(None)
    fig.savefig(path)
    plt.close(fig)


def _draw_paths(ax: Any, core: Any, env: Any, n: int, cmap: Any, span: float) -> None:
    """Each robot's true path in its own colour, as one collection (drawn like one line per
    robot: same widths, joins, caps, transparency and order)."""
    from matplotlib.collections import LineCollection

    lines: list[list[tuple[float, float]]] = []
    colours: list[Any] = []
    for i, robot in enumerate(core.robots.values()):
        pts = [env.position(v) for _, v in robot.path]
        if len(pts) < 2:
            continue
        off = (i / max(1, n) - 0.5) * span * 0.004
        lines.append([(p[0] + off, p[1] + off) for p in pts])
        colours.append(cmap(i / max(1, n) if n > 10 else i % 10))
    if lines:
        ax.add_collection(
            LineCollection(
                lines,
                colors=colours,
                linewidths=1.0,
                alpha=0.8,
                zorder=3,
                capstyle="projecting",
                joinstyle="round",
            ),
            autolim=False,
        )


def _draw_markers(ax: Any, core: Any, env: Any) -> None:
    """The markers left, one artist per kind of marker."""
    spots: dict[bool, tuple[list[float], list[float]]] = {True: ([], []), False: ([], [])}
    for v, markers in core.markers.items():
        x, y = env.position(v)
        for mk in markers:
            xs, ys = spots[mk.kind == "start"]
            xs.append(x)
            ys.append(y)
    for start, (xs, ys) in spots.items():
        if xs:
            ax.plot(
                xs,
                ys,
                linestyle="none",
                marker="*" if start else "o",
                ms=8 if start else 4,
                color="gold" if start else "tab:green",
                mec="k",
                mew=0.4,
                zorder=4,
            )


def _draw_discs(ax: Any, bodies: dict[int, Any], radius: float, n: int, cmap: Any) -> None:
    """Disc robots: each body's trajectory (its centre at every control step it moved, so the
    deformations by the velocity obstacles show, Fig 19) and the disc itself to scale where it
    stands at the end (a team standing aside shows its line formation, Sec 6.3 item 3)."""
    from matplotlib.patches import Circle

    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for b in bodies.values():
        xs = [b.x, *(p[1] for p in b.trace)]
        ys = [b.y, *(p[2] for p in b.trace)]
        x0, x1 = min(x0, min(xs) - 2 * radius), max(x1, max(xs) + 2 * radius)
        y0, y1 = min(y0, min(ys) - 2 * radius), max(y1, max(ys) + 2 * radius)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    for i, rid in enumerate(sorted(bodies)):
        b = bodies[rid]
        colour = cmap(i / max(1, n) if n > 10 else i % 10)
        if b.trace:
            xs = [p[1] for p in b.trace]
            ys = [p[2] for p in b.trace]
            ax.plot(xs, ys, color=colour, lw=0.8, alpha=0.8, zorder=3)
        ax.add_patch(
            Circle((b.x, b.y), radius, facecolor=colour, edgecolor="k", lw=0.5, alpha=0.6, zorder=5)
        )


def _span(env: Any) -> float:
    xs, ys = [], []
    for v in range(env.n_vertices):
        x, y = env.position(v)
        xs.append(x)
        ys.append(y)
    return max(max(xs) - min(xs), max(ys) - min(ys), 1e-9)

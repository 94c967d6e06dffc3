"""What ``final.png`` shows, gathered from a finished run as plain data.

Gathering needs the run (:class:`~circumnav.world.session.WorldSession`); drawing needs only this
(:mod:`circumnav.world.picture`). The split lets another process draw the picture: one that
imported matplotlib while the run went (:mod:`circumnav.world.picture_worker`), so that the end
of a run does not wait for that import.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

Point = tuple[float, float]


@dataclass(frozen=True)
class DiscTrace:
    """A disc robot: its centre at every control step it moved, and where it stands now."""

    trace: list[Point]
    end: Point


@dataclass(frozen=True)
class PictureData:
    """Everything ``final.png`` draws (picklable; no matplotlib)."""

    map: Any  #: the run's :class:`~circumnav.world.maps.model.Map`
    title: str
    n_robots: int
    start: Point
    #: Each robot's path (an ``(n, 2)`` array, already offset so that shared edges stay
    #: apart), with its robot's index in the team (its colour).
    paths: list[tuple[int, Any]] = field(default_factory=list)
    ends: list[Point] = field(default_factory=list)  #: point robots: where each one ended
    start_markers: list[Point] = field(default_factory=list)
    markers: list[Point] = field(default_factory=list)
    discs: list[DiscTrace] = field(default_factory=list)  #: in robot id order
    radius: float = 0.0


def picture_data(
    session: Any, *, title: str | None = None, metrics: dict[str, Any] | None = None
) -> PictureData:
    """What ``final.png`` of ``session`` (a WorldSession, finished or stopped) shows.

    ``metrics`` (the run's, if already computed) gives the title; otherwise they are computed.
    """
    env = session.env
    core = session.core
    n = len(core.robots)
    bodies = getattr(getattr(session, "motion", None), "bodies", None)
    m = metrics if metrics is not None else session.metrics(wall_seconds=0.0)
    if title is None:
        title = (
            f"{m.get('strategy')} - {m.get('robots')} robots - h={m.get('backtrack')} - "
            f"{m['obstacles_circumnavigated']}/{m['obstacles']} obstacles - "
            f"distance {m['cumulative_distance']:.1f} - time {m['execution_time']:.1f}"
        )
    starts, others = _markers(core, env)
    data = PictureData(
        map=session.map,
        title=title,
        n_robots=n,
        start=tuple(env.position(env.start_vertex)),  # type: ignore[arg-type]
        start_markers=starts,
        markers=others,
    )
    if bodies:
        discs = [_disc(bodies[rid]) for rid in sorted(bodies)]
        return _replace(data, discs=discs, radius=float(env.radius))
    ends = [tuple(env.position(robot.vertex)) for robot in core.robots.values()]
    return _replace(data, paths=_paths(core, env, n, _span(env)), ends=ends)


def _replace(data: PictureData, **changes: Any) -> PictureData:
    import dataclasses

    return dataclasses.replace(data, **changes)


def _paths(core: Any, env: Any, n: int, span: float) -> list[tuple[int, Any]]:
    """Each robot's true path (an array of points: a long run's paths pickle as buffers, not
    as millions of tuples); offsets keep the paths of robots that share an edge apart, so every
    colour stays visible."""
    import numpy as np

    xy = np.array([env.position(v) for v in range(env.n_vertices)], dtype=float).reshape(-1, 2)
    paths = []
    for i, robot in enumerate(core.robots.values()):
        if len(robot.path) < 2:
            continue
        off = (i / max(1, n) - 0.5) * span * 0.004
        paths.append((i, xy[[v for _, v in robot.path]] + off))
    return paths


def _markers(core: Any, env: Any) -> tuple[list[Point], list[Point]]:
    """The markers left: the start markers, and the others."""
    spots: dict[bool, list[Point]] = {True: [], False: []}
    for v, markers in core.markers.items():
        x, y = env.position(v)
        for mk in markers:
            spots[mk.kind == "start"].append((x, y))
    return spots[True], spots[False]


def _disc(body: Any) -> DiscTrace:
    return DiscTrace([(float(p[1]), float(p[2])) for p in body.trace], (body.x, body.y))


def _span(env: Any) -> float:
    xs, ys = [], []
    for v in range(env.n_vertices):
        x, y = env.position(v)
        xs.append(x)
        ys.append(y)
    return max(max(xs) - min(xs), max(ys) - min(ys), 1e-9)

"""The run's measures (Sec 6): cumulative distance, execution time, coverage, and the rest.

Computed from the oracle's truth at the end of a run and written to ``metrics.json``.
"""

from __future__ import annotations

import json
import math
from bisect import bisect_right
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from circumnav.world.core import WorldCore
from circumnav.world.environment import Environment
from circumnav.world.robots import Phase


def reachable_obstacles(env: Environment) -> set[int]:
    """Obstacles (and the boundary, as -1) reachable from the start over bitangents (Lemma 1)."""
    start = env.obstacle_of(env.start_vertex)
    seen = {start}
    queue = deque([start])
    while queue:
        o = queue.popleft()
        for v in env.obstacle_vertices(o):
            for b in env.bitangents_at(v):
                t = env.obstacle_of(b.target)
                if t not in seen:
                    seen.add(t)
                    queue.append(t)
    return seen


def count_bitangents(env: Environment) -> int:
    """Number of undirected bitangents (and corner segments) in the environment."""
    pairs = set()
    for v in range(env.n_vertices):
        for b in env.bitangents_at(v):
            pairs.add((min(v, b.target), max(v, b.target)))
    return len(pairs)


def longest_bitangent(env: Environment, traveled: Iterable[tuple[int, int]]) -> float:
    """Length of the longest bitangent any robot traveled (0 without one): with a bounded
    sensor (Sec 6.4) it never exceeds the range."""
    return max((math.dist(env.position(a), env.position(b)) for a, b in traveled), default=0.0)


def distance_by(core: WorldCore, t: float) -> float:
    """Cumulative distance all robots had covered at virtual time ``t`` (moves interpolated)."""
    total = 0.0
    for robot in core.robots.values():
        for dep, arr, length in robot.moves:
            if arr <= t:
                total += length
            elif dep < t:
                total += length * (t - dep) / (arr - dep)
    return total


def head_on_collisions(core: WorldCore) -> int:
    """Meetings of two robots between vertices: the pairs of moves that travelled one segment in
    opposite directions during overlapping times (open intervals).

    Two point robots moving along the same segment towards each other, at constant speed, must
    pass through one another somewhere strictly inside it, which a physical team could not do.
    Boundary edges are walked one way only (counter-clockwise), so only bitangents produce such
    meetings. Robots standing at one vertex (the paper's rendezvous), a team travelling a
    bitangent together, or one robot arriving at a vertex as another leaves it do not count.
    Robots crossing on two different bitangents are not counted either: with point robots it needs
    the same instant at the crossing point (see docs/algorithms.md, "Collisions").

    Read from each robot's arrivals (``RobotState.path``) and moves (``RobotState.moves``): move
    ``k`` goes from ``path[k]`` to ``path[k + 1]``. O(M log M) for M moves.
    """
    by_segment: dict[tuple[int, int], tuple[list[tuple[float, float]], list[tuple[float, float]]]]
    by_segment = {}
    for robot in core.robots.values():
        path = robot.path
        for k, (dep, arr, _length) in enumerate(robot.moves):
            u, w = path[k][1], path[k + 1][1]
            both = by_segment.setdefault((min(u, w), max(u, w)), ([], []))
            both[0 if u < w else 1].append((dep, arr))
    return sum(_overlapping(a, b) for a, b in by_segment.values() if a and b)


def _overlapping(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> int:
    """Pairs ``(x, y)``, ``x`` in ``a`` and ``y`` in ``b``, whose open time intervals overlap:
    all pairs but those where one ends before (or as) the other starts.

    "As" allows a few ulps: a move's departure is recorded as its arrival minus its duration,
    which can land an ulp before the instant the robot really left (for instance the instant
    another robot, or itself, arrived there).
    """
    a_end = sorted(arr for _, arr in a)
    b_end = sorted(arr for _, arr in b)
    b_first = sum(bisect_right(b_end, dep + _slack(dep)) for dep, _ in a)
    a_first = sum(bisect_right(a_end, dep + _slack(dep)) for dep, _ in b)
    return len(a) * len(b) - b_first - a_first


def _slack(t: float) -> float:
    return 1e-9 * max(1.0, abs(t))


def compute_metrics(
    core: WorldCore,
    *,
    coverage: float,
    wall_seconds: float,
    settings: Mapping[str, Any],
    messages: Mapping[str, int] | None = None,
    lower_bounds: Mapping[str, float] | None = None,
    extra: Mapping[str, Any] | None = None,
    reachable: Callable[[Environment], set[int]] = reachable_obstacles,
) -> dict[str, Any]:
    """Every measure of the run as a JSON-ready dict (the keys ``metrics.json`` promises)."""
    env = core.env
    robots = list(core.robots.values())
    reach = {o for o in reachable(env) if o >= 0}
    circ = set(core.circumnavigated_at)
    all_done = reach <= circ
    finished = [r for r in robots if r.phase is Phase.FINISHED]
    crashed = [r for r in robots if r.phase is Phase.CRASHED]
    survivors_finished = all(
        r.phase is not Phase.COMPUTING and r.phase is not Phase.BLOCKED for r in robots
    )
    t_all = max((core.circumnavigated_at[o] for o in reach), default=0.0) if all_done else None
    finish_times = [r.finish_time for r in robots if r.finish_time is not None]
    execution_time = (
        max(finish_times, default=0.0)
        if survivors_finished
        else max((r.local_time for r in robots), default=0.0)
    )
    distances = [r.distance for r in robots]
    cumulative = math.fsum(distances)
    counters = core.counters
    msg = {"sent": counters.sent, "delivered": counters.delivered, "dropped": counters.dropped}
    if messages:
        msg.update(messages)
    out: dict[str, Any] = {
        "complete": bool(
            all_done and len(finished) + len(crashed) == len(robots) and len(finished) > 0
        ),
        "obstacles": env.n_obstacles,
        "obstacles_reachable": len(reach),
        "obstacles_circumnavigated": len(circ),
        "coverage": coverage,
        "cumulative_distance": cumulative,
        "robot_distance": distances,
        "execution_time": execution_time,
        "time_all_obstacles_circumnavigated": t_all,
        "distance_all_obstacles_circumnavigated": distance_by(core, t_all)
        if t_all is not None
        else None,
        "bitangents": count_bitangents(env),
        "bitangents_traveled": len(core.bitangents_traveled),
        "longest_bitangent_traveled": longest_bitangent(env, core.bitangents_traveled),
        "messages": msg,
        "collisions": head_on_collisions(core),
        "actions": counters.actions,
        "refused": counters.refused,
        "refusals": dict(counters.refusals),
        "robots_finished": len(finished),
        "robots_crashed": sorted(r.id for r in crashed),
        "wall_seconds": wall_seconds,
    }
    for k in ("seed", "robots", "strategy", "backtrack", "sensor_range", "clock", "map"):
        if k in settings:
            out[k] = settings[k]
    if lower_bounds:
        out["lower_bounds"] = dict(lower_bounds)
        total = lower_bounds.get("total")
        if total:
            out["distance_ratio"] = cumulative / total
    if extra:
        out.update(extra)
    return out


def write_metrics(metrics: Mapping[str, Any], path: Path) -> None:
    """Write ``metrics.json`` (sorted keys, so diffs between runs read well)."""
    path.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")

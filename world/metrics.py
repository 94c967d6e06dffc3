"""The run's measures (Sec 6): cumulative distance, execution time, coverage, and the rest.

Computed from the oracle's truth at the end of a run and written to ``metrics.json``.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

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
    ``k`` goes from ``path[k]`` to ``path[k + 1]``. O(M log M) for M moves, in numpy (one sort).
    """
    segment, forward, dep, arr = _moves(core)
    if segment.size == 0:
        return 0
    # Segments as small ids; per segment the moves each way, and the pairs of opposite moves.
    ids, segment = np.unique(segment, return_inverse=True)
    n = ids.size
    a, b = forward, ~forward
    pairs = int((np.bincount(segment[a], minlength=n) * np.bincount(segment[b], minlength=n)).sum())
    # A pair does not overlap when one move ends before (or as) the other starts.
    b_first = _ends_by(segment[b], arr[b], segment[a], dep[a] + _slack(dep[a]))
    a_first = _ends_by(segment[a], arr[a], segment[b], dep[b] + _slack(dep[b]))
    return pairs - b_first - a_first


def _moves(core: WorldCore) -> tuple[NDArray[np.int64], NDArray[np.bool_], Any, Any]:
    """Every robot's moves as columns: segment key (``min * V + max`` of its two vertices),
    whether it goes from the smaller vertex to the larger, departure, arrival."""
    us, ws, deps, arrs = [], [], [], []
    for robot in core.robots.values():
        moves = robot.moves
        if not moves:
            continue
        times = np.asarray(moves, dtype=np.float64)
        vertices = np.fromiter((v for _, v in robot.path), dtype=np.int64, count=len(robot.path))
        us.append(vertices[: len(moves)])
        ws.append(vertices[1 : len(moves) + 1])
        deps.append(times[:, 0])
        arrs.append(times[:, 1])
    if not us:
        empty = np.zeros(0, dtype=np.int64)
        return empty, np.zeros(0, dtype=np.bool_), np.zeros(0), np.zeros(0)
    u, w = np.concatenate(us), np.concatenate(ws)
    top = int(max(u.max(), w.max())) + 1
    key = np.minimum(u, w) * top + np.maximum(u, w)
    return key, u < w, np.concatenate(deps), np.concatenate(arrs)


def _ends_by(
    end_segment: NDArray[np.int64], ends: Any, at_segment: NDArray[np.int64], at: Any
) -> int:
    """Sum over the instants ``at`` of the ends in the same segment at or before each of them
    (``bisect_right`` within the segment, done for all at once by one sort: by segment, then
    time, then ends before instants, so that an end equal to an instant counts)."""
    if end_segment.size == 0 or at_segment.size == 0:
        return 0
    segment = np.concatenate([end_segment, at_segment])
    value = np.concatenate([ends, at])
    is_end = np.concatenate([np.ones(ends.size, bool), np.zeros(at.size, bool)])
    order = np.lexsort((~is_end, value, segment))
    segment, is_end = segment[order], is_end[order]
    seen = np.cumsum(is_end)  # ends so far, over all segments
    first = np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]])
    before = np.r_[0, seen][first]  # ends of earlier segments, at each segment's start
    runs = np.diff(np.r_[first, segment.size])
    mine = seen - np.repeat(before, runs)
    return int(mine[~is_end].sum())


def _slack(t: Any) -> Any:
    """A few ulps of ``t`` (vectorised ``1e-9 * max(1, |t|)``)."""
    return 1e-9 * np.maximum(1.0, np.abs(t))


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

"""Splitting a team over targets: the paper's assignment rules as pure functions.

Two rules, one per strategy, both deterministic functions of the sorted team and an ordered list
of targets, so that every robot of a team computes (or checks) the same split:

* :func:`split_evenly` -- Sec 3.3 (distinguishable obstacles): each robot gets exactly one target.
* :func:`distribute` -- Sec 4.4 (indistinguishable obstacles): each robot gets a schedule, a list
  of targets, and every target is given to at least one robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

T = TypeVar("T")


def split_evenly(team: Sequence[int], targets: Sequence[T]) -> dict[int, T]:
    """Sec 3.3: give every robot of ``team`` one of ``targets``, round-robin in id order.

    With ``t = len(targets) < n = len(team)`` robots, ``n = k*t + l``: every target gets ``k``
    robots and the first ``l`` targets one more (Table 1: unexplored ``[O2, O4, O5, O7]`` and
    ``r1..r6`` give ``r1->O2, r2->O4, r3->O5, r4->O7, r5->O2, r6->O4``). With ``t >= n`` robot
    ``i`` (in id order) gets ``targets[i]`` and the remaining targets are given to nobody: the
    caller keeps them unexplored (see :func:`select_targets`). No targets: nobody gets anything.
    """
    robots = sorted(set(team))
    if not targets:
        return {}
    return {r: targets[i % len(targets)] for i, r in enumerate(robots)}


def select_targets(unexplored: Sequence[T], team_size: int) -> list[T]:
    """Which unexplored obstacles of the stack ``D_i`` a team of ``team_size`` visits now.

    All of them when there are fewer than robots (Sec 3.3, first case). Otherwise the
    ``team_size`` on top of the stack (the most recently discovered, usually the children of the
    current obstacle, which are one bitangent away), kept in stack order so that the lowest id
    takes the oldest of them. The others stay unexplored in every robot's stack and are taken
    later by whichever robot is free first -- that is the depth-first choice: older entries were
    discovered higher in the tree, where other robots also know of them.
    """
    if team_size <= 0:
        return []
    if len(unexplored) <= team_size:
        return list(unexplored)
    return list(unexplored[len(unexplored) - team_size :])


def distribute(team: Sequence[int], items: Sequence[T]) -> dict[int, list[T]]:
    """Sec 4.4: spread the bitangents ``items`` of a node evenly over ``team``.

    With at least as many robots as bitangents, the robots are dealt round-robin over the
    bitangents (teams of ``n div b`` or one more, as in :func:`split_evenly`), each robot's
    schedule is that one bitangent. With more bitangents than robots, robot ``i`` (in id order)
    gets bitangents ``i, i+n, i+2n, ...``: several, kept in detection order so that it meets them
    in one counter-clockwise walk around the obstacle. Every item is in at least one schedule.
    """
    robots = sorted(set(team))
    if not items or not robots:
        return {r: [] for r in robots}
    n, b = len(robots), len(items)
    if n >= b:
        return {r: [items[i % b]] for i, r in enumerate(robots)}
    return {r: list(items[i::n]) for i, r in enumerate(robots)}


def team_of(assignment: dict[int, T], target: T) -> list[int]:
    """The robots of ``assignment`` sent to ``target``, in id order: the next team."""
    return sorted(r for r, t in assignment.items() if t == target)

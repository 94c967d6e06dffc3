"""Carrying out a route on the robot, checking each step against what the sensor reports."""

from __future__ import annotations

import logging
from collections.abc import Sequence

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies.route import Follow, NodeId, RouteError, Step, Travel
from circumnav.protocol.messages import Observation

log = logging.getLogger(__name__)

#: A travel refused as ``blocked`` (a disc that made no progress for a long time) is tried
#: again this many times before the robot gives it up.
BLOCKED_RETRIES = 2


async def follow(robot: Robot, count: int, *, raise_blocked: bool = False) -> Observation | None:
    """Follow the boundary ``count`` vertices counter-clockwise; the last observation.

    A step refused as ``blocked`` is tried again; the last refusal is raised, or with
    ``raise_blocked`` a :class:`Blocked` that says how many steps were made."""
    obs = robot.observation
    if robot.body is None and count > 0:
        # A point robot is never blocked: the whole walk is one action (or a few).
        return await robot.follow_boundary(count)
    for done in range(count):
        for attempt in range(1 + BLOCKED_RETRIES):
            try:
                obs = await robot.follow_boundary()
                break
            except ActionRefused as exc:
                # As for a travel: the body retraces to the station, then tries again.
                if exc.code != "blocked" or attempt == BLOCKED_RETRIES:
                    if raise_blocked and exc.code == "blocked":
                        raise Blocked(f"boundary blocked: {exc}", done) from exc
                    raise
                log.info("robot %d: boundary blocked, trying again: %s", robot.id, exc)
    return obs


class Blocked(RouteError):
    """A move was refused as ``blocked`` every time it was tried (a jammed disc); ``done``
    boundary steps of the walk it belonged to had been made."""

    def __init__(self, message: str, done: int = 0):
        super().__init__(message)
        self.done = done


async def travel(robot: Robot, rank: int, *, raise_blocked: bool = False) -> Observation | None:
    """Travel the bitangent of ``rank`` if the sensor shows one; ``None`` (and stay) otherwise.

    A rank comes from a recorded or shared route; checking it against the current observation
    means a stale or corrupt route makes the robot stop, not crash.
    """
    obs = robot.observation
    if obs is None or not 0 <= rank < len(obs.bitangents):
        log.warning("robot %d: no bitangent of rank %d here", robot.id, rank)
        return None
    for attempt in range(1 + BLOCKED_RETRIES):
        try:
            return await robot.travel(rank)
        except ActionRefused as exc:
            if exc.code == "blocked" and attempt < BLOCKED_RETRIES:
                # A disc stuck in a crowd: its body retraces to the station and tries again
                # (the walk back is the back-off; the crowd has moved on meanwhile).
                log.info("robot %d: travel blocked, trying again: %s", robot.id, exc)
                continue
            log.warning("robot %d: travel refused: %s", robot.id, exc)
            if raise_blocked and exc.code == "blocked":
                raise Blocked(f"travel of rank {rank} blocked") from exc
            return None
    return None


class Position:
    """Where a robot stands on the tree: a node and the vertex offset from its arrival vertex."""

    def __init__(self, node: NodeId, offset: int = 0):
        self.node = node
        self.offset = offset

    def __repr__(self) -> str:
        return f"Position({self.node}, {self.offset})"


async def execute(robot: Robot, steps: Sequence[Step], pos: Position) -> list[tuple[NodeId, int]]:
    """Walk ``steps`` from ``pos`` (updated as the robot moves).

    Returns ``(node, arrival_rank)`` for every child node entered over a bitangent, so the caller
    can record how to come back (Sec 4.2). Raises :class:`RouteError` if a step cannot be made,
    :class:`Blocked` if that is because the robot's body was blocked every time it tried.
    """
    entered: list[tuple[NodeId, int]] = []
    for step in steps:
        if isinstance(step, Follow):
            start = pos.offset
            try:
                await follow(robot, step.count, raise_blocked=True)
            except Blocked as exc:
                # Where the steps made took it (the caller plans its way on from there): a
                # walk that passes offset 0 wraps round, and then the count is the size.
                size = start + step.count - step.to
                pos.offset = (start + exc.done) % size if size > 0 else start + exc.done
                raise
            pos.offset = step.to
        elif isinstance(step, Travel):
            obs = await travel(robot, step.rank, raise_blocked=True)
            if obs is None:
                raise RouteError(f"cannot travel rank {step.rank}")
            pos.node, pos.offset = step.node, step.offset
            if step.down and obs.arrival_rank is not None:
                entered.append((step.node, obs.arrival_rank))
    return entered

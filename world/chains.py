"""Boundary chains: one :class:`~circumnav.protocol.messages.FollowBoundary` over several vertices.

A scout's circuit, or a walk along the boundary to a known vertex, asks for nothing at the
vertices in between: without chains each of them cost a reply and a command (the barrier's
rounds are mostly not saved: other robots are answered in the same batches, docs/runtime.md).
A chain makes the same boundary steps inside the oracle. Each step's arrival is
completed as usual; where the robot would have been answered, the oracle instead buffers the
next step for it, at the arrival's time, exactly as if the robot had sent it at once. The
commands are applied in the clock's fixed order whoever sent them, so the run is the same --
every time, position, marker, message and metric but the wire's counts -- as with one
action per vertex (tests/unit/world/test_chains.py compares whole runs).

A chain stops, and the robot is answered, after its last step; at a vertex with a marker when
``until_marker`` is set; where a target is in view (the robot must learn of it there); and at
anything but an observation (a refusal: a disc blocked). A target in view only pauses it: the
robot learns of it there and asks for the rest of its walk.
"""

from __future__ import annotations

import dataclasses

from circumnav.protocol import messages as m
from circumnav.world.robots import Chain, RobotState

#: The boundary step a chain buffers for its robot between two vertices.
STEP = m.FollowBoundary()


def start(robot: RobotState, seq: int, action: m.Action) -> None:
    """``robot`` was given ``action`` (a command it sent): a chain starts if it asks for one."""
    robot.chain = None
    if type(action) is m.FollowBoundary and (action.count > 1 or action.until_marker):
        robot.chain = Chain(seq, action.count - 1, action.until_marker)


def advance(robot: RobotState, reply: m.Reply) -> m.Reply | None:
    """The reply ``robot`` would get now. ``None``: its chain goes on (the caller buffers
    :data:`STEP` for it); otherwise the reply to send, carrying what the chain passed."""
    chain = robot.chain
    if chain is None:
        return reply
    result = reply.result
    if type(result) is not m.Observation:
        robot.chain = None
        if isinstance(result, m.Refused) and chain.passed:
            why = f"{result.reason} (after {len(chain.passed)} vertices of the chain)"
            return dataclasses.replace(reply, result=m.Refused(result.code, why))
        return reply
    stop = chain.left == 0 or (chain.until_marker and result.markers) or result.targets
    if not stop:
        chain.left -= 1
        chain.passed.append(result.bitangents)
        chain.traveled += result.traveled
        return None
    robot.chain = None
    if not chain.passed:
        return reply
    whole = dataclasses.replace(
        result, passed=tuple(chain.passed), traveled=chain.traveled + result.traveled
    )
    return dataclasses.replace(reply, result=whole)

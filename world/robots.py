"""The oracle's truth about each robot: where it really is, what it is doing, what it has done."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from circumnav.protocol import messages as m


class Phase(Enum):
    """Where a robot stands in the request/response cycle, as the virtual clock sees it."""

    #: It has its latest reply (or has not joined yet) and is computing its next command.
    COMPUTING = "computing"
    #: Its command is buffered or applied and it is blocked waiting for the reply.
    BLOCKED = "blocked"
    FINISHED = "finished"
    CRASHED = "crashed"


@dataclass
class Pending:
    """A command the oracle has applied and not yet answered."""

    seq: int
    action: m.Action
    #: Virtual time at which the reply is due; ``None`` for a wait without timeout.
    due: float | None
    #: The vertex the event happens at (the destination of a move).
    vertex: int
    #: Bumped whenever the pending event is replaced, so stale heap entries can be skipped.
    token: int
    #: The result, when it is known at apply time (zero-duration actions, refusals).
    result: m.Result | None = None
    #: For moves: length and the vertex left, so arrival can be accounted for.
    length: float = 0.0
    origin: int = -1
    bitangent_target: bool = False


@dataclass
class Chain:
    """A :class:`~circumnav.protocol.messages.FollowBoundary` over several vertices under way:
    the boundary steps still to make, whether a marker stops it, and what was seen so far."""

    seq: int
    left: int
    until_marker: bool
    #: The bitangents seen at each vertex passed, in order.
    passed: list[tuple[m.BitangentView, ...]] = field(default_factory=list)
    #: The odometry of the steps made so far.
    traveled: float = 0.0


@dataclass
class RobotState:
    """Everything the oracle knows about one robot. None of it is ever sent to robots as is."""

    id: int
    vertex: int
    phase: Phase = Phase.COMPUTING
    #: Virtual time of the robot's latest reply: the time its next command happens at.
    local_time: float = 0.0
    last_seq: int = -1
    #: Encoded reply to ``last_seq``, resent verbatim when a duplicate of it arrives.
    cached_reply: bytes | None = None
    pending: Pending | None = None
    moving: bool = False
    inbox: list[m.Delivered] = field(default_factory=list)
    #: Vertex where this robot's unique starting marker lies, if placed.
    start_marker_at: int | None = None
    arrival_rank: int | None = None
    distance: float = 0.0
    actions: int = 0
    joined: bool = False
    finish_time: float | None = None
    #: (virtual time, vertex) of every arrival, for pictures and replay.
    path: list[tuple[float, int]] = field(default_factory=list)
    #: (departure time, arrival time, length) of every move, for distance-by-time metrics.
    moves: list[tuple[float, float, float]] = field(default_factory=list)
    #: Its boundary chain under way, if any (see :mod:`circumnav.world.chains`).
    chain: Chain | None = None

    @property
    def live(self) -> bool:
        """Still part of the run: neither finished nor crashed."""
        return self.phase in (Phase.COMPUTING, Phase.BLOCKED)

    @property
    def present(self) -> bool:
        """Standing at :attr:`vertex` where others can see and hear it (not moving, still live)."""
        return self.live and not self.moving

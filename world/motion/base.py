"""How robots move: the seam between the world's rules and a robot body.

A :class:`MotionModel` turns a move action into a pending move (where to, how long, or a
refusal), carries out the arrival, tells where a robot is at a virtual time (pictures, the live
view, radios that need positions), and declares how soon moving can carry influence from one
place to another -- the bound the clock's lookahead needs (:mod:`circumnav.world.clock.lookahead`).

Today's model is :class:`~circumnav.world.motion.point.PointMotion`: point robots hopping from
vertex to vertex along boundary edges and bitangents. A disc-robot model integrated in control
steps goes beside it, as another module of this package.
"""

from __future__ import annotations

from typing import Protocol

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.robots import Pending, RobotState


class Refusal(Exception):
    """An action is illegal where the robot stands; it changes nothing and is answered as
    :class:`~circumnav.protocol.messages.Refused` with this ``code``."""

    def __init__(self, code: str, reason: str):
        self.code = code
        self.reason = reason
        super().__init__(f"{code}: {reason}")


class Arrival:
    """What an arrival did, for the world's bookkeeping (visits, circumnavigation, bitangents)."""

    __slots__ = ("bitangent", "edge_from", "vertex")

    def __init__(self, vertex: int, edge_from: int | None, bitangent: tuple[int, int] | None):
        #: The vertex reached.
        self.vertex = vertex
        #: For a boundary step: the vertex whose outgoing edge was walked.
        self.edge_from = edge_from
        #: For a bitangent: its two end vertices, smaller first.
        self.bitangent = bitangent


class MotionModel(Protocol):
    """A robot body and how it moves."""

    def handles(self, action: m.Action) -> bool:
        """True if ``action`` is a move of this model."""
        ...

    def depart(self, robot: RobotState, pending: Pending, action: m.Action, t: float) -> None:
        """Start the move ``action`` at time ``t``: set ``pending``'s target vertex, length and
        due time, or raise :class:`Refusal`."""
        ...

    def arrive(self, robot: RobotState, pending: Pending) -> Arrival:
        """Complete the move: put ``robot`` at its target and account its distance and path."""
        ...

    def position(self, robot: RobotState, t: float) -> tuple[float, float]:
        """Where ``robot`` is at virtual time ``t`` (world coordinates: the oracle's own)."""
        ...

    def influence_bound(self) -> InfluenceBound:
        """How soon a move can bring a robot's influence from one place to another."""
        ...

"""A disc robot's side of a move: choosing its velocity every control step (Sec 6.3).

The oracle answers a disc robot's move with :class:`~circumnav.protocol.messages.Steer`
requests while someone is near; :class:`Steerer` turns each into a velocity with the velocity
obstacles of :mod:`circumnav.agents.avoidance`, in the robot's own frame (it never sees a world
coordinate). The rule it declares once (:class:`~circumnav.protocol.messages.Steering`): while
nobody is within :meth:`BodySpec.attention` its velocity is its preferred one -- along its path
at full speed -- so nothing needs to be asked; that distance is where the velocity obstacles'
horizon begins to matter.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from circumnav.agents.avoidance import (
    AvoidanceParams,
    Neighbour,
    ReflexVertex,
    SensingError,
    Situation,
    choose_velocity,
)
from circumnav.protocol import messages as m

log = logging.getLogger(__name__)

#: The velocity obstacles' settings a disc robot uses: neighbours count when they could close
#: the gap within 2 s (the module's 4 s made every robot of a 50-robot team steer almost all
#: the time, for no measured gain in separation: docs/algorithms.md, Sec 6.3).
PARAMS = AvoidanceParams(horizon=2.0)


@dataclass(frozen=True)
class BodySpec:
    """A disc robot's body, as its run configuration gives it (``run.yaml``)."""

    radius: float
    max_speed: float
    control_step: float

    def attention(self, params: AvoidanceParams = PARAMS) -> float:
        """How near another robot must be for me to steer: the farthest the velocity obstacles
        look (two robots at full speed over the horizon, plus our radii and margin), plus one
        control step's travel."""
        r = self.radius
        reach = 2.0 * self.max_speed * params.horizon
        return reach + 2.0 * r + params.safety_margin * r + self.max_speed * self.control_step


class Steerer:
    """Chooses robot ``ident``'s velocity from each :class:`~circumnav.protocol.messages.Steer`."""

    def __init__(self, ident: int, body: BodySpec, params: AvoidanceParams = PARAMS):
        self.ident = ident
        self.body = body
        self.params = params
        self.decisions = 0

    def preferred(self, goal: tuple[float, float]) -> tuple[float, float]:
        """Full speed towards the goal, or exactly onto it when it is less than a step away."""
        b = self.body
        d = math.hypot(goal[0], goal[1])
        if d == 0.0:
            return (0.0, 0.0)
        step = b.max_speed * b.control_step
        if d <= step:
            return (goal[0] / b.control_step, goal[1] / b.control_step)
        return (goal[0] * b.max_speed / d, goal[1] * b.max_speed / d)

    def velocity(self, steer: m.Steer) -> tuple[float, float]:
        """My velocity for the next step (my axes). A message no sensor could produce is
        logged and answered with standing still."""
        self.decisions += 1
        try:
            situation = self.situation(steer)
        except (SensingError, ValueError, TypeError) as exc:
            log.warning("robot %d: bad steering message (%s): standing still", self.ident, exc)
            return (0.0, 0.0)
        return choose_velocity(situation, self.params)

    def situation(self, s: m.Steer) -> Situation:
        """The velocity obstacles' input for one :class:`~circumnav.protocol.messages.Steer`."""
        cols = (s.nx, s.ny, s.nvx, s.nvy, s.nradius, s.nkeeps, s.nid)
        if len({len(c) for c in cols}) > 1 or len({len(s.rx), len(s.ry), len(s.rlabel)}) > 1:
            raise SensingError("neighbour or reflex-vertex columns differ in length")
        if len(s.goal) != 2 or len(s.velocity) != 2 or len(s.destination) not in (0, 2):
            raise SensingError("goal, velocity and destination must be 2-vectors")
        neighbours = tuple(
            Neighbour((x, y), (vx, vy), r, keeps, ident)
            for x, y, vx, vy, r, keeps, ident in zip(*cols, strict=True)
        )
        reflex = tuple(
            ReflexVertex((x, y), label) for x, y, label in zip(s.rx, s.ry, s.rlabel, strict=True)
        )
        b = self.body
        goal = (s.goal[0], s.goal[1])
        return Situation(
            ident=self.ident,
            radius=b.radius,
            max_speed=b.max_speed,
            velocity=(s.velocity[0], s.velocity[1]),
            preferred_velocity=self.preferred(goal),
            neighbours=neighbours,
            reflex_vertices=reflex,
            destination=(s.destination[0], s.destination[1]) if s.destination else None,
            control_step=b.control_step,
        )

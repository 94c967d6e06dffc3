"""Point robots communicate only at a rendezvous (Sec 2, 3.1): a message reaches the robots
standing at the sender's vertex at that instant, and nobody else."""

from __future__ import annotations

from collections.abc import Collection, Iterable

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.radio.base import RadioWorld
from circumnav.world.robots import RobotState


class RendezvousRadio:
    """Only robots present at the sender's vertex hear it, in id order."""

    def audience(
        self, sender: RobotState, world: RadioWorld, among: Collection[int] | None = None
    ) -> Iterable[int]:
        """Robots present at the sender's vertex, in id order."""
        here = world.at_vertex.get(sender.vertex, ())
        robots = world.robots
        return sorted(r for r in here if r != sender.id and robots[r].present)

    def place(self, sender: RobotState) -> int:
        """The sender's vertex."""
        return sender.vertex

    def hears(self, world: RadioWorld, place: int, rid: int, t: float) -> bool:
        """``rid`` still stands at ``place``."""
        target = world.robots[rid]
        return target.present and target.vertex == place

    def transmit(
        self, world: RadioWorld, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        """At once: the addressee stands right there."""
        world.deliver(rid, message, t)

    def arrange(
        self, world: RadioWorld, rid: int, inbox: list[m.Delivered], t: float
    ) -> list[m.Delivered]:
        """In the order the messages arrived."""
        return inbox

    def influence_bound(self, motion: InfluenceBound) -> InfluenceBound:
        """A robot is heard only where it stands, so influence spreads no faster than moving."""
        return motion

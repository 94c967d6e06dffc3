"""Who may hear a robot-to-robot message at a virtual instant.

The oracle relays every message and asks a :class:`Radio` who is allowed to hear it. Point robots
communicate only at a rendezvous (Sec 2, 3.1): :class:`RendezvousRadio` delivers to the robots at
the sender's vertex. Disc robots (later) will communicate with a clear line of sight (Sec 5.1);
that is another ``Radio`` plugged in at the same place.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Protocol

from circumnav.world.robots import RobotState


class Radio(Protocol):
    """Decides the audience of a message sent by ``sender`` now."""

    def audience(self, sender: RobotState, robots: Mapping[int, RobotState]) -> Iterable[int]:
        """Ids of the robots that can hear ``sender`` at this instant (never ``sender`` itself)."""
        ...


class RendezvousRadio:
    """Point robots: only robots standing at the sender's vertex hear it."""

    def __init__(self, at_vertex: Mapping[int, set[int]]):
        # at_vertex is the oracle's live index vertex -> ids of robots present there.
        self._at_vertex = at_vertex

    def audience(self, sender: RobotState, robots: Mapping[int, RobotState]) -> Iterable[int]:
        """Robots present at the sender's vertex, in id order."""
        here = self._at_vertex.get(sender.vertex, ())
        return sorted(r for r in here if r != sender.id and robots[r].present)

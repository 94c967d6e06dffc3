"""Who may hear a robot-to-robot message, and how it gets there: the radio seam.

The oracle relays every message (``Send``) and asks its :class:`Radio` who can hear it now
(:meth:`Radio.audience`) and to carry it to each of them (:meth:`Radio.transmit`). A radio also
declares how it changes the clock's lookahead (:meth:`Radio.influence_bound`): a radio that
reaches only the sender's own place adds nothing to how fast moving spreads influence; one that
reaches across the map makes it zero.

The radios are :class:`~circumnav.world.radio.rendezvous.RendezvousRadio` (point robots talk
only where they meet, Sec 2, 3.1) and
:class:`~circumnav.world.radio.line_of_sight.LineOfSightRadio` (robots with a clear line of sight
hear each other, Sec 5.1). Radio faults are a decorator over any radio (:mod:`.faulty`).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from typing import Any, Protocol

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.robots import RobotState


class RadioWorld(Protocol):
    """What a radio may look at and do in the world (the oracle's :class:`WorldCore`)."""

    @property
    def robots(self) -> Mapping[int, RobotState]:
        """Every robot's true state, by id."""
        ...

    @property
    def at_vertex(self) -> Mapping[int, set[int]]:
        """Ids of the robots standing at each vertex."""
        ...

    def deliver(self, rid: int, message: m.Delivered, t: float) -> None:
        """Put ``message`` in robot ``rid``'s inbox at time ``t``."""
        ...

    def lose(self, rid: int, message: m.Delivered) -> None:
        """Account ``message`` to ``rid`` as dropped."""
        ...

    def report_fault(self, robot: int, record: dict[str, Any], t: float) -> None:
        """Record a fault injected on purpose."""
        ...


class Radio(Protocol):
    """Decides the audience of a message and carries it."""

    def audience(
        self, sender: RobotState, world: RadioWorld, among: Collection[int] | None = None
    ) -> Iterable[int]:
        """Ids of the robots that can hear ``sender`` at this instant, the sender's own time
        ``sender.local_time`` (never ``sender``). ``among``: the addressees, when the message
        has some; a radio may leave out everyone else (the caller filters anyway)."""
        ...

    def place(self, sender: RobotState) -> Any:
        """Where ``sender`` speaks from (at ``sender.local_time``), in the terms :meth:`hears`
        takes."""
        ...

    def hears(self, world: RadioWorld, place: Any, rid: int, t: float) -> bool:
        """Could robot ``rid`` still hear, at time ``t``, a message spoken at ``place``?"""
        ...

    def transmit(
        self, world: RadioWorld, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        """Carry ``message`` from ``sender`` to ``rid`` (one of its audience) at time ``t``."""
        ...

    def arrange(
        self, world: RadioWorld, rid: int, inbox: list[m.Delivered], t: float
    ) -> list[m.Delivered]:
        """The messages a wait of ``rid`` returns, in the order it gets them."""
        ...

    def influence_bound(self, motion: InfluenceBound) -> InfluenceBound:
        """The lookahead bound with this radio, given the motion model's."""
        ...

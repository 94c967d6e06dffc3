"""Radio faults as a decorator over any radio: lost, duplicated, delayed and reordered messages.

:class:`FaultyRadio` wraps the radio of a run whose fault plan makes the radio misbehave. It asks
:class:`~circumnav.world.faults.RadioFaults` for each transmission's fate (the draws are seeded
and made in the order the oracle applies ``Send`` actions, which the virtual clock fixes, so a
run with radio faults is as reproducible as one without), delivers at once, drops, or schedules
the delivery as a world event. A delayed message reaches its addressee only if the inner radio
says it can still hear the sender's place when it arrives (at a rendezvous: it still stands
there; with line of sight: its line to where the sender spoke is still clear); otherwise it is
lost late. Every fault is reported for the recording.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from typing import Any

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.faults import RadioFaults
from circumnav.world.radio.base import Radio, RadioWorld
from circumnav.world.robots import RobotState


class FaultyRadio:
    """``inner`` with the faults of ``faults``; delayed messages go through ``scheduler``."""

    def __init__(self, inner: Radio, faults: RadioFaults, scheduler: Scheduler):
        self.inner = inner
        self.faults = faults
        self._scheduler = scheduler

    def audience(
        self, sender: RobotState, world: RadioWorld, among: Collection[int] | None = None
    ) -> Iterable[int]:
        return self.inner.audience(sender, world, among)

    def place(self, sender: RobotState) -> Any:
        return self.inner.place(sender)

    def hears(self, world: RadioWorld, place: Any, rid: int, t: float) -> bool:
        return self.inner.hears(world, place, rid, t)

    def transmit(
        self, world: RadioWorld, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        """Draw the transmission's fate, then deliver, drop or schedule each copy."""
        copies = self.faults.fates()
        who = {"sender": sender.id, "to": rid}
        if not copies:
            world.lose(rid, message)
            world.report_fault(sender.id, {"fault": "radio-loss", **who}, t)
        for i, delay in enumerate(copies):
            if i:
                world.report_fault(sender.id, {"fault": "radio-duplicate", **who}, t)
            if delay > 0:
                world.report_fault(sender.id, {"fault": "radio-delay", **who, "delay": delay}, t)
                self._later(world, self.inner.place(sender), rid, message, t + delay)
            else:
                self.faults.counts.delivered += 1
                self.inner.transmit(world, sender, rid, message, t)

    def _later(
        self, world: RadioWorld, place: Any, rid: int, message: m.Delivered, due: float
    ) -> None:
        def arrive(now: float) -> list[m.Reply]:
            if self.inner.hears(world, place, rid, now):
                self.faults.counts.delivered += 1
                world.deliver(rid, message, now)
            else:
                world.lose(rid, message)
                self.faults.counts.late += 1
                world.report_fault(
                    message.sender,
                    {"fault": "radio-late", "sender": message.sender, "to": rid},
                    now,
                )
            return []

        self._scheduler.at(due, arrive)

    def arrange(
        self, world: RadioWorld, rid: int, inbox: list[m.Delivered], t: float
    ) -> list[m.Delivered]:
        """The inner radio's order, shuffled now and then."""
        inbox = self.inner.arrange(world, rid, inbox, t)
        if len(inbox) > 1:
            shuffled = self.faults.reorder(inbox)
            if shuffled is not inbox:
                world.report_fault(rid, {"fault": "radio-reorder", "robot": rid}, t)
                return shuffled
        return inbox

    def influence_bound(self, motion: InfluenceBound) -> InfluenceBound:
        """Delays only make messages later, so the inner radio's bound holds."""
        return self.inner.influence_bound(motion)

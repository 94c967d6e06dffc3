"""Faults the oracle injects on purpose: a lossy, duplicating, delaying, reordering radio, and
robots crashing at a given virtual time.

The faults plug in where they act: :class:`RadioFaults` draws each transmission's fate for the
radio decorator (:class:`~circumnav.world.radio.faulty.FaultyRadio`), :class:`CrashSchedule`
puts the crashes on the scheduler as world events, and link faults are a transport decorator
(:class:`~circumnav.protocol.faults.FaultyTransport`) on both sides of the wire. The rules of the
world (:mod:`circumnav.world.core`) have no fault branches.

:class:`FaultPlan` is the whole plan of a run (it also carries the parts other processes carry
out: link faults in the agents' transports, killing an agent process). It is plain data; the
command line and scenario files are parsed into it by :mod:`circumnav.deploy.faults`.

:class:`RadioFaults` decides the fate of each robot-to-robot transmission. It draws from a
generator derived from the run seed, a fixed number of draws per transmission, in the order the
oracle applies ``Send`` actions -- which the virtual clock fixes -- so a virtual-clock run with
radio faults is as deterministic as one without.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from circumnav.protocol import messages as m
from circumnav.protocol.faults import STREAM_RADIO, fault_rng

if TYPE_CHECKING:
    from circumnav.world.clock.scheduler import Scheduler
    from circumnav.world.core import WorldCore

DelayDistribution = Literal["exponential", "uniform", "fixed"]
DISTRIBUTIONS: tuple[str, ...] = ("exponential", "uniform", "fixed")


@dataclass(frozen=True)
class FaultPlan:
    """Every fault of a run. All probabilities are in [0, 1]; times are virtual seconds except
    ``kill``'s, which are wall seconds after the agent processes started."""

    #: Robot-to-robot radio (applied by the oracle's relay).
    radio_loss: float = 0.0
    radio_duplicate: float = 0.0
    #: Mean extra latency of a delayed message, and how likely a message is delayed.
    radio_delay: float = 0.0
    delay_probability: float = 1.0
    delay_distribution: DelayDistribution = "exponential"
    #: Probability that the messages a wait returns (two or more) come in a shuffled order.
    radio_reorder: float = 0.0
    #: Robot <-> oracle link (applied in the transports, on both sides).
    link_loss: float = 0.0
    link_duplicate: float = 0.0
    #: (robot, virtual time): the oracle takes the robot out at that time.
    crashes: tuple[tuple[int, float], ...] = ()
    #: (agent process index, wall seconds): the launcher SIGKILLs that process.
    kill: tuple[tuple[int, float], ...] = ()
    #: Seed of the fault generators; ``None``: the run seed.
    seed: int | None = None
    #: Robot-side retransmission timeout (wall s) under link faults; ``None``: the default.
    retransmit: float | None = field(default=None)

    @property
    def radio_active(self) -> bool:
        """True if the radio misbehaves at all."""
        return bool(
            self.radio_loss
            or self.radio_duplicate
            or (self.radio_delay and self.delay_probability)
            or self.radio_reorder
        )

    @property
    def link_active(self) -> bool:
        """True if the robot <-> oracle link loses or duplicates messages."""
        return bool(self.link_loss or self.link_duplicate)

    @property
    def active(self) -> bool:
        """True if the plan injects any fault."""
        return self.radio_active or self.link_active or bool(self.crashes or self.kill)

    def seed_for(self, run_seed: int) -> int:
        """The seed the fault generators derive from."""
        return run_seed if self.seed is None else self.seed

    def as_dict(self) -> dict[str, Any]:
        """The YAML/JSON view, in the keys a scenario's ``faults:`` mapping uses."""
        d = asdict(self)
        d["crash"] = [{"robot": r, "at": t} for r, t in self.crashes]
        d["kill_process"] = [{"process": p, "after_wall": t} for p, t in self.kill]
        del d["crashes"], d["kill"]
        return d


@dataclass
class RadioCounts:
    """What the faulty radio did, for ``metrics.json``."""

    transmissions: int = 0
    delivered: int = 0
    lost: int = 0
    duplicated: int = 0
    delayed: int = 0
    #: Delayed messages whose addressee had left the rendezvous when they arrived (dropped).
    late: int = 0
    reordered: int = 0

    @property
    def dropped(self) -> int:
        """Transmissions that never reached their addressee."""
        return self.lost + self.late


class RadioFaults:
    """The fate of each transmission (one message to one addressee) under a :class:`FaultPlan`."""

    def __init__(self, plan: FaultPlan, run_seed: int):
        self.plan = plan
        self._rng = fault_rng(plan.seed_for(run_seed), STREAM_RADIO)
        self.counts = RadioCounts()

    def _delay(self, u_when: float, u_size: float) -> float:
        p = self.plan
        if not p.radio_delay or u_when >= p.delay_probability:
            return 0.0
        if p.delay_distribution == "fixed":
            return p.radio_delay
        if p.delay_distribution == "uniform":
            return 2.0 * p.radio_delay * u_size
        return -p.radio_delay * math.log1p(-u_size)  # exponential, by inverse transform

    def fates(self) -> list[float]:
        """Delays (virtual s, 0 = at once) of the copies that reach the addressee; [] if lost.

        Always six draws, so one transmission's fate never shifts the draws of the next.
        """
        u = self._rng.random(6)
        p = self.plan
        c = self.counts
        c.transmissions += 1
        if u[0] < p.radio_loss:
            c.lost += 1
            return []
        copies = [self._delay(float(u[1]), float(u[2]))]
        if u[3] < p.radio_duplicate:
            c.duplicated += 1
            copies.append(self._delay(float(u[4]), float(u[5])))
        c.delayed += sum(1 for d in copies if d > 0)
        return copies

    def reorder(self, inbox: list[m.Delivered]) -> list[m.Delivered]:
        """``inbox`` as a wait returns it: shuffled with probability ``radio_reorder``."""
        if len(inbox) < 2 or not self.plan.radio_reorder:
            return inbox
        u = float(self._rng.random())
        order = self._rng.permutation(len(inbox))
        if u >= self.plan.radio_reorder or list(order) == list(range(len(inbox))):
            return inbox
        self.counts.reordered += 1
        return [inbox[int(i)] for i in order]

    def as_dict(self) -> dict[str, int]:
        """Counts for ``metrics.json``."""
        d = asdict(self.counts)
        d["dropped"] = self.counts.dropped
        return d


class CrashSchedule:
    """The fault plan's crashes, as world events: at its time a robot drops out of the run.

    A crash takes the robot out and answers its pending command with a refusal, so that its
    process learns it is out of the run; the refusal is the event's reply.
    """

    def __init__(self, plan: FaultPlan, core: WorldCore, scheduler: Scheduler):
        self._core = core
        #: (robot, virtual time) of every crash carried out.
        self.done: list[tuple[int, float]] = []
        for rid, at in plan.crashes:
            if rid in core.robots:
                scheduler.at(at, self._crasher(rid))

    def _crasher(self, rid: int) -> Callable[[float], list[m.Reply]]:
        def crash(due: float) -> list[m.Reply]:
            core = self._core
            robot = core.robots[rid]
            if not robot.live:
                return []
            pending = robot.pending
            when = max(due, robot.local_time)
            core.report_fault(rid, {"fault": "crash", "robot": rid, "at": due}, when)
            self.done.append((rid, when))
            core.crash(rid, when)
            robot.local_time = when
            if pending is None:
                return []
            refusal = m.Refused("crashed", f"robot {rid} crashed at {due:g}")
            return [m.Reply(rid, pending.seq, when, refusal)]

        return crash

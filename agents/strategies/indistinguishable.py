"""Exploration of indistinguishable obstacles (Sec 4, Algorithm 1): a depth-first schedule.

Without colours a robot cannot tell whether two bitangents lead to the same obstacle, so it
travels them all. Each robot keeps its own tree as a stack of :class:`Frame` -- one per obstacle on
the way from the root to where it stands -- and in each frame its *schedule*: the bitangents of
that obstacle it was given (Sec 4.2). At an obstacle:

1. the team's lowest id is the scout (Algorithm 1, lines 1-3): it places its starting marker and
   circumnavigates, recording every bitangent ``(offset from the arrival vertex, rank)`` in
   ``N_c``, the arrival bitangent excluded;
2. case 2 (Sec 4.3): if it sees a generic marker, or a starting marker of a lower id, the obstacle
   is (being) explored by someone else: it says so, and every robot of the team that still has
   unexplored bitangents travels back over the arrival bitangent and goes on with its schedule;
   the others stop there (lines 4-10; ``return_when_needed: false`` returns always);
3. case 1: it picks its marker up, leaves a generic marker, and tells the team ``N_c``; the
   bitangents are spread over the team (:func:`~assignment.distribute`, Sec 4.4, lines 14-19) and
   subteams never merge again.

Schedules are worked through depth first, each obstacle's bitangents in detection order (one walk
round the obstacle); a robot climbs back over the arrival bitangent when its schedule at a node is
done, so each tree edge is travelled at most twice (Sec 4.5, Fig 4). A robot whose whole stack is
empty has nothing to do anywhere and turns off where it is. See ``docs/algorithms.md``.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import share
from circumnav.agents.strategies.assignment import distribute
from circumnav.agents.strategies.options import Options
from circumnav.agents.strategies.registry import StrategyConfig, register_strategy
from circumnav.agents.strategies.rendezvous import ack, hear, muster, sent_by, tell, tell_acked
from circumnav.agents.strategies.scout import circumnavigate
from circumnav.agents.strategies.walk import follow, travel
from circumnav.protocol.messages import MarkerView

log = logging.getLogger(__name__)

Bitangent = tuple[int, int]  # (vertex offset from the arrival vertex, angular rank)


@dataclass
class Frame:
    """One obstacle on the robot's way down the tree (a node of its own tree, Sec 4.2).

    ``back`` is the rank at the arrival vertex leading to the parent (``None`` at the root),
    ``offset`` the vertex the robot stands on, ``teams`` who travels each scheduled bitangent.
    """

    size: int
    schedule: deque[Bitangent]
    teams: dict[Bitangent, list[int]] = field(default_factory=dict)
    offset: int = 0
    back: int | None = None


class Outcome:
    """Case 2 of Sec 4.3: the obstacle is someone else's."""


ABANDONED = Outcome()


class Scheduler:
    """One robot's state for the indistinguishable strategy."""

    def __init__(self, robot: Robot, config: StrategyConfig):
        self.robot = robot
        self.me = robot.id
        self.floor = config.patience_floor
        # Fault tolerance (docs/algorithms.md, "Faults"): on from the start when the run expects
        # faults, else from this robot's first timeout (StrategyConfig).
        self.ft = config.tolerant_from_start
        self.longest = 0.0  # the longest circumnavigation this robot has seen (virtual s)
        # Robots known to have crashed: team mates given up on, owners of starting markers that
        # stayed put. Their starting markers are no reason to abandon an obstacle.
        self.dead: set[int] = set()
        options = Options.parse(config.params)
        self.limit = options.max_circuit
        # Algorithm 1, line 5: after case 2, go back only when there is something left to do.
        self.return_when_needed = options.return_when_needed
        self.frames: list[Frame] = []
        self.travels = 0  # bitangents travelled: equal for all members of a team (the token)

    def alarm(self, markers: Iterable[MarkerView]) -> bool:
        """Sec 4.3 case 2: a generic marker, or a starting marker of a lower id than ours."""
        return any(
            m.kind == "generic"
            or (m.kind == "start" and m.owner < self.me and m.owner not in self.dead)
            for m in markers
        )

    def hold(self) -> float:
        """Fault tolerance: how long a scout waits at a lower id's starting marker for its owner
        to come round (``wait_timeout``, at least the longest circumnavigation seen)."""
        assert self.floor is not None
        return max(self.floor, self.longest)

    def patience(self) -> float | None:
        """How long the team waits for its scout: room for a circumnavigation and a hold."""
        if self.floor is None:
            return None
        return 3.0 * self.floor + 3.0 * self.longest

    async def confirm(self, markers: list[MarkerView]) -> bool:
        """Fault tolerance: is the alarm real? A generic marker is. For a lower id's starting
        marker, wait here for its owner to come round: it then leaves a generic marker (explored,
        case 2) or picks its marker up (it abandoned for someone else's sake, case 2). A marker
        still lying after :meth:`hold` belongs to a crashed robot: not a reason to abandon."""
        if any(m.kind == "generic" for m in markers):
            return True
        owners = {m.owner for m in markers if m.kind == "start" and m.owner < self.me}
        owners -= self.dead
        start = self.robot.time
        hold = self.hold()
        while owners:
            left = start + hold - self.robot.time
            if left <= 0:
                break
            await self.robot.wait(min(left, hold / 10))  # messages here are not for a scout
            obs = await self.robot.observe()
            if any(m.kind == "generic" for m in obs.markers):
                return True
            lying = {m.owner for m in obs.markers if m.kind == "start"}
            if owners - lying:
                return True
        log.warning("robot %d: starting markers of %s stay put; exploring", self.me, sorted(owners))
        self.dead |= owners
        return False

    async def run(self, team: list[int]) -> None:
        back: int | None = None
        while True:
            outcome = await self.explore(team, back)
            if isinstance(outcome, Frame):
                self.frames.append(outcome)
            elif self.return_when_needed and not self._work_left():
                return  # lines 8-9: nothing left to explore, stop here
            elif not await self._return(back):
                return
            nxt = await self._next()
            if nxt is None:
                return
            team, back = nxt

    # ---- one obstacle --------------------------------------------------------------------------

    async def explore(self, team: list[int], back: int | None) -> Frame | Outcome:
        """Algorithm 1, lines 1-13, for this robot: its frame at the obstacle, or abandoned."""
        team = sorted(team)
        while True:
            scout = team[0]
            if scout == self.me:
                report = await self._scout(team, back)
            else:
                token = self.travels

                def from_scout(
                    sender: int, msg: share.Message, scout: int = scout, token: int = token
                ) -> bool:
                    return (
                        sender == scout
                        and isinstance(msg, share.NodeReport | share.Abandon)
                        and msg.travels == token
                    )

                started = self.robot.time
                got = await hear(self.robot, from_scout, self.patience(), sent_by(scout))
                if got is None:
                    log.warning("robot %d: scout %d did not report; carrying on", self.me, scout)
                    if not self.ft:
                        log.warning("robot %d: fault-tolerant from now on", self.me)
                    self.ft = True  # a fault happened: tolerate faults from now on
                    self.dead.add(scout)
                    team = team[1:]
                    continue
                if isinstance(got, share.NodeReport):
                    self.longest = max(self.longest, self.robot.time - started)
                if self.ft:
                    kind = share.NODE if isinstance(got, share.NodeReport) else share.ABANDON
                    await ack(self.robot, scout, kind, 0, token)
                report = got if isinstance(got, share.NodeReport) else None
            if report is None:
                return ABANDONED
            return self._frame(team, report, back)

    async def _scout(self, team: list[int], back: int | None) -> share.NodeReport | None:
        others = [r for r in team if r != self.me]
        obs = self.robot.observation or await self.robot.observe()
        report: share.NodeReport | None = None
        confirm = self.confirm if self.ft else None
        alarmed = self.alarm(obs.markers)
        if alarmed and confirm is not None:
            alarmed = await confirm(list(obs.markers))
        if not alarmed:
            started = self.robot.time
            circuit = await circumnavigate(self.robot, self.alarm, self.limit, confirm)
            self.longest = max(self.longest, self.robot.time - started)
            if not circuit.complete:
                raise ActionRefused("lost", "the starting marker disappeared")
            if not circuit.alarmed:
                await self.robot.place_marker("generic")
                items = [
                    (offset, view.rank)
                    for offset, views in enumerate(circuit.views)
                    for view in views
                    if not (offset == 0 and view.rank == back)
                ]
                report = share.NodeReport(self.travels, circuit.size, items)
        if others:
            msg: share.Message = report if report is not None else share.Abandon(self.travels)
            if self.ft:
                token = (share.NODE if report is not None else share.ABANDON, 0, self.travels)

                def acked(_sender: int, m: share.Message) -> bool:
                    return isinstance(m, share.Ack) and (m.kind, m.round, m.travels) == token

                await tell_acked(self.robot, share.encode(msg), others, acked)
            else:
                await tell(self.robot, share.encode(msg), others)
        return report

    def _frame(self, team: list[int], report: share.NodeReport, back: int | None) -> Frame:
        split = distribute(team, report.bitangents)
        mine = split.get(self.me, [])
        teams = {b: [r for r in team if b in split[r]] for b in mine}
        return Frame(report.size, deque(mine), teams, 0, back)

    # ---- moving on the tree ----------------------------------------------------------------------

    def _work_left(self) -> bool:
        """Algorithm 1, line 5: this robot still has unexplored bitangents in its schedule."""
        return any(f.schedule for f in self.frames)

    async def _return(self, back: int | None) -> bool:
        """Travel back over the arrival bitangent to the parent (case 2); False if impossible."""
        if back is None or not self.frames:
            return False
        obs = await travel(self.robot, back)
        if obs is None:
            return False
        self.travels += 1
        return True

    async def _next(self) -> tuple[list[int], int | None] | None:
        """Travel the next bitangent of the schedule, climbing as needed; the team and way back."""
        while self.frames:
            f = self.frames[-1]
            while f.schedule:
                q, j = f.schedule.popleft()
                await follow(self.robot, (q - f.offset) % f.size)
                f.offset = q
                obs = await travel(self.robot, j)
                if obs is None:
                    continue
                self.travels += 1
                if obs.arrival_rank is None:
                    log.error("robot %d: no way back from here; stopping", self.me)
                    return None
                return f.teams.get((q, j), [self.me]), obs.arrival_rank
            if not any(fr.schedule for fr in self.frames):
                return None  # nothing left anywhere: turn off here (Sec 4.3, case 2's end)
            await follow(self.robot, (f.size - f.offset) % f.size)
            if f.back is None or await travel(self.robot, f.back) is None:
                return None
            self.travels += 1
            self.frames.pop()
        return None


@register_strategy("indistinguishable")
async def indistinguishable(
    robot: Robot, config: StrategyConfig, team: list[int] | None = None
) -> None:
    """Sec 4, Algorithm 1: explore an environment whose obstacles cannot be told apart.

    ``team`` is the team at the start vertex when the caller has already mustered it.
    """
    try:
        if team is None:
            team = await muster(robot)
        await Scheduler(robot, config).run(team)
    except ActionRefused as exc:
        log.error("robot %d: stopped: %s", robot.id, exc)
    if not robot.finished:
        await robot.finish()

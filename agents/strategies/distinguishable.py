"""Exploration of distinguishable obstacles (Sec 3): scout, share, split, and backtrack.

Every robot runs this same program; a team is a set of robots standing on one vertex that moved
together since they were formed. At each obstacle:

1. the team's lowest id is the scout (Sec 3.2): it circumnavigates with its starting marker and
   pushes every obstacle it sees for the first time onto its stack ``D_i`` (:mod:`stack`), with the
   route to it counted from the team's vertex (:mod:`route`); the others wait on that vertex;
2. the scout picks its marker up, splits the team over the unexplored obstacles (Sec 3.3,
   :mod:`assignment`), marks the chosen ones as assigned and tells the team (:mod:`share`) -- its
   stack and the split are the team's common knowledge from then on;
3. each new team walks its route to its obstacle and starts again.

With backtracking height ``h > 0`` (Sec 3.5) a team that has explored an obstacle at depth ``h`` of
the current round (or has nothing left to explore) walks back to the round's root and waits there
for every robot that left it with it; they merge their stacks and a new round starts. The round's
root is the start vertex (``gather: root``, the default), or with ``gather: subtree`` the deepest
node all of the round's targets hang from. A scout shares its stack with its team and, by
default (``share_met``), with every robot of another team on its vertex (Sec 3.2). A robot
finishes when it knows of no unexplored obstacle. See ``docs/algorithms.md`` and
:mod:`.options`.
"""

from __future__ import annotations

import logging

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import share
from circumnav.agents.strategies.assignment import select_targets, split_evenly, team_of
from circumnav.agents.strategies.options import Options
from circumnav.agents.strategies.registry import StrategyConfig, register_strategy
from circumnav.agents.strategies.rendezvous import (
    Accept,
    Want,
    ack,
    hear,
    listen,
    muster,
    sent_by,
    tell,
    tell_acked,
)
from circumnav.agents.strategies.route import (
    ROOT,
    Node,
    NodeId,
    RouteError,
    Travel,
    common_ancestor,
    plan,
)
from circumnav.agents.strategies.scout import Circuit, circumnavigate
from circumnav.agents.strategies.stack import Stack
from circumnav.agents.strategies.walk import Blocked, Position, execute
from circumnav.protocol.messages import Observation

log = logging.getLogger(__name__)

#: A gathering waits for the group at least this many times as long as the round has lasted
#: (see :meth:`Explorer.gathering_patience`; measured in docs/algorithms.md, "Waiting").
GATHER_FACTOR = 4.0
#: A robot whose way back to the gathering is refused (a jammed disc) tries it again this many
#: times from where it got to.
GATHER_RETRIES = 2


class Explorer:
    """One robot's state for the distinguishable strategy."""

    def __init__(self, robot: Robot, config: StrategyConfig, team: list[int], colour: int):
        self.robot = robot
        self.me = robot.id
        self.h = max(0, int(config.backtrack))
        self.floor = config.patience_floor
        self.adaptive = config.adaptive
        # Fault tolerance (docs/algorithms.md, "Faults"): acked shares, a gathering also at
        # h = 0, a new leader when the leader never comes. On from the start when the run
        # expects faults, else from this robot's first timeout (StrategyConfig).
        self.ft = config.tolerant_from_start
        self.longest = 0.0  # the longest circumnavigation this robot has seen (virtual s)
        options = Options.parse(config.params)
        self.limit = options.max_circuit
        # Sec 3.5's two readings (options.py): gather at the start, or at the round's own root.
        self.subtree = options.gather == "subtree"
        # Sec 3.2: a scout shares D_i with every robot on its vertex, not only its team.
        self.share_met = options.share_met
        self.stack = Stack.rooted(colour)
        # Sec 3.5: what the group knew when the round began; arrivals say only what is new.
        self.base = self.stack.snapshot()
        self.pos = Position(ROOT, 0)
        # Sec 3.5: the robots that left the root with this one, who it waits for at the gathering.
        self.group = sorted(team)
        # Where this round's group gathers: the start, or with ``gather: subtree`` the deepest
        # node all of the round's targets hang from.
        self.round_root: NodeId = ROOT
        self.team = self.group
        self.round = 0
        self.travels = 0  # bitangents travelled this round: the team's shared token
        self.depth = 0  # depth of the current node in this round's tree
        self.round_started = 0.0  # when this round left the root (virtual s)
        self.arrived = 0.0  # when this robot last reached a gathering (virtual s)
        self._serial = 0

    # ---- the main loop -----------------------------------------------------------------------

    def patience(self) -> float | None:
        """How long to wait for a team mate: the floor (``StrategyConfig.patience_floor``), but
        at least twice the longest circumnavigation this robot has seen (a scout on a big
        obstacle is slow, not dead)."""
        if self.floor is None:
            return None
        return max(self.floor, 2.0 * self.longest)

    def gathering_patience(self, since: float) -> float | None:
        """How long to wait at the gathering, counted from ``since`` (the last arrival heard, or
        this robot's own): :meth:`patience`, but at least ``GATHER_FACTOR`` times as long as the
        round had lasted by then (with the adaptive default only: a number given is the rule
        as it was). Team mates of a round come back after trips of their own (down to depth h
        and back), not after a circumnavigation: one that has been away for a long time is on a
        long trip, not dead."""
        patience = self.patience()
        if patience is None or not self.adaptive:
            return patience
        return max(patience, GATHER_FACTOR * (since - self.round_started))

    def timed_out(self) -> None:
        """A wait for a team mate ran out: a fault happened, so tolerate faults from now on."""
        if not self.ft:
            log.warning("robot %d: a team mate is missing; fault-tolerant from now on", self.me)
        self.ft = True

    async def run(self) -> None:
        team = self.group
        while True:
            self.team = team  # who this robot moves with (they gather together, Sec 3.5)
            assignment = await self.explore(team)
            target = assignment.get(self.me)
            if target is None:
                if self.h == 0 and not self.ft:
                    break
                regrouped = await self._regroup()
                if regrouped is None:
                    break
                target, team = regrouped
            else:
                team = team_of(assignment, target)
            if not await self._reach(target):
                # The way there is blocked (a disc that made no progress, several times): go
                # back and gather instead of stopping, so the group does not wait out its
                # patience for this robot, and the obstacle is assigned again there (the
                # leader clears the assigned marks, Sec 3.5).
                if not self.ft:
                    log.warning("robot %d: fault-tolerant from now on", self.me)
                self.ft = True
                self.team = [self.me]
                regrouped = await self._regroup()
                if regrouped is None:
                    break
                target, team = regrouped
                if not await self._reach(target):
                    raise RouteError(f"cannot reach {target} again")
            self.depth += 1
        log.debug("robot %d: nothing left to explore", self.me)

    async def _regroup(self) -> tuple[NodeId, list[int]] | None:
        """Gather (Sec 3.5) and take this robot's next target and team from the new split;
        ``None`` if it was given none."""
        assignment = await self.gather()
        target = assignment.get(self.me)
        if target is None:
            return None
        return target, team_of(assignment, target)

    # ---- one obstacle --------------------------------------------------------------------------

    async def explore(self, team: list[int]) -> share.Assignment:
        """Explore the current obstacle with ``team``; the split the scout decided."""
        team = sorted(team)
        while True:
            scout = team[0]
            if scout == self.me:
                return await self._scout(team)
            token = (self.round, self.travels)

            def from_scout(
                sender: int, msg: share.Message, scout: int = scout, token: tuple[int, int] = token
            ) -> bool:
                return (
                    sender == scout
                    and isinstance(msg, share.Explored)
                    and (msg.round, msg.travels) == token
                )

            started = self.robot.time
            msg = await self._hear_scout(team, from_scout, sent_by(scout))
            if isinstance(msg, share.Explored):
                self.longest = max(self.longest, self.robot.time - started)
                if self.ft:
                    await ack(self.robot, scout, share.EXPLORED, *token)
                self.stack.merge(msg.stack)
                members = set(team)
                return {r: t for r, t in msg.assignment.items() if r in members}
            # The scout did not come back in time: carry on without it, the next id scouts.
            log.warning("robot %d: scout %d did not report; carrying on without it", self.me, scout)
            self.timed_out()
            team = team[1:]

    async def _hear_scout(
        self, team: list[int], from_scout: Accept, want: Want
    ) -> share.Message | None:
        """The scout's report (``hear``); with ``share_met`` the reports of other teams' scouts
        heard meanwhile on this vertex are merged into our stack (Sec 3.2) and the wait goes on."""
        if not self.share_met:
            return await hear(self.robot, from_scout, self.patience(), want)
        members = set(team)

        def foreign(sender: int, msg: share.Message) -> bool:
            if sender not in members and isinstance(msg, share.Explored):
                self.stack.merge(msg.stack)
            return from_scout(sender, msg)

        return await hear(self.robot, foreign, self.patience())

    async def _scout(self, team: list[int]) -> share.Assignment:
        obs = self.robot.observation or await self.robot.observe()
        colour = self._here_colour(obs)
        started = self.robot.time
        circuit = await circumnavigate(self.robot, limit=self.limit)
        self.longest = max(self.longest, self.robot.time - started)
        self._record(circuit, colour)
        assignment = self._split(team)
        others = [r for r in team if r != self.me]
        msg = share.Explored(self.round, self.travels, self.stack, assignment)
        if others:
            await self._say(msg, others, (share.EXPLORED, self.round, self.travels))
        if self.share_met:
            # Sec 3.2: "shares D_i with the rest of the robots located at the same obstacle" --
            # those of other teams standing on this vertex now hear it too (they merge it).
            obs = await self.robot.observe()
            met = sorted(set(obs.robots) - set(team))
            if met:
                await self.robot.send(share.encode(msg), to=met)
        return assignment

    async def _say(self, msg: share.Message, to: list[int], token: tuple[int, int, int]) -> None:
        """Tell ``to``; with fault tolerance, again until each has acknowledged (or left).

        ``token`` is the acknowledgement expected: (tag, round, travels)."""
        data = share.encode(msg)
        if not self.ft:
            await tell(self.robot, data, to)
            return

        def acked(_sender: int, m: share.Message) -> bool:
            return isinstance(m, share.Ack) and (m.kind, m.round, m.travels) == token

        await tell_acked(self.robot, data, to, acked)

    def _here_colour(self, obs: Observation) -> int:
        node = self.stack.nodes[self.pos.node]
        if obs.colour is not None and obs.colour != node.colour:
            # The route led elsewhere (it should not): explore what is really here.
            log.warning(
                "robot %d: expected obstacle %d, found %d", self.me, node.colour, obs.colour
            )
            node.colour = obs.colour
            if obs.colour not in self.stack.order:
                self.stack.order.append(obs.colour)
        return node.colour

    def _record(self, circuit: Circuit, colour: int) -> None:
        """Push the obstacles seen for the first time, each with its route (Sec 3.2)."""
        for offset, views in enumerate(circuit.views):
            for view in views:  # sorted by angle: only the first occurrence of an obstacle counts
                c = view.colour
                if c is None or c == colour or self.stack.knows(c):
                    continue
                self._serial += 1
                nid = (self.me + 1, self._serial)
                self.stack.push(Node(nid, self.pos.node, offset, view.rank, c))
        self.stack.mark_explored(self.pos.node, circuit.size)

    def _split(self, team: list[int]) -> share.Assignment:
        """Sec 3.3, or nothing when the round has reached the backtracking height (Sec 3.5)."""
        if self.h > 0 and self.depth >= self.h:
            return {}
        return self._assign(team, self.pos.node)

    def _assign(self, team: list[int], at: NodeId) -> share.Assignment:
        reachable: list[tuple[int, NodeId]] = []
        for c in self.stack.unexplored():
            nid = self.stack.node_for(c, at)
            if nid is not None:
                reachable.append((c, nid))
        chosen = select_targets(reachable, len(team))
        split = split_evenly(team, chosen)
        # Sec 3.3: before leaving, mark what the other teams will visit.
        self.stack.assigned.update(c for c, _ in split.values())
        return {r: nid for r, (_, nid) in split.items()}

    # ---- moving --------------------------------------------------------------------------------

    async def _reach(self, target: NodeId) -> bool:
        """:meth:`go_to`; false if the robot's body was blocked on the way every time it tried
        (it stays where the route got it, its position known)."""
        try:
            await self.go_to(target)
        except Blocked as exc:
            log.warning("robot %d: cannot reach %s: %s", self.me, target, exc)
            return False
        return True

    async def go_to(self, target: NodeId) -> None:
        """Walk the recorded route to ``target``, recording the way back on each new node."""
        steps = plan(self.stack.nodes, self.pos.node, self.pos.offset, target)
        entered = await execute(self.robot, steps, self.pos)
        self.travels += sum(isinstance(s, Travel) for s in steps)
        for nid, back in entered:
            node = self.stack.nodes[nid]
            if node.back < 0:
                node.back = back

    # ---- backtracking (Sec 3.5) ----------------------------------------------------------------

    async def gather(self) -> share.Assignment:
        """Return to the round's root, merge with everybody of the group, get the next split."""
        for attempt in range(1 + GATHER_RETRIES):
            try:
                await self.go_to(self.round_root)
                break
            except Blocked as exc:
                # Blocked on the way (discs): the robot is where the route got it; try the way
                # from there again rather than leave the group waiting for it.
                if attempt == GATHER_RETRIES:
                    raise
                log.warning("robot %d: way back blocked (%s), trying again", self.me, exc)
                if not self.ft:
                    log.warning("robot %d: fault-tolerant from now on", self.me)
                self.ft = True
        self.arrived = self.robot.time
        leader = self.group[0]
        others = [r for r in self.group if r != self.me]
        if others:
            # Only the leader uses an arrival; the leader's own wakes those already waiting, who
            # answer it. (Telling the whole group woke every waiting robot for every arrival:
            # n^2/2 deliveries of a stack, most of them to robots still away and so dropped.)
            to = others if leader == self.me else [leader]
            await self.robot.send(share.encode(self._arrival()), to=to)
        if leader == self.me:
            return await self._lead(others)
        # With fault tolerance any lower id of the group may have taken the lead (see below).
        lower = {r for r in self.group if r < self.me}
        gone: set[int] = set()
        # The patience counts the round up to this robot's arrival, never up to now: each wait
        # that ran out made the next one GATHER_FACTOR times longer (disc teams on random:16
        # waited 1.65 million virtual s after 2,065 s of work), and so did each word of a leader
        # still hearing its group (50 discs on grid:81: 3.2 million). A word restarts the wait.
        patience = self.gathering_patience(self.arrived)
        poll: float | None = None  # once the leader was seen waiting: how often to look again
        while True:
            # Only the leader's messages matter here: the others' arrivals are not even decoded.
            want = (lambda s, _d: s in lower) if self.ft else sent_by(leader)
            batch = await listen(self.robot, patience if poll is None else poll, want)
            if batch is None:
                obs = await self.robot.observe()
                disc = getattr(self.robot, "body", None) is not None  # (scripted test robots)
                if disc and leader in obs.robots and leader not in gone:
                    # The leader stands here: it is alive, and still waiting for someone away
                    # (who may have stopped; it waits longer, counting from the last arrival).
                    # Tell it again that we are here (the arrival may have been lost) and wait
                    # on, looking again every eighth of our patience. Taking the lead from it
                    # split the group in two, each leader waiting for the other half
                    # (docs/algorithms.md, "Faults"). Discs only: point robots keep the rule
                    # their pinned runs were recorded with.
                    mine = self.patience()
                    assert mine is not None  # the wait had a timeout
                    poll = mine / 8
                    await self.robot.send(share.encode(self._arrival()), to=[leader])
                    continue
                # The leader has crashed (or is very late): the lowest id here takes the lead.
                self.timed_out()
                gone.add(leader)
                here = sorted(
                    {self.me, *(r for r in self.group if r in obs.robots and r not in gone)}
                )
                log.warning("robot %d: leader %d did not come; %d leads", self.me, leader, here[0])
                leader = here[0]
                if leader == self.me:
                    if len(here) > 1:
                        await self.robot.send(share.encode(self._arrival()), to=here[1:])
                    return await self._lead(here[1:])
                continue
            for sender, msg in batch:
                if sender != leader and not (self.ft and sender in lower):
                    continue
                if isinstance(msg, share.Arrive) and msg.round == self.round:
                    # The leader came after us and did not hear our arrival: tell it again.
                    leader = sender
                    reply = self._arrival(own=msg.same == share.TELL_OWN)
                    await self.robot.send(share.encode(reply), to=[leader])
                elif isinstance(msg, share.Go) and msg.round == self.round:
                    if self.ft:
                        await ack(self.robot, sender, share.GO, self.round, 0)
                    if self.me not in msg.group:
                        return await self._lead([])
                    self.stack = msg.stack
                    self._new_round(sorted(msg.group), msg.assignment)
                    self.base = self.stack.snapshot()
                    return msg.assignment

    async def _lead(self, expected: list[int]) -> share.Assignment:
        here = [self.me]
        # Merged summaries: team mates who came back together say "same as" their lowest; the
        # deltas heard (and our own) by digest, and who referred to one not heard.
        known = {share.digest(self.stack.since(self.base))}
        referred: dict[int, int] = {}
        await self._hear_group(set(expected), here, known, referred)
        ask = sorted(r for r, d in referred.items() if d not in known)
        if ask:
            log.info("robot %d: asking %s for their own news", self.me, ask)
            call = share.Arrive(self.round, Stack(), share.TELL_OWN)
            await self.robot.send(share.encode(call), to=ask)
            await self._hear_group(set(ask), [], known, {})
        # Everything assigned in the last round was explored by the robots now here, or by one
        # that is missing: in both cases it is safe (complete) to assign it afresh -- and a robot
        # missing because it crashed has its obstacles taken over here.
        self.stack.assigned.clear()
        self.stack.prune(self.round_root)
        old_round = self.round
        assignment = self._assign(sorted(here), self.round_root)
        self._new_round(sorted(here), assignment)
        self.base = self.stack.snapshot()  # what the Go below tells the group
        if len(self.group) > 1:
            go = share.Go(old_round, self.stack, assignment, self.group)
            to = [r for r in self.group if r != self.me]
            if self.ft:
                await self._say(go, to, (share.GO, old_round, 0))
            else:
                await self.robot.send(share.encode(go), to=to)
        return assignment

    async def _hear_group(
        self, pending: set[int], here: list[int], known: set[int], referred: dict[int, int]
    ) -> None:
        """Hear the arrivals of ``pending`` (merging each delta), until all came or patience
        ran out; add them to ``here``."""
        last = self.robot.time  # the last arrival heard (fault tolerance: the wait counts from it)
        # The round's length for the patience: up to the latest arrival (this robot's own, then
        # each one heard), not up to when this robot took the lead after waiting for another.
        trip = self.arrived
        while pending:
            if self.ft:
                patience = self.gathering_patience(trip)
                assert patience is not None
                remaining = last + patience - self.robot.time
                if remaining <= 0:
                    batch = None
                else:
                    batch = await listen(
                        self.robot, min(remaining, patience / 8), lambda s, _: s in pending
                    )
                    if batch is None:
                        # Ask again those of the group who stand here unheard: their arrival,
                        # or our call that they answer, was lost.
                        obs = await self.robot.observe()
                        ask = sorted(pending & set(obs.robots))
                        if ask:
                            await self.robot.send(share.encode(self._arrival()), to=ask)
                        continue
            else:
                # Up to the last arrival heard, not restarted by any other word: members that
                # wait on, seeing the leader here, say their arrival again now and then, and
                # restarting at each of those the leader never stopped waiting.
                wait = self.gathering_patience(trip)
                if wait is not None:
                    wait = max(0.0, last + wait - self.robot.time)
                batch = await listen(self.robot, wait, lambda s, _: s in pending)
            if batch is None:
                log.warning("robot %d: %s did not come back to the root", self.me, sorted(pending))
                self.timed_out()
                break
            for sender, msg in batch:
                if isinstance(msg, share.Arrive) and msg.round == self.round and sender in pending:
                    if msg.same < 0:
                        self.stack.merge(msg.stack)
                        known.add(share.digest(msg.stack))
                    else:
                        referred[sender] = msg.digest
                    pending.discard(sender)
                    here.append(sender)
                    last = trip = self.robot.time

    def _arrival(self, *, own: bool = False) -> share.Arrive:
        """This robot's arrival at the gathering: what it learnt since the round began.

        A team that comes back together learnt the same (its members merged the same reports):
        only the lowest of them present tells it, the others refer to it (a merged summary),
        unless ``own`` is asked for or faults are tolerated (a referred-to robot may be gone)."""
        delta = self.stack.since(self.base)
        if not own and not self.ft:
            obs = self.robot.observation
            present = set(obs.robots) if obs is not None else set()
            speaker = min(r for r in self.team if r == self.me or r in present)
            if speaker != self.me:
                return share.Arrive(self.round, Stack(), speaker, share.digest(delta))
        return share.Arrive(self.round, delta)

    def _new_round(self, group: list[int], assignment: share.Assignment) -> None:
        self.group = group
        self.round_started = self.robot.time
        self.round += 1
        self.travels = 0
        self.depth = 0
        if self.subtree and assignment:
            # The deepest node every new target hangs from: the new root (Sec 3.5, "subtree").
            parents = {self.stack.nodes[t].parent or t for t in assignment.values()}
            self.round_root = common_ancestor(self.stack.nodes, parents)


@register_strategy("distinguishable")
async def distinguishable(robot: Robot, config: StrategyConfig) -> None:
    """Sec 3: explore an environment whose obstacles can be told apart (colours)."""
    team = await muster(robot)
    obs = robot.observation or await robot.observe()
    if obs.colour is None:
        # Nothing to tell obstacles apart: Sec 4's strategy needs no colours at all.
        from circumnav.agents.strategies.indistinguishable import indistinguishable

        log.info("robot %d: obstacles are not distinguishable, using Sec 4", robot.id)
        await indistinguishable(robot, config, team)
        return
    try:
        await Explorer(robot, config, team, obs.colour).run()
    except (RouteError, ActionRefused) as exc:
        log.error("robot %d: stopped: %s", robot.id, exc)
    if not robot.finished:
        await robot.finish()

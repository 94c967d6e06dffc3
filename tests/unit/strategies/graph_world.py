"""A test-only fake world: an abstract graph of obstacles and an in-memory oracle over it.

Obstacles are cycles of vertices (counter-clockwise order); bitangents are undirected edges
between vertices, listed at each endpoint in "angular" order (the order they were added). There is
no geometry: only the visibility structure the strategies can sense. The oracle runs the robots
as asyncio tasks on a deterministic virtual clock: it always serves the earliest pending event,
ties broken by robot id, once every robot is blocked on a request (the mock-clock barrier).

It records what the tests check: who circumnavigated which obstacle with which team, every
directed bitangent each robot travelled, every message and its size.
"""

from __future__ import annotations

import asyncio
import heapq
import math
import random
from collections import defaultdict
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.registry import StrategyConfig
from circumnav.protocol import messages as m

Vertex = tuple[int, int]  # (obstacle, index)
StrategyFn = Callable[[Robot, StrategyConfig], Awaitable[None]]


class GraphWorld:
    """Obstacles of ``sizes[i]`` vertices; ``edges`` are bitangents between two vertices."""

    def __init__(
        self,
        sizes: Sequence[int],
        edges: Sequence[tuple[Vertex, Vertex]],
        *,
        colours: Sequence[int] | None = None,
        distinguishable: bool = True,
        start: Vertex = (0, 0),
        edge_length: float = 1.0,
        bitangent_length: float = 2.0,
    ):
        self.sizes = list(sizes)
        self.colours = list(colours) if colours is not None else [i + 1 for i in range(len(sizes))]
        self.distinguishable = distinguishable
        self.start = start
        self.edge_length = edge_length
        self.bitangent_length = bitangent_length
        self.at: dict[Vertex, list[Vertex]] = defaultdict(list)
        for a, b in edges:
            assert a != b and b not in self.at[a], (a, b)
            self.at[a].append(b)
            self.at[b].append(a)

    def next_vertex(self, v: Vertex) -> Vertex:
        return (v[0], (v[1] + 1) % self.sizes[v[0]])

    def colour(self, obstacle: int) -> int | None:
        return self.colours[obstacle] if self.distinguishable else None

    def reachable(self) -> set[int]:
        """Obstacles connected to the start obstacle by bitangents."""
        seen = {self.start[0]}
        todo = [self.start[0]]
        while todo:
            o = todo.pop()
            for i in range(self.sizes[o]):
                for t in self.at[(o, i)]:
                    if t[0] not in seen:
                        seen.add(t[0])
                        todo.append(t[0])
        return seen


def random_world(rng: random.Random, obstacles: int, *, distinguishable: bool = True) -> GraphWorld:
    """A connected random graph world, with the odd self-bitangent (non-convex obstacles)."""
    sizes = [rng.randint(3, 7) for _ in range(obstacles)]
    edges: set[tuple[Vertex, Vertex]] = set()

    def add(a: Vertex, b: Vertex) -> None:
        if a != b and (a, b) not in edges and (b, a) not in edges:
            edges.add((a, b))

    for o in range(1, obstacles):  # a random spanning tree keeps everything reachable
        p = rng.randrange(o)
        add((o, rng.randrange(sizes[o])), (p, rng.randrange(sizes[p])))
    for _ in range(rng.randint(0, 2 * obstacles)):
        a, b = rng.randrange(obstacles), rng.randrange(obstacles)
        add((a, rng.randrange(sizes[a])), (b, rng.randrange(sizes[b])))
    ordered = sorted(edges)
    rng.shuffle(ordered)
    colours = rng.sample(range(100, 1000), obstacles)  # colours are arbitrary integers
    return GraphWorld(sizes, ordered, colours=colours, distinguishable=distinguishable)


@dataclass
class _RobotState:
    id: int
    vertex: Vertex
    time: float = 0.0
    seq: int = 0
    moving: bool = False
    finished: bool = False
    inbox: list[m.Delivered] = field(default_factory=list)
    waiting: Any = None  # the future of a pending Wait
    wait_token: int = 0
    start_marker: Vertex | None = None
    walked_since_marker: int = 0


@dataclass
class Exploration:
    """A completed circumnavigation: ``scout`` walked all round ``obstacle`` from its marker."""

    time: float
    obstacle: int
    scout: int
    team: tuple[int, ...]


@dataclass
class RunResult:
    """What a run did, for the assertions."""

    finished: dict[int, bool]
    errors: dict[int, BaseException]
    hung: bool
    explorations: list[Exploration]
    travels: dict[int, dict[tuple[Vertex, int], int]]
    distance: dict[int, float]
    time: float
    message_sizes: list[int]
    messages_delivered: int
    generic: list[tuple[float, int, int]]  # (time, obstacle, robot) of each generic marker placed

    def explored(self) -> set[int]:
        return {e.obstacle for e in self.explorations}


class FakeOracle:
    """Runs ``strategies`` (one per robot id) on ``world`` until every robot has finished."""

    def __init__(self, world: GraphWorld, robot_ids: Sequence[int], *, max_events: int = 500_000):
        self.world = world
        self.ids = sorted(robot_ids)
        self.robots = {r: _RobotState(r, world.start) for r in self.ids}
        self.markers: dict[Vertex, list[m.MarkerView]] = defaultdict(list)
        self.heap: list[tuple[float, int, int, str, Any]] = []
        self.pending: dict[int, tuple[m.Action, asyncio.Future[m.Reply]]] = {}
        self.running: set[int] = set()
        self.max_events = max_events
        self.explorations: list[Exploration] = []
        self.travels: dict[int, dict[tuple[Vertex, int], int]] = {
            r: defaultdict(int) for r in self.ids
        }
        self.distance: dict[int, float] = dict.fromkeys(self.ids, 0.0)
        self.message_sizes: list[int] = []
        self.delivered = 0
        self.generic: list[tuple[float, int, int]] = []
        self.now = 0.0

    # ---- the link ----------------------------------------------------------------------------

    def link(self, rid: int) -> _Link:
        return _Link(self, rid)

    def submit(self, rid: int, action: m.Action) -> asyncio.Future[m.Reply]:
        fut: asyncio.Future[m.Reply] = asyncio.get_running_loop().create_future()
        st = self.robots[rid]
        st.seq += 1
        self.running.discard(rid)
        self._push(st.time, rid, "act", (action, fut))
        return fut

    def _push(self, t: float, rid: int, kind: str, payload: Any) -> None:
        st = self.robots[rid]
        st.seq += 1
        heapq.heappush(self.heap, (t, rid, st.seq, kind, payload))

    def _reply(self, rid: int, fut: asyncio.Future[m.Reply], t: float, result: m.Result) -> None:
        st = self.robots[rid]
        st.time = t
        self.running.add(rid)
        if not fut.done():
            fut.set_result(m.Reply(rid, st.seq, t, result))

    # ---- sensing ---------------------------------------------------------------------------------

    def observe(
        self, rid: int, arrival_rank: int | None = None, traveled: float = 0.0
    ) -> m.Observation:
        st = self.robots[rid]
        v = st.vertex
        views = []
        targets = self.world.at[v]
        for rank, t in enumerate(targets):
            angle = math.pi * (rank + 1) / (len(targets) + 1)
            views.append(m.BitangentView(rank, angle, self.world.colour(t[0])))
        present = tuple(
            o.id
            for o in self.robots.values()
            if o.id != rid and o.vertex == v and not o.moving and not o.finished
        )
        return m.Observation(
            tuple(views),
            tuple(self.markers[v]),
            present,
            self.world.colour(v[0]),
            arrival_rank,
            traveled,
            True,
        )

    # ---- the event loop --------------------------------------------------------------------------

    async def run(
        self, strategies: dict[int, StrategyFn] | StrategyFn, config: StrategyConfig
    ) -> RunResult:
        fns = strategies if isinstance(strategies, dict) else dict.fromkeys(self.ids, strategies)
        errors: dict[int, BaseException] = {}
        tasks: dict[int, asyncio.Task[None]] = {}

        async def drive(rid: int) -> None:
            robot = Robot(rid, self.link(rid))
            try:
                await fns[rid](robot, config)
            except BaseException as exc:  # recorded for the assertions
                errors[rid] = exc
            finally:
                self.running.discard(rid)
                st = self.robots[rid]
                if not st.finished:
                    st.finished = True

        self.running = set(self.ids)
        for rid in self.ids:
            tasks[rid] = asyncio.create_task(drive(rid))
        hung = False
        events = 0
        while True:
            while self.running:
                await asyncio.sleep(0)
            if all(st.finished for st in self.robots.values()):
                break
            if not self.heap or events > self.max_events:
                hung = True
                break
            events += 1
            t, rid, _, kind, payload = heapq.heappop(self.heap)
            self.now = max(self.now, t)
            self._process(t, rid, kind, payload)
        for task in tasks.values():
            if not task.done():
                task.cancel()
        await asyncio.gather(*tasks.values(), return_exceptions=True)
        return RunResult(
            finished={r: st.finished and r not in errors for r, st in self.robots.items()},
            errors=errors,
            hung=hung,
            explorations=self.explorations,
            travels={r: dict(d) for r, d in self.travels.items()},
            distance=self.distance,
            time=self.now,
            message_sizes=self.message_sizes,
            messages_delivered=self.delivered,
            generic=self.generic,
        )

    def _process(self, t: float, rid: int, kind: str, payload: Any) -> None:
        st = self.robots[rid]
        if kind == "arrive":
            vertex, fut, traveled, arrival_rank = payload
            st.vertex, st.moving = vertex, False
            self.distance[rid] += traveled
            self._reply(rid, fut, t, self.observe(rid, arrival_rank, traveled))
            return
        if kind == "timeout":
            token, fut = payload
            if st.waiting is fut and st.wait_token == token:
                st.waiting = None
                self._reply(rid, fut, t, m.Messages((), timed_out=True))
            return
        action, fut = payload
        if st.finished:
            self._reply(rid, fut, t, m.Refused("finished", "robot has finished"))
            return
        w = self.world
        if isinstance(action, m.Observe):
            self._reply(rid, fut, t, self.observe(rid))
        elif isinstance(action, m.FollowBoundary):
            st.moving = True
            if st.start_marker is not None:
                st.walked_since_marker += 1
            self._push(
                t + w.edge_length,
                rid,
                "arrive",
                (w.next_vertex(st.vertex), fut, w.edge_length, None),
            )
        elif isinstance(action, m.TravelBitangent):
            targets = w.at[st.vertex]
            if not 0 <= action.rank < len(targets):
                self._reply(rid, fut, t, m.Refused("rank", f"no bitangent of rank {action.rank}"))
                return
            target = targets[action.rank]
            back = w.at[target].index(st.vertex)
            self.travels[rid][(st.vertex, action.rank)] += 1
            st.moving = True
            self._push(
                t + w.bitangent_length, rid, "arrive", (target, fut, w.bitangent_length, back)
            )
        elif isinstance(action, m.PlaceMarker):
            view = m.MarkerView(action.kind, rid)
            if action.kind == "start":
                if st.start_marker is not None:
                    self._reply(rid, fut, t, m.Refused("marker", "starting marker already placed"))
                    return
                st.start_marker = st.vertex
                st.walked_since_marker = 0
            else:
                self.generic.append((t, st.vertex[0], rid))
            self.markers[st.vertex].append(view)
            self._reply(rid, fut, t, m.Done())
        elif isinstance(action, m.PickMarker):
            view = m.MarkerView(action.kind, action.owner)
            if view not in self.markers[st.vertex]:
                self._reply(rid, fut, t, m.Refused("marker", "no such marker here"))
                return
            self.markers[st.vertex].remove(view)
            if action.kind == "start" and action.owner == rid:
                o = st.vertex[0]
                if st.walked_since_marker >= w.sizes[o]:
                    # The team is whoever waits on the scout's vertex when it comes back.
                    team = tuple(sorted((rid, *self.observe(rid).robots)))
                    self.explorations.append(Exploration(t, o, rid, team))
                st.start_marker = None
            self._reply(rid, fut, t, m.Done())
        elif isinstance(action, m.Send):
            self.message_sizes.append(len(action.data))
            for other in self.robots.values():
                if other.id == rid or other.finished or other.moving or other.vertex != st.vertex:
                    continue
                if action.to is not None and other.id not in action.to:
                    continue
                other.inbox.append(m.Delivered(rid, action.data))
                self.delivered += 1
                if other.waiting is not None:
                    wfut = other.waiting
                    other.waiting = None
                    msgs, other.inbox = tuple(other.inbox), []
                    self._reply(other.id, wfut, t, m.Messages(msgs))
            self._reply(rid, fut, t, m.Done())
        elif isinstance(action, m.Wait):
            if st.inbox:
                msgs, st.inbox = tuple(st.inbox), []
                self._reply(rid, fut, t, m.Messages(msgs))
                return
            st.waiting = fut
            st.wait_token += 1
            if action.timeout is not None:
                self._push(t + action.timeout, rid, "timeout", (st.wait_token, fut))
        elif isinstance(action, m.Finish):
            st.finished = True
            self._reply(rid, fut, t, m.Finished())
        else:  # pragma: no cover - every action type is handled above
            self._reply(rid, fut, t, m.Refused("unknown", type(action).__name__))


class _Link:
    def __init__(self, oracle: FakeOracle, rid: int):
        self.oracle = oracle
        self.rid = rid

    async def request(self, action: m.Action) -> m.Reply:
        return await self.oracle.submit(self.rid, action)


async def run_world(
    world: GraphWorld,
    robots: int | Sequence[int],
    strategy: StrategyFn | dict[int, StrategyFn],
    *,
    backtrack: int = 0,
    wait_timeout: float | None = None,
    params: dict[str, Any] | None = None,
) -> RunResult:
    """Run ``strategy`` with robots ``1..robots`` (or the given ids) on ``world``."""
    ids = list(range(1, robots + 1)) if isinstance(robots, int) else list(robots)
    oracle = FakeOracle(world, ids)
    config = StrategyConfig(backtrack=backtrack, wait_timeout=wait_timeout, params=params or {})
    return await oracle.run(strategy, config)

"""Abstract graph worlds for strategy tests, run by the real oracle.

:class:`GraphEnvironment` implements :class:`circumnav.world.environment.Environment` with no
geometry: obstacles are cycles of vertices (walked in the order given), bitangents are edges
between two vertices, listed at each endpoint in the order they were given (that order is their
angular order, hence their rank), with the lengths given. Everything else -- who acts when, what a
robot senses, who hears a message, markers, the virtual clock -- is the real oracle's
(:func:`circumnav.deploy.sim.simulate`: the real :class:`~circumnav.world.core.WorldCore`,
clock, codec and robot runtime), so a strategy test exercises the same rules as a real run.

:func:`explore` runs strategies on such a world and reads back what the tests check -- who
circumnavigated which obstacle with which team, every directed bitangent each robot travelled,
every message and its size -- from the oracle's truth (each robot's arrivals, ``RobotState.path``)
and from its recording of every command and reply. Nothing here decides an outcome.
"""

from __future__ import annotations

import math
import random
from collections import defaultdict
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.registry import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.protocol import messages as m
from circumnav.world.environment import Bitangent
from circumnav.world.robots import Phase
from circumnav.world.session import WorldSession
from tests.helpers.recording import ListRecorder

Label = tuple[int, int]  # (obstacle, index along its cycle)
StrategyFn = Callable[[Robot, StrategyConfig], Awaitable[None]]
Edge = tuple[Label, Label] | tuple[Label, Label, float]


class GraphEnvironment:
    """Obstacles of ``sizes[i]`` vertices; ``edges`` are bitangents ``(a, b)`` or
    ``(a, b, length)`` between two vertices named ``(obstacle, index)``.

    Boundary edges are ``edge_length`` long, bitangents ``bitangent_length`` unless an edge gives
    its own. An edge within one obstacle is a self-bitangent (a non-convex obstacle). There is no
    outer boundary. ``position`` puts each obstacle's vertices on a small circle, for pictures
    only: no rule uses it.
    """

    def __init__(
        self,
        sizes: Sequence[int],
        edges: Sequence[Edge],
        *,
        start: Label = (0, 0),
        edge_length: float = 1.0,
        bitangent_length: float = 2.0,
        name: str = "graph",
    ):
        if any(k < 3 for k in sizes):
            raise ValueError("an obstacle has at least 3 vertices")
        self.sizes = list(sizes)
        self.name = name
        self._offsets = [0]
        for k in self.sizes:
            self._offsets.append(self._offsets[-1] + k)
        self._owner = [o for o, k in enumerate(self.sizes) for _ in range(k)]
        self._edge_length = float(edge_length)
        targets: list[list[tuple[int, float]]] = [[] for _ in range(self.n_vertices)]
        self.edges: list[tuple[Label, Label, float]] = []
        for edge in edges:
            a, b = edge[0], edge[1]
            length = float(edge[2]) if len(edge) == 3 else float(bitangent_length)  # type: ignore[misc]
            u, w = self.vertex(a), self.vertex(b)
            if u == w or any(t == w for t, _ in targets[u]) or not length > 0:
                raise ValueError(f"bad bitangent {a} - {b}")
            targets[u].append((w, length))
            targets[w].append((u, length))
            self.edges.append((a, b, length))
        self._bitangents: list[tuple[Bitangent, ...]] = []
        self._rank: dict[tuple[int, int], int] = {}
        for v, out in enumerate(targets):
            views = tuple(
                # Any strictly increasing angle in [0, pi) keeps the given order as the ranks.
                Bitangent(v, t, length, math.pi * (r + 1) / (len(out) + 1), r)
                for r, (t, length) in enumerate(out)
            )
            self._bitangents.append(views)
            for b in views:
                self._rank[(v, b.target)] = b.rank
        self._start = self.vertex(start)

    # --- naming --------------------------------------------------------------------------------

    def vertex(self, label: Label) -> int:
        """The global vertex id of ``(obstacle, index)``."""
        o, i = label
        if not (0 <= o < len(self.sizes) and 0 <= i < self.sizes[o]):
            raise ValueError(f"no vertex {label}")
        return self._offsets[o] + i

    def label(self, v: int) -> Label:
        """``(obstacle, index)`` of a global vertex id."""
        o = self._owner[v]
        return (o, v - self._offsets[o])

    def reachable(self) -> set[int]:
        """Obstacles joined to the start obstacle by bitangents (from the edges as given)."""
        start = self._owner[self._start]
        seen, todo = {start}, [start]
        adjacent: dict[int, set[int]] = defaultdict(set)
        for a, b, _ in self.edges:
            adjacent[a[0]].add(b[0])
            adjacent[b[0]].add(a[0])
        while todo:
            for t in adjacent[todo.pop()] - seen:
                seen.add(t)
                todo.append(t)
        return seen

    # --- the Environment protocol --------------------------------------------------------------

    @property
    def n_vertices(self) -> int:
        return self._offsets[-1]

    @property
    def n_obstacles(self) -> int:
        return len(self.sizes)

    @property
    def start_vertex(self) -> int:
        return self._start

    def position(self, v: int) -> tuple[float, float]:
        o, i = self.label(v)
        a = 2 * math.pi * i / self.sizes[o]
        return (3.0 * o + math.cos(a), math.sin(a))

    def obstacle_of(self, v: int) -> int:
        return self._owner[v]

    def next_vertex(self, v: int) -> int:
        o, i = self.label(v)
        return self._offsets[o] + (i + 1) % self.sizes[o]

    def edge_length(self, v: int) -> float:
        return self._edge_length

    def bitangents_at(self, v: int) -> Sequence[Bitangent]:
        return self._bitangents[v]

    def rank_back(self, source: int, target: int) -> int:
        return self._rank[(target, source)]

    def is_convex(self, v: int) -> bool:
        return False  # no outer boundary, so no Sec 5.1 corners

    def obstacle_vertices(self, obstacle: int) -> Sequence[int]:
        return range(self._offsets[obstacle], self._offsets[obstacle + 1])

    def perimeter(self, obstacle: int) -> float:
        return self._edge_length * self.sizes[obstacle]

    def min_edge_length(self) -> float:
        return min([self._edge_length, *(length for _, _, length in self.edges)])

    # --- what the lower bounds need (circumnav.world.geometry.bounds) --------------------------

    def nodes(self) -> list[int]:
        return list(range(self.n_obstacles))

    def obstacle_graph(self) -> dict[tuple[int, int], float]:
        graph: dict[tuple[int, int], float] = {}
        for a, b, length in self.edges:
            if a[0] != b[0]:
                key = (min(a[0], b[0]), max(a[0], b[0]))
                graph[key] = min(length, graph.get(key, math.inf))
        return graph


def random_world(rng: random.Random, obstacles: int) -> GraphEnvironment:
    """A connected random graph world, with the odd self-bitangent (non-convex obstacles)."""
    sizes = [rng.randint(3, 7) for _ in range(obstacles)]
    edges: set[tuple[Label, Label]] = set()

    def add(a: Label, b: Label) -> None:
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
    return GraphEnvironment(sizes, ordered)


# --- running strategies on the real oracle -------------------------------------------------------


@dataclass
class Exploration:
    """A completed circumnavigation: ``scout`` walked all round ``obstacle`` from its marker,
    and ``team`` (the scout included) stood at that vertex when it came back."""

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
    travels: dict[int, dict[tuple[Label, int], int]]
    distance: dict[int, float]
    time: float
    message_sizes: list[int]
    messages_delivered: int
    generic: list[tuple[float, int, int]]  # (time, obstacle, robot) of each generic marker placed
    metrics: dict[str, Any] = field(default_factory=dict)

    def explored(self) -> set[int]:
        return {e.obstacle for e in self.explorations}


_MOVES = (m.FollowBoundary, m.TravelBitangent)


class _Reader:
    """Reads one robot's run from its exchanges and its true arrivals (``RobotState.path``)."""

    def __init__(self, env: GraphEnvironment, rid: int, path: list[tuple[float, int]]):
        self.env, self.rid, self.path = env, rid, path
        self.travels: dict[tuple[Label, int], int] = defaultdict(int)
        self.explorations: list[Exploration] = []
        self.generic: list[tuple[float, int, int]] = []
        self.sizes: list[int] = []

    def read(self, exchanges: list[tuple[m.Action, m.Reply]]) -> None:
        env, step = self.env, 0
        vertex = self.path[0][1]
        marker: tuple[int, int] | None = None  # (vertex, boundary steps since) of the start marker
        seen: tuple[int, ...] = ()
        for action, reply in exchanges:
            result = reply.result
            if isinstance(result, m.Refused):
                continue
            if isinstance(action, _MOVES):
                # A boundary chain (FollowBoundary over several vertices) made them all.
                steps = 1 + (len(result.passed) if isinstance(result, m.Observation) else 0)
                step += steps
                arrived, vertex = self.path[step], self.path[step][1]
                assert arrived[0] == reply.time, (self.rid, arrived, reply)
                if isinstance(action, m.TravelBitangent):
                    self.travels[(env.label(self.path[step - 1][1]), action.rank)] += 1
                    marker = None if marker is None else (marker[0], -math.inf)  # left the circuit
                elif marker is not None:
                    marker = (marker[0], marker[1] + steps)
            if isinstance(result, m.Observation):
                seen = result.robots
            elif isinstance(action, m.Send):
                self.sizes.append(len(action.data))
            elif isinstance(action, m.PlaceMarker):
                if action.kind == "start":
                    marker = (vertex, 0)
                else:
                    self.generic.append((reply.time, env.obstacle_of(vertex), self.rid))
            elif isinstance(action, m.PickMarker) and action.kind == "start":
                o = env.obstacle_of(vertex)
                if (
                    action.owner == self.rid
                    and marker is not None
                    and marker[0] == vertex
                    and marker[1] >= env.sizes[o]
                ):
                    team = tuple(sorted((self.rid, *seen)))
                    self.explorations.append(Exploration(reply.time, o, self.rid, team))
                marker = None
        assert step == len(self.path) - 1, (self.rid, step, len(self.path))


async def _finish_at_once(robot: Robot, config: StrategyConfig) -> None:
    await robot.finish()


def explore(
    world: GraphEnvironment,
    robots: int | Sequence[int],
    strategy: StrategyFn | dict[int, StrategyFn],
    *,
    backtrack: int = 0,
    wait_timeout: float | None = None,
    distinguishable: bool = True,
    seed: int = 0,
    params: dict[str, Any] | None = None,
) -> RunResult:
    """Run ``strategy`` (one for all, or one per id) with robots ``0..robots-1`` (or the given
    ids) on ``world`` through the real oracle; read back what happened.

    The oracle numbers robots ``0..n-1``; with explicit ids, the robots not listed finish at
    once, at time 0, before anyone has sensed anything -- so the others never meet them, as if
    those processes had never started. ``params``: the strategy's (``StrategyConfig.params``).
    """
    ids = list(range(robots)) if isinstance(robots, int) else sorted(robots)
    table = strategy if isinstance(strategy, dict) else dict.fromkeys(ids, strategy)
    errors: dict[int, BaseException] = {}

    async def dispatch(robot: Robot, config: StrategyConfig) -> None:
        try:
            await table.get(robot.id, _finish_at_once)(robot, config)
        except Exception as exc:  # kept for the assertion message; run_robot logs it too
            errors[robot.id] = exc
            raise

    dispatch.__name__ = "graph-test"
    sessions: list[WorldSession] = []
    recorder = ListRecorder()
    metrics = simulate(
        world,
        dispatch,
        max(ids) + 1,
        backtrack=backtrack,
        seed=seed,
        distinguishable=distinguishable,
        wait_timeout=wait_timeout,
        recorder=recorder,
        inspect=sessions.append,
        params=params,
    )
    core = sessions[0].core
    exchanges = recorder.exchanges()
    readers = {rid: _Reader(world, rid, core.robots[rid].path) for rid in ids}
    for rid, reader in readers.items():
        reader.read(exchanges.get(rid, []))
    explorations = sorted(
        (e for r in readers.values() for e in r.explorations), key=lambda e: (e.time, e.scout)
    )
    for e in explorations:  # the oracle's own record agrees: every edge of it was walked
        assert core.circumnavigated_at[e.obstacle] <= e.time, e
    return RunResult(
        finished={r: core.robots[r].phase is Phase.FINISHED and r not in errors for r in ids},
        errors=errors,
        hung=bool(metrics["stalled"]),
        explorations=explorations,
        travels={r: dict(readers[r].travels) for r in ids},
        distance={r: core.robots[r].distance for r in ids},
        time=float(metrics["execution_time"]),
        message_sizes=[s for r in ids for s in readers[r].sizes],
        messages_delivered=core.counters.delivered,
        generic=sorted(g for r in readers.values() for g in r.generic),
        metrics=metrics,
    )

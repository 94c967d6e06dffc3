"""Boundary chains (``FollowBoundary(count, until_marker)``) change nothing but the wire.

The reference is the robot-side loop of single boundary steps that ``Robot.follow_boundary``
falls back to when chains are off (``MAX_CHAIN`` = 1): it checks the same stopping rules on
each observation itself. Whole runs with chains must give every robot the same answers at the
same virtual times, the same paths and the same metrics, with fewer replies.
"""

from __future__ import annotations

import random
import time
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world import chains
from circumnav.world.robots import RobotState
from circumnav.world.session import RunSettings, WorldSession
from tests.golden.cases import load_map
from tests.unit.world.test_clock_equivalence import lattice

Seen = dict[int, list[Any]]


def chained(steps: int, seed: int, seen: Seen) -> Any:
    """Random robots that follow the boundary over random stretches, with and without the
    marker stop, among markers, messages and waits; each notes what every action gave it."""

    async def strategy(robot: Robot, config: StrategyConfig) -> None:
        rng = random.Random(seed * 1000 + robot.id)
        log = seen.setdefault(robot.id, [])
        obs = await robot.observe()
        for _ in range(steps):
            roll = rng.random()
            try:
                if roll < 0.45:
                    count = rng.choice([1, 2, 3, 5, 9, 70])
                    obs = await robot.follow_boundary(count, until_marker=rng.random() < 0.5)
                    log.append((robot.time, obs))
                elif roll < 0.6 and obs.bitangents:
                    obs = await robot.travel(rng.randrange(len(obs.bitangents)))
                    log.append((robot.time, obs))
                elif roll < 0.75:
                    await robot.place_marker("generic")
                elif roll < 0.8:
                    await robot.pick_marker("generic", rng.randrange(4))
                elif roll < 0.9 and obs.robots:
                    await robot.send([robot.id, robot.time])
                else:
                    log.append((robot.time, await robot.wait(timeout=rng.choice([0.5, 1.0, 3.0]))))
            except ActionRefused as exc:
                log.append((robot.time, exc.code))

    return strategy


def run(world: Any, strategy: Any, robots: int, seed: int, **kw: Any) -> tuple[dict, dict]:
    paths: dict[int, Any] = {}

    def inspect(session: WorldSession) -> None:
        for rid, r in session.core.robots.items():
            paths[rid] = (list(r.path), list(r.moves), r.distance, r.actions, r.phase)
        paths[-1] = {v: list(ms) for v, ms in session.core.markers.items()}

    metrics = simulate(world, strategy, robots, seed=seed, inspect=inspect, **kw)
    return metrics, paths


def same_but_wire(a: dict[str, Any], b: dict[str, Any]) -> None:
    skip = {"wire", "wall_seconds", "run_id"}
    assert {k: v for k, v in a.items() if k not in skip} == {
        k: v for k, v in b.items() if k not in skip
    }


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), robots=st.integers(1, 6), size=st.integers(1, 3))
def test_chains_give_what_single_steps_give(seed: int, robots: int, size: int) -> None:
    world = lattice(size)
    with_chains: Seen = {}
    single: Seen = {}
    a, pa = run(world, chained(30, seed, with_chains), robots, seed)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(m, "MAX_CHAIN", 1)
        b, pb = run(world, chained(30, seed, single), robots, seed)
    assert with_chains == single
    assert pa == pb
    same_but_wire(a, b)
    assert a["strategy_failures"] == 0
    assert a["wire"]["replies"] <= b["wire"]["replies"]


@pytest.mark.parametrize(
    ("map_", "strategy", "robots", "backtrack", "targets"),
    [
        ("grid-16", "distinguishable", 6, 1, 0),
        ("grid-16", "indistinguishable", 4, 0, 0),
        ("random-20", "indistinguishable", 5, 0, 0),
        ("room-6", "distinguishable", 5, 2, 0),
        # A target in view pauses a chain (the robot must learn of it there), never ends a walk.
        ("grid-16", "distinguishable", 2, 0, 3),
        ("grid-16", "indistinguishable", 3, 0, 4),
    ],
)
def test_strategies_run_the_same_with_fewer_replies(
    map_: str, strategy: str, robots: int, backtrack: int, targets: int
) -> None:
    world = load_map(map_)
    a, pa = run(world, strategy, robots, 0, backtrack=backtrack, targets=targets)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(m, "MAX_CHAIN", 1)
        b, pb = run(world, strategy, robots, 0, backtrack=backtrack, targets=targets)
    assert a["complete"] and b["complete"]
    assert pa == pb
    same_but_wire(a, b)
    # Targets pause chains often (4 on 16 squares: 6% fewer replies only).
    assert a["wire"]["replies"] < (0.99 if targets else 0.9) * b["wire"]["replies"]


def _robot() -> RobotState:
    return RobotState(id=3, vertex=0)


def _obs(markers: tuple[m.MarkerView, ...] = (), targets: tuple[Any, ...] = ()) -> m.Observation:
    views = (m.BitangentView(0, 0.5, None),)
    return m.Observation(views, markers, (), traveled=1.5, targets=targets)


def test_a_chain_stops_where_it_was_asked_to() -> None:
    robot = _robot()
    chains.start(robot, 7, m.FollowBoundary(3))
    assert chains.advance(robot, m.Reply(3, 7, 1.0, _obs())) is None
    assert chains.advance(robot, m.Reply(3, 7, 2.0, _obs())) is None
    last = chains.advance(robot, m.Reply(3, 7, 3.0, _obs()))
    assert last is not None and robot.chain is None
    assert isinstance(last.result, m.Observation)
    assert len(last.result.passed) == 2 and last.result.traveled == 4.5 and last.seq == 7


def test_a_marker_stops_a_chain_only_when_asked() -> None:
    here = (m.MarkerView("generic", 1),)
    robot = _robot()
    chains.start(robot, 1, m.FollowBoundary(5))
    assert chains.advance(robot, m.Reply(3, 1, 1.0, _obs(here))) is None
    chains.start(robot, 2, m.FollowBoundary(5, until_marker=True))
    assert chains.advance(robot, m.Reply(3, 2, 1.0, _obs())) is None
    stop = chains.advance(robot, m.Reply(3, 2, 2.0, _obs(here)))
    assert stop is not None and isinstance(stop.result, m.Observation)
    assert stop.result.markers == here and len(stop.result.passed) == 1


def test_a_target_in_view_or_a_refusal_ends_a_chain() -> None:
    robot = _robot()
    chains.start(robot, 1, m.FollowBoundary(5))
    seen = (m.TargetView(0, 1.0, 0.5),)
    assert chains.advance(robot, m.Reply(3, 1, 1.0, _obs(targets=seen))) is not None
    chains.start(robot, 2, m.FollowBoundary(5))
    assert chains.advance(robot, m.Reply(3, 2, 1.0, _obs())) is None
    refused = chains.advance(robot, m.Reply(3, 2, 1.0, m.Refused("blocked", "jammed")))
    assert refused is not None and isinstance(refused.result, m.Refused)
    assert refused.result.code == "blocked" and "after 1 vertices" in refused.result.reason
    assert robot.chain is None


def test_other_actions_start_no_chain() -> None:
    robot = _robot()
    chains.start(robot, 1, m.FollowBoundary())
    assert robot.chain is None
    chains.start(robot, 2, m.FollowBoundary(4))
    chains.start(robot, 3, m.Observe())
    assert robot.chain is None


def test_a_realtime_chain_wakes_the_waiter_for_each_step() -> None:
    # The realtime service sleeps until the clock's next wall deadline; a chain's next step
    # schedules an event inside a pump, so the clock must say so (as a command does), or the
    # robot stands at the vertex until something else wakes the service.
    replies: list[m.Reply] = []
    session = WorldSession(
        lattice(1),
        RunSettings(robots=1, run_id="t", clock="realtime", realtime_scale=1000.0),
        send=lambda rid, p: replies.append(codec.decode(p, m.Reply)),
    )
    wakes: list[float] = []
    session.clock.on_deadline = lambda: wakes.append(session.clock.now())
    session.oracle.admit(0, 7)
    payload = codec.encode(m.Command(0, 0, m.FollowBoundary(3), "t", 7))
    session.oracle.on_command(keys.robot_cmd("t", 0), payload)
    deadline = time.monotonic() + 10.0
    while not replies and time.monotonic() < deadline:
        time.sleep(0.0005)
        session.oracle.pump()
    assert replies and isinstance(replies[0].result, m.Observation)
    assert len(replies[0].result.passed) == 2 and session.clock.chained == 2
    assert len(wakes) == 3  # the command, then each of the two chained steps

"""Target search through the real oracle and robots (in memory): detection only when seen,
knowledge only by the radio's rules, declarations checked, and ``stop_when_found``."""

from __future__ import annotations

from typing import Any

import msgpack
import pytest

from circumnav.agents.mission import KNOWLEDGE, NOTHING, Knowledge, Mission
from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.protocol import messages as m
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map

# Two squares in a room; the start is (0, 0) on the first. Target 0 is beside the first square
# (seen from its vertices), target 1 behind the second one, seen only from its far side.
ROOM = Map(
    obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))),
    boundary=((-1, -1), (6, -1), (6, 2), (-1, 2)),
    targets=((0.5, 1.5), (5.0, 0.5)),
)


async def walk_start_obstacle(robot: Robot, config: StrategyConfig) -> None:
    """Robot 0 walks once round the start obstacle and back to the start; the rest stay."""
    await robot.observe()
    if robot.id == 0:
        for _ in range(4):
            await robot.follow_boundary()
    await robot.finish()


def test_only_targets_in_view_are_found() -> None:
    r = simulate(ROOM, walk_start_obstacle, 2)
    assert r["targets"] == 2
    assert r["targets_found"] == 1  # the one behind the second square stays hidden
    found = r["target_search"]["detected"]
    assert found[0] is not None and found[1] is None
    assert r["time_all_targets"] is None and r["time_all_targets_known"] is None


async def tell_or_not(robot: Robot, config: StrategyConfig) -> None:
    """Robot 0 walks round the start obstacle, sensing target 0, then speaks at the start
    vertex; robot 1 waits there (``meet``) or at the next vertex (no rendezvous)."""
    meet = bool(config.params["meet"])
    await robot.observe()
    if robot.id == 0:
        for _ in range(4):
            await robot.follow_boundary()
        await robot.send({"hello": 1})
    else:
        if not meet:
            await robot.follow_boundary()
        await robot.wait(20.0)
        await robot.observe()  # an action after learning: its declaration goes first
    await robot.finish()


@pytest.mark.parametrize("meet", [True, False])
def test_knowledge_reaches_a_team_mate_only_at_a_rendezvous(meet: bool) -> None:
    target_alone = Map(ROOM.obstacles, ROOM.boundary, targets=ROOM.targets[:1])
    r = simulate(target_alone, tell_or_not, 2, params={"meet": meet})
    search = r["target_search"]
    assert search["detected"][0][1] == 0  # robot 0 saw it
    assert search["known_by_leader"] is not None
    # Robot 1 never saw it: it knows of it only if it stood where robot 0 spoke.
    assert search["robots_knowing_all"] == (2 if meet else 1)
    assert (search["known_by_every_survivor"] is not None) == meet


async def declare_unseen(robot: Robot, config: StrategyConfig) -> None:
    reply = await robot._link.request(m.Declare((1,)))  # nobody has detected target 1
    config.params["result"].append(reply.result)
    await robot.finish()


def test_a_target_nobody_detected_cannot_be_declared() -> None:
    results: list[Any] = []
    r = simulate(ROOM, declare_unseen, 1, params={"result": results})
    assert isinstance(results[0], m.Refused) and results[0].code == "unknown_target"
    assert r["refusals"] == {"unknown_target": 1}


@pytest.mark.parametrize("strategy,h", [("distinguishable", 1), ("indistinguishable", 0)])
def test_stop_when_found_ends_the_run_early(strategy: str, h: int) -> None:
    grid = generate("grid", obstacles=36, seed=0)
    full = simulate(grid, strategy, 8, backtrack=h, seed=1, targets=3)
    stop = simulate(grid, strategy, 8, backtrack=h, seed=1, targets=3, stop_when_found=True)
    assert full["complete"] and full["mission_over_at"] is None
    assert stop["mission_over_at"] == stop["time_all_targets_known"] is not None
    # The same search up to the moment the team knew; then it stops, long before the end.
    assert stop["time_all_targets"] == full["time_all_targets"]
    assert stop["execution_time"] < full["execution_time"] / 3
    assert stop["cumulative_distance"] < full["cumulative_distance"] / 3
    assert not stop["complete"] and not stop["stalled"] and stop["strategy_failures"] == 0


def test_runs_without_targets_have_no_target_keys() -> None:
    r = simulate(generate("grid", obstacles=4, seed=0), "distinguishable", 2)
    assert not any(k.startswith(("target", "time_first", "time_all_t")) for k in r)


def test_knowledge_rides_along_and_hostile_knowledge_is_refused() -> None:
    sender, listener = Knowledge(Mission(3)), Knowledge(Mission(3))
    assert sender.wrap(b"\x01") == b"\x01"  # nothing known: the strategy's bytes as they were
    sender.saw([m.TargetView(2, 0.0, 1.0)])
    wrapped = msgpack.unpackb(sender.wrap(msgpack.packb({"a": 1})), raw=False)
    assert listener.unwrap(wrapped) == {"a": 1} and listener.known == {2}
    only = msgpack.unpackb(sender.wrap(None), raw=False)
    assert listener.unwrap(only) is NOTHING
    for bad in ([["x"], None], [[-1], None], [[1], 5]):
        ext = msgpack.ExtType(KNOWLEDGE, msgpack.packb(bad))
        with pytest.raises(ValueError):
            listener.unwrap(ext)
    big = msgpack.ExtType(KNOWLEDGE, msgpack.packb([[7], None]))
    listener.unwrap(big)
    assert 7 not in listener.known  # ids beyond the mission's count are ignored

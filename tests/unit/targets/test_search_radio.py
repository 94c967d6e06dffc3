"""Target reports over the pose robots' range radio (the frontier baseline's), the search's
moments in order, and ``stop_when_found`` for the baselines."""

from __future__ import annotations

import pytest

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map

# Two squares in a room, the start (0, 0) on the first; the target hides behind the second
# square from everywhere west of it at its height.
ROOM = Map(
    obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))),
    boundary=((-1, -1), (6, -1), (6, 3), (-1, 3)),
    targets=((5.5, 0.5),),
)
#: Where robot 0 sees the target from and speaks: 3.81 from the gap between the squares,
#: 5.85 from the start.
SPEAKER = (5.5, 2.0)
GAP = (2.0, 0.5)
COMM_RANGE = 4.0


async def speak_from_afar(robot: Robot, config: StrategyConfig) -> None:
    """Robot 0 drives under the squares to where it sees the target and speaks; robot 1 stays
    at the start or waits in the gap between the squares (where it cannot see the target)."""
    await robot.drive([], [])
    if robot.id == 0:
        scan = await robot.drive([0.0, 5.5, SPEAKER[0]], [-0.5, -0.5, SPEAKER[1]])
        assert (scan.x, scan.y) == SPEAKER and not scan.blocked
        await robot.send({"hello": 1})
    else:
        if config.params["near"]:
            await robot.drive([GAP[0], GAP[0]], [-0.5, GAP[1]])
        await robot.wait(30.0)
        await robot.drive([], [])  # an action after hearing: the declaration goes first
    await robot.finish()


@pytest.mark.parametrize("near", [True, False])
def test_a_report_reaches_only_team_mates_in_radio_range(near: bool) -> None:
    r = simulate(
        ROOM,
        speak_from_afar,
        2,
        robot_model="pose",
        comm_range=COMM_RANGE,
        params={"near": near},
    )
    assert r["strategy_failures"] == 0
    search = r["target_search"]
    assert search["detected"][0][1] == 0  # only robot 0 ever saw it
    assert search["known_by_leader"] is not None
    assert search["robots_knowing_all"] == (2 if near else 1)
    assert (search["known_by_every_survivor"] is not None) == near


def test_an_unbounded_radio_reaches_everyone() -> None:
    r = simulate(ROOM, speak_from_afar, 2, robot_model="pose", params={"near": False})
    assert r["target_search"]["robots_knowing_all"] == 2


@pytest.mark.parametrize(
    "strategy,h,robots",
    [("distinguishable", 1, 6), ("indistinguishable", 0, 4), ("frontier", 0, 4)],
)
def test_the_search_moments_come_in_order(strategy: str, h: int, robots: int) -> None:
    r = simulate(
        generate("grid", obstacles=16, seed=3),
        strategy,
        robots,
        backtrack=h,
        seed=2,
        targets=4,
        comm_range=6.0 if strategy == "frontier" else None,
    )
    assert r["targets_found"] == 4
    times = [r["time_first_target"], r["time_all_targets"], r["time_all_targets_known"]]
    dists = [r[k.replace("time", "distance")] for k in ("time_first_target", "time_all_targets")]
    dists.append(r["distance_all_targets_known"])
    assert None not in times and times == sorted(times)
    assert times[-1] <= r["execution_time"]
    assert dists == sorted(dists) and dists[-1] <= r["cumulative_distance"] + 1e-9
    # Each detection time is one of the robot's own observation moments, never before it saw.
    detections = [t for t, _robot in r["target_search"]["detected"]]
    assert min(detections) == times[0] and max(detections) == times[1]


def test_frontier_robots_turn_off_once_the_team_knows() -> None:
    grid = generate("grid", obstacles=16, seed=1)
    kw = {"comm_range": 100.0, "seed": 4, "targets": 2}
    full = simulate(grid, "frontier", 3, **kw)
    stop = simulate(grid, "frontier", 3, stop_when_found=True, **kw)
    assert full["mission_over_at"] is None and full["coverage"] >= 0.99
    assert stop["mission_over_at"] == stop["time_all_targets_known"] is not None
    assert stop["time_all_targets"] == full["time_all_targets"]
    assert stop["execution_time"] < full["execution_time"] / 2
    assert stop["cumulative_distance"] < full["cumulative_distance"] / 2
    assert stop["strategy_failures"] == 0


async def find_and_walk_on(robot: Robot, config: StrategyConfig) -> None:
    """Robot 1 drives to where it sees the target, then would drive back; the others wait at
    the start, out of its radio's range."""
    await robot.drive([], [])
    if robot.id == 1:
        await robot.drive([0.0, 5.5, SPEAKER[0]], [-0.5, -0.5, SPEAKER[1]])
        await robot.drive([5.5, 0.0, 0.0], [-0.5, -0.5, 0.0])
    else:
        await robot.wait(30.0)
    await robot.finish()


@pytest.mark.parametrize("stop", [True, False])
def test_a_robot_that_knows_every_target_turns_off_by_itself(stop: bool) -> None:
    r = simulate(
        ROOM,
        find_and_walk_on,
        3,
        robot_model="pose",
        comm_range=COMM_RANGE,
        stop_when_found=stop,
    )
    assert r["strategy_failures"] == 0
    assert r["target_search"]["robots_knowing_all"] == 1
    assert r["mission_over_at"] is None  # neither the leader nor every survivor knows
    leg = 0.5 + 5.5 + 2.5
    assert r["cumulative_distance"] == pytest.approx(leg if stop else 2 * leg)

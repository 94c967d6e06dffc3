"""A robot whose way to its obstacle stays blocked (a jammed disc) goes back and gathers.

The blocked travel is simulated on point robots (the real oracle and strategy, in process): the
robot's own ``travel`` refuses as ``blocked``, as the disc motion does after a jam, as many
times as the strategy tries. A robot that then stopped for good (the rule before) made its
group wait out its patience and left its obstacle assigned; now it walks back to the round's
root, gathers, and takes part in the next rounds.
"""

from __future__ import annotations

from typing import Any

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import StrategyConfig, get_strategy
from circumnav.agents.strategies.walk import BLOCKED_RETRIES
from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate

VICTIM = 1


def test_blocked_robot_gathers_and_goes_on() -> None:
    inner = get_strategy("distinguishable")
    log: dict[str, Any] = {"refused": 0, "after": 0, "finished_at": None}

    async def strategy(robot: Robot, config: StrategyConfig) -> None:
        if robot.id == VICTIM:
            travel = robot.travel
            finish = robot.finish

            async def blocked_once(rank: int) -> Any:
                # Its first way out of the root: blocked every time it is tried.
                if log["refused"] < 1 + BLOCKED_RETRIES:
                    log["refused"] += 1
                    raise ActionRefused("blocked", "no progress for a long time (test)")
                log["after"] += 1
                return await travel(rank)

            async def finishing() -> None:
                log["finished_at"] = robot.time
                await finish()

            robot.travel = blocked_once  # type: ignore[method-assign]
            robot.finish = finishing  # type: ignore[method-assign]
        await inner(robot, config)

    res = simulate(generate("grid", 9, seed=0), strategy, 4, backtrack=1, seed=0)
    assert log["refused"] == 1 + BLOCKED_RETRIES
    assert res["complete"] is True
    assert res["obstacles_circumnavigated"] == res["obstacles"]
    assert res["strategy_failures"] == 0
    # It went back (bitangents walked after the refusals) and finished with the others, not
    # at the instant of its last refusal.
    assert log["after"] >= 1
    assert log["finished_at"] is not None and log["finished_at"] > 0.0

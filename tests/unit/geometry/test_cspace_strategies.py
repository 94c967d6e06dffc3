"""The strategies run unchanged on the disc environment: through the Environment protocol,
with today's hopping motion (each action takes its path's length), they explore the start
component and report the obstacles behind narrow gaps as unreachable, not as failures."""

from __future__ import annotations

import pytest

from circumnav.deploy.sim import simulate
from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.maps.generators import generate


@pytest.mark.parametrize("strategy", ["distinguishable", "indistinguishable"])
@pytest.mark.parametrize(("kind", "n", "radius"), [("courtyard", 8, 0.7), ("grid", 9, 0.5)])
def test_strategies_explore_the_start_component(
    strategy: str, kind: str, n: int, radius: float
) -> None:
    env = DiscEnvironment(generate(kind, obstacles=n, seed=1), radius)
    metrics = simulate(env, strategy, 4, backtrack=1, seed=1)
    assert metrics["complete"]
    assert metrics["obstacles_circumnavigated"] == len(env.reachable_obstacles())
    if kind == "courtyard":
        assert len(env.reachable_obstacles()) == 4  # the walls; the inner squares are cut off

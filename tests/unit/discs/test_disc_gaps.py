"""Narrow gaps split the configuration space (Sec 5.1, Remark 1; issue 12 "Must show"), and
discs never collide (property over maps and seeds).

The courtyard's gaps are 1 wide: discs of radius 0.7 cannot pass, so the free space has two
components, the four walls are reachable from the start outside and the four squares inside
are reported unreachable, not as failures; the run completes by circumnavigating the walls.
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from circumnav.deploy.sim import simulate
from circumnav.protocol.errors import UserError
from circumnav.world.maps.generators import generate


@pytest.mark.parametrize("strategy", ["distinguishable", "indistinguishable"])
def test_narrow_gaps_split_the_cspace_and_the_run_completes(strategy: str) -> None:
    m = generate("courtyard", obstacles=8, seed=0)
    res = simulate(m, strategy, 2, backtrack=1, seed=0, robot_radius=0.7)
    assert res["cspace_components"] == 2
    assert res["obstacles_reachable"] == 4
    assert res["obstacles_unreachable"] == [4, 5, 6, 7]
    assert res["obstacles_circumnavigated"] == 4
    assert res["complete"] is True
    assert res["collisions"] == 0


def test_below_half_the_gap_the_courtyard_is_one_component() -> None:
    m = generate("courtyard", obstacles=8, seed=0)
    res = simulate(m, "distinguishable", 1, backtrack=1, seed=0, robot_radius=0.3)
    assert res["cspace_components"] == 1 and res["obstacles_reachable"] == 8
    assert res["obstacles_unreachable"] == []


MAPS = st.sampled_from([("grid", 4), ("grid", 9), ("few", 4), ("courtyard", 8)])


def _collisions(kind: str, n: int, robots: int, seed: int, radius: float) -> dict[str, Any]:
    m = generate(kind, obstacles=n, seed=seed)
    try:
        return simulate(m, "distinguishable", robots, backtrack=1, seed=seed, robot_radius=radius)
    except UserError as e:
        # A team the start cannot place (the known gap) never runs: nothing to collide.
        assume("room for only" not in str(e))
        raise


def _check(res: dict[str, Any], radius: float) -> None:
    assert res["collisions"] == 0, res
    assert res["min_separation"] >= 2 * radius * (1 - 1e-6)
    assert res["min_clearance"] >= radius * (1 - 1e-6)


@given(MAPS, st.integers(2, 4), st.integers(0, 50), st.sampled_from([0.15, 0.25]))
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_no_collisions_over_maps_and_seeds(map_, robots, seed, radius) -> None:
    _check(_collisions(*map_, robots, seed, radius), radius)


@pytest.mark.slow
# At most 6: the start places no more discs on grid 4 (a known gap, README "Status"); a run
# that cannot start is a user error, not a collision.
@given(MAPS, st.integers(2, 6), st.integers(0, 10_000), st.sampled_from([0.1, 0.2, 0.3]))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_no_collisions_over_many_maps_and_seeds(map_, robots, seed, radius) -> None:
    _check(_collisions(*map_, robots, seed, radius), radius)

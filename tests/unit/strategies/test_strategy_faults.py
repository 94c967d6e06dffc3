"""The strategies tolerate radio loss and crashes (docs/algorithms.md, "Faults").

Every run goes through ``simulate`` (the real oracle and strategies, in process) with a
``wait_timeout``, which turns the fault-tolerant protocol on. The survivors must circumnavigate
every obstacle and the run must end (not stall). Fault-free runs without a timeout are pinned by
``test_regression.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

generators = pytest.importorskip("circumnav.world.maps.generators")
sim = pytest.importorskip("circumnav.deploy.sim")
faults = pytest.importorskip("circumnav.world.faults")

WAIT = 60.0
MAPS = [("grid", 9), ("random", 12)]


def _run(kind: str, obstacles: int, strategy: str, robots: int, h: int, seed: int, plan=None):
    map_ = generators.generate(kind, obstacles=obstacles, seed=seed)
    return sim.simulate(
        map_, strategy, robots, backtrack=h, seed=seed, wait_timeout=WAIT, faults=plan
    )


def _crashes(robots: int, seed: int, horizon: float, scout: bool = False):
    rng = np.random.default_rng(seed + 100 * robots)
    if scout:  # the first scout of the run: its starting marker stays on the start obstacle
        return ((0, float(rng.uniform(0.0, horizon / 2))),)
    k = max(1, robots // 4)
    victims = rng.choice(robots, size=k, replace=False)
    at = rng.uniform(0.0, horizon, size=k)
    return tuple((int(v), float(t)) for v, t in zip(victims, at, strict=True))


def _complete(m: dict) -> None:
    assert m["obstacles_circumnavigated"] == m["obstacles"]
    assert not m["stalled"]


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 7, 10])
@pytest.mark.parametrize("h", [0, 1])
@pytest.mark.parametrize("seed", [0, 1])
def test_distinguishable_survives_crashes(kind, obstacles, robots, h, seed) -> None:
    ref = _run(kind, obstacles, "distinguishable", robots, h, seed)
    _complete(ref)
    plan = faults.FaultPlan(crashes=_crashes(robots, seed, ref["execution_time"]))
    m = _run(kind, obstacles, "distinguishable", robots, h, seed, plan)
    _complete(m)
    assert len(m["robots_crashed"]) == len(plan.crashes)


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 10])
@pytest.mark.parametrize("h", [0, 1])
@pytest.mark.parametrize("seed", [0, 1])
def test_distinguishable_recovers_lost_shares(kind, obstacles, robots, h, seed) -> None:
    ref = _run(kind, obstacles, "distinguishable", robots, h, seed)
    m = _run(kind, obstacles, "distinguishable", robots, h, seed, faults.FaultPlan(radio_loss=0.2))
    _complete(m)
    assert m["faults"]["radio"]["lost"] > 0
    # A lost share is said again, not waited out: no robot redoes a team's work alone.
    assert m["cumulative_distance"] <= 1.1 * ref["cumulative_distance"]
    assert m["execution_time"] <= 1.6 * ref["execution_time"]


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 10])
@pytest.mark.parametrize("seed", [0, 1])
def test_indistinguishable_survives_scout_crash(kind, obstacles, robots, seed) -> None:
    ref = _run(kind, obstacles, "indistinguishable", robots, 0, seed)
    plan = faults.FaultPlan(crashes=_crashes(robots, seed, ref["execution_time"], scout=True))
    _complete(_run(kind, obstacles, "indistinguishable", robots, 0, seed, plan))


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 10])
def test_indistinguishable_survives_crashes_and_loss(kind, obstacles, robots) -> None:
    ref = _run(kind, obstacles, "indistinguishable", robots, 0, 0)
    plan = faults.FaultPlan(radio_loss=0.2, crashes=_crashes(robots, 0, ref["execution_time"]))
    _complete(_run(kind, obstacles, "indistinguishable", robots, 0, 0, plan))


def test_crashed_scouts_marker_does_not_block_others() -> None:
    """Team 0's scout crashes mid-circuit: its starting marker stays on the start obstacle."""
    plan = faults.FaultPlan(crashes=((0, 5.0),))
    m = _run("grid", 9, "indistinguishable", 4, 0, 0, plan)
    _complete(m)
    assert m["robots_crashed"]

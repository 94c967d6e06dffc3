"""The strategies tolerate radio loss and crashes (docs/algorithms.md, "Faults").

Every run goes through ``simulate`` (the real oracle and strategies, in process) with a
``wait_timeout``, which turns the fault-tolerant protocol on. The survivors must circumnavigate
every obstacle and the run must end (not stall). Fault-free runs without a timeout are pinned by
``test_regression.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from circumnav.deploy import sim
from circumnav.world import faults
from circumnav.world.maps import generators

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
    assert m["stalled"] is False
    assert m["complete"] is True
    # A crashed robot's strategy stops on a "crashed" refusal: that is not a failure.
    assert m["strategy_failures"] == 0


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
    assert m["robots_crashed"] == sorted(r for r, _ in plan.crashes)


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 10])
@pytest.mark.parametrize("h", [0, 1])
@pytest.mark.parametrize("seed", [0, 1])
def test_distinguishable_recovers_lost_shares(kind, obstacles, robots, h, seed) -> None:
    ref = _run(kind, obstacles, "distinguishable", robots, h, seed)
    _complete(ref)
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
    m = _run(kind, obstacles, "indistinguishable", robots, 0, seed, plan)
    _complete(m)
    assert m["robots_crashed"] == [0]


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("robots", [4, 10])
def test_indistinguishable_survives_crashes_and_loss(kind, obstacles, robots) -> None:
    ref = _run(kind, obstacles, "indistinguishable", robots, 0, 0)
    plan = faults.FaultPlan(radio_loss=0.2, crashes=_crashes(robots, 0, ref["execution_time"]))
    m = _run(kind, obstacles, "indistinguishable", robots, 0, 0, plan)
    _complete(m)
    # A robot that finished before its crash time is not crashed.
    carried_out = sorted(c["robot"] for c in m["faults"]["crashed"])
    assert m["robots_crashed"] == carried_out
    assert set(carried_out) <= {r for r, _ in plan.crashes}
    assert m["faults"]["radio"]["lost"] > 0


def test_crashed_scouts_marker_does_not_block_others() -> None:
    """Team 0's scout crashes mid-circuit: its starting marker stays on the start obstacle."""
    plan = faults.FaultPlan(crashes=((0, 5.0),))
    m = _run("grid", 9, "indistinguishable", 4, 0, 0, plan)
    _complete(m)
    assert m["robots_crashed"]


# ---- the default: adaptive waits, and fault tolerance from the first evidence of a fault ------


def _default(kind, obstacles, strategy, robots, h, seed, plan):
    """A run with the default ``wait_timeout`` whose robots are *not* told to expect faults: they
    run the paper's protocol until a wait of their own times out."""
    map_ = generators.generate(kind, obstacles=obstacles, seed=seed)
    return sim.simulate(map_, strategy, robots, backtrack=h, seed=seed, faults=plan, tolerant=False)


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("seed", [0, 1])
def test_default_survives_a_crash_found_at_the_gathering(kind, obstacles, seed) -> None:
    robots, h = 7, 1
    ref = _default(kind, obstacles, "distinguishable", robots, h, seed, None)
    _complete(ref)
    plan = faults.FaultPlan(crashes=_crashes(robots, seed, ref["execution_time"]))
    m = _default(kind, obstacles, "distinguishable", robots, h, seed, plan)
    _complete(m)
    assert m["robots_crashed"]


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("h", [0, 1])
@pytest.mark.parametrize("seed", [0, 1])
def test_default_survives_radio_loss(kind, obstacles, h, seed) -> None:
    # At h = 0 the paper's robots finish when they know of nothing left; a robot that has
    # timed out on a lost share goes back to gather instead (the tolerant protocol), which is
    # what finds the obstacles the lost share would have assigned.
    plan = faults.FaultPlan(radio_loss=0.2)
    m = _default(kind, obstacles, "distinguishable", 10, h, seed, plan)
    _complete(m)
    assert m["faults"]["radio"]["lost"] > 0


@pytest.mark.parametrize("kind,obstacles", MAPS)
@pytest.mark.parametrize("seed", [0, 1])
def test_default_survives_a_crashed_scout_indistinguishable(kind, obstacles, seed) -> None:
    plan = faults.FaultPlan(crashes=((0, 1.0),))  # the first scout, mid-circuit
    m = _default(kind, obstacles, "indistinguishable", 5, 0, seed, plan)
    _complete(m)


def test_waiting_forever_stalls_on_a_crash() -> None:
    """``wait_timeout=None`` is the paper's protocol alone: the team of a crashed scout waits
    for ever, and the oracle ends the run as stalled (``circumnav run`` then exits 3)."""
    map_ = generators.generate("grid", obstacles=9, seed=0)
    m = sim.simulate(
        map_, "distinguishable", 4, wait_timeout=None, faults=faults.FaultPlan(crashes=((0, 1.0),))
    )
    assert m["stalled"] and not m["complete"]

"""The strategies' speed-ups change nothing: the same decisions, the same runs.

The figures below were recorded with ``circumnav.deploy.sim.simulate`` before the strategies were
made fast (linear stack validation, listeners that skip messages they would drop). One change
since then is deliberate: a robot arriving at the root gathering (Sec 3.5) tells only its leader,
not the whole group, so with backtracking ``actions`` (fewer wake-ups of robots waiting at the
root) and ``delivered``/``dropped`` are lower than recorded before; distances, times, per-robot
distances, bitangents travelled and messages sent are the originals. The runs use the
switchable readings as they were then (``BEFORE_OPTIONS``), and the ``few`` point was
re-recorded when that generator changed. Any change of
a decision -- a different route, split, scout, or an extra or missing action -- moves at least
one of them. They also depend on the world (sensing, bitangents, the oracle's ordering): a
deliberate change there may have to re-record them, which this test makes visible.
"""

from __future__ import annotations

import hashlib
from typing import NamedTuple

import pytest

from circumnav.deploy import sim
from circumnav.world.maps import generators


class P(NamedTuple):
    kind: str
    obstacles: int
    strategy: str
    robots: int
    backtrack: int
    seed: int
    cumulative_distance: float
    execution_time: float
    actions: int
    messages: tuple[int, int, int]  # sent, delivered, dropped
    robot_distance: str  # sha256 prefix of repr(list of per-robot distances)
    bitangents_traveled: int


#: The switchable readings as they were when these runs were recorded (options.py; the defaults
#: now share D_i with robots met on a vertex and return after case 2 only when needed).
BEFORE_OPTIONS = {"share_met": False, "return_when_needed": False}

# fmt: off
POINTS = [
    P("grid", 36, "distinguishable", 20, 0, 0, 14063.124270558445, 854.5348378960093, 4486, (10, 28, 0), "ab31edb1acee26f0", 286),  # noqa: E501
    P("grid", 36, "distinguishable", 20, 1, 0, 2871.476750771749, 211.53546728511648, 1136, (91, 177, 52), "430d40565fecf1fb", 35),  # noqa: E501
    P("grid", 36, "distinguishable", 40, 2, 1, 5524.288776315071, 200.86809340937745, 1791, (131, 297, 68), "4499b2e338418c3c", 58),  # noqa: E501
    P("random", 50, "distinguishable", 30, 1, 2, 7605.75228837334, 406.9468615201554, 1327, (83, 167, 56), "6d78451f22adadf6", 49),  # noqa: E501
    # Re-recorded when ``few`` became Voronoi cells (few bitangents per obstacle, Fig 8b).
    P("few", 10, "distinguishable", 7, 3, 0, 3697.622194157535, 951.3072337017476, 298, (16, 28, 5), "90b35c8c85aeba14", 13),  # noqa: E501
    P("grid", 36, "indistinguishable", 30, 0, 0, 26692.28411290977, 4121.484543669632, 9029, (12, 40, 0), "51d86ffe9f05b992", 670),  # noqa: E501
    P("random", 50, "indistinguishable", 25, 0, 3, 236623.90290870672, 47140.709189129884, 39121, (1, 24, 0), "08f09f5a25e6ae07", 2053),  # noqa: E501
    pytest.param(P("grid", 144, "distinguishable", 200, 1, 0, 30791.648326427276, 297.5980665498539, 6725, (515, 1270, 389), "cd7d68a242dbd202", 143), marks=pytest.mark.slow),  # noqa: E501
    pytest.param(P("grid", 144, "indistinguishable", 100, 0, 0, 307642.0268271374, 11059.95652061527, 63484, (34, 166, 0), "6ff175241b4c4a54", 4825), marks=pytest.mark.slow),  # noqa: E501
]
# fmt: on


def _id(p: P) -> str:
    return f"{p.kind}{p.obstacles}-{p.strategy[:5]}-n{p.robots}-h{p.backtrack}-s{p.seed}"


@pytest.mark.parametrize("p", POINTS, ids=lambda p: _id(p) if isinstance(p, P) else None)
def test_same_runs_as_recorded(p: P) -> None:
    map_ = generators.generate(p.kind, obstacles=p.obstacles, seed=p.seed)
    m = sim.simulate(
        map_, p.strategy, p.robots, backtrack=p.backtrack, seed=p.seed, params=BEFORE_OPTIONS
    )
    assert m["complete"]
    assert m["strategy_failures"] == 0
    msgs = m["messages"]
    got = P(
        p.kind,
        p.obstacles,
        p.strategy,
        p.robots,
        p.backtrack,
        p.seed,
        m["cumulative_distance"],
        m["execution_time"],
        m["actions"],
        (msgs["sent"], msgs["delivered"], msgs["dropped"]),
        hashlib.sha256(repr(m["robot_distance"]).encode()).hexdigest()[:16],
        m["bitangents_traveled"],
    )
    assert got == p

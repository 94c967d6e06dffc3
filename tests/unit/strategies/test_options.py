"""The switchable readings of the paper (agents/strategies/options.py): each one's behaviour, and
that the paper-faithful setting is the default."""

from __future__ import annotations

import pytest

from circumnav.agents.strategies.distinguishable import distinguishable
from circumnav.agents.strategies.indistinguishable import indistinguishable
from circumnav.agents.strategies.options import Options
from circumnav.agents.strategies.route import ROOT, Node, common_ancestor
from circumnav.deploy.sim import simulate
from circumnav.protocol.errors import UserError
from circumnav.world.maps.generators import generate
from tests.helpers.graph_world import GraphEnvironment, explore


def test_defaults_are_the_papers() -> None:
    o = Options.parse({})
    assert (o.gather, o.share_met, o.return_when_needed) == ("root", True, True)
    assert Options.parse({"gather": "subtree", "share_met": False}).gather == "subtree"
    for bad in ({"gather": "leaf"}, {"share_met": "yes"}, {"nosuch": 1}, {"max_circuit": 0}):
        with pytest.raises(UserError):
            Options.parse(bad)


def test_common_ancestor() -> None:
    nodes = {
        ROOT: Node(ROOT, None, 0, 0, 1),
        (1, 1): Node((1, 1), ROOT, 0, 0, 2),
        (1, 2): Node((1, 2), (1, 1), 0, 0, 3),
        (1, 3): Node((1, 3), (1, 1), 1, 0, 4),
        (1, 4): Node((1, 4), ROOT, 1, 0, 5),
    }
    assert common_ancestor(nodes, [(1, 2), (1, 3)]) == (1, 1)
    assert common_ancestor(nodes, [(1, 2)]) == (1, 2)
    assert common_ancestor(nodes, [(1, 2), (1, 4)]) == ROOT


def triangle() -> GraphEnvironment:
    """0 - 1 - 2 - 0, indistinguishable: one robot meets the explored obstacle 0 from 2, and
    last of all obstacle 2 again from 0, with nothing left to do."""
    edges = [((0, 0), (1, 0)), ((1, 1), (2, 0)), ((2, 1), (0, 1))]
    return GraphEnvironment([3, 3, 3], edges)


def test_return_only_when_something_is_left_to_do() -> None:
    faithful = explore(triangle(), 1, indistinguishable, distinguishable=False)
    always_return = {"return_when_needed": False}
    always = explore(triangle(), 1, indistinguishable, distinguishable=False, params=always_return)
    for r in (faithful, always):
        assert not r.hung and not r.errors and r.metrics["strategy_failures"] == 0
        assert r.explored() == {0, 1, 2}
    # Always returning costs exactly one bitangent more: back from 2 to 0 at the very end.
    assert always.distance[0] - faithful.distance[0] == pytest.approx(2.0)
    assert sum(always.travels[0].values()) == sum(faithful.travels[0].values()) + 1


def two_teams_meet() -> GraphEnvironment:
    """Obstacle 0 sees 1 and 2; both see 3 at the same vertex (3, 0), so the two teams sent to 1
    and 2 arrive at 3 on one vertex; 3 sees 4, 4 sees 5."""
    edges = [
        ((0, 0), (1, 0)),
        ((0, 1), (2, 0)),
        ((1, 1), (3, 0)),
        ((2, 1), (3, 0)),
        ((3, 1), (4, 0)),
        ((4, 1), (5, 0)),
    ]
    return GraphEnvironment([3, 3, 3, 4, 3, 3], edges)


def test_scouts_share_with_robots_met_on_their_vertex() -> None:
    met = explore(two_teams_meet(), 4, distinguishable)
    alone = explore(two_teams_meet(), 4, distinguishable, params={"share_met": False})
    for r in (met, alone):
        assert not r.hung and not r.errors and r.metrics["strategy_failures"] == 0
        assert r.explored() == {0, 1, 2, 3, 4, 5}
    # Both teams reach obstacle 3 on one vertex at once: with Sec 3.2's sharing each scout's
    # report also reaches the other team's member there (one more delivery per shared report
    # at 3, 4 and 5), and what they learn never makes anyone explore more.
    assert met.messages_delivered == alone.messages_delivered + 3
    assert len(met.explorations) <= len(alone.explorations)


@pytest.mark.parametrize("robots", [3, 10])
def test_subtree_gathering_follows_the_chain(robots: int) -> None:
    m = generate("chain", obstacles=10, seed=1)
    h0 = simulate(m, "distinguishable", robots, backtrack=0, seed=1)
    root = simulate(m, "distinguishable", robots, backtrack=1, seed=1)
    sub = simulate(m, "distinguishable", robots, backtrack=1, seed=1, params={"gather": "subtree"})
    assert h0["complete"] and root["complete"] and sub["complete"]
    # Gathering at the start walks back the whole chain every round (quadratic); gathering at
    # the round's own root walks back one obstacle (linear).
    assert sub["cumulative_distance"] < root["cumulative_distance"] / 2
    # Without backtracking the reading changes nothing.
    h0s = simulate(m, "distinguishable", robots, backtrack=0, seed=1, params={"gather": "subtree"})
    assert h0s["cumulative_distance"] == h0["cumulative_distance"]


def test_subtree_on_a_grid_is_complete() -> None:
    m = generate("grid", obstacles=25, seed=3)
    for h in (1, 2, 3):
        r = simulate(m, "distinguishable", 6, backtrack=h, seed=3, params={"gather": "subtree"})
        assert r["complete"] and r["coverage"] == pytest.approx(1.0)

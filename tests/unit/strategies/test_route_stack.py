"""Routes over the tree and the stack D_i: planning, merging, wire form and validation."""

from __future__ import annotations

from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from circumnav.agents.strategies.route import ROOT, Follow, Node, Travel, hops, plan
from circumnav.agents.strategies.stack import Stack


def tree() -> Stack:
    s = Stack.rooted(10)
    s.mark_explored(ROOT, 6)
    s.push(Node((2, 1), ROOT, 2, 1, 20, back=0, size=4))  # A: from root vertex 2, rank 1
    s.push(Node((2, 2), ROOT, 4, 0, 30, back=1, size=5))  # B
    s.push(Node((3, 1), (2, 1), 3, 2, 40))  # C, child of A at A's vertex 3
    s.explored |= {20, 30}
    return s


def test_plan_down_from_root() -> None:
    s = tree()
    assert plan(s.nodes, ROOT, 0, (3, 1)) == [
        Follow(2, 2),
        Travel(1, (2, 1), 0, down=True),
        Follow(3, 3),
        Travel(2, (3, 1), 0, down=True),
    ]


def test_plan_across_wraps_round_the_common_ancestor() -> None:
    s = tree()
    # From B's vertex 3: back to B's arrival vertex (2 more of 5), up to root vertex 4, then
    # round the root (6 vertices) from 4 to 2, and down to A.
    assert plan(s.nodes, (2, 2), 3, (2, 1)) == [
        Follow(2, 0),
        Travel(1, ROOT, 4, down=False),
        Follow(4, 2),
        Travel(1, (2, 1), 0, down=True),
    ]
    assert hops(s.nodes, (2, 2), (3, 1)) == 3


def test_plan_to_ancestor_ends_on_its_arrival_vertex() -> None:
    s = tree()
    assert plan(s.nodes, (2, 1), 1, ROOT) == [
        Follow(3, 0),
        Travel(0, ROOT, 2, down=False),
        Follow(4, 0),
    ]
    assert plan(s.nodes, ROOT, 0, ROOT) == []


def test_encode_decode_round_trip() -> None:
    s = tree()
    s.assigned.add(40)
    d = Stack.decode(s.encode())
    assert d is not None
    assert d.nodes == s.nodes and d.order == s.order
    assert d.explored == s.explored and d.assigned == s.assigned


def test_merge_unions_knowledge_and_fills_unknowns() -> None:
    a, b = tree(), tree()
    b.nodes[(3, 1)].back = 5
    b.push(Node((4, 1), (2, 2), 1, 0, 50))
    b.explored.add(40)
    a.assigned.add(40)
    a.merge(b)
    assert a.nodes[(3, 1)].back == 5
    assert (4, 1) in a.nodes and 50 in a.order
    assert 40 in a.explored and 40 not in a.assigned
    assert a.unexplored() == [50]


def test_prune_keeps_routes_to_unexplored_only() -> None:
    s = tree()
    s.push(Node((5, 1), (2, 2), 0, 3, 40))  # a second route to C
    s.prune(ROOT)
    assert set(s.nodes) == {ROOT, (2, 1), (3, 1)}  # the nearest route to C, with its ancestors


def test_decode_rejects_broken_trees() -> None:
    good = tree().encode()
    orphan = [[*good[0], 7, 7, 9, 9, 0, 0, 99, -1, 0], [*good[1], 99], good[2], good[3]]
    assert Stack.decode(orphan) is None
    no_root = [good[0][9:], good[1], good[2], good[3]]
    assert Stack.decode(no_root) is None
    assert Stack.decode([good[0][:-1], *good[1:]]) is None
    assert Stack.decode([[True] * 9, [], [], []]) is None
    assert Stack.decode(None) is None


json = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 40) | st.text(max_size=3),
    lambda inner: st.lists(inner, max_size=12),
    max_leaves=60,
)


@given(json)
def test_decode_never_raises(data: Any) -> None:
    Stack.decode(data)
    Stack.decode([data, [], [], []])

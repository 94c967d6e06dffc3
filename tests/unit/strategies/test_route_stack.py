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


def _reference_decode_ok(data: list[Any]) -> bool:
    """The original, quadratic validation of a wire stack: the linear one must agree with it."""
    from circumnav.agents.strategies.route import RouteError, ancestors

    flat, order = data[0], data[1]
    nodes: dict[tuple[int, int], Node] = {}
    for i in range(0, len(flat), 9):
        a, b, pa, pb, offset, rank, colour, back, size = flat[i : i + 9]
        if offset < 0 or rank < 0 or back < -1 or size < 0:
            return False
        parent = None if (pa, pb) == (-1, -1) else (pa, pb)
        if (parent is None) != ((a, b) == ROOT) or (a, b) in nodes:
            return False
        nodes[(a, b)] = Node((a, b), parent, offset, rank, colour, back, size)
    if ROOT not in nodes:
        return False
    for n in nodes.values():
        try:
            ancestors(nodes, n.id)
        except RouteError:
            return False
        if n.parent is not None and nodes[n.parent].size and n.offset >= nodes[n.parent].size:
            return False
    return {n.colour for n in nodes.values()} <= set(order)


small = st.integers(-1, 3)


@st.composite
def wire_stacks(draw: st.DrawFn) -> list[Any]:
    """Mostly well-formed trees, with the odd broken link, cycle, duplicate or bad field."""
    ids = [(0, 0)] + [(draw(st.integers(1, 2)), k) for k in range(draw(st.integers(0, 7)))]
    parents = {nid: draw(st.sampled_from(ids[:i])) for i, nid in enumerate(ids) if i}
    parents[(0, 0)] = (-1, -1)
    if draw(st.booleans()):
        ids = draw(st.permutations(ids))
    flat: list[int] = []
    colours: list[int] = []
    for nid in ids:
        parent = parents[nid]
        if draw(st.integers(0, 9)) == 0:
            parent = draw(st.sampled_from([*ids, (-1, -1), (5, 5)]))
        fields = [draw(st.integers(-1, 3)) if draw(st.integers(0, 9)) == 0 else 1 for _ in range(4)]
        offset, rank, back, size = (
            draw(st.integers(0, 4)),
            fields[1] if fields[1] != 1 else 0,
            fields[2] if fields[2] != 1 else -1,
            draw(st.integers(0, 4)),
        )
        if fields[0] != 1:
            offset = fields[0]
        colour = draw(st.integers(0, 5))
        colours.append(colour)
        flat += [*nid, *parent, offset, rank, colour, back, size]
    order = draw(st.lists(st.integers(0, 5), max_size=8))
    if draw(st.integers(0, 4)):
        order += colours
    return [flat, order, draw(st.lists(small, max_size=3)), draw(st.lists(small, max_size=3))]


@given(wire_stacks())
def test_linear_decode_accepts_exactly_what_the_reference_does(data: list[Any]) -> None:
    got = Stack.decode(data)
    assert (got is not None) == _reference_decode_ok(data)
    if got is not None:
        assert got.order == list(dict.fromkeys(data[1]))
        assert len(got.nodes) * 9 == len(data[0])
        assert got.encode()[0] == data[0]
        assert got.assigned == set(data[3]) - set(data[2])


def test_decode_of_a_deep_tree_is_linear() -> None:
    # A chain 20 000 deep: checking every node's chain separately would take minutes.
    s = Stack.rooted(0)
    prev = ROOT
    for k in range(1, 20_001):
        s.push(Node((1, k), prev, 0, 0, k, back=0, size=1))
        prev = (1, k)
    d = Stack.decode(s.encode())
    assert d is not None and len(d.nodes) == 20_001
    s.nodes[(1, 5)].parent = (1, 20_000)  # a cycle deep down
    assert Stack.decode(s.encode()) is None


# ---- deltas: what a robot learnt since the round began ----------------------------------------


def _grow(stack: Stack, rng: Any, creator: int, steps: int) -> None:
    """Random growth as in a round: new children, filled-in backs and sizes, explored colours."""
    serial = 0
    for _ in range(steps):
        nodes = list(stack.nodes.values())
        kind = rng.randrange(4)
        if kind == 0 or len(nodes) < 2:
            parent = rng.choice(nodes)
            serial += 1
            colour = rng.randrange(30)
            stack.push(
                Node((creator, serial), parent.id, rng.randrange(5), rng.randrange(4), colour)
            )
        elif kind == 1:
            n = rng.choice(nodes)
            if n.back < 0:
                n.back = rng.randrange(4)
        elif kind == 2:
            n = rng.choice(nodes)
            if n.size <= 0:
                stack.mark_explored(n.id, rng.randrange(5, 9))
        else:
            stack.assigned.add(rng.choice(stack.order))


@given(st.integers(0, 10**6), st.integers(0, 12), st.integers(0, 12), st.integers(0, 12))
def test_merging_a_delta_is_merging_the_whole_stack(seed: int, a: int, b: int, c: int) -> None:
    import random

    rng = random.Random(seed)
    base = Stack.rooted(100)
    _grow(base, rng, 1, a)
    snapshot = base.snapshot()
    member = Stack.decode(base.encode())
    leader = Stack.decode(base.encode())
    assert member is not None and leader is not None
    _grow(member, rng, 2, b)
    _grow(leader, rng, 3, c)
    whole = Stack.decode(leader.encode())
    assert whole is not None
    whole.merge(member)
    delta = Stack.decode(member.since(snapshot).encode(), partial=True)
    assert delta is not None
    leader.merge(delta)
    assert leader.encode() == whole.encode()
    assert len(member.since(snapshot).encode()[0]) <= len(member.encode()[0])

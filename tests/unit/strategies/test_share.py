"""Team messages: compact, round-tripping, and harmless when malformed."""

from __future__ import annotations

from typing import Any

import msgpack
from hypothesis import given
from hypothesis import strategies as st

from circumnav.agents.strategies import share
from circumnav.agents.strategies.route import ROOT, Node
from circumnav.agents.strategies.stack import Stack


def stack() -> Stack:
    s = Stack.rooted(1)
    s.mark_explored(ROOT, 4)
    s.push(Node((2, 1), ROOT, 1, 0, 2))
    return s


def test_round_trip_all_kinds() -> None:
    s = stack()
    msgs: list[share.Message] = [
        share.Explored(0, 3, s, {1: (2, 1), 5: (2, 1)}),
        share.Arrive(2, s),
        share.Go(1, s, {1: (2, 1)}, [1, 2]),
        share.NodeReport(4, 5, [(0, 1), (3, 0)]),
        share.Abandon(7),
    ]
    for msg in msgs:
        wire = msgpack.unpackb(msgpack.packb(share.encode(msg)), strict_map_key=False)
        back = share.decode(wire)
        assert type(back) is type(msg)
        assert share.encode(back) == share.encode(msg)


def test_assignment_to_unknown_node_is_rejected() -> None:
    wire = share.encode(share.Explored(0, 0, stack(), {1: (2, 1)}))
    wire[4] = [1, 9, 9]
    assert share.decode(wire) is None


def test_node_report_offsets_checked() -> None:
    assert share.decode([share.NODE, 0, 3, [5, 0]]) is None
    assert share.decode([share.NODE, 0, 0, []]) is None


json = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 50) | st.floats() | st.text(max_size=3),
    lambda inner: st.lists(inner, max_size=8) | st.dictionaries(st.text(max_size=2), inner),
    max_leaves=15,
)


@given(st.sampled_from([31, 32, 33, 41, 42, 0]), st.lists(json, max_size=5))
def test_decode_never_raises(tag: int, rest: list[Any]) -> None:
    share.decode([tag, *rest])
    share.decode(rest)

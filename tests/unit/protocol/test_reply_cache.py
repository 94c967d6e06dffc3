"""A reply carrying an observation is encoded from cached observation bytes: exactly the bytes
of the plain encoder, whatever fields repeat and whatever odd values they hold."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.protocol import codec
from circumnav.protocol import messages as m
from tests.unit.protocol.test_codec import message

VIEWS = st.lists(message(m.BitangentView), max_size=5).map(tuple)
#: Values that compare (and hash) equal but pack differently: the cache must not mix them up.
ODOMETRY = st.sampled_from([0.0, -0.0, 0, 1, 1.0, 2.5, True])
SMALL_INT = st.sampled_from([None, 0, 1, 2, True, False])
CONVEX = st.sampled_from([True, False, 1, 0])


@st.composite
def observations(draw: st.DrawFn, pool: list[tuple[m.BitangentView, ...]]) -> m.Observation:
    crowd = draw(st.integers(0, 5)) == 0  # now and then someone or something is there
    return m.Observation(
        bitangents=draw(st.sampled_from(pool)),
        markers=draw(st.lists(message(m.MarkerView), max_size=2).map(tuple)) if crowd else (),
        robots=(draw(st.integers(0, 9)),) if crowd else (),
        colour=draw(SMALL_INT),
        arrival_rank=draw(SMALL_INT),
        traveled=draw(ODOMETRY),
        convex=draw(CONVEX),
    )


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_cached_replies_are_the_plain_bytes(data: st.DataObject) -> None:
    codec._OBS_CACHE.clear()
    pool = data.draw(st.lists(VIEWS, min_size=1, max_size=3))
    # Equal lists that are different objects, as a fresh decode would make them.
    pool += [tuple(list(v)) for v in pool if v]
    replies: list[Any] = []
    for i in range(data.draw(st.integers(1, 30))):
        obs = data.draw(observations(pool))
        replies.append(m.Reply(data.draw(st.integers(0, 2000)), i, float(i) / 3, obs))
    for reply in replies:
        assert codec.encode_reply(reply) == codec.encode(reply)


def test_repeated_observations_are_served_from_the_cache() -> None:
    codec._OBS_CACHE.clear()
    views = (m.BitangentView(0, 1.0), m.BitangentView(1, 2.0))
    obs = m.Observation(bitangents=views, markers=(), robots=(), traveled=3.0, arrival_rank=1)
    first = codec.encode_reply(m.Reply(1, 0, 0.5, obs))
    assert len(codec._OBS_CACHE) == 1
    second = codec.encode_reply(m.Reply(2, 7, 1.5, obs))
    assert len(codec._OBS_CACHE) == 1
    assert first != second and second == codec.encode(m.Reply(2, 7, 1.5, obs))


@pytest.mark.parametrize(
    "field, a, b",
    [
        ("traveled", 0.0, -0.0),
        ("traveled", 1.0, 1),
        ("traveled", 1.0, True),
        ("convex", True, 1),
        ("colour", 1, True),
        ("arrival_rank", 0, False),
    ],
)
def test_equal_values_that_pack_differently_are_not_mixed_up(field: str, a: Any, b: Any) -> None:
    codec._OBS_CACHE.clear()
    views = (m.BitangentView(0, 1.0),)
    for value in (a, b, a):
        obs = dataclasses.replace(
            m.Observation(bitangents=views, markers=(), robots=()), **{field: value}
        )
        reply = m.Reply(1, 0, 0.5, obs)
        assert codec.encode_reply(reply) == codec.encode(reply)

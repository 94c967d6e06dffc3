"""The codec: every message survives a round trip; hostile bytes only ever raise DecodeError."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import msgpack
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError

TOP_LEVEL: tuple[type, ...] = (
    *m.ACTIONS,
    *m.RESULTS,
    m.Delivered,
    m.Command,
    m.Reply,
    m.Status,
    m.Join,
    m.Welcome,
    m.JoinRefused,
)
NESTED: tuple[type, ...] = (m.BitangentView, m.MarkerView, m.TargetView)
ALL: tuple[type, ...] = TOP_LEVEL + NESTED
TAGS = sorted({cls.TAG for cls in ALL})  # type: ignore[attr-defined]

_MAX_INT = 2**63 - 1


def _for_type(tp: Any, meta: typing.Mapping[str, Any]) -> st.SearchStrategy[Any]:
    """A strategy for valid values of one annotated field (honouring min/max metadata)."""
    if tp == tuple[m.BitangentView, ...]:
        # A vertex's bitangents are sorted: element i has rank i (the codec sends ranks implied).
        return st.lists(message(m.BitangentView), max_size=4).map(
            lambda bs: tuple(dataclasses.replace(b, rank=i) for i, b in enumerate(bs))
        )
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        rest = [a for a in args if a is not type(None)]
        if all(dataclasses.is_dataclass(a) for a in rest):
            inner = st.one_of(*[message(a) for a in rest])
        else:
            (only,) = rest
            inner = _for_type(only, meta)
        return st.none() | inner if type(None) in args else inner
    if origin is Literal:
        return st.sampled_from(get_args(tp))
    if origin is tuple:
        return st.lists(_for_type(get_args(tp)[0], {}), max_size=4).map(tuple)
    if dataclasses.is_dataclass(tp):
        return message(tp)  # type: ignore[arg-type]
    lo, hi = meta.get("min"), meta.get("max")
    if tp is bool:
        return st.booleans()
    if tp is int:
        return st.integers(
            min_value=-_MAX_INT if lo is None else lo, max_value=_MAX_INT if hi is None else hi
        )
    if tp is float:
        return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)
    if tp is str:
        return st.text(max_size=20)
    if tp is bytes:
        return st.binary(max_size=40)
    raise TypeError(tp)


def message(cls: type) -> st.SearchStrategy[Any]:
    """A strategy for valid instances of a message dataclass, derived from its annotations."""
    hints = get_type_hints(cls)
    fields = {f.name: _for_type(hints[f.name], f.metadata) for f in dataclasses.fields(cls)}
    return st.builds(cls, **fields)


any_top_level = st.one_of(*[message(cls) for cls in TOP_LEVEL])


@pytest.mark.parametrize("cls", TOP_LEVEL, ids=lambda c: c.__name__)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_round_trip_every_message_type(cls: type, data: st.DataObject) -> None:
    msg = data.draw(message(cls))
    payload = codec.encode(msg)
    assert codec.decode(payload) == msg
    assert codec.decode(payload, expect=cls) == msg


@settings(max_examples=200, deadline=None)
@given(any_top_level)
def test_decode_with_wrong_expectation_is_a_decode_error(msg: Any) -> None:
    other = m.Status if type(msg) is not m.Status else m.Command
    with pytest.raises(DecodeError):
        codec.decode(codec.encode(msg), expect=other)


def test_every_tag_is_covered() -> None:
    # A new message type must be added to the tuples above, or this test will not exercise it.
    assert set(TAGS) == set(codec._BY_TAG)


def _decode_or_decode_error(payload: bytes) -> None:
    """The contract: a message comes back, or DecodeError is raised -- nothing else."""
    try:
        result = codec.decode(payload)
    except DecodeError:
        return
    assert type(result) in ALL


@settings(max_examples=1500, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_only_raise_decode_error(payload: bytes) -> None:
    _decode_or_decode_error(payload)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_top_level, st.data())
def test_corrupted_valid_payloads_only_raise_decode_error(msg: Any, data: st.DataObject) -> None:
    payload = bytearray(codec.encode(msg))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(payload) - 1))
        payload[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(payload)))
    _decode_or_decode_error(bytes(payload[:cut]))


# Anything msgpack can carry, including values no message field accepts.
msgpack_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**63), max_value=2**64 - 1)
    | st.floats()  # NaN and infinities included on purpose
    | st.text(max_size=10)
    | st.binary(max_size=10),
    lambda children: (
        st.lists(children, max_size=5)
        | st.dictionaries(
            st.text(max_size=5) | st.integers(-(2**63), 2**63 - 1), children, max_size=3
        )
    ),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(msgpack_values)
def test_wrong_shapes_only_raise_decode_error(value: Any) -> None:
    _decode_or_decode_error(msgpack.packb(value, use_bin_type=True))


@settings(max_examples=400, deadline=None)
@given(
    st.sampled_from([m.SCHEMA_VERSION] * 6 + [m.SCHEMA_VERSION + 1, True]),
    st.sampled_from(TAGS),
    st.lists(msgpack_values, max_size=9),
)
def test_known_tags_with_wrong_fields_only_raise_decode_error(
    version: Any, tag: int, fields: list[Any]
) -> None:
    # Reach the per-field validators: right envelope, wrong contents.
    _decode_or_decode_error(msgpack.packb([version, tag, *fields], use_bin_type=True))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(TAGS), st.sampled_from(TAGS), st.lists(msgpack_values, max_size=6))
def test_nested_messages_with_wrong_fields_only_raise_decode_error(
    outer: int, inner: int, fields: list[Any]
) -> None:
    nested = [inner, *fields]
    for body in ([outer, 1, 2, nested], [outer, 1, 2, 0.5, nested], [outer, [nested], [], []]):
        _decode_or_decode_error(msgpack.packb([m.SCHEMA_VERSION, *body], use_bin_type=True))


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\xc1",  # never-used msgpack byte
        msgpack.packb([m.SCHEMA_VERSION]),
        msgpack.packb([m.SCHEMA_VERSION, 999]),
        msgpack.packb([m.SCHEMA_VERSION, m.TravelBitangent.TAG, -1]),
        msgpack.packb([m.SCHEMA_VERSION, m.TravelBitangent.TAG, True]),
        msgpack.packb([m.SCHEMA_VERSION, m.Wait.TAG, float("nan")]),
        msgpack.packb([m.SCHEMA_VERSION, m.Wait.TAG, float("inf")]),
        msgpack.packb([m.SCHEMA_VERSION, m.PlaceMarker.TAG, "nonsense"]),
        msgpack.packb({"version": 1}),
        b"\x81\x01\x02",  # a map with an integer key
        b"\x91" * 100_000 + b"\xc0",  # absurdly deep nesting
        b"\xdd\xff\xff\xff\xff",  # claims a 4-billion-element array
        b"\x00" * (codec.MAX_PAYLOAD + 1),
    ],
)
def test_hostile_payloads(payload: bytes) -> None:
    with pytest.raises(DecodeError):
        codec.decode(payload)


def test_too_many_items_is_refused() -> None:
    payload = msgpack.packb(
        [m.SCHEMA_VERSION, m.Observation.TAG, [[], None], [], list(range(100_001))]
    )
    with pytest.raises(DecodeError, match="more than"):
        codec.decode(payload)


@pytest.mark.parametrize("bad", [[1, 2, True], [1, 2.0], [1, "2"], [1, None], [[1]]])
def test_int_lists_refuse_anything_but_ints(bad: list[Any]) -> None:
    # The fast path for robot id lists must refuse what the item-by-item path refuses.
    obs = m.Observation(bitangents=(), markers=(), robots=(1, 2))
    good = codec.encode(m.Reply(robot=0, seq=1, time=0.0, result=obs))
    assert codec.decode(good, m.Reply).result.robots == (1, 2)
    raw = msgpack.unpackb(good, raw=False)
    text = repr(raw)
    assert "[1, 2]" in text
    hostile = msgpack.packb(_replace_list(raw, [1, 2], bad), use_bin_type=True)
    with pytest.raises(DecodeError):
        codec.decode(hostile, m.Reply)


def _replace_list(obj: Any, old: list[Any], new: list[Any]) -> Any:
    if obj == old and isinstance(obj, list):
        return new
    if isinstance(obj, list):
        return [_replace_list(x, old, new) for x in obj]
    return obj


# ---------------------------------------------------------------------- compiled vs closures

_ODD_VALUES = st.sampled_from(
    [
        None,
        True,
        False,
        -1,
        0,
        7,
        2**70,
        1.5,
        -0.5,
        float("nan"),
        float("inf"),
        6.4,
        "x",
        "",
        b"b",
        [],
        [1, 2],
        [1, "x"],
        [True],
        [[1, 2], None],
        [[0.5], [1]],
        {"a": 1},
    ]
)


def _generic_decode(obj: Any) -> Any:
    cls = codec._BY_TAG[obj[0]]
    return codec._GENERIC_DECODERS[cls](obj, "")


def _compiled_decode(obj: Any) -> Any:
    cls = codec._BY_TAG[obj[0]]
    return codec._DECODERS[cls](obj, "")


def _outcome(fn: Any, obj: Any) -> tuple[str, Any]:
    try:
        return "ok", fn(obj)
    except DecodeError as exc:
        return "error", str(exc)
    except (TypeError, ValueError) as exc:  # decode() turns these into DecodeError too
        return "error", type(exc).__name__


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.__name__)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_compiled_codec_behaves_like_the_annotation_closures(
    cls: type, data: st.DataObject
) -> None:
    assert codec._DECODERS[cls] is not codec._GENERIC_DECODERS[cls]  # really compiled
    msg = data.draw(message(cls))
    body = codec._GENERIC_ENCODERS[cls](msg)
    assert codec._ENCODERS[cls](msg) == body
    obj = msgpack.unpackb(msgpack.packb(body, use_bin_type=True), raw=False)
    assert _outcome(_compiled_decode, obj) == _outcome(_generic_decode, obj) == ("ok", msg)
    # Corrupt some fields (or drop trailing ones) and compare what each side says.
    for _ in range(data.draw(st.integers(1, 3))):
        if len(obj) > 1 and data.draw(st.booleans()):
            i = data.draw(st.integers(1, len(obj) - 1))
            obj[i] = data.draw(_ODD_VALUES)
        else:
            obj = obj[: data.draw(st.integers(1, len(obj)))]
        assert _outcome(_compiled_decode, obj) == _outcome(_generic_decode, obj)


# ---------------------------------------------------------------------- float columns

_FLOAT_ITEMS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.booleans(),
    st.sampled_from(["x", None, b"b", [1.0]]),
)


def _float_column_reference(v: list[Any]) -> tuple[str, Any]:
    """A column of floats decoded item by item (the checks of one float field, in order)."""
    item = codec._scalar_decoder(float, None)
    try:
        return "ok", tuple(item(x, f"Steer.goal[{i}]") for i, x in enumerate(v))
    except DecodeError as exc:
        return "error", str(exc)


@settings(max_examples=300, deadline=None)
@given(column=st.lists(_FLOAT_ITEMS, max_size=6), floats_only=st.booleans())
def test_float_columns_decode_as_item_by_item(column: list[Any], floats_only: bool) -> None:
    # The fast path for float columns (a Steer has a dozen) must accept exactly the values, and
    # give exactly the results and the errors, of checking each item on its own.
    if floats_only:
        column = [float(x) for x in column if type(x) in (float, int) and abs(x) < 2**60]
    e: tuple[Any, ...] = ()
    steer = m.Steer((1.0, 2.0), (0.0, 0.0), e, e, e, e, e, e, e, e, e, e, e)
    obj = msgpack.unpackb(
        msgpack.packb(codec._GENERIC_ENCODERS[m.Steer](steer), use_bin_type=True), raw=False
    )
    obj[1] = column
    want = _float_column_reference(column)
    for decode in (codec._DECODERS[m.Steer], codec._GENERIC_DECODERS[m.Steer]):
        got = _outcome(lambda o, d=decode: d(o, ""), obj)
        if want[0] == "ok":
            assert got[0] == "ok" and got[1].goal == want[1]
            assert all(type(x) is float for x in got[1].goal)
        else:
            assert got == want

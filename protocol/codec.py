"""The one msgpack codec for every wire message.

A top-level payload is the msgpack array ``[SCHEMA_VERSION, TAG, field_1, field_2, ...]``; nested
messages are ``[TAG, field_1, ...]``. Arrays, not maps, keep payloads small and decoding fast.

Decoding checks everything -- version, tag, arity, each field's type, ``None``-ability and range --
from the dataclass annotations, so a new message type needs no codec code. Anything wrong raises
:class:`~circumnav.protocol.errors.DecodeError`; nothing else escapes :func:`decode`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import msgpack

from circumnav.protocol import messages as m
from circumnav.protocol.blobs import SHARE_MIN, with_shared
from circumnav.protocol.errors import DecodeError

T = TypeVar("T")

#: Payloads larger than this are refused before msgpack even looks at them.
MAX_PAYLOAD = 4 * 1024 * 1024
#: No tuple field may hold more elements than this (a hostile peer cannot make us allocate).
MAX_ITEMS = 100_000

_Decoder = Callable[[Any, str], Any]
_Encoder = Callable[[Any], Any]

_BY_TAG: dict[int, type] = {}
_DECODERS: dict[type, _Decoder] = {}
_ENCODERS: dict[type, _Encoder] = {}
# The closures built from the annotations: the reference the compiled ones are tested against,
# and what compiled code calls for the fields it does not inline.
_GENERIC_DECODERS: dict[type, _Decoder] = {}
_GENERIC_ENCODERS: dict[type, _Encoder] = {}


_INT_ONLY = frozenset({int})
_FLOAT_ONLY = frozenset({float})


def _fail(path: str, what: str) -> typing.NoReturn:
    raise DecodeError(f"{path}: {what}")


def _range_check(meta: typing.Mapping[str, Any]) -> Callable[[Any, str], None] | None:
    lo = meta.get("min")
    hi = meta.get("max")
    if lo is None and hi is None:
        return None

    def check(value: Any, path: str) -> None:
        if lo is not None and value < lo:
            _fail(path, f"{value!r} is below {lo}")
        if hi is not None and value > hi:
            _fail(path, f"{value!r} is above {hi}")

    return check


def _decoder_for(tp: Any, meta: typing.Mapping[str, Any]) -> _Decoder:
    if tp == tuple[m.BitangentView, ...]:
        return _decode_bitangents
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return _union_decoder(tp, meta)
    if origin is Literal:
        allowed = frozenset(get_args(tp))

        def dec_lit(v: Any, path: str) -> Any:
            if not isinstance(v, str) or v not in allowed:
                _fail(path, f"expected one of {sorted(allowed)}, got {v!r}")
            return v

        return dec_lit
    if origin is tuple:
        return _tuple_decoder(tp)
    if dataclasses.is_dataclass(tp):
        return _message_union_decoder((tp,))  # type: ignore[arg-type]
    return _scalar_decoder(tp, _range_check(meta))


def _union_decoder(tp: Any, meta: typing.Mapping[str, Any]) -> _Decoder:
    args = get_args(tp)
    nullable = type(None) in args
    rest = tuple(a for a in args if a is not type(None))
    if rest and all(dataclasses.is_dataclass(a) for a in rest):
        inner = _message_union_decoder(rest)
    elif len(rest) == 1:
        inner = _decoder_for(rest[0], meta)
    else:
        raise TypeError(f"unsupported union {tp!r}")
    if not nullable:
        return inner

    def dec_opt(v: Any, path: str) -> Any:
        return None if v is None else inner(v, path)

    return dec_opt


def _tuple_decoder(tp: Any) -> _Decoder:
    args = get_args(tp)
    if len(args) != 2 or args[1] is not Ellipsis:
        raise TypeError(f"only tuple[X, ...] is supported, got {tp!r}")
    item = _decoder_for(args[0], {})
    if args[0] is int:
        # Robot id lists can be hundreds long (everyone at the start vertex): check the
        # element types at C speed, and only walk item by item to name a bad one.
        def dec_int_tuple(v: Any, path: str) -> Any:
            if not isinstance(v, (list, tuple)):
                _fail(path, f"expected a list, got {type(v).__name__}")
            if len(v) > MAX_ITEMS:
                _fail(path, f"{len(v)} items is more than {MAX_ITEMS}")
            if set(map(type, v)) <= _INT_ONLY:
                return tuple(v)
            return tuple(item(x, f"{path}[{i}]") for i, x in enumerate(v))

        return dec_int_tuple
    if args[0] is float:
        # A Steer carries a dozen float columns per control step: check a column of plain
        # finite floats at C speed, and walk item by item (converting ints, naming a bad item)
        # only when it holds anything else. The same values and the same errors either way.
        def dec_float_tuple(v: Any, path: str) -> Any:
            if not isinstance(v, (list, tuple)):
                _fail(path, f"expected a list, got {type(v).__name__}")
            if len(v) > MAX_ITEMS:
                _fail(path, f"{len(v)} items is more than {MAX_ITEMS}")
            if set(map(type, v)) <= _FLOAT_ONLY and all(map(math.isfinite, v)):
                return tuple(v)
            return tuple(item(x, f"{path}[{i}]") for i, x in enumerate(v))

        return dec_float_tuple

    def dec_tuple(v: Any, path: str) -> Any:
        if not isinstance(v, (list, tuple)):
            _fail(path, f"expected a list, got {type(v).__name__}")
        if len(v) > MAX_ITEMS:
            _fail(path, f"{len(v)} items is more than {MAX_ITEMS}")
        return tuple(item(x, f"{path}[{i}]") for i, x in enumerate(v))

    return dec_tuple


def _scalar_decoder(tp: Any, check: Any) -> _Decoder:
    if tp is bool:

        def dec_bool(v: Any, path: str) -> Any:
            if not isinstance(v, bool):
                _fail(path, f"expected a bool, got {type(v).__name__}")
            return v

        return dec_bool
    if tp is int:

        def dec_int(v: Any, path: str) -> Any:
            if not isinstance(v, int) or isinstance(v, bool):
                _fail(path, f"expected an int, got {type(v).__name__}")
            if check is not None:
                check(v, path)
            return v

        return dec_int
    if tp is float:

        def dec_float(v: Any, path: str) -> Any:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                _fail(path, f"expected a number, got {type(v).__name__}")
            v = float(v)
            if not math.isfinite(v):
                _fail(path, f"{v!r} is not finite")
            if check is not None:
                check(v, path)
            return v

        return dec_float
    return _text_decoder(tp)


def _text_decoder(tp: Any) -> _Decoder:
    if tp is str:

        def dec_str(v: Any, path: str) -> Any:
            if not isinstance(v, str):
                _fail(path, f"expected a string, got {type(v).__name__}")
            return v

        return dec_str
    if tp is bytes:

        def dec_bytes(v: Any, path: str) -> Any:
            if not isinstance(v, (bytes, bytearray)):
                _fail(path, f"expected bytes, got {type(v).__name__}")
            return bytes(v)

        return dec_bytes
    raise TypeError(f"unsupported field type {tp!r}")


def _message_union_decoder(classes: tuple[type, ...]) -> _Decoder:
    allowed = {c.TAG: c for c in classes}  # type: ignore[attr-defined]

    def dec(v: Any, path: str) -> Any:
        if not isinstance(v, (list, tuple)) or not v:
            _fail(path, "expected a message array")
        tag = v[0]
        cls = allowed.get(tag) if isinstance(tag, int) and not isinstance(tag, bool) else None
        if cls is None:
            _fail(path, f"unexpected message tag {tag!r}")
        return _DECODERS[cls](v, path)

    return dec


def _build(cls: type) -> None:
    hints = get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls)]
    names = [f.name for f in fields]
    required = sum(
        1
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    decoders = [_decoder_for(hints[f.name], f.metadata) for f in fields]
    name = cls.__name__
    n = len(fields)

    def decode_fields(v: Any, path: str) -> Any:
        # v is [TAG, *fields]; trailing optional fields may be omitted by older peers.
        count = len(v) - 1
        if count < required or count > n:
            _fail(path or name, f"{name} takes {required}..{n} fields, got {count}")
        kwargs = {}
        for i in range(count):
            fname = names[i]
            kwargs[fname] = decoders[i](v[i + 1], f"{path or name}.{fname}")
        return cls(**kwargs)

    fields_getters = [f.name for f in fields]
    tag = cls.TAG  # type: ignore[attr-defined]
    field_encoders: list[_Encoder | None] = []
    for f in fields:
        tp = hints[f.name]
        field_encoders.append(_encoder_for(tp))

    def encode_fields(obj: Any) -> Any:
        out: list[Any] = [tag]
        for fname, enc in zip(fields_getters, field_encoders, strict=True):
            value = getattr(obj, fname)
            out.append(enc(value) if enc is not None and value is not None else value)
        return out

    _GENERIC_DECODERS[cls] = decode_fields
    _GENERIC_ENCODERS[cls] = encode_fields
    _DECODERS[cls] = _compiled_decoder(cls, hints, fields, decoders) or decode_fields
    _ENCODERS[cls] = _compiled_encoder(cls, hints, fields, field_encoders) or encode_fields
    if tag in _BY_TAG and _BY_TAG[tag] is not cls:
        raise TypeError(f"duplicate message tag {tag} ({_BY_TAG[tag].__name__}, {name})")
    _BY_TAG[tag] = cls


def _encoder_for(tp: Any) -> _Encoder | None:
    if tp == tuple[m.BitangentView, ...]:
        return _encode_bitangents
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        rest = tuple(a for a in get_args(tp) if a is not type(None))
        if rest and all(dataclasses.is_dataclass(a) for a in rest):
            return _encode_any
        if len(rest) == 1:
            return _encoder_for(rest[0])
        return None
    if origin is tuple:
        item = _encoder_for(get_args(tp)[0])
        if item is None:
            return list
        return lambda v: [item(x) for x in v]
    if dataclasses.is_dataclass(tp):
        return _encode_any
    return None


# ---------------------------------------------------------------------- compiled fast paths
#
# The closures above interpret the annotations on every message: one call per field, an error
# path string per field, keyword construction. The oracle and every agent decode and encode one
# message per robot action, so each class also gets a function generated from the same
# annotations (as dataclasses generates __init__): scalar fields are checked inline, error paths
# are built only on failure, everything else calls the closure of that field. The behaviour --
# the values accepted, the result, the DecodeError message -- is the closures'; a hypothesis test
# (tests/unit/protocol/test_codec.py) compares the two on valid and corrupted messages.


def _scalar_check(tp: Any, meta: typing.Mapping[str, Any], x: str, where: str) -> list[str] | None:
    """Source lines checking (and normalising) variable ``x`` of scalar type ``tp``; ``None`` if
    ``tp`` is not a scalar this generator inlines. ``where`` is the error path expression."""
    lo, hi = meta.get("min"), meta.get("max")
    rng = []
    if lo is not None:
        rng += [f"if {x} < {lo!r}:", f"    _fail({where}, f'{{{x}!r}} is below {lo}')"]
    if hi is not None:
        rng += [f"if {x} > {hi!r}:", f"    _fail({where}, f'{{{x}!r}} is above {hi}')"]
    if tp is int:
        return [
            f"if type({x}) is not int and (isinstance({x}, bool) or not isinstance({x}, int)):",
            f"    _fail({where}, f'expected an int, got {{type({x}).__name__}}')",
            *rng,
        ]
    if tp is float:
        return [
            f"if type({x}) is not float:",
            f"    if isinstance({x}, bool) or not isinstance({x}, (int, float)):",
            f"        _fail({where}, f'expected a number, got {{type({x}).__name__}}')",
            f"    {x} = float({x})",
            f"if not _isfinite({x}):",
            f"    _fail({where}, f'{{{x}!r}} is not finite')",
            *rng,
        ]
    if tp is bool:
        return [
            f"if {x} is not True and {x} is not False:",
            f"    _fail({where}, f'expected a bool, got {{type({x}).__name__}}')",
        ]
    if tp is str:
        return [
            f"if not isinstance({x}, str):",
            f"    _fail({where}, f'expected a string, got {{type({x}).__name__}}')",
        ]
    return None


def _compiled_decoder(
    cls: type, hints: dict[str, Any], fields: list[Any], decoders: list[_Decoder]
) -> _Decoder | None:
    if any(f.default_factory is not dataclasses.MISSING or f.kw_only is True for f in fields):
        return None
    name = cls.__name__
    n = len(fields)
    required = sum(1 for f in fields if f.default is dataclasses.MISSING)
    env: dict[str, Any] = {
        "_fail": _fail,
        "_isfinite": math.isfinite,
        "_cls": cls,
        "_INT_ONLY": _INT_ONLY,
        "_FLOAT_ONLY": _FLOAT_ONLY,
    }
    lines = [
        "def decode(v, path):",
        "    count = len(v) - 1",
        f"    if count < {required} or count > {n}:",
        f"        _fail(path or {name!r}, f'{name} takes {required}..{n} fields, got {{count}}')",
    ]
    for i, f in enumerate(fields):
        x = f"x{i}"
        where = f"(path or {name!r}) + {'.' + f.name!r}"
        tp = hints[f.name]
        env[f"_dec{i}"] = decoders[i]
        body: list[str] | None
        origin = get_origin(tp)
        nullable = False
        inner = tp
        if origin in (Union, types.UnionType):
            args = get_args(tp)
            rest = tuple(a for a in args if a is not type(None))
            if len(rest) == 1 and not dataclasses.is_dataclass(rest[0]):
                nullable, inner = type(None) in args, rest[0]
        body = _scalar_check(inner, f.metadata, x, where)
        if body is not None and nullable:
            body = [f"if {x} is not None:", *("    " + b for b in body)]
        if body is None and tp == tuple[int, ...]:
            body = [
                f"if type({x}) is list and len({x}) <= {MAX_ITEMS} and "
                f"set(map(type, {x})) <= _INT_ONLY:",
                f"    {x} = tuple({x})",
                "else:",
                f"    {x} = _dec{i}({x}, {where})",
            ]
        if body is None and tp == tuple[float, ...]:
            body = [
                f"if type({x}) is list and len({x}) <= {MAX_ITEMS} and "
                f"set(map(type, {x})) <= _FLOAT_ONLY and all(map(_isfinite, {x})):",
                f"    {x} = tuple({x})",
                "else:",
                f"    {x} = _dec{i}({x}, {where})",
            ]
        if body is None:  # anything else: the field's own closure
            body = [f"{x} = _dec{i}({x}, {where})"]
        get = [f"{x} = v[{i + 1}]"]
        if i >= required:
            env[f"_default{i}"] = f.default
            get = [f"if count > {i}:", f"    {x} = v[{i + 1}]"]
            get += ["    " + b for b in body]
            get += ["else:", f"    {x} = _default{i}"]
            body = []
        lines += ["    " + b for b in (*get, *body)]
    lines.append(f"    return _cls({', '.join(f'x{i}' for i in range(n))})")
    exec("\n".join(lines), env)  # the source is built above from the annotations only
    return env["decode"]  # type: ignore[no-any-return]


def _compiled_encoder(
    cls: type, hints: dict[str, Any], fields: list[Any], encoders: list[_Encoder | None]
) -> _Encoder | None:
    env: dict[str, Any] = {}
    items = [repr(cls.TAG)]  # type: ignore[attr-defined]
    for i, (f, enc) in enumerate(zip(fields, encoders, strict=True)):
        value = f"obj.{f.name}"
        if enc is None:
            items.append(value)
        else:
            env[f"_enc{i}"] = enc
            items.append(f"(None if {value} is None else _enc{i}({value}))")
    src = f"def encode(obj):\n    return [{', '.join(items)}]"
    exec(src, env)  # the source is built above from the annotations only
    return env["encode"]  # type: ignore[no-any-return]


# The bitangent list is most of every observation, so it travels in columns -- angles, then
# colours (or nil) -- with the rank implied by the position. This is several times cheaper to
# encode and decode than one nested array per bitangent, and the oracle sends the same (static)
# list of a vertex many times, so its columns are cached by identity.
_BT_CACHE: dict[int, tuple[Any, list[Any]]] = {}


def _encode_bitangents(views: Any) -> list[Any]:
    hit = _BT_CACHE.get(id(views))
    if hit is not None and hit[0] is views:
        return hit[1]
    colours = [b.colour for b in views]
    out = [[b.angle for b in views], None if all(c is None for c in colours) else colours]
    if len(_BT_CACHE) > 100_000:
        _BT_CACHE.clear()
    _BT_CACHE[id(views)] = (views, out)
    return out


_ANGLE_MAX = dict(dataclasses.fields(m.BitangentView)[1].metadata)["max"]


# A receiver sees the same vertex's list many times too: decoded lists are cached by value, so
# that a repeated list costs a hash instead of one dataclass per bitangent. The views are frozen,
# so sharing them is safe; the cache is bounded.
_BT_DECODED: dict[tuple[Any, ...], tuple[m.BitangentView, ...]] = {}
_BT_DECODED_MAX = 50_000


def _decode_bitangents(v: Any, path: str) -> Any:
    if not isinstance(v, list) or len(v) != 2:
        _fail(path, "expected [angles, colours]")
    angles, colours = v
    if not isinstance(angles, list) or len(angles) > MAX_ITEMS:
        _fail(path, "angles must be a list")
    # Checked before the cache is consulted: 1 == 1.0 == True, so a hit proves nothing of types.
    for a in angles:
        if type(a) is not float or not 0.0 <= a <= _ANGLE_MAX:
            _fail(path, f"angle {a!r} is not a number in [0, {_ANGLE_MAX}]")
    if colours is not None:
        if not isinstance(colours, list) or len(colours) != len(angles):
            _fail(path, "colours must be a list as long as the angles")
        for c in colours:
            if c is not None and (type(c) is not int or c < 0):
                _fail(path, f"colour {c!r} is not a non-negative int")
    # Angles are floats and colours ints or None: the key cannot mix up two different lists.
    key = (*angles, None) if colours is None else (*angles, *colours, len(angles))
    hit = _BT_DECODED.get(key)
    if hit is not None:
        return hit
    view = m.BitangentView
    if colours is None:
        views = tuple([view(i, a, None) for i, a in enumerate(angles)])
    else:
        views = tuple([view(i, a, c) for i, (a, c) in enumerate(zip(angles, colours, strict=True))])
    if len(_BT_DECODED) >= _BT_DECODED_MAX:
        _BT_DECODED.clear()
    _BT_DECODED[key] = views
    return views


def _encode_any(obj: Any) -> Any:
    return _ENCODERS[type(obj)](obj)


def register(cls: type[T]) -> type[T]:
    """Make a message dataclass known to the codec (it needs a unique integer ``TAG``)."""
    _build(cls)
    return cls


for _cls in (
    *m.ACTIONS,
    m.BitangentView,
    m.MarkerView,
    m.TargetView,
    *m.RESULTS,
    m.Delivered,
    m.Command,
    m.Reply,
    m.Status,
    m.Join,
    m.Welcome,
    m.JoinRefused,
):
    if _cls not in _DECODERS:
        _build(_cls)


def encode(msg: Any) -> bytes:
    """Serialise a top-level message: ``[SCHEMA_VERSION, TAG, ...fields]``."""
    body = _ENCODERS[type(msg)](msg)
    body.insert(0, m.SCHEMA_VERSION)
    return msgpack.packb(body, use_bin_type=True)  # type: ignore[no-any-return]


def encode_reply(reply: m.Reply) -> bytes:
    """:func:`encode` of a reply; the message data it carries are shared parts of the result
    (:class:`~circumnav.protocol.blobs.SharedBytes`), so that an envelope of replies carries
    each message said to many listeners once. An observation's bytes come from a cache
    (:func:`_observation_bytes`): the same bytes as :func:`encode`."""
    result = reply.result
    if type(result) is m.Observation:
        body = _observation_bytes(result)
        if body is not None:
            # [version, tag, robot, seq, time] packed, then the result: one array of six.
            head = msgpack.packb(
                [m.SCHEMA_VERSION, _REPLY_TAG, reply.robot, reply.seq, reply.time],
                use_bin_type=True,
            )
            return b"\x96" + head[1:] + body
    payload = encode(reply)
    if isinstance(result, m.Messages) and len(payload) >= SHARE_MIN:
        return with_shared(payload, [d.data for d in result.messages])
    return payload


_REPLY_TAG = m.Reply.TAG
# The oracle encodes an observation per robot action, and they repeat: the same vertex seen
# again after the same kind of step, mostly with nobody and no marker there. Packing the
# bitangent angles again each time was most of a reply's encoding, so the packed bytes of such
# observations are cached, keyed by the bitangent list (by identity: the entry holds the list,
# as _BT_CACHE does) and the scalar fields by value. Only types that pack one way are keyed (no
# bool for an int, no int for a float), and a zero odometry by its sign too, so that equal keys
# always mean equal bytes.
_OBS_CACHE: dict[tuple[Any, ...], tuple[Any, bytes]] = {}
_OBS_CACHE_MAX = 100_000


def _observation_bytes(obs: m.Observation) -> bytes | None:
    """The packed bytes of ``obs`` (``[TAG, ...fields]``) if it may be cached, else ``None``."""
    if obs.markers or obs.robots or obs.targets or obs.passed:
        return None
    colour, rank, traveled, convex = obs.colour, obs.arrival_rank, obs.traveled, obs.convex
    if (
        type(traveled) is not float
        or (colour is not None and type(colour) is not int)
        or (rank is not None and type(rank) is not int)
        or (convex is not True and convex is not False)
    ):
        return None
    views = obs.bitangents
    key = (id(views), colour, rank, traveled if traveled else repr(traveled), convex)
    hit = _OBS_CACHE.get(key)
    if hit is not None:  # the entry holds the list, so its id cannot have been reused
        return hit[1]
    body: bytes = msgpack.packb(_ENCODERS[m.Observation](obs), use_bin_type=True)
    if len(_OBS_CACHE) >= _OBS_CACHE_MAX:
        _OBS_CACHE.clear()
    _OBS_CACHE[key] = (views, body)
    return body


def decode(payload: bytes | bytearray | memoryview, expect: type[T] | None = None) -> T:
    """Parse and validate a top-level message; raise :class:`DecodeError` on anything wrong.

    With ``expect``, a well-formed message of another type is also an error.
    """
    if len(payload) > MAX_PAYLOAD:
        raise DecodeError(f"payload of {len(payload)} bytes is over {MAX_PAYLOAD}")
    try:
        obj = msgpack.unpackb(
            payload,
            raw=False,
            use_list=True,
            strict_map_key=True,
        )
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise DecodeError(f"not msgpack: {type(exc).__name__}") from None
    if not isinstance(obj, list) or len(obj) < 2:
        raise DecodeError("expected [version, tag, ...]")
    version = obj[0]
    if version != m.SCHEMA_VERSION or isinstance(version, bool):
        raise DecodeError(f"schema version {version!r}, this side speaks {m.SCHEMA_VERSION}")
    tag = obj[1]
    cls = _BY_TAG.get(tag) if isinstance(tag, int) and not isinstance(tag, bool) else None
    if cls is None:
        raise DecodeError(f"unknown message tag {tag!r}")
    if expect is not None and cls is not expect:
        raise DecodeError(f"expected {expect.__name__}, got {cls.__name__}")
    try:
        return _DECODERS[cls](obj[1:], "")  # type: ignore[no-any-return]
    except DecodeError:
        raise
    except (TypeError, ValueError, RecursionError) as exc:
        raise DecodeError(f"{cls.__name__}: {exc}") from None


def to_jsonable(msg: Any) -> Any:
    """A JSON-friendly dict view of a message (bytes become hex), for logs and dumps."""
    if dataclasses.is_dataclass(msg) and not isinstance(msg, type):
        out: dict[str, Any] = {"type": type(msg).__name__}
        for f in dataclasses.fields(msg):
            out[f.name] = to_jsonable(getattr(msg, f.name))
        return out
    if isinstance(msg, (list, tuple)):
        return [to_jsonable(x) for x in msg]
    if isinstance(msg, (bytes, bytearray)):
        return {"hex": bytes(msg).hex()}
    return msg

"""What team mates tell each other at a rendezvous: compact lists of ints, validated on receipt.

Point robots talk only when they stand on the same vertex (Sec 2), so every message here is said
at a rendezvous: the scout back at the team's vertex (Sec 3.2, Sec 4.3 case 1), a robot arriving
at the root gathering (Sec 3.5), the gathering's leader sending the teams off. Each message starts
with a tag (distinct across strategies) and a *token* -- the sender's round and travel count,
which its team mates share because they have moved together since the team was formed -- so that a
late or stray message is recognised and ignored. Decoders return ``None`` for anything they cannot
parse: a bad message from another robot never crashes a strategy.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import msgpack

from circumnav.agents.strategies.route import NodeId
from circumnav.agents.strategies.stack import Stack

EXPLORED = 31  # distinguishable: scout -> team, after circumnavigating (Sec 3.2-3.3)
ARRIVE = 32  # distinguishable: a robot at the root gathering -> the others (Sec 3.5)
GO = 33  # distinguishable: the gathering's leader -> everybody gathered (Sec 3.5)
NODE = 41  # indistinguishable: scout -> team, case 1 of Sec 4.3 (the node N_c)
ABANDON = 42  # indistinguishable: scout -> team, case 2 of Sec 4.3
ACK = 30  # fault tolerance: "I heard your message of this kind and token" (docs/algorithms.md)

Assignment = dict[int, NodeId]


@dataclass(frozen=True)
class Explored:
    """The scout's report: its stack after the circumnavigation and the split of the team."""

    round: int
    travels: int
    stack: Stack
    assignment: Assignment


#: ``Arrive.same`` of a robot that tells its own delta.
OWN = -1
#: ``Arrive.same`` of a leader's call that asks for every robot's own delta.
TELL_OWN = -2


@dataclass(frozen=True)
class Arrive:
    """A robot reached the gathering at the root and tells what it learnt this round: its
    stack since the round began (:meth:`Stack.since`; the group shares the rest).

    A *merged summary*: team mates who come back together learnt the same, so only the lowest
    of them tells it; the others say ``same`` = that robot, with the ``digest`` of their own
    delta (:func:`digest`) and an empty stack. ``same`` is :data:`OWN` for a robot's own delta;
    a leader's call with :data:`TELL_OWN` asks everyone for their own.
    """

    round: int
    stack: Stack
    same: int = OWN
    digest: int = 0


@dataclass(frozen=True)
class Go:
    """The gathering's leader: the merged stack, who gathered, and the new split."""

    round: int
    stack: Stack
    assignment: Assignment
    group: list[int]


@dataclass(frozen=True)
class NodeReport:
    """Case 1 of Sec 4.3: the obstacle's vertex count and its bitangents ``(offset, rank)``."""

    travels: int
    size: int
    bitangents: list[tuple[int, int]]


@dataclass(frozen=True)
class Abandon:
    """Case 2 of Sec 4.3: the obstacle was explored (or is being explored) by someone else."""

    travels: int


@dataclass(frozen=True)
class Ack:
    """Fault tolerance: the sender heard a message with tag ``kind`` and this token.

    Indistinguishable messages carry no round: ``round`` is 0 for them.
    """

    kind: int
    round: int
    travels: int


Message = Explored | Arrive | Go | NodeReport | Abandon | Ack


def digest(stack: Stack) -> int:
    """A 63-bit fingerprint of ``stack``'s wire form (for :class:`Arrive` summaries)."""
    raw = msgpack.packb(stack.encode(), use_bin_type=True)
    return int.from_bytes(hashlib.blake2b(raw, digest_size=8).digest(), "big") >> 1


def _flat_assignment(a: Assignment) -> list[int]:
    out: list[int] = []
    for r in sorted(a):
        out += [r, a[r][0], a[r][1]]
    return out


def encode(msg: Message) -> list[Any]:
    """The wire form of ``msg`` (nested lists of ints, msgpack-able)."""
    if isinstance(msg, Explored):
        return [
            EXPLORED,
            msg.round,
            msg.travels,
            msg.stack.encode(),
            _flat_assignment(msg.assignment),
        ]
    if isinstance(msg, Arrive):
        if msg.same == OWN and not msg.digest:
            return [ARRIVE, msg.round, msg.stack.encode()]
        return [ARRIVE, msg.round, msg.stack.encode(), msg.same, msg.digest]
    if isinstance(msg, Go):
        return [
            GO,
            msg.round,
            msg.stack.encode(),
            _flat_assignment(msg.assignment),
            list(msg.group),
        ]
    if isinstance(msg, NodeReport):
        flat: list[int] = []
        for q, j in msg.bitangents:
            flat += [q, j]
        return [NODE, msg.travels, msg.size, flat]
    if isinstance(msg, Ack):
        return [ACK, msg.kind, msg.round, msg.travels]
    return [ABANDON, msg.travels]


_INT_TYPE = {int}


def _is_ints(x: Any) -> bool:
    # ``type(v) is int`` for every item (bools and floats are not ints here), at C speed.
    return isinstance(x, list | tuple) and (not x or set(map(type, x)) == _INT_TYPE)


def _assignment(flat: Any, stack: Stack) -> Assignment | None:
    if not _is_ints(flat) or len(flat) % 3:
        return None
    out: Assignment = {}
    nodes = stack.nodes
    it = iter(flat)
    for r, a, b in zip(it, it, it, strict=True):
        nid = (a, b)
        if nid not in nodes or r in out:
            return None
        out[r] = nid
    return out


def decode(data: Any) -> Message | None:
    """The message in ``data``, or ``None`` if it is not one of ours or is malformed."""
    try:
        return _decode(data)
    except (TypeError, ValueError, KeyError, IndexError):
        return None


def _decode(data: Any) -> Message | None:
    if not isinstance(data, list | tuple) or not data or type(data[0]) is not int:
        return None
    tag = data[0]
    if tag == EXPLORED and len(data) == 5 and type(data[1]) is int and type(data[2]) is int:
        stack = Stack.decode(data[3])
        if stack is None:
            return None
        assignment = _assignment(data[4], stack)
        return None if assignment is None else Explored(data[1], data[2], stack, assignment)
    if tag == ARRIVE and len(data) in (3, 5) and type(data[1]) is int:
        same, dig = (data[3], data[4]) if len(data) == 5 else (OWN, 0)
        if type(same) is not int or type(dig) is not int or same < TELL_OWN:
            return None
        stack = Stack.decode(data[2], partial=True)
        return None if stack is None else Arrive(data[1], stack, same, dig)
    if tag == GO and len(data) == 5 and type(data[1]) is int and _is_ints(data[4]):
        stack = Stack.decode(data[2])
        if stack is None:
            return None
        assignment = _assignment(data[3], stack)
        return None if assignment is None else Go(data[1], stack, assignment, list(data[4]))
    if tag == NODE and len(data) == 4 and _is_ints(data[:3]) and _is_ints(data[3]):
        _, travels, size, flat = data
        if size <= 0 or len(flat) % 2:
            return None
        items = [(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]
        if any(not (0 <= q < size) or j < 0 for q, j in items):
            return None
        return NodeReport(travels, size, items)
    if tag == ABANDON and len(data) == 2 and type(data[1]) is int:
        return Abandon(data[1])
    if tag == ACK and len(data) == 4 and _is_ints(data):
        return Ack(data[1], data[2], data[3])
    return None

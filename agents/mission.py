"""A robot's side of a target search (docs/baselines.md): what it knows, and telling it.

A robot learns of a target by sensing it (:attr:`~circumnav.protocol.messages.Observation.targets`)
or by hearing of it from a team mate. Knowledge travels the way everything else does, by the
radio's rules: the ids a robot knows ride along on every message its strategy sends (a msgpack
extension value wrapping the strategy's own data, so strategies see exactly what they sent), and
the robot tells the oracle what it knows (:class:`~circumnav.protocol.messages.Declare`) before
its next action whenever that grew. Strategies need no change for any of it.

With ``stop_when_found`` a robot that knows every target turns off: it declares, tells whoever
can hear it now (a message carrying only the knowledge), and finishes; its strategy is stopped
by :class:`MissionAccomplished`, which :func:`~circumnav.agents.runtime.run_robot` expects.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import msgpack

from circumnav.protocol import messages as m

#: The oracle's refusal code once the team knows every target (with ``stop_when_found``).
MISSION_OVER = "mission_over"
#: The msgpack extension code of a message carrying target knowledge (17 is a fragment).
KNOWLEDGE = 18
#: Target ids one message may carry at most (a hostile peer cannot make us allocate).
MAX_IDS = 10_000


@dataclass(frozen=True)
class Mission:
    """What the team is told of the search before it starts: how many targets there are
    (0: no search) and whether to turn off once they are all known."""

    targets: int = 0
    stop_when_found: bool = False


class MissionAccomplished(BaseException):
    """Every target is known and the mission says stop: the strategy is over.

    A ``BaseException``, like ``asyncio.CancelledError``, so that a strategy's ``except
    Exception`` does not swallow it."""


#: What :meth:`Knowledge.unwrap` returns for a message that carried knowledge only.
NOTHING: Any = object()


class Knowledge:
    """The targets one robot knows of, and what it has declared to the oracle."""

    def __init__(self, mission: Mission):
        self.mission = mission
        self.known: set[int] = set()
        self.declared: set[int] = set()

    @property
    def active(self) -> bool:
        """This run is a search."""
        return self.mission.targets > 0

    @property
    def complete(self) -> bool:
        """Every target is known."""
        return self.active and len(self.known) >= self.mission.targets

    @property
    def stop(self) -> bool:
        """Every target is known and the mission says turn off."""
        return self.mission.stop_when_found and self.complete

    def saw(self, views: Iterable[m.TargetView]) -> None:
        """Targets this robot sensed itself."""
        self.known.update(v.id for v in views)

    def undeclared(self) -> tuple[int, ...]:
        """Known targets not yet declared (and now taken as declared)."""
        new = tuple(sorted(self.known - self.declared))
        self.declared.update(new)
        return new

    def wrap(self, payload: bytes | None) -> bytes:
        """``payload`` with this robot's knowledge riding along (unchanged if it knows none).

        ``None``: a message carrying the knowledge only."""
        if not self.active or (not self.known and payload is not None):
            return payload if payload is not None else b""
        body = msgpack.packb([sorted(self.known), payload], use_bin_type=True)
        return msgpack.packb(msgpack.ExtType(KNOWLEDGE, body), use_bin_type=True)  # type: ignore[no-any-return]

    def unwrap(self, data: Any) -> Any:
        """The strategy's data of a heard message, learning what it carried; :data:`NOTHING`
        for a knowledge-only message. Raises ``ValueError`` on a malformed one."""
        if not isinstance(data, msgpack.ExtType) or data.code != KNOWLEDGE:
            return data
        ids, payload = msgpack.unpackb(data.data, raw=False)
        if (
            not isinstance(ids, list)
            or len(ids) > MAX_IDS
            or not all(type(i) is int and i >= 0 for i in ids)
        ):
            raise ValueError("malformed target knowledge")
        if payload is not None and not isinstance(payload, bytes):
            raise ValueError("malformed target knowledge")
        if self.active:
            self.known.update(i for i in ids if i < self.mission.targets)
        if payload is None:
            return NOTHING
        return msgpack.unpackb(payload, raw=False, strict_map_key=False)

"""Which agent process (host) owns which robots.

The oracle answers a robot only on its owner's keys, refuses commands for it from any other
host, and takes all of a host's robots out of the run when the host's liveliness token goes.

With a deployment plan (``plan.yaml``, or the ``processes`` of a ``run.yaml``) the owners are
fixed before anyone joins. Without one (an oracle started by hand, hosts joining with ``--ids``)
a robot belongs to the first host that joins it, and to no other for the rest of the run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping


class HostTable:
    """Robot -> owning host, from a plan or learnt at join."""

    def __init__(self, plan: Mapping[int, Iterable[int]] | None = None):
        #: True if the owners come from a plan (a join cannot change them).
        self.planned = plan is not None
        self._owner: dict[int, int] = {}
        self._robots: dict[int, list[int]] = {}
        for host, robots in (plan or {}).items():
            for rid in robots:
                if rid in self._owner:
                    raise ValueError(f"robot {rid} is in hosts {self._owner[rid]} and {host}")
                self._owner[rid] = host
                self._robots.setdefault(host, []).append(rid)

    def owner(self, robot: int) -> int | None:
        """The host that owns ``robot``, or ``None`` if nobody does (yet)."""
        return self._owner.get(robot)

    def claim(self, host: int, robot: int) -> bool:
        """Host ``host`` joins ``robot``: True if it owns it (now, or already)."""
        owner = self._owner.get(robot)
        if owner is not None:
            return owner == host
        if self.planned:
            return False  # not in the plan: nobody may have it
        self._owner[robot] = host
        self._robots.setdefault(host, []).append(robot)
        return True

    def robots_of(self, host: int) -> list[int]:
        """The robots ``host`` owns."""
        return list(self._robots.get(host, ()))

    def hosts(self) -> list[int]:
        """Every host that owns a robot."""
        return sorted(self._robots)

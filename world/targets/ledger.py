"""The oracle's record of a target search: who saw what when, and who declared knowing what.

Detection is the oracle's own truth (it builds every observation). Knowledge is not: the oracle
cannot read the robots' messages, so a robot *declares* the targets it knows of
(:class:`~circumnav.protocol.messages.Declare`); a robot cannot declare a target nobody has
detected yet. The team knows of a target when its **leader** (robot 0, the lowest id: the first
scout of both of the paper's strategies and the leader of every gathering at the root, Sec 3.5)
or **every surviving robot** (not crashed) has declared it; ``time_all_targets_known`` is the
earlier of the two moments for the last target.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from circumnav.protocol import messages as m
from circumnav.world.maps.model import Point
from circumnav.world.motion.base import Refusal
from circumnav.world.targets.sight import TargetSight

#: The robot whose knowledge is the team's (see the module doc).
LEADER = 0


class TargetLedger:
    """Detections and declarations of one run's targets."""

    def __init__(
        self,
        points: Sequence[Point],
        sight: TargetSight,
        *,
        n_robots: int,
        stop_when_found: bool = False,
    ):
        self.points = tuple((float(x), float(y)) for x, y in points)
        self.sight = sight
        self.n_robots = n_robots
        self.stop_when_found = stop_when_found
        #: target -> (virtual time, robot) of its first detection.
        self.detected: dict[int, tuple[float, int]] = {}
        #: robot -> {target: virtual time it declared knowing it}.
        self.known: dict[int, dict[int, float]] = {}
        self._vertex_cache: dict[int, list[int]] = {}
        #: With ``stop_when_found``: the virtual time the team came to know every target.
        self.mission_over_at: float | None = None

    @property
    def n(self) -> int:
        return len(self.points)

    # ------------------------------------------------------------------ sensing

    def sense(
        self,
        robot: int,
        point: Point,
        t: float,
        reference: float,
        *,
        place: int | None = None,
    ) -> tuple[m.TargetView, ...]:
        """The targets a robot sensing at ``point`` at time ``t`` sees, as it sees them
        (bearing ccw from ``reference``); records first detections. ``place``: a key under which
        the visible set may be cached (a vertex)."""
        if not self.points:
            return ()
        ids = self._vertex_cache.get(place) if place is not None else None
        if ids is None:
            ids = self.sight.visible(point)
            if place is not None:
                self._vertex_cache[place] = ids
        out = []
        for i in ids:
            if i not in self.detected or self.detected[i][0] > t:
                self.detected[i] = (t, robot)
            bearing, distance = self.sight.bearing_distance(point, i, reference)
            out.append(m.TargetView(i, bearing, distance))
        return tuple(out)

    # ------------------------------------------------------------------ knowledge

    def declare(
        self, robot: int, targets: Iterable[int], t: float, crashed: Callable[[], set[int]]
    ) -> None:
        """``robot`` says it knows of ``targets`` at time ``t``; refuses ids nobody detected.

        ``crashed()`` gives the robots out of the run, for the team's knowledge (the mission is
        over, with ``stop_when_found``, once the leader or every survivor knows every target)."""
        ids = list(targets)
        for i in ids:
            if not (0 <= i < self.n) or i not in self.detected:
                raise Refusal("unknown_target", f"no detected target {i}")
        mine = self.known.setdefault(robot, {})
        for i in ids:
            mine.setdefault(i, t)
        over = self.stop_when_found and self.mission_over_at is None and len(mine) == self.n
        if over and self.team_knows_at(crashed()) is not None:
            self.mission_over_at = t

    def team_knows_at(self, crashed: set[int]) -> float | None:
        """When the team knew every target: the leader, or every survivor (``None``: not yet)."""
        leader = None if LEADER in crashed else self.knows_all_at(LEADER)
        each = [self.knows_all_at(r) for r in range(self.n_robots) if r not in crashed]
        team = None
        if each and all(x is not None for x in each):
            team = max(x for x in each if x is not None)
        known = [x for x in (leader, team) if x is not None]
        return min(known) if known else None

    def knows_all_at(self, robot: int) -> float | None:
        """When ``robot`` had declared every target (``None``: it never did)."""
        mine = self.known.get(robot, {})
        if self.n == 0 or len(mine) < self.n:
            return None
        return max(mine.values())

    # ------------------------------------------------------------------ metrics

    def metrics(self, crashed: set[int], distance_by: Callable[[float], float]) -> dict[str, Any]:
        """The target-search measures (see docs/baselines.md)."""
        times = sorted(t for t, _ in self.detected.values())
        first = times[0] if times else None
        all_found = times[-1] if len(times) == self.n and self.n else None
        leader = None if LEADER in crashed else self.knows_all_at(LEADER)
        survivors = [r for r in range(self.n_robots) if r not in crashed]
        each = [self.knows_all_at(r) for r in survivors]
        team = None
        if each and all(x is not None for x in each):
            team = max(x for x in each if x is not None)
        t_known = self.team_knows_at(crashed)

        def at(t: float | None) -> float | None:
            return None if t is None else distance_by(t)

        return {
            "targets": self.n,
            "targets_found": len(self.detected),
            "time_first_target": first,
            "distance_first_target": at(first),
            "time_all_targets": all_found,
            "distance_all_targets": at(all_found),
            "time_all_targets_known": t_known,
            "distance_all_targets_known": at(t_known),
            "stop_when_found": self.stop_when_found,
            "mission_over_at": self.mission_over_at,
            "target_search": {
                "positions": [list(p) for p in self.points],
                "detected": [
                    list(self.detected[i]) if i in self.detected else None for i in range(self.n)
                ],
                "known_by_leader": leader,
                "known_by_every_survivor": team,
                "robots_knowing_all": sum(1 for r in survivors if self.knows_all_at(r) is not None),
            },
        }

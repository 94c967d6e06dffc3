"""What the world oracle needs to know about the environment, and nothing more.

The geometry package (:mod:`circumnav.world.geometry`) builds an :class:`Environment` from a
:class:`circumnav.world.maps.model.Map`. The oracle, the metrics and the pictures use only this
interface, so the geometry can be replaced (for example by a disc-robot configuration space later)
without touching them.

Vertices are numbered globally, ``0 .. n_vertices-1``: obstacle 0's vertices first, in
counter-clockwise order, then obstacle 1's, and so on; the outer boundary's vertices, if there is
a boundary, come last. These numbers are the oracle's private business: they never go on the wire.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

# The obstacle index used for the outer boundary's vertices.
BOUNDARY = -1


@dataclass(frozen=True, slots=True)
class Bitangent:
    """One travelable segment leaving a vertex, as the abstract sensor sees it (Sec 2).

    ``angle`` is measured counter-clockwise, in radians in ``[0, 2*pi)``, from the direction of the
    vertex's outgoing boundary edge. ``rank`` is the position of this bitangent in its vertex's
    list sorted by angle (0-based). ``kind`` is ``"bitangent"``, or ``"corner"`` for a segment from
    a convex corner of the outer boundary to an obstacle (Sec 5.1, last paragraph).
    """

    source: int
    target: int
    length: float
    angle: float
    rank: int
    kind: str = "bitangent"


class Environment(Protocol):
    """The static world: obstacles, boundary walking and the bitangent sensor."""

    @property
    def n_vertices(self) -> int: ...

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles, not counting the outer boundary."""
        ...

    @property
    def start_vertex(self) -> int: ...

    def position(self, v: int) -> tuple[float, float]: ...

    def obstacle_of(self, v: int) -> int:
        """Obstacle index of vertex ``v``, or :data:`BOUNDARY`."""
        ...

    def next_vertex(self, v: int) -> int:
        """The next vertex when following the boundary counter-clockwise from ``v``.

        On an obstacle this is the next vertex in counter-clockwise order; on the outer boundary
        it is the direction that keeps the free space on the robot's left.
        """
        ...

    def edge_length(self, v: int) -> float:
        """Length of the boundary edge from ``v`` to :meth:`next_vertex` ``(v)``."""
        ...

    def bitangents_at(self, v: int) -> Sequence[Bitangent]:
        """The bitangents at ``v`` sorted by angle; element ``i`` has ``rank == i``."""
        ...

    def rank_back(self, source: int, target: int) -> int:
        """Rank, at ``target``, of the bitangent that leads back to ``source``."""
        ...

    def is_convex(self, v: int) -> bool:
        """True if the free space sees a convex corner at ``v`` (Sec 5.1)."""
        ...

    def obstacle_vertices(self, obstacle: int) -> Sequence[int]:
        """Vertex ids of an obstacle (or :data:`BOUNDARY`) in walking order."""
        ...

    def perimeter(self, obstacle: int) -> float: ...

    def min_edge_length(self) -> float:
        """Shortest boundary edge or bitangent: the virtual clock's lookahead for point robots."""
        ...

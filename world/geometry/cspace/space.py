"""The free configuration space of a map for discs of radius R: loops, components, the start.

``build_cspace(map, R)`` grows the obstacles (:mod:`.grown`), clips them to the free boundary
(:mod:`.clip`), stitches the loops (:mod:`.loops`), nests them into components
(:mod:`.nesting`) and finds the stations (:mod:`.stations`). The robots start at the first
station of the map's start vertex (the disc touching it, :mod:`.stations`); if that vertex has
none, the start is not in free space and :class:`StartNotFree` says so in one line.

**Reachable** obstacles (issue 12) are those with a piece of grown boundary on a loop of the
start component; an obstacle swallowed by its neighbours' grown versions, or behind gaps
narrower than 2R, is not. Obstacles whose grown versions overlap share one loop (one
C-obstacle); each still owns its own pieces of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from circumnav.protocol.errors import UserError
from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.cspace.clip import free_pieces
from circumnav.world.geometry.cspace.grown import GrownRings, IntArray, grow
from circumnav.world.geometry.cspace.loops import Loops, stitch
from circumnav.world.geometry.cspace.nesting import components, loop_parents
from circumnav.world.geometry.cspace.stations import Station, Walk, find_stations, walks
from circumnav.world.geometry.layout import build_layout
from circumnav.world.maps.model import Map


class StartNotFree(UserError):
    """The robot radius leaves no room for a disc touching the start vertex."""


@dataclass(frozen=True, eq=False)
class CSpace:
    """The free configuration space (see the module docstring).

    ``component_of_loop[k]`` is loop ``k``'s component; ``enclosing[c]`` the enclosing loop of
    component ``c`` (-1: the unbounded one). ``stations`` covers every loop; ``start`` indexes
    it.
    """

    map: Map
    rings: GrownRings
    loops: Loops
    walks: tuple[Walk, ...]
    stations: tuple[Station, ...]
    component_of_loop: IntArray
    enclosing: IntArray
    start: int

    @property
    def radius(self) -> float:
        return self.rings.radius

    @property
    def contact(self) -> float:
        """The contact radius (:func:`.grown.contact_radius`)."""
        return self.rings.contact

    @property
    def n_components(self) -> int:
        """Connected components of the free configuration space (``cspace_components``)."""
        return int(self.enclosing.size)

    @property
    def start_component(self) -> int:
        return int(self.component_of_loop[self.stations[self.start].loop])

    def loops_of(self, component: int) -> list[int]:
        return [int(k) for k in np.flatnonzero(self.component_of_loop == component)]

    def owners_in(self, component: int) -> set[int]:
        """Obstacles (and :data:`BOUNDARY`) owning a piece of a loop of ``component``."""
        loops = self.loops
        mask = self.component_of_loop[loops.loop_of] == component
        return {int(o) for o in np.unique(self.rings.owner[loops.prim[mask]])}

    def loops_without_stations(self, component: int) -> list[int]:
        """Loops of ``component`` that no station lies on (only offset segments and the corners
        where grown obstacles meet): robots that move between stations cannot reach them."""
        stationed = {s.loop for s in self.stations}
        return [k for k in self.loops_of(component) if k not in stationed]

    def free_area(self, component: int) -> float:
        """Area of a component (infinite for the unbounded one)."""
        if self.enclosing[component] < 0:
            return float("inf")
        return -float(np.sum(self.loops.area[self.loops_of(component)]))


def _start_station(stations: tuple[Station, ...], m: Map, rings: GrownRings) -> int:
    obstacle, vertex = m.start
    lay = rings.layout
    base = lay.offsets[lay.n_obstacles if obstacle == BOUNDARY else obstacle]
    v0 = base + vertex
    mine = [i for i, s in enumerate(stations) if s.vertex == v0]
    if not mine:
        where = "the boundary" if obstacle == BOUNDARY else f"obstacle {obstacle}"
        raise StartNotFree(
            f"robot radius {rings.radius:g} is too large: a disc touching the start vertex "
            f"(vertex {vertex} of {where}) overlaps the map"
        )
    return mine[0]


def build_cspace(m: Map, radius: float) -> CSpace:
    """The configuration space of a validated map for discs of radius ``radius`` (map units,
    ``>= 0``; 0 gives the map itself). Raises :class:`StartNotFree` when no disc fits at the
    start vertex, :class:`ValueError` for a negative or non-finite radius."""
    layout = build_layout(m.obstacles, m.boundary)
    rings = grow(layout, radius)
    loops = stitch(rings, free_pieces(rings))
    all_walks = tuple(walks(loops))
    stations = tuple(find_stations(rings, loops, list(all_walks)))
    comp, enclosing = components(loops, loop_parents(rings, loops), m.boundary is not None)
    start = _start_station(stations, m, rings)
    return CSpace(
        map=m,
        rings=rings,
        loops=loops,
        walks=all_walks,
        stations=stations,
        component_of_loop=comp,
        enclosing=enclosing,
        start=start,
    )


def cspace_components(space: CSpace) -> int:
    """Number of connected components of the free configuration space (a metric, issue 12)."""
    return space.n_components


def obstacles_reachable(space: CSpace) -> frozenset[int]:
    """Obstacles with some grown boundary in the start component (the boundary not counted)."""
    return frozenset(o for o in space.owners_in(space.start_component) if o != BOUNDARY)

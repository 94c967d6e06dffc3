"""The disc-robot :class:`~circumnav.world.environment.Environment`: the start component of the
configuration space, seen through the same sensor interface as the point-robot one.

Vertices are the stations of the start component (:mod:`.stations`), numbered by the vertex they
touch (so obstacle 0's first, in counter-clockwise order for an obstacle that is not merged with
another), then along a split arc. ``next_vertex`` is the next station walking counter-clockwise
along the loop and ``edge_length`` the length of that boundary step, arcs included;
``bitangents_at`` are the disc bitangents (:mod:`.tangents`, :mod:`.links`) leaving a station,
with ``angle`` measured ccw from the station's reference direction and ``length`` the whole
travel (rolls included). With R = 0 everything equals :class:`..environment.GeometricEnvironment`
(same ids, lengths, angles, ranks), which the tests check on every generator.

Beyond the protocol it gives what a continuous motion model needs, in map units and world
coordinates: :meth:`boundary_path`, :meth:`bitangent_path`, :meth:`touched_vertex`, and for
"circumnavigated" (issue 12) :meth:`step_obstacles` / :meth:`obstacle_steps`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from circumnav.world.environment import BOUNDARY, Bitangent
from circumnav.world.geometry.bitangents import KIND_BITANGENT, KIND_CORNER
from circumnav.world.geometry.cspace.curves import Path, Segment, path_length
from circumnav.world.geometry.cspace.links import Link, build_links, reverse
from circumnav.world.geometry.cspace.space import CSpace, build_cspace, obstacles_reachable
from circumnav.world.geometry.cspace.stations import Station, step_path, step_pieces
from circumnav.world.geometry.cspace.tangents import candidate_vertex_pairs, find_tangents
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.maps.model import Map

_TWO_PI = 2.0 * math.pi
Pair = tuple[int, int]


class DiscEnvironment:
    """Boundary walking and the bitangent sensor for discs of radius ``radius`` (map units).

    Raises :class:`.space.StartNotFree` if no disc fits at the start vertex. ``all_pairs``
    tries every vertex pair for bitangents instead of the pruned candidates (for tests).
    """

    def __init__(self, m: Map, radius: float, all_pairs: bool = False):
        self.map = m
        self._all_pairs = all_pairs
        self.cspace: CSpace = build_cspace(m, radius)
        cs = self.cspace
        self.layout: VertexLayout = cs.rings.layout
        comp = cs.start_component
        members = [k for k, s in enumerate(cs.stations) if cs.component_of_loop[s.loop] == comp]
        self._ids = {k: i for i, k in enumerate(members)}
        self._stations: list[Station] = [cs.stations[k] for k in members]
        self._start = self._ids[cs.start]
        self._build_steps()
        self._links = self._find_links()
        self._bitangents, self._rank, self._paths = self._sensor_lists()

    # --- construction ---------------------------------------------------------------------

    def _build_steps(self) -> None:
        cs = self.cspace
        by_loop: dict[int, list[int]] = {}
        for i, s in enumerate(self._stations):
            by_loop.setdefault(s.loop, []).append(i)
        n = len(self._stations)
        self._next = [0] * n
        self._step: list[Path] = [()] * n
        self._step_owners: list[frozenset[int]] = [frozenset()] * n
        owner = cs.rings.owner
        for loop, ids in by_loop.items():
            walk = cs.walks[loop]
            ids.sort(key=lambda i: self._stations[i].index)
            for k, i in enumerate(ids):
                j = ids[(k + 1) % len(ids)]
                a, b = self._stations[i].index, self._stations[j].index
                self._next[i] = j
                self._step[i] = step_path(cs.rings, cs.loops, walk, a, b)
                pieces = [int(walk.pieces[p]) for p in step_pieces(walk, a, b)]
                self._step_owners[i] = frozenset(
                    int(owner[cs.loops.prim[p]]) for p in pieces if cs.loops.length[p] > 0
                )
        self._edge_length = [path_length(p) for p in self._step]

    def _find_links(self) -> list[Link]:
        cs = self.cspace
        rings = cs.rings
        arc = rings.contact > 0.0
        vertices = sorted(
            {
                s.vertex
                for s in self._stations
                if (s.kind == "arc" if arc else bool(rings.turn[s.vertex] > 0))
            }
        )
        corner_ids = [
            i
            for i, s in enumerate(self._stations)
            if s.kind == "corner" and s.obstacle == BOUNDARY and rings.turn[s.vertex] < 0
        ]
        corners = np.array([self._stations[i].vertex for i in corner_ids], dtype=np.int64)
        points = np.array([self._stations[i].point for i in corner_ids]).reshape(-1, 2)
        verts = np.array(vertices, dtype=np.int64)
        pairs = None if self._all_pairs else candidate_vertex_pairs(rings, verts)
        tangents = find_tangents(rings, verts, corners, points, pairs)
        vertex_station = {
            s.vertex: i for i, s in enumerate(self._stations) if s.kind == "corner" or not arc
        }
        return build_links(cs, tangents, self._ids, vertex_station)

    def _sensor_lists(
        self,
    ) -> tuple[
        list[tuple[Bitangent, ...]], dict[tuple[int, int], int], dict[tuple[int, int], Path]
    ]:
        links = self._links
        paths = [lk.path for lk in links] + [reverse(lk.path) for lk in links]
        src = np.array([lk.a for lk in links] + [lk.b for lk in links], dtype=np.int64)
        dst = np.array([lk.b for lk in links] + [lk.a for lk in links], dtype=np.int64)
        corner = [lk.corner for lk in links] * 2
        seg = [next(c for c in p if isinstance(c, Segment)) for p in paths]
        d = np.array([(s.end[0] - s.start[0], s.end[1] - s.start[1]) for s in seg]).reshape(-1, 2)
        out = np.array([self._stations[int(s)].reference for s in src]).reshape(-1, 2)
        cross = out[:, 0] * d[:, 1] - out[:, 1] * d[:, 0]
        dot = out[:, 0] * d[:, 0] + out[:, 1] * d[:, 1]
        angle = np.mod(np.arctan2(cross, dot), _TWO_PI)
        angle = np.where(angle >= _TWO_PI, 0.0, angle)
        order = np.lexsort((angle, src))
        per_station: list[list[Bitangent]] = [[] for _ in self._stations]
        rank: dict[tuple[int, int], int] = {}
        by_pair: dict[tuple[int, int], Path] = {}
        for i in order:
            s, t = int(src[i]), int(dst[i])
            r = len(per_station[s])
            per_station[s].append(
                Bitangent(
                    source=s,
                    target=t,
                    length=path_length(paths[i]),
                    angle=float(angle[i]),
                    rank=r,
                    kind=KIND_CORNER if corner[i] else KIND_BITANGENT,
                )
            )
            rank[(s, t)] = r
            by_pair[(s, t)] = paths[i]
        return [tuple(b) for b in per_station], rank, by_pair

    # --- the Environment protocol ---------------------------------------------------------

    @property
    def n_vertices(self) -> int:
        return len(self._stations)

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles of the map (reachable or not), not counting the boundary."""
        return self.map.n_obstacles

    @property
    def start_vertex(self) -> int:
        return self._start

    def position(self, v: int) -> tuple[float, float]:
        """The disc centre at station ``v``."""
        return self._stations[v].point

    def obstacle_of(self, v: int) -> int:
        """Obstacle (or :data:`BOUNDARY`) of the vertex station ``v`` touches."""
        return self._stations[v].obstacle

    def next_vertex(self, v: int) -> int:
        """The next station walking counter-clockwise along ``v``'s loop."""
        return self._next[v]

    def edge_length(self, v: int) -> float:
        """Length of the boundary step from ``v`` to :meth:`next_vertex` (arcs included)."""
        return self._edge_length[v]

    def bitangents_at(self, v: int) -> Sequence[Bitangent]:
        """Disc bitangents (and corner segments) at ``v`` sorted by angle ccw from the
        station's reference direction; element ``i`` has ``rank == i``."""
        return self._bitangents[v]

    def rank_back(self, source: int, target: int) -> int:
        """Rank, at ``target``, of the bitangent that leads back to ``source``."""
        return self._rank[(target, source)]

    def is_convex(self, v: int) -> bool:
        """True at a corner station where free space has a convex corner (a reflex obstacle
        vertex, a convex boundary corner); never on an arc."""
        return self._stations[v].convex

    def obstacle_vertices(self, obstacle: int) -> Sequence[int]:
        """Stations touching ``obstacle`` (or the boundary), by vertex and then along arcs."""
        return tuple(i for i, s in enumerate(self._stations) if s.obstacle == obstacle)

    def perimeter(self, obstacle: int) -> float:
        """Length of ``obstacle``'s grown boundary in the start component."""
        cs = self.cspace
        loops = cs.loops
        comp = cs.start_component
        mask = (cs.component_of_loop[loops.loop_of] == comp) & (
            cs.rings.owner[loops.prim] == obstacle
        )
        return math.fsum(float(x) for x in loops.length[mask])

    def min_edge_length(self) -> float:
        """Shortest boundary step or bitangent travel."""
        shortest = min(self._edge_length) if self._edge_length else math.inf
        for lst in self._bitangents:
            for b in lst:
                shortest = min(shortest, b.length)
        return shortest

    # --- what a continuous motion model needs ---------------------------------------------

    @property
    def radius(self) -> float:
        return self.cspace.radius

    @property
    def contact_radius(self) -> float:
        """Where a centre sits when the disc touches a wall: R plus a hair
        (:func:`..cspace.grown.contact_radius`)."""
        return self.cspace.contact

    def touched_vertex(self, v: int) -> int:
        """The map vertex (layout id) station ``v`` touches."""
        return self._stations[v].vertex

    def boundary_path(self, v: int) -> Path:
        """The exact path of the boundary step from ``v`` to :meth:`next_vertex` ``(v)``."""
        return self._step[v]

    def bitangent_path(self, v: int, rank: int) -> Path:
        """The exact path of travelling bitangent ``rank`` from ``v``: roll to the tangent
        point, the segment, roll to the target station."""
        b = self._bitangents[v][rank]
        return self._paths[(v, b.target)]

    def step_obstacles(self, v: int) -> frozenset[int]:
        """Obstacles (and :data:`BOUNDARY`) whose grown boundary the step from ``v`` follows."""
        return self._step_owners[v]

    def obstacle_steps(self, obstacle: int) -> tuple[int, ...]:
        """Stations whose boundary steps follow part of ``obstacle``: it is circumnavigated when
        robots have walked all of them."""
        return tuple(i for i, o in enumerate(self._step_owners) if obstacle in o)

    def reachable_obstacles(self) -> frozenset[int]:
        """Obstacles with grown boundary in the start component (:func:`.obstacles_reachable`)."""
        return obstacles_reachable(self.cspace)

    # --- extras for the command line, bounds and pictures ---------------------------------

    def bitangent_pairs(self) -> list[tuple[int, int, str]]:
        """Every undirected bitangent once, as ``(u, w, kind)``."""
        return [(lk.a, lk.b, KIND_CORNER if lk.corner else KIND_BITANGENT) for lk in self._links]

    def obstacle_graph(self) -> dict[tuple[int, int], float]:
        """Shortest bitangent travel between each pair of distinct obstacles joined by one."""
        graph: dict[tuple[int, int], float] = {}
        for lk in self._links:
            i, j = self.obstacle_of(lk.a), self.obstacle_of(lk.b)
            if i == j:
                continue
            key = (min(i, j), max(i, j))
            graph[key] = min(graph.get(key, math.inf), lk.length)
        return graph

    def nodes(self) -> list[int]:
        """Obstacles (and :data:`BOUNDARY`) with grown boundary in the start component."""
        return sorted(self.cspace.owners_in(self.cspace.start_component))


def build_disc_environment(m: Map, radius: float) -> DiscEnvironment:
    """The disc environment of a validated map (see :class:`DiscEnvironment`)."""
    return DiscEnvironment(m, radius)

"""From tangent segments to travelable bitangents between stations, with their exact paths.

A disc bitangent touches its grown obstacles at tangent points on the arcs of two vertices; the
robot stands at a station, the first point of the arc piece (:mod:`.stations`). So a travel is
three curves: roll along the arc from the station to the tangent point (forward, in walking
order, since the station is where the piece begins), the straight segment, and roll back along
the target arc to the target station. Corner segments start or end at a corner station: no roll
there. With R = 0 the rolls vanish and the path is the segment between the vertices.

When two tangents join the same two stations (possible only near a vertex sharper than
``asin(2R/d)``), the shorter is kept: a robot names a bitangent by its rank and finds the way
back by the pair of stations (``rank_back``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from circumnav.world.geometry.cspace.curves import Arc, Curve, Path, Point, Segment, path_length
from circumnav.world.geometry.cspace.grown import FloatArray, GrownRings, IntArray
from circumnav.world.geometry.cspace.space import CSpace
from circumnav.world.geometry.cspace.tangents import TangentSet

_PARAM_TOL = 1e-9


@dataclass(frozen=True)
class Link:
    """One undirected bitangent between stations ``a`` and ``b`` (environment ids); ``path``
    runs from ``a``'s station to ``b``'s."""

    a: int
    b: int
    path: Path
    corner: bool

    @property
    def length(self) -> float:
        return path_length(self.path)


def reverse(path: Path) -> Path:
    """The same path travelled the other way."""
    return tuple(c.reversed() for c in reversed(path))


class _ArcStations:
    """The arc stations of each vertex with their pieces' parameter ranges."""

    def __init__(self, space: CSpace, ids: dict[int, int]):
        self.by_vertex: dict[int, list[tuple[int, float, float, float]]] = {}
        loops = space.loops
        for k, st in enumerate(space.stations):
            if st.kind != "arc" or k not in ids:
                continue
            walk = space.walks[st.loop]
            piece = int(walk.pieces[st.index])
            lo, hi = float(loops.lo[piece]), float(loops.hi[piece])
            entry = lo if walk.forward else hi
            self.by_vertex.setdefault(st.vertex, []).append((ids[k], lo, hi, entry))

    def find(self, vertex: int, lam: float) -> tuple[int, float] | None:
        """(station id, entry parameter) of the piece of ``vertex``'s arc containing ``lam``."""
        for sid, lo, hi, entry in self.by_vertex.get(vertex, ()):
            if lo - _PARAM_TOL <= lam <= hi + _PARAM_TOL:
                return sid, entry
        return None


def _roll(
    rings: GrownRings, vertex: int, lam0: float, lam1: float, p0: Point, p1: Point
) -> Arc | None:
    """The roll around ``vertex`` from arc parameter ``lam0`` to ``lam1`` (None if empty)."""
    if lam0 == lam1:
        return None
    prim = int(rings.arc_of[vertex])
    t0, sw = float(rings.theta0[prim]), float(rings.sweep[prim])
    c = rings.layout.points[vertex]
    a0 = t0 + lam0 * sw
    return Arc((float(c[0]), float(c[1])), rings.contact, a0, (lam1 - lam0) * sw, p0, p1)


def _params(rings: GrownRings, v: IntArray, t: FloatArray) -> FloatArray:
    prim = rings.arc_of[v]
    c = rings.layout.points[v]
    theta = np.arctan2(t[:, 1] - c[:, 1], t[:, 0] - c[:, 0])
    sweep = np.where(prim >= 0, rings.sweep[prim], 1.0)
    return np.where(prim >= 0, np.mod(theta - rings.theta0[prim], 2.0 * np.pi) / sweep, 0.0)


class _End(NamedTuple):
    """One end of a tangent: its station, the station's entry parameter on the arc (None at a
    corner station: no roll), the tangent point, the vertex and the point's arc parameter."""

    station: int
    entry: float | None
    point: Point
    vertex: int
    lam: float


def _ends(
    space: CSpace, tangents: TangentSet, ids: dict[int, int], vertex_station: dict[int, int]
) -> list[tuple[int, _End, _End]]:
    rings = space.rings
    arcs = _ArcStations(space, ids)
    lam_a = _params(rings, tangents.a, tangents.ta)
    lam_b = _params(rings, tangents.b, tangents.tb)
    out = []
    for i in range(len(tangents)):
        ends: list[_End] = []
        for v, lam, t, at_corner in (
            (int(tangents.a[i]), float(lam_a[i]), tangents.ta[i], bool(tangents.corner[i])),
            (int(tangents.b[i]), float(lam_b[i]), tangents.tb[i], False),
        ):
            point = (float(t[0]), float(t[1]))
            if at_corner or rings.contact == 0.0:
                sid = vertex_station.get(v)
                if sid is not None:
                    ends.append(_End(sid, None, point, v, lam))
            else:
                hit = arcs.find(v, lam)
                if hit is not None:
                    ends.append(_End(hit[0], hit[1], point, v, lam))
        if len(ends) == 2:
            out.append((i, ends[0], ends[1]))
    return out


def build_links(
    space: CSpace, tangents: TangentSet, ids: dict[int, int], vertex_station: dict[int, int]
) -> list[Link]:
    """Links between the stations (``ids``: cspace station index -> environment id) of the
    tangents; ``vertex_station`` gives the corner (or, with R = 0, the only) station of a
    vertex. Tangent points off every station's piece are dropped (they are not on the free
    boundary of the start component)."""
    rings = space.rings
    stations = {ids[k]: s for k, s in enumerate(space.stations) if k in ids}
    best: dict[tuple[int, int], Link] = {}
    for i, a, b in _ends(space, tangents, ids, vertex_station):
        # Where a tangent point is the station itself (no roll), the path starts at the
        # station's own floats, so that consecutive travels meet exactly.
        pa, pb = stations[a.station].point, stations[b.station].point
        curves: list[Curve] = []
        first = _roll(rings, a.vertex, a.entry, a.lam, pa, a.point) if a.entry is not None else None
        last = _roll(rings, b.vertex, b.lam, b.entry, b.point, pb) if b.entry is not None else None
        curves += [first] if first is not None else []
        curves.append(Segment(a.point if first else pa, b.point if last else pb))
        curves += [last] if last is not None else []
        link = Link(a.station, b.station, tuple(curves), bool(tangents.corner[i]))
        pair = (min(a.station, b.station), max(a.station, b.station))
        if pair not in best or link.length < best[pair].length:
            best[pair] = link
    return list(best.values())

"""Which loop lies inside which, and so the connected components of the free space.

Loops are disjoint closed curves, so one point of a loop says whether the whole loop is inside
another: a ray from it crosses the other an odd number of times (exact curves, segments and arcs,
not a polygonised copy, so loops as close as a hair are still told apart). The ray direction is
fixed and irrational-looking so that it never runs through a lattice map's junctions.

A free component is bounded by at most one enclosing (negative) loop and by the C-obstacle
(positive) loops whose innermost enclosing loop is that one; without an outer boundary there is
also the unbounded component, around every C-obstacle that no loop encloses.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from circumnav.world.geometry.cspace.grown import ARC, FloatArray, GrownRings, IntArray, point_on
from circumnav.world.geometry.cspace.loops import Loops

_RAY = (math.cos(1.2345678901), math.sin(1.2345678901))


def loop_points(rings: GrownRings, loops: Loops) -> FloatArray:
    """A sample point on each loop: the middle of its longest piece."""
    pts = np.zeros((len(loops.loops), 2))
    for k, lp in enumerate(loops.loops):
        i = lp[int(np.argmax(loops.length[lp]))]
        mid = np.array([0.5 * (loops.lo[i] + loops.hi[i])])
        pts[k] = point_on(rings, loops.prim[i : i + 1], mid)[0]
    return pts


def _crossings(rings: GrownRings, loops: Loops, p: FloatArray, pieces: IntArray) -> IntArray:
    """How many times the ray from ``p`` crosses each of ``pieces``."""
    rx, ry = _RAY
    prim = loops.prim[pieces]
    q0, q1 = loops.start[pieces], loops.end[pieces]
    ex, ey = q1[:, 0] - q0[:, 0], q1[:, 1] - q0[:, 1]
    wx, wy = q0[:, 0] - p[0], q0[:, 1] - p[1]
    denom = rx * ey - ry * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (wx * ey - wy * ex) / denom
        t = (wx * ry - wy * rx) / denom
    seg = (denom != 0.0) & (s > 0.0) & (t >= 0.0) & (t < 1.0)
    count = seg.astype(np.int64)
    arc = np.flatnonzero(rings.kind[prim] == ARC)
    if arc.size:
        pa = prim[arc]
        c = rings.centre[pa]
        fx, fy = p[0] - c[:, 0], p[1] - c[:, 1]
        b = fx * rx + fy * ry
        disc = b * b - (fx * fx + fy * fy - rings.contact**2)
        root = np.sqrt(np.where(disc > 0.0, disc, 0.0))
        arc_count = np.zeros(arc.size, dtype=np.int64)
        for s_root in (-b - root, -b + root):
            x = p[0] + s_root * rx - c[:, 0]
            y = p[1] + s_root * ry - c[:, 1]
            lam = np.mod(np.arctan2(y, x) - rings.theta0[pa], 2.0 * np.pi) / rings.sweep[pa]
            inside = (lam >= loops.lo[pieces[arc]]) & (lam < loops.hi[pieces[arc]])
            arc_count += (disc > 0.0) & (s_root > 0.0) & inside
        count[arc] = arc_count
    return count


def loop_parents(rings: GrownRings, loops: Loops) -> IntArray:
    """For each loop the innermost other loop that contains it, or -1."""
    n = len(loops.loops)
    parents = np.full(n, -1, dtype=np.int64)
    if n < 2:
        return parents
    pts = loop_points(rings, loops)
    lo = np.array([loops.start[lp].min(axis=0) for lp in loops.loops]) - 2.0 * rings.contact
    hi = np.array([loops.start[lp].max(axis=0) for lp in loops.loops]) + 2.0 * rings.contact
    tree = shapely.STRtree(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
    which, cand = tree.query(shapely.points(pts))
    size = np.abs(loops.area)
    for k in range(n):
        others = cand[(which == k) & (cand != k)]
        if others.size == 0:
            continue
        pieces = np.concatenate([loops.loops[j] for j in others])
        hits = _crossings(rings, loops, pts[k], pieces)
        per_loop = np.bincount(loops.loop_of[pieces], weights=hits, minlength=n)
        inside = [j for j in others if int(per_loop[j]) % 2 == 1]
        if inside:
            parents[k] = min(inside, key=lambda j: size[j])
    return parents


def components(loops: Loops, parents: IntArray, bounded: bool) -> tuple[IntArray, IntArray]:
    """``(component of each loop, enclosing loop of each component or -1 if unbounded)``.

    Components are numbered by their enclosing loop's number; the unbounded one (only when the
    map has no outer boundary) comes last.
    """
    negative = np.flatnonzero(loops.area < 0.0)
    comp_of_enclosing = {int(j): c for c, j in enumerate(negative)}
    unbounded = len(negative)
    comp = np.full(len(loops.loops), -1, dtype=np.int64)
    for k in range(len(loops.loops)):
        if loops.area[k] < 0.0:
            comp[k] = comp_of_enclosing[k]
            continue
        parent = int(parents[k])
        if parent >= 0 and loops.area[parent] < 0.0:
            comp[k] = comp_of_enclosing[parent]
        else:
            comp[k] = unbounded
    enclosing = [int(j) for j in negative]
    if not bounded or (comp == unbounded).any():
        enclosing.append(-1)
    return comp, np.asarray(enclosing, dtype=np.int64)

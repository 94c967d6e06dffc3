"""Robust orientation predicates: the only place where geometry decides "left, right or on".

Lattice maps put many vertices exactly on a common line, and the bitangent rule (Sec 2) turns on
exactly those cases (a segment that grazes a vertex is not a bitangent). A plain floating-point
determinant cannot tell a graze from a near miss, so every sign here is exact:

1. a float filter (Shewchuk's ``ccwerrboundA``) settles almost every case;
2. for the rest we check whether the float evaluation happened to be exact (it is for integer or
   short dyadic coordinates, i.e. every lattice map), using error-free transformations;
3. whatever is still undecided is recomputed with :class:`fractions.Fraction` on the input floats.

All functions take coordinates as floats; the vectorised ones take numpy arrays of equal shape.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Shewchuk, "Adaptive precision floating-point arithmetic", ccwerrboundA = (3 + 16 eps) eps.
_EPS = np.finfo(np.float64).eps / 2.0
_ERRBOUND_A = (3.0 + 16.0 * _EPS) * _EPS
_SPLITTER = 134217729.0  # 2**27 + 1, Dekker's split of a double into two 26-bit halves


def orient_exact(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    """Sign of the orientation of ``(a, b, c)`` in exact rational arithmetic.

    +1 if ``c`` is left of the directed line ``a -> b`` (counter-clockwise turn), -1 if right,
    0 if the three points are collinear.
    """
    fax, fay = Fraction(ax), Fraction(ay)
    det = (Fraction(bx) - fax) * (Fraction(cy) - fay) - (Fraction(by) - fay) * (Fraction(cx) - fax)
    return (det > 0) - (det < 0)


def orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    """Exact orientation sign of one triple, with a float filter in front (see module doc)."""
    detleft = (ax - cx) * (by - cy)
    detright = (ay - cy) * (bx - cx)
    det = detleft - detright
    if abs(det) > _ERRBOUND_A * (abs(detleft) + abs(detright)):
        return 1 if det > 0 else -1
    return orient_exact(ax, ay, bx, by, cx, cy)


def _diff_is_exact(a: FloatArray, b: FloatArray, d: FloatArray) -> NDArray[np.bool_]:
    # Knuth's TwoDiff: the rounding error of d = fl(a - b) is exactly (around + bround).
    bvirt = a - d
    avirt = d + bvirt
    bround = bvirt - b
    around = a - avirt
    return (around + bround) == 0.0


def _product_is_exact(a: FloatArray, b: FloatArray, p: FloatArray) -> NDArray[np.bool_]:
    # Dekker's TwoProduct: the rounding error of p = fl(a * b), computed without an FMA.
    with np.errstate(over="ignore", invalid="ignore"):
        ca = _SPLITTER * a
        ahi = ca - (ca - a)
        alo = a - ahi
        cb = _SPLITTER * b
        bhi = cb - (cb - b)
        blo = b - bhi
        err = alo * blo - (((p - ahi * bhi) - alo * bhi) - ahi * blo)
    return err == 0.0


def orient_array(
    ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray, cx: FloatArray, cy: FloatArray
) -> IntArray:
    """Exact orientation signs (+1, 0, -1) of many triples at once; see :func:`orient`."""
    acx = ax - cx
    bcy = by - cy
    acy = ay - cy
    bcx = bx - cx
    detleft = acx * bcy
    detright = acy * bcx
    det = detleft - detright
    signs = np.sign(det).astype(np.int64)
    unsure = np.abs(det) <= _ERRBOUND_A * (np.abs(detleft) + np.abs(detright))
    if not unsure.any():
        return signs
    idx = np.flatnonzero(unsure)
    # If both differences and both products were exact, fl(detleft - detright) has the exact
    # sign: rounding is monotonic and a difference of two floats rounds to 0 only when equal.
    dx1 = _diff_is_exact(ax[idx], cx[idx], acx[idx])
    dy2 = _diff_is_exact(by[idx], cy[idx], bcy[idx])
    dy1 = _diff_is_exact(ay[idx], cy[idx], acy[idx])
    dx2 = _diff_is_exact(bx[idx], cx[idx], bcx[idx])
    # A product is exact if a factor is an exact zero (shared endpoints: c == a or c == b), or
    # if both factors are exact and so is their product.
    left_ok = (
        ((acx[idx] == 0) & dx1)
        | ((bcy[idx] == 0) & dy2)
        | (dx1 & dy2 & _product_is_exact(acx[idx], bcy[idx], detleft[idx]))
    )
    right_ok = (
        ((acy[idx] == 0) & dy1)
        | ((bcx[idx] == 0) & dx2)
        | (dy1 & dx2 & _product_is_exact(acy[idx], bcx[idx], detright[idx]))
    )
    exact = left_ok & right_ok
    for i in idx[~exact]:
        signs[i] = orient_exact(
            float(ax[i]), float(ay[i]), float(bx[i]), float(by[i]), float(cx[i]), float(cy[i])
        )
    return signs


def orient_points(a: FloatArray, b: FloatArray, c: FloatArray) -> IntArray:
    """:func:`orient_array` on ``(..., 2)`` point arrays (broadcast to a common shape)."""
    a, b, c = np.broadcast_arrays(a, b, c)
    shape = a.shape[:-1]
    res = orient_array(
        np.ascontiguousarray(a[..., 0]).ravel(),
        np.ascontiguousarray(a[..., 1]).ravel(),
        np.ascontiguousarray(b[..., 0]).ravel(),
        np.ascontiguousarray(b[..., 1]).ravel(),
        np.ascontiguousarray(c[..., 0]).ravel(),
        np.ascontiguousarray(c[..., 1]).ravel(),
    )
    return res.reshape(shape)


def strictly_between(a: FloatArray, b: FloatArray, p: FloatArray) -> NDArray[np.bool_]:
    """For ``p`` already known to be collinear with ``a`` and ``b``: is ``p`` inside the open
    segment ``(a, b)``? Exact, because it only compares input coordinates."""
    use_x = a[..., 0] != b[..., 0]
    ax = np.where(use_x, a[..., 0], a[..., 1])
    bx = np.where(use_x, b[..., 0], b[..., 1])
    px = np.where(use_x, p[..., 0], p[..., 1])
    return (np.minimum(ax, bx) < px) & (px < np.maximum(ax, bx))

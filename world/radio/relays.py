"""Robots whose bodies a line of sight passes through: the relays of the line-of-sight radio.

Theorem 3's proof: "if an agent occludes the view of another then the agent causing the
occlusion is able to detect the information missed by the other and communicate it to that
agent". A message from ``a`` to ``b`` whose segment passes through the discs of other robots is
carried along the segment by them, one after the other; this module finds them.

A disc of radius ``R`` centred at ``c`` occludes the segment when the segment enters the open
disc: the distance from ``c`` to the segment is below ``R`` (a segment tangent to the disc passes
it). Disc centres are floats produced by the motion model, so the test is in floating point; the
discs never overlap, so the only borderline case is a tangent line, which has measure zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Segments x discs per numpy block: bounds the memory (8 bytes per entry, a few arrays).
_BLOCK = 250_000


def occluders(
    a: FloatArray,
    ends: FloatArray,
    centres: FloatArray,
    radius: float,
    ends_index: IntArray,
    a_index: int,
) -> IntArray:
    """How many discs each segment ``a -> ends[j]`` passes through.

    ``centres`` (``(k, 2)``) are every body's centre; ``ends_index[j]`` is the index in
    ``centres`` of the robot at ``ends[j]`` and ``a_index`` that of the robot at ``a`` (``-1``:
    none): a robot does not occlude its own line.
    """
    m = int(ends.shape[0])
    k = int(centres.shape[0])
    counts = np.zeros(m, dtype=np.int64)
    if m == 0 or k == 0 or radius <= 0:
        return counts
    r2 = radius * radius
    step = max(1, _BLOCK // k)
    rel = centres - a  # (k, 2)
    for lo in range(0, m, step):
        hi = min(m, lo + step)
        d = ends[lo:hi] - a  # (s, 2)
        dd = np.einsum("ij,ij->i", d, d)  # (s,)
        dot = d @ rel.T  # (s, k)
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.clip(np.where(dd[:, None] > 0, dot / dd[:, None], 0.0), 0.0, 1.0)
        px = f * d[:, 0:1] - rel[None, :, 0]
        py = f * d[:, 1:2] - rel[None, :, 1]
        inside = px * px + py * py < r2
        inside[np.arange(hi - lo), ends_index[lo:hi]] = False
        if a_index >= 0:
            inside[:, a_index] = False
        counts[lo:hi] = inside.sum(axis=1)
    return counts

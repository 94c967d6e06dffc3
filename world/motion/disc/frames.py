"""Each robot's own axes: a seeded rotation the oracle never reveals.

Everything the oracle tells a disc robot about its surroundings is relative to the robot's centre
*and* expressed in these axes, so not even the direction of a world axis can be read off a
message; the velocity the robot answers with is in the same axes and is turned back here.
"""

from __future__ import annotations

import math

import numpy as np

Vec = tuple[float, float]


class Frames:
    """Per-robot rotations, drawn once from the run's seed."""

    def __init__(self, seed: int, robots: int):
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xF2A3E]))
        angles = rng.uniform(0.0, 2.0 * math.pi, size=robots)
        self._cos = [math.cos(a) for a in angles.tolist()]
        self._sin = [math.sin(a) for a in angles.tolist()]

    def to_robot(self, rid: int, v: Vec) -> Vec:
        """A world vector in robot ``rid``'s axes."""
        c, s = self._cos[rid], self._sin[rid]
        return (c * v[0] + s * v[1], -s * v[0] + c * v[1])

    def to_world(self, rid: int, v: Vec) -> Vec:
        """A vector in robot ``rid``'s axes, in world axes."""
        c, s = self._cos[rid], self._sin[rid]
        return (c * v[0] - s * v[1], s * v[0] + c * v[1])

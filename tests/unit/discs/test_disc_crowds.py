"""What lets a crowd of discs move (world/motion/disc/): the start formation, and the way back
after a move given up mid-way.

* The team is placed in a formation with lanes: 50 discs of R = 0.3 fit at the start of the
  81-square grid (the slot search that walks round placed bodies walled itself in after 6), a
  pitch apart, each a lane's clearance from the walls, each with a walk to the station that keeps
  R from the walls (checked by dense sampling, not by the field's own test).
* :func:`~circumnav.world.motion.disc.legs.traversed`: the retraced way of a move given up at any
  point of a real bitangent path never comes closer than R to a wall (a straight line back to
  the station crossed obstacles, and arcs retraced through points on them cut the corners by
  up to R (1 - cos(step / 2))).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.world.geometry.cspace.environment import build_disc_environment
from circumnav.world.maps.generators import generate
from circumnav.world.motion.disc.legs import path_legs, traversed
from circumnav.world.motion.disc.motion import START_PITCH, DiscMotion
from circumnav.world.motion.disc.walls import Walls

R = 0.3


def _polyline_clearance(walls: Walls, pts: list[tuple[float, float]]) -> float:
    out = math.inf
    for a, b in itertools.pairwise(pts):
        n = max(2, math.ceil(math.dist(a, b) / (R / 50)))
        f = np.linspace(0.0, 1.0, n)[:, None]
        line = np.array(a) + f * (np.array(b) - np.array(a))
        out = min(out, float(walls.clearance(line).min()))
    return out


def test_fifty_discs_start_in_a_formation_with_lanes() -> None:
    env = build_disc_environment(generate("grid", obstacles=81, seed=0), R)
    mo = DiscMotion(env, robots=50, max_speed=1.0, control_step=0.1, seed=0)
    assert len(mo.bodies) == 50
    pos = np.array([b.pos for b in mo.bodies.values()])
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(50, 1)].min() >= START_PITCH * R * (1 - 1e-9)
    walls = Walls(env.layout)
    assert float(walls.clearance(pos).min()) >= 3.0 * R
    station, _ = mo._station(env.start_vertex)
    for b in mo.bodies.values():
        # The way to the station retraces the walk: slot, walk points back, station.
        way = [b.pos, *reversed(b.walk[: b.reached]), station]
        assert _polyline_clearance(walls, way) >= R * (1 - 1e-6)


ENV = build_disc_environment(generate("grid", obstacles=9, seed=1), R)
WALLS = Walls(ENV.layout)
PATHS = [(v, k) for v in range(ENV.n_vertices) for k in range(len(ENV.bitangents_at(v)))]


@given(st.sampled_from(PATHS), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
@settings(max_examples=300, deadline=None)
def test_the_way_back_from_a_move_given_up_keeps_clear_of_the_walls(path, where, s) -> None:
    v, rank = path
    legs = path_legs(ENV.bitangent_path(v, rank), bitangent=True)
    leg = min(int(where * len(legs)), len(legs) - 1)
    at = s * legs[leg].curve.length
    here = legs[leg].curve.point_at(at)
    way = traversed(legs, leg, at, here)
    assert way[0] == legs[0].curve.start and way[-1] == here
    assert _polyline_clearance(WALLS, way) >= R * (1 - 1e-9)

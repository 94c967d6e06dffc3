"""Properties of the velocity decision, checked against vo_reference (an independent statement).

Scenes come from a numpy generator seeded by hypothesis, so that coordinates are continuous and
exact ties (which a rotation or reflection may break either way) have probability zero.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon
from vo_reference import (
    cross,
    destination_visible,
    grown_obstacles,
    hits_static,
    penetration,
)

from circumnav.agents.avoidance import (
    DEFAULT_PARAMS,
    AvoidanceParams,
    ConeKind,
    Neighbour,
    ReflexVertex,
    SensingError,
    Situation,
    choose_velocity,
    decide,
)

EVERYTHING = AvoidanceParams(horizon=math.inf, static_horizon=math.inf, sight=False, detour=False)


def _polygon(rng: np.random.Generator, robot_clearance: float) -> Polygon | None:
    for _ in range(20):
        c = rng.uniform(-4.0, 4.0, 2)
        k = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0.0, 2 * math.pi, k))
        rad = rng.uniform(0.3, 1.2, k)
        poly = Polygon(np.stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)], 1))
        hull = poly.convex_hull
        if hull.area > 0.05 and hull.distance(Point(0.0, 0.0)) > robot_clearance:
            return hull
    return None


def random_scene(seed: int, reflex: bool = True, followers: bool = True) -> Situation:
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.2, 0.8)
    vmax = rng.uniform(0.5, 2.0)
    neighbours = []
    for ident in range(int(rng.integers(0, 7))):
        r = rng.uniform(0.2, 0.8)
        d = rng.uniform(radius * (1.0 + DEFAULT_PARAMS.safety_margin) + r + 0.02, 6.0)
        a = rng.uniform(-math.pi, math.pi)
        neighbours.append(
            Neighbour(
                (d * math.cos(a), d * math.sin(a)),
                tuple(rng.uniform(-vmax, vmax, 2)),
                r,
                followers and bool(rng.random() < 0.3),
                ident + 1,
            )
        )
    vertices = []
    if reflex:
        for label in range(int(rng.integers(0, 3))):
            hull = _polygon(rng, radius + 0.05)
            if hull is not None:
                vertices += [ReflexVertex((x, y), label) for x, y in hull.exterior.coords[:-1]]
    h = rng.uniform(-math.pi, math.pi)
    pref_speed = vmax * (1.0 if rng.random() < 0.7 else rng.uniform(0.1, 1.5))
    return Situation(
        0,
        radius,
        vmax,
        tuple(rng.uniform(-vmax, vmax, 2) / math.sqrt(2)),
        (pref_speed * math.cos(h), pref_speed * math.sin(h)),
        tuple(neighbours),
        tuple(vertices),
    )


def sample_disc(rng: np.random.Generator, vmax: float, m: int) -> np.ndarray:
    r = vmax * np.sqrt(rng.uniform(0.0, 1.0, m))
    a = rng.uniform(-math.pi, math.pi, m)
    return np.stack([r * np.cos(a), r * np.sin(a)], 1)


seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=150, deadline=None)
@given(seeds)
def test_velocity_is_outside_every_velocity_obstacle_when_one_is_feasible(seed: int) -> None:
    s = random_scene(seed)
    d = decide(s, EVERYTHING)
    v = np.asarray(d.velocity)
    assert math.hypot(*v) <= s.max_speed * (1.0 + 1e-12)
    if d.feasible:
        assert penetration(s, v, EVERYTHING)[0] <= 1e-9
        assert not hits_static(s, v, EVERYTHING, length=100.0)[0]


@settings(max_examples=120, deadline=None)
@given(seeds)
def test_velocity_is_the_nearest_feasible_one_to_the_preferred(seed: int) -> None:
    """No sampled velocity outside every rule is nearer v_pref; and 'infeasible' is honest."""
    s = random_scene(seed)
    d = decide(s, EVERYTHING)
    rng = np.random.default_rng(seed ^ 0x5EED)
    samples = sample_disc(rng, s.max_speed, 3000)
    free = ~hits_static(s, samples, EVERYTHING, length=100.0)
    free &= penetration(s, samples, EVERYTHING) < -1e-6
    if not d.feasible:
        assert not free.any()
        return
    pref = np.asarray(s.preferred_velocity)
    best = float(np.hypot(*(np.asarray(d.velocity) - pref)))
    if free.any():
        nearest = float(np.min(np.hypot(*(samples[free] - pref).T)))
        assert best <= nearest + 1e-9


@settings(max_examples=150, deadline=None)
@given(seeds)
def test_speed_never_exceeds_max_speed_with_the_default_rules(seed: int) -> None:
    s = random_scene(seed)
    assert math.hypot(*choose_velocity(s)) <= s.max_speed * (1.0 + 1e-12)


@settings(max_examples=150, deadline=None)
@given(seeds, st.floats(0.0, 10.0))
def test_nothing_near_gives_the_preferred_velocity(seed: int, far: float) -> None:
    s = random_scene(seed, reflex=False)
    p = DEFAULT_PARAMS
    # Everything moved beyond its horizon: robots beyond (my speed + theirs) x horizon, reflex
    # corners beyond max_speed x static_horizon; and nothing at all.
    moved = []
    for n in s.neighbours:
        reach = (s.max_speed + math.hypot(*n.velocity)) * p.horizon
        u = np.asarray(n.position) / math.hypot(*n.position)
        d = n.radius + s.radius * (1.0 + p.safety_margin) + reach + 1e-6 + far
        moved.append(Neighbour(tuple(u * d), n.velocity, n.radius, n.following_boundary, n.ident))
    corner = s.radius + s.max_speed * p.static_horizon + 1e-6 + far
    vertices = (ReflexVertex((corner, 0.0), 0), ReflexVertex((corner + 1.0, 1.0), 0))
    clipped = np.asarray(s.preferred_velocity) * min(
        1.0, s.max_speed / math.hypot(*s.preferred_velocity)
    )
    for situation in (
        Situation(0, s.radius, s.max_speed, s.velocity, s.preferred_velocity),
        Situation(
            0, s.radius, s.max_speed, s.velocity, s.preferred_velocity, tuple(moved), vertices
        ),
    ):
        assert choose_velocity(situation) == pytest.approx(tuple(clipped), abs=1e-15)


def _transform(s: Situation, m: np.ndarray, perm: np.random.Generator | None = None) -> Situation:
    def t(v: tuple[float, float]) -> tuple[float, float]:
        w = m @ np.asarray(v)
        return (float(w[0]), float(w[1]))

    nb = [
        Neighbour(t(n.position), t(n.velocity), n.radius, n.following_boundary, n.ident)
        for n in s.neighbours
    ]
    rv = [ReflexVertex(t(r.position), r.obstacle) for r in s.reflex_vertices]
    if perm is not None:
        nb = [nb[i] for i in perm.permutation(len(nb))]
        rv = [rv[i] for i in perm.permutation(len(rv))]
    return Situation(
        s.ident,
        s.radius,
        s.max_speed,
        t(s.velocity),
        t(s.preferred_velocity),
        tuple(nb),
        tuple(rv),
        None if s.destination is None else t(s.destination),
        s.control_step,
    )


@settings(max_examples=150, deadline=None)
@given(seeds, st.floats(-math.pi, math.pi), st.booleans())
def test_the_frame_does_not_matter(seed: int, angle: float, reflect: bool) -> None:
    """Equivariant under rotations and reflections of my axes, and under the listing order.

    A stalled robot's detour turns to its right (the deterministic symmetry breaking), and a
    mirror turns right into left: detoured scenes are equivariant under rotations only."""
    s = random_scene(seed)
    assume(not (reflect and decide(s).detoured))
    c, sn = math.cos(angle), math.sin(angle)
    m = np.array([[c, -sn], [sn, c]]) @ (np.diag([1.0, -1.0]) if reflect else np.eye(2))
    moved = _transform(s, m, np.random.default_rng(seed))
    ours = m @ np.asarray(choose_velocity(s))
    assert np.asarray(choose_velocity(moved)) == pytest.approx(ours, abs=1e-8)


def test_identical_situations_listed_differently_give_identical_velocities() -> None:
    for seed in range(40):
        s = random_scene(seed)
        moved = _transform(s, np.eye(2), np.random.default_rng(seed))
        assert choose_velocity(moved) == choose_velocity(s)


def test_a_boundary_follower_gets_a_plain_velocity_obstacle() -> None:
    """Non-reciprocal: the apex is the follower's own velocity, whatever mine is."""
    follower = Neighbour((2.0, 0.5), (0.0, 0.7), 0.5, True, 3)
    traveller = Neighbour((2.0, 0.5), (0.0, 0.7), 0.5, False, 3)
    for mine in ((1.0, 0.0), (0.3, -0.8)):
        s = Situation(0, 0.5, 1.0, mine, (1.0, 0.0), (follower,))
        cones = decide(s).cones
        assert cones.kind.tolist() == [ConeKind.FOLLOWER]
        assert cones.apex[0] == pytest.approx((0.0, 0.7), abs=1e-12)
        shared = decide(Situation(0, 0.5, 1.0, mine, (1.0, 0.0), (traveller,))).cones
        assert shared.kind.tolist() == [ConeKind.ROBOT]
        assert abs(shared.apex[0] - cones.apex[0]).max() > 0.05


def test_fig18_cone_spans_the_tangents_to_the_extremal_circles() -> None:
    """A hexagon seen from the side: the cone is bounded by the tangents to the circles at its
    extremal visible vertices a and c, and covers the edge between them (velocities aimed at b
    or between the circles are blocked)."""
    radius = 0.5
    hexagon = [(4.0 + math.cos(k * math.pi / 3), math.sin(k * math.pi / 3)) for k in range(6)]
    a, b, c = hexagon[4], hexagon[3], hexagon[2]  # the three corners facing me
    s = Situation(
        0, radius, 1.0, (0.0, 0.0), (1.0, 0.0), (), tuple(ReflexVertex(p, 9) for p in (a, b, c))
    )
    cones = decide(s, EVERYTHING).cones
    assert len(cones) == 1
    for corner, side in ((a, cones.side1[0]), (c, cones.side2[0])):
        d = math.hypot(*corner)
        tangent = math.atan2(corner[1], corner[0]) + math.copysign(
            math.asin(radius / d), -1.0 if corner is a else 1.0
        )
        assert math.atan2(side[1], side[0]) == pytest.approx(tangent, abs=1e-12)
    v = np.asarray(choose_velocity(s, EVERYTHING))
    assert not hits_static(s, v, EVERYTHING, 100.0)[0]
    # The nearest velocity to v_pref outside the cone: v_pref's projection onto the nearer side.
    side = (
        cones.side1[0]
        if abs(cross(cones.side1[0], np.array([1.0, 0.0])))
        < abs(cross(cones.side2[0], np.array([1.0, 0.0])))
        else cones.side2[0]
    )
    assert v == pytest.approx(side * side[0], abs=1e-12)


def test_sight_of_the_destination_is_kept() -> None:
    """Beside the shadow of a square that stands between me and D, v_pref would carry me into
    the shadow within one step; the sight half-plane keeps D visible, without it D is lost."""
    square = [(2.0, 0.0), (3.0, 0.0), (3.0, 1.0), (2.0, 1.0)]
    dest = (5.0, 3.0)  # D: a corner of another obstacle
    other = [dest, (6.0, 3.0), (6.0, 4.0), (5.0, 4.0)]
    # The ray from D through the square's corner (2, 1) passes 0.28 below me; half a second at
    # v_pref = (0.6, -0.8) would take me 0.4 down, across it.
    s = Situation(
        0,
        0.2,
        1.0,
        (0.0, 0.0),
        (0.6, -0.8),
        (),
        tuple(ReflexVertex(p, 0) for p in square) + tuple(ReflexVertex(p, 1) for p in other),
        dest,
        0.5,
    )
    obstacles = [Polygon(square), Polygon(other)]
    assert destination_visible(np.zeros(2), np.asarray(dest), obstacles)
    blind = AvoidanceParams(sight=False)
    lost = np.asarray(choose_velocity(s, blind)) * s.control_step
    assert not destination_visible(lost, np.asarray(dest), obstacles)
    kept = np.asarray(choose_velocity(s)) * s.control_step
    assert destination_visible(kept, np.asarray(dest), obstacles)
    assert ConeKind.SIGHT in decide(s).cones.kind.tolist()
    assert not any(g.contains(Point(*kept)) for g in grown_obstacles(s, DEFAULT_PARAMS))


def test_a_stalled_robot_turns_right() -> None:
    """Pressed against a corner it wants to go through (its circle 1e-3 away, dead ahead): the
    nearest free velocity is a crawl along the tangent; the detour takes v_pref turned clockwise
    and slides off to the right instead, faster."""
    s = Situation(0, 0.5, 1.0, (0.0, 0.0), (1.0, 0.0), (), (ReflexVertex((0.501, 0.0), 0),))
    plain = decide(s, AvoidanceParams(detour=False))
    turned = decide(s)
    assert math.hypot(*plain.velocity) < 0.1 and not plain.detoured
    assert turned.detoured and turned.feasible
    assert turned.velocity[1] < 0.0 and math.hypot(*turned.velocity) > 0.5


def test_infeasible_scenes_fall_back_to_satisfying_the_nearest_constraints_first() -> None:
    """Four robots closing in at half my speed, none giving way: each alone leaves me room, all
    four leave none. The fallback keeps out of the two nearest ones' cones and gives up the
    farther ones."""
    ring = [(1.2, 0.0), (0.0, 1.5), (-1.8, 0.0), (0.0, -2.1)]
    nb = tuple(
        Neighbour(p, (-0.5 * p[0] / math.hypot(*p), -0.5 * p[1] / math.hypot(*p)), 0.5, True, i)
        for i, p in enumerate(ring)
    )
    s = Situation(0, 0.5, 1.0, (0.0, 0.0), (1.0, 0.0), nb)
    d = decide(s, AvoidanceParams(detour=False))
    assert not d.feasible
    c, v = d.cones, np.asarray(d.velocity)
    q = v[None, :] - c.apex
    depth = np.minimum(cross(c.side1, q), -cross(c.side2, q))
    assert depth[0] <= 1e-9 and depth[1] <= 1e-9  # outside (or on) the two nearest cones
    assert math.hypot(*v) <= 1.0 + 1e-12
    for one in nb:  # each alone is feasible
        assert decide(Situation(0, 0.5, 1.0, (0.0, 0.0), (1.0, 0.0), (one,))).feasible


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius": -1.0},
        {"max_speed": math.nan},
        {"velocity": (math.inf, 0.0)},
        {"preferred_velocity": (0.0, math.nan)},
        {"control_step": 0.0},
        {"destination": (math.nan, 1.0)},
        {"neighbours": ((1.0, 2.0),)},
    ],
)
def test_impossible_sensing_is_refused(kwargs: dict[str, object]) -> None:
    base: dict[str, object] = {
        "ident": 0,
        "radius": 0.5,
        "max_speed": 1.0,
        "velocity": (0.0, 0.0),
        "preferred_velocity": (1.0, 0.0),
    }
    base.update(kwargs)
    with pytest.raises(SensingError):
        Situation(**base)  # type: ignore[arg-type]
    with pytest.raises(SensingError):
        Neighbour((0.0, math.nan), (0.0, 0.0), 0.5)
    with pytest.raises(SensingError):
        Neighbour((1.0, 0.0), (0.0, 0.0), -0.5)


finite = st.floats(-1e12, 1e12, allow_nan=False)
vec = st.tuples(finite, finite)


@settings(max_examples=150, deadline=None)
@given(
    st.floats(0.0, 1e6),
    st.floats(0.0, 1e6),
    vec,
    vec,
    st.lists(st.tuples(vec, vec, st.floats(0.0, 1e6), st.booleans()), max_size=5),
    st.lists(st.tuples(vec, st.integers(-3, 3)), max_size=6),
    st.none() | vec,
    st.floats(1e-9, 1e6),
)
def test_any_well_formed_message_gives_a_finite_velocity_within_max_speed(
    radius: float,
    vmax: float,
    velocity: tuple[float, float],
    pref: tuple[float, float],
    neighbours: list[tuple[tuple[float, float], tuple[float, float], float, bool]],
    corners: list[tuple[tuple[float, float], int]],
    destination: tuple[float, float] | None,
    step: float,
) -> None:
    """Extreme but finite numbers from a hostile or broken sensor never crash the decision."""
    s = Situation(
        0,
        radius,
        vmax,
        velocity,
        pref,
        tuple(Neighbour(p, v, r, f, i) for i, (p, v, r, f) in enumerate(neighbours)),
        tuple(ReflexVertex(p, k) for p, k in corners),
        destination,
        step,
    )
    v = choose_velocity(s)
    assert all(math.isfinite(c) for c in v)
    assert math.hypot(*v) <= vmax * (1.0 + 1e-9)


@settings(max_examples=200, deadline=None)
@given(seeds)
def test_the_shortcut_gives_exactly_what_the_full_decision_gives(seed: int) -> None:
    """choose_velocity skips the candidates when v_pref is free; the answer is decide's, bit for
    bit, with and without neighbours, corners and a destination."""
    s = random_scene(seed)
    with_sight = Situation(
        s.ident,
        s.radius,
        s.max_speed,
        s.velocity,
        s.preferred_velocity,
        s.neighbours,
        s.reflex_vertices,
        s.reflex_vertices[0].position if s.reflex_vertices else None,
        0.5,
    )
    for situation in (s, with_sight):
        assert choose_velocity(situation) == decide(situation).velocity

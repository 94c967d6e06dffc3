"""The HRVO of agents/avoidance agrees with navground 0.7.0's HRVO on random scenes.

Every responsibility 0.5, no reflex circles, no sight constraint, no stall detour, and the horizon
at infinity (navground considers every neighbour within 2 x its horizon, set huge here).
navground's HRVO caps the speed at |v_pref| (its `maxSpeed_ = prefSpeed_`), so the scenes ask for
max_speed = |v_pref|, which is what a robot on a bitangent asks for anyway.

Two details of navground's HRVO cannot be matched by construction, and are handled as follows:
- It computes in single precision (the HRVO library's Vector2 holds floats), we in double, so
  velocities agree to float32 rounding, about 1e-6 here (3000 random scenes: largest difference
  2.6e-6); the tolerance is 2e-5 times the scene's largest speed. Where rounding reorders two
  candidates that are equally good, the velocities differ by more; then navground's velocity must
  be an equally good answer in our cones (outside them to 1e-5, as near v_pref to 1e-5), and that
  is asserted instead.
- It picks the hybrid cone's branch from the sign of det(p_B, v_pref - v_B) in float32; where
  that is within float32 rounding of zero but not zero (|det| < 1e-6 |p_B| |v_pref - v_B|, e.g. a
  coordinate of 1e-80 that float32 flushes to 0) the branch, and so the velocity, may differ:
  such scenes are left out. Exact zeros are kept (both pass on the right).
- Its right-hand apex is reflected (params.ApexRule): `HRVO_LIBRARY` reproduces it and must agree
  on every scene; the default `SNAPE_2011` must agree on scenes where every neighbour is passed on
  the left, and on the mirror image of scenes where every neighbour is passed on the right.
"""

from __future__ import annotations

import math

import navground.core as core  # a dev extra: a missing install fails here, it is not skipped
import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from navground.core.behaviors import HRVOBehavior
from navground.core.kinematics import OmnidirectionalKinematics

from circumnav.agents.avoidance import (
    ApexRule,
    AvoidanceParams,
    Neighbour,
    Situation,
    build_cones,
    decide,
)

LIBRARY = AvoidanceParams(
    apex_rule=ApexRule.HRVO_LIBRARY, horizon=math.inf, detour=False, safety_margin=0.1
)
SNAPE = AvoidanceParams(horizon=math.inf, detour=False, safety_margin=0.1)


def navground_velocity(s: Situation) -> np.ndarray:
    speed = math.hypot(*s.preferred_velocity)
    b = HRVOBehavior(OmnidirectionalKinematics(speed, 1.0), s.radius)
    b.horizon = 1e6
    b.safety_margin = 0.1 * s.radius  # ours is a fraction of R
    b.pose = core.Pose2((0.0, 0.0), 0.0)
    b.twist = core.Twist2(s.velocity, 0.0)
    b.target = core.Target(direction=s.preferred_velocity, speed=speed)
    b.environment_state.neighbors = [
        core.Neighbor(n.position, n.radius, n.velocity, n.ident) for n in s.neighbours
    ]
    b.compute_cmd(s.control_step)
    return np.asarray(b.desired_velocity, dtype=float)


@st.composite
def scenes(draw: st.DrawFn) -> Situation:
    c = st.floats(-1.0, 1.0)
    radius = draw(st.floats(0.1, 1.0))
    neighbours = []
    for ident in range(draw(st.integers(0, 6))):
        r = draw(st.floats(0.1, 1.0))
        x, y = draw(st.floats(-6.0, 6.0)), draw(st.floats(-6.0, 6.0))
        # Clear of contact (navground pushes nearer ones out to a 2e-3 gap, and so do we, but the
        # cone then becomes ill-conditioned in single precision) and at distinct distances (the
        # order of equally near neighbours is float32 rounding in navground).
        if math.hypot(x, y) - r - 1.1 * radius < 0.05:
            continue
        if any(abs(math.hypot(x, y) - math.hypot(*n.position)) < 1e-4 for n in neighbours):
            continue
        neighbours.append(Neighbour((x, y), (draw(c), draw(c)), r, False, ident))
    speed = draw(st.floats(0.2, 2.0))
    heading = draw(st.floats(-math.pi, math.pi))
    pref = (speed * math.cos(heading), speed * math.sin(heading))
    return Situation(0, radius, speed, (draw(c), draw(c)), pref, tuple(neighbours))


def branch_is_float32_ambiguous(s: Situation) -> bool:
    px, py = s.preferred_velocity
    for n in s.neighbours:
        rx, ry = px - n.velocity[0], py - n.velocity[1]
        d = n.position[0] * ry - n.position[1] * rx
        if d != 0.0 and abs(d) < 1e-6 * math.hypot(*n.position) * math.hypot(rx, ry):
            return True
    return False


def assert_agrees(s: Situation, params: AvoidanceParams, theirs: np.ndarray) -> None:
    assume(not branch_is_float32_ambiguous(s))
    d = decide(s, params)
    ours = np.asarray(d.velocity)
    scale = max(1.0, s.max_speed, *(math.hypot(*n.velocity) for n in s.neighbours))
    if np.abs(ours - theirs).max() <= 2e-5 * scale:
        return
    # An equally good optimum that float32 rounding preferred: outside our cones and as near v_pref.
    assert d.feasible, (ours, theirs)
    cones = build_cones(s, params)
    q = theirs[None, :] - cones.apex
    depth = np.minimum(
        cones.side1[:, 0] * q[:, 1] - cones.side1[:, 1] * q[:, 0],
        -(cones.side2[:, 0] * q[:, 1] - cones.side2[:, 1] * q[:, 0]),
    )
    pref = np.asarray(s.preferred_velocity)
    assert depth.max() < 1e-5 * scale, (ours, theirs, depth.max())
    assert abs(np.sum((theirs - pref) ** 2) - np.sum((ours - pref) ** 2)) < 1e-5 * scale**2


def mirror(s: Situation) -> Situation:
    def m(v: tuple[float, float]) -> tuple[float, float]:
        return (v[0], -v[1])

    return Situation(
        s.ident,
        s.radius,
        s.max_speed,
        m(s.velocity),
        m(s.preferred_velocity),
        tuple(
            Neighbour(m(n.position), m(n.velocity), n.radius, n.following_boundary, n.ident)
            for n in s.neighbours
        ),
    )


def branch_signs(s: Situation) -> list[float]:
    """For each neighbour, det(p_B, v_pref - v_B): > 0 takes HRVO's left-hand branch, else right."""
    px, py = s.preferred_velocity
    return [
        n.position[0] * (py - n.velocity[1]) - n.position[1] * (px - n.velocity[0])
        for n in s.neighbours
    ]


@settings(max_examples=400, deadline=None)
@given(scenes())
def test_library_apex_rule_matches_navground(s: Situation) -> None:
    assert_agrees(s, LIBRARY, navground_velocity(s))


@settings(max_examples=300, deadline=None)
@given(scenes())
def test_snape_apex_rule_matches_navground_where_the_construction_is_the_same(
    s: Situation,
) -> None:
    signs = branch_signs(s)
    if all(d > 0.0 for d in signs):
        assert_agrees(s, SNAPE, navground_velocity(s))
    elif all(d < 0.0 for d in signs):
        # The mirror image passes everybody on the left, where navground's apex is right. (An
        # exact tie, d = 0, is right-handed in both images, so it has no left-handed twin.)
        theirs = navground_velocity(mirror(s)) * np.array([1.0, -1.0])
        assert_agrees(s, SNAPE, theirs)


def test_navground_is_not_mirror_symmetric_and_ours_is() -> None:
    """The finding behind ApexRule, kept as a test so that a navground fix would show."""
    s = Situation(
        0, 0.5, 1.0, (1.0, 0.0), (1.0, 0.0), (Neighbour((3.0, 0.1), (-1.0, 0.0), 0.5, False, 1),)
    )
    flip = np.array([1.0, -1.0])
    theirs, theirs_mirrored = navground_velocity(s), navground_velocity(mirror(s)) * flip
    assert np.abs(theirs - theirs_mirrored).max() > 0.5
    ours = np.asarray(decide(s, SNAPE).velocity)
    ours_mirrored = np.asarray(decide(mirror(s), SNAPE).velocity) * flip
    assert np.abs(ours - ours_mirrored).max() < 1e-12
    # The neighbour is a little to my left: the geometric HRVO passes it on the right (it keeps
    # the side I was on); the library's reflected apex sends me across to its left.
    assert ours[1] < 0.0 < theirs[1]

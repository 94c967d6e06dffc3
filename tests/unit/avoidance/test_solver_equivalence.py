"""The solver reuses what does not depend on the preferred velocity across the questions of one
decision (agents/avoidance/solver.py, ``Solver``); its answers must be those of the solver as
it was (``solver_reference.py``, a copy of it), bit for bit, on random cones and crowded scenes,
feasible or not, for every preferred velocity the stall detour asks about."""

from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np
import pytest
import solver_reference
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.agents.avoidance import DEFAULT_PARAMS, Neighbour, Situation, decide
from circumnav.agents.avoidance.cones import Cones
from circumnav.agents.avoidance.solver import Solver, solve

DECIDE = importlib.import_module("circumnav.agents.avoidance.decide")
seeds = st.integers(0, 2**32 - 1)


def random_cones(rng: np.random.Generator, n: int, vmax: float) -> Cones:
    apex = rng.normal(size=(n, 2)) * vmax * rng.choice([0.2, 1.0, 3.0])
    facing = rng.uniform(-math.pi, math.pi, n)
    opening = rng.uniform(0.05, math.pi / 2, n)
    half = rng.random(n) < 0.2  # some half-planes (side2 = -side1)
    opening = np.where(half, math.pi / 2, opening)
    side1 = np.stack([np.cos(facing - opening), np.sin(facing - opening)], 1)
    side2 = np.stack([np.cos(facing + opening), np.sin(facing + opening)], 1)
    side2 = np.where(half[:, None], -side1, side2)
    return Cones(apex, side1, side2, np.ones(n, dtype=np.int8))


@settings(max_examples=300, deadline=None)
@given(seeds, st.integers(0, 25))
def test_the_solver_answers_as_the_reference_for_every_preferred_velocity(
    seed: int, n: int
) -> None:
    rng = np.random.default_rng(seed)
    vmax = float(rng.uniform(0.5, 2.0))
    cones = random_cones(rng, n, vmax)
    solver = Solver(cones, vmax)
    for _ in range(5):  # one decision asks up to four times; the cache must not leak answers
        pref = rng.normal(size=2) * vmax * rng.choice([0.3, 1.0, 2.0])
        got, ok = solver.solve(pref)
        want, want_ok = solver_reference.solve(cones, pref, vmax)
        assert ok == want_ok
        assert np.array_equal(got, want), (got, want)
        assert np.array_equal(solve(cones, pref, vmax)[0], want)


def crowd(seed: int) -> Situation:
    """A robot in a crowd of up to 20 (most decisions of a 50-disc run are in one)."""
    rng = np.random.default_rng(seed)
    radius, vmax = 0.3, 1.0
    neighbours = []
    for ident in range(int(rng.integers(1, 21))):
        d = rng.uniform(2 * radius * (1 + DEFAULT_PARAMS.safety_margin) + 0.01, 3.5)
        a = rng.uniform(-math.pi, math.pi)
        v = tuple(rng.uniform(-vmax, vmax, 2) * (rng.random() < 0.7))
        neighbours.append(
            Neighbour((d * math.cos(a), d * math.sin(a)), v, radius, rng.random() < 0.3, ident)
        )
    h = rng.uniform(-math.pi, math.pi)
    return Situation(
        0,
        radius,
        vmax,
        tuple(rng.uniform(-vmax, vmax, 2) * 0.5),
        (vmax * math.cos(h), vmax * math.sin(h)),
        tuple(neighbours),
    )


class _ReferenceSolver:
    def __init__(self, cones: Cones, max_speed: float):
        self.cones, self.max_speed = cones, max_speed

    def solve(self, pref: Any) -> tuple[Any, bool]:
        return solver_reference.solve(self.cones, pref, self.max_speed)  # type: ignore[no-any-return]


@settings(max_examples=200, deadline=None)
@given(seeds)
def test_decisions_in_a_crowd_are_the_reference_solvers(seed: int) -> None:
    s = crowd(seed)
    got = decide(s)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(DECIDE, "Solver", _ReferenceSolver)
        want = decide(s)
    assert got.velocity == want.velocity
    assert (got.feasible, got.detoured) == (want.feasible, want.detoured)

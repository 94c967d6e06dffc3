"""``--strategy frontier``: nearest-frontier exploration on a shared occupancy grid.

A stronger robot than the paper's (docs/baselines.md): it knows its pose (as a robot running
SLAM does) and drives waypoints of its choosing (:class:`~circumnav.protocol.messages.Drive`);
its sensor is the paper's omnidirectional one (the view polygon), which it turns into an
occupancy grid (:mod:`.grid`). Each leg:

1. hear what team mates in radio range said (a zero-second wait): their poses, goals and maps;
2. pick a frontier goal (:mod:`.planner`: nearest by grid path, utilities lowered near goals
   team mates announced) and drive at most ``leg`` map units of the grid path to it;
3. scan, add it to the grid; tell whoever is in range its pose and goal, and every
   ``share_every`` legs its whole grid (compressed).

A robot finishes when its grid has no reachable frontier left (or after ``max_legs``).

Parameters (``strategy_params``): ``cell`` (0.25 map units), ``leg`` (16 cells), ``share_every``
(5), ``claim_radius`` (20 cells), ``min_frontier`` (3 cells), ``max_legs`` (5000).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.frontier.grid import OCCUPIED, OccupancyGrid
from circumnav.agents.strategies.frontier.planner import (
    choose,
    distances,
    frontier_cells,
    frontier_goals,
    give_up,
    path_to,
    still_a_goal,
    traversable,
    waypoints,
    with_escape,
)
from circumnav.agents.strategies.registry import StrategyConfig, register_strategy
from circumnav.protocol import messages as m

log = logging.getLogger(__name__)

#: Blocked drives in a row before the robot gives up.
MAX_BLOCKED = 20
#: Virtual seconds a team mate's announced goal counts as a claim.
CLAIM_TTL = 30.0


@dataclass(frozen=True)
class FrontierParams:
    """The baseline's settings, from ``StrategyConfig.params`` (checked)."""

    cell: float = 0.25
    leg: float = 4.0
    share_every: int = 5
    claim_radius: float = 5.0
    min_frontier: int = 3
    max_legs: int = 5000

    @classmethod
    def parse(cls, params: dict[str, Any]) -> FrontierParams:
        """Read and check ``params``; ``ValueError`` naming the first bad one."""
        unknown = sorted(set(params) - set(KNOWN))
        if unknown:
            raise ValueError(
                f"unknown frontier parameter {unknown[0]!r} (known: {', '.join(KNOWN)})"
            )
        cell = _positive(params, "cell", 0.25)
        p = cls(
            cell=cell,
            leg=_positive(params, "leg", 16 * cell),
            share_every=int(_positive(params, "share_every", 5, integer=True)),
            claim_radius=_positive(params, "claim_radius", 20 * cell),
            min_frontier=int(_positive(params, "min_frontier", 3, integer=True)),
            max_legs=int(_positive(params, "max_legs", 5000, integer=True)),
        )
        return p


KNOWN = ("cell", "leg", "share_every", "claim_radius", "min_frontier", "max_legs")


def _positive(params: dict[str, Any], name: str, default: float, integer: bool = False) -> float:
    v = params.get(name, default)
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
    if not ok or (integer and not isinstance(v, int)):
        what = "a positive integer" if integer else "a positive number"
        raise ValueError(f"{name} must be {what}, got {v!r}")
    return float(v)


class FrontierExplorer:
    """One robot's state: its grid, its pose, what team mates announced."""

    def __init__(self, robot: Robot, params: FrontierParams):
        self.robot = robot
        self.p = params
        self.grid = OccupancyGrid(params.cell)
        self.pose = (0.0, 0.0)
        self.claims: dict[int, tuple[float, tuple[float, float]]] = {}
        self.goal: tuple[float, float] | None = None
        self.target: tuple[int, int] | None = None  # the goal cell the robot is committed to
        #: Goals reached whose frontier stayed (team frame): their frontier cells no longer count.
        self.given_up: list[tuple[float, float]] = []
        #: The current route's cell centres (team frame), start to goal.
        self.route: list[tuple[float, float]] = []
        self.legs = 0
        self._dead_key: tuple[Any, ...] | None = None
        self._dead_mask = np.zeros((0, 0), dtype=np.bool_)
        self._dead_count = 0

    def take(self, scan: m.Scan) -> None:
        self.pose = (scan.x, scan.y)
        self.grid.integrate(scan.x, scan.y, scan.ring_x, scan.ring_y, scan.solid)

    def hear(self, messages: list[tuple[int, Any]]) -> None:
        for sender, data in messages:
            if not isinstance(data, dict) or data.get("f") != 1:
                continue
            goal = data.get("g")
            if isinstance(goal, list) and len(goal) == 2:
                try:
                    self.claims[sender] = (self.robot.time, (float(goal[0]), float(goal[1])))
                except (TypeError, ValueError):
                    pass
            if data.get("m") is not None:
                self.grid.merge(data["m"])

    def plan(self) -> list[tuple[float, float]] | None:
        """The next leg's waypoints; ``None`` when no frontier is left."""
        grid = self.grid
        here = grid.index(*self.pose)
        ok = with_escape(grid, traversable(grid), here)
        if self._yields():  # a team mate with priority is headed there: choose again
            self.target, self.goal, self.route = None, None, []
        dead = self._dead()
        frontier = frontier_cells(grid, dead)
        kept = self._kept_route(ok, here, frontier)
        if kept is not None:
            return waypoints(grid, ok, self.pose, kept, self.p.leg)
        dist, pred = distances(ok, here)
        # Keep the goal while it still borders the unknown and can be reached (a robot that
        # changes its mind every leg dithers between goals); else choose again.
        cell = self.target
        if cell is not None:
            cell = grid.index(*self.goal) if self.goal is not None else None
        if cell is not None and not _inside(grid, cell):
            cell = None
        if cell is None or not (np.isfinite(dist[cell]) and still_a_goal(frontier, cell)):
            goals = frontier_goals(grid, ok, dist, self.p.min_frontier, dead, frontier)
            chosen = choose(grid, goals, self._priority_claims(), self.p.claim_radius)
            if chosen is None:
                return None
            cell = chosen[0]
        self.target = cell
        self.goal = grid.centre(*cell)
        cells = path_to(pred, here, cell)
        self.route = [grid.centre(*c) for c in cells]
        return waypoints(grid, ok, self.pose, cells, self.p.leg)

    def _priority_claims(self) -> list[tuple[float, float]]:
        """Fresh goals of team mates with priority over this robot (lower ids).

        Robots that plan at the same instant with the same map choose the same frontier; if
        each avoided every other's goal they would all avoid the same one and move as a convoy.
        With priorities (Burgard et al. assign robots one after another) the lowest id keeps
        its choice and the others give way, one leg after they hear it."""
        now = self.robot.time
        me = self.robot.id
        return [g for s, (t, g) in self.claims.items() if s < me and now - t <= CLAIM_TTL]

    def _yields(self) -> bool:
        """This robot's goal lies within the claim radius of a goal a team mate with priority
        announced."""
        if self.goal is None:
            return False
        gx, gy = self.goal
        r = self.p.claim_radius
        return any(math.hypot(x - gx, y - gy) <= r for x, y in self._priority_claims())

    def _kept_route(
        self, ok: NDArray[np.bool_], here: tuple[int, int], frontier: NDArray[np.bool_]
    ) -> list[tuple[int, int]] | None:
        """The rest of the current route, if the goal still borders the unknown and every
        cell of the route is still traversable (no need to search again)."""
        if self.target is None or self.goal is None or not self.route:
            return None
        grid = self.grid
        cells = [grid.index(x, y) for x, y in self.route]
        if here not in cells or not all(_inside(grid, c) and ok[c] for c in cells[1:]):
            return None
        if not still_a_goal(frontier, cells[-1]):
            return None
        rest = cells[cells.index(here) :]
        return rest if len(rest) > 1 else None

    def _dead(self) -> NDArray[np.bool_]:
        """The given-up mask, grown with the grid (given-up places are kept in team frame).

        Kept between legs and remade only when the grid grew or moved: the places given up
        only ever grow, so the new ones are added to the kept mask."""
        grid = self.grid
        key = (grid.shape, float(grid.origin[0]), float(grid.origin[1]))
        if self._dead_key != key:
            self._dead_key, self._dead_mask, self._dead_count = key, np.zeros(grid.shape, bool), 0
        for x, y in self.given_up[self._dead_count :]:
            give_up(self._dead_mask, grid.index(x, y))
        self._dead_count = len(self.given_up)
        return self._dead_mask

    def message(self) -> dict[str, Any]:
        out: dict[str, Any] = {"f": 1, "p": list(self.pose), "g": list(self.goal or self.pose)}
        if self.legs % self.p.share_every == 0:
            out["m"] = self.grid.pack()
        return out

    async def run(self) -> None:
        robot = self.robot
        self.take(await robot.drive([], []))
        blocked = 0
        while self.legs < self.p.max_legs:
            self.hear(await robot.wait(0.0))
            leg = self.plan()
            if leg is None:
                break
            if not leg:  # at the goal and it still borders the unknown: give it up
                self.given_up.append(self.goal or self.pose)
                self.target = None
                continue
            await robot.send(self.message())
            self.legs += 1
            scan = await robot.drive([p[0] for p in leg], [p[1] for p in leg])
            self.take(scan)
            if scan.blocked:
                blocked += 1
                self.grid.mark(*leg[0], OCCUPIED)  # do not try that segment again
                if blocked >= MAX_BLOCKED:
                    log.warning("robot %d: blocked %d times in a row; stopping", robot.id, blocked)
                    break
            else:
                blocked = 0


def _inside(grid: OccupancyGrid, cell: tuple[int, int]) -> bool:
    return 0 <= cell[0] < grid.shape[0] and 0 <= cell[1] < grid.shape[1]


@register_strategy("frontier")
async def frontier(robot: Robot, config: StrategyConfig) -> None:
    """Frontier exploration with a shared occupancy grid (see the module doc)."""
    await FrontierExplorer(robot, FrontierParams.parse(config.params)).run()
    await robot.finish()

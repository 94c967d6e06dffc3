"""What the baselines need before their robots start (docs/baselines.md).

The centralised reference is planned here, in the launcher, from the whole map: the plan is
written into the run folder (``RUN/plan.json``, named in ``run.yaml``'s agents section) and every
agent process reads its robots' tours from it -- the agents never see the map. A run's plan is
part of its record: ``replay --verify`` reuses it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from circumnav.protocol.errors import ScenarioError

CENTRALISED = "centralised"
FRONTIER = "frontier"
PLAN_FILE = "plan.json"
#: Strategy parameters the launcher reads for the planner (the rest reach the robots).
PLANNER_PARAMS = ("time_limit",)


def time_limit_of(params: dict[str, Any]) -> float | None:
    """The planner's optional wall-time limit (``strategy_params.time_limit``, seconds)."""
    limit = params.get("time_limit")
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0:
        raise ScenarioError(f"time_limit must be a positive number of seconds, got {limit!r}")
    return float(limit)


def check_params(strategy: str, params: dict[str, Any]) -> None:
    """The baselines' parameters, checked before anything starts (one-line errors)."""
    if strategy == CENTRALISED:
        time_limit_of(params)
    elif strategy == FRONTIER:
        from circumnav.agents.strategies.frontier.strategy import FrontierParams

        try:
            FrontierParams.parse(params)
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"strategy_params: {exc}") from None


def plan_for(map_: Any, robots: int, params: dict[str, Any]) -> Any:
    """The centralised plan of ``robots`` robots on ``map_`` (a :class:`Plan`)."""
    from circumnav.world.geometry.environment import build_environment
    from circumnav.world.planning.plan import make_plan

    env = map_ if hasattr(map_, "bitangents_at") else build_environment(map_)
    return make_plan(env, robots, time_limit=time_limit_of(params))


def write_plan(map_path: Path, robots: int, params: dict[str, Any], out: Path) -> Path:
    """Plan the run of ``map_path`` and write ``out/plan.json``; its path."""
    from circumnav.world.maps.io import load_map

    out.mkdir(parents=True, exist_ok=True)
    return plan_for(load_map(map_path), robots, params).write(out / PLAN_FILE)  # type: ignore[no-any-return]


def robot_params(strategy: str, params: dict[str, Any], plan: str | None) -> dict[str, Any]:
    """The parameters the robots get: for the centralised reference, with their tours."""
    if strategy != CENTRALISED:
        return dict(params)
    from circumnav.world.planning.plan import Plan

    if plan is None:
        raise ScenarioError("the centralised strategy needs the run's plan (run it with --config)")
    try:
        steps = Plan.read(Path(plan)).steps
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return {**{k: v for k, v in params.items() if k not in PLANNER_PARAMS}, "plan": steps}

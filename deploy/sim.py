"""In-process harness: the real oracle and the real strategies, without Zenoh.

Every command and reply still goes through the wire codec and the oracle's dedup rules; only the
transport is replaced by direct calls. It is for unit tests and quick experiments. The
integration tests and ``circumnav run`` use real processes over real Zenoh.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from circumnav.agents.link import ReliableLink
from circumnav.agents.mission import Mission
from circumnav.agents.robot import Robot
from circumnav.agents.runtime import run_robot
from circumnav.agents.strategies import Strategy, StrategyConfig, get_strategy
from circumnav.agents.strategies.registry import ADAPTIVE, WaitTimeout
from circumnav.deploy.run_config import body_spec
from circumnav.protocol import keys
from circumnav.world.clock.lookahead import StraightLineBound, UniformBound
from circumnav.world.faults import FaultPlan
from circumnav.world.session import RunSettings, WorldSession
from circumnav.world.settings import default_distinguishable


def simulate(
    map_: Any,
    strategy: str | Strategy,
    robots: int,
    *,
    backtrack: int = 0,
    seed: int = 0,
    distinguishable: bool | None = None,
    wait_timeout: WaitTimeout = ADAPTIVE,
    recorder: Any = None,
    clock: str = "virtual",
    lookahead: float | str | None = None,
    run_id: str = "sim",
    faults: FaultPlan | None = None,
    params: dict[str, Any] | None = None,
    sensor_range: float | None = None,
    tolerant: bool | None = None,
    inspect: Callable[[WorldSession], None] | None = None,
    radio: str | None = None,
    comm_range: float | None = None,
    robot_radius: float = 0.0,
    max_speed: float = 1.0,
    control_step: float = 0.1,
    session_out: list[Any] | None = None,
    targets: int = 0,
    stop_when_found: bool = False,
    coverage_curve: bool = False,
    robot_model: str | None = None,
) -> dict[str, Any]:
    """Run ``strategy`` (a name or a coroutine function) with ``robots`` robots on ``map_`` in
    this process; return the metrics. ``lookahead`` overrides the virtual clock's (tests).
    ``faults``: the radio faults and crashes of a fault plan (link faults and killed processes
    need real processes: see :mod:`circumnav.deploy.launch`). ``params``: the strategy's
    parameters (``StrategyConfig.params``, a scenario's ``strategy_params``). A plan that
    injects anything also tells the robots to expect faults (``StrategyConfig.tolerant``), as
    ``circumnav run`` does; ``tolerant`` overrides that (tests of robots that must find out
    about faults themselves). ``inspect`` is called with the finished session, so that tests
    can read the oracle's truth (paths, markers, counters). ``radio``, ``comm_range``: as
    :class:`RunSettings` has them (``None``: the default radio). ``sensor_range``: a bounded
    sensor (Sec 6.4). ``robot_radius`` > 0: disc robots (with ``max_speed`` and
    ``control_step``). ``session_out``: a list that receives the :class:`WorldSession`
    (tests, pictures). ``targets``: a search for that many seeded random targets (or the map's
    own), ``stop_when_found``: the robots turn off once they know them all. ``robot_model``:
    ``"pose"`` (the frontier baseline's robots) or ``"point"``; by default the strategy's own."""
    if tolerant is None:
        tolerant = faults is not None and faults.active
    name = strategy if isinstance(strategy, str) else getattr(strategy, "__name__", "custom")
    settings = RunSettings(
        robots=robots,
        strategy=name,
        backtrack=backtrack,
        seed=seed,
        distinguishable=default_distinguishable(name)
        if distinguishable is None
        else distinguishable,
        wait_timeout=wait_timeout,
        sensor_range=sensor_range,
        tolerant=tolerant,
        clock=clock,
        run_id=run_id,
        radio=radio,
        comm_range=comm_range,
        robot_radius=robot_radius,
        max_speed=max_speed,
        control_step=control_step,
        targets=targets,
        stop_when_found=stop_when_found,
        robot_model=robot_model or ("pose" if name == "frontier" else "point"),
        coverage_curve=coverage_curve,
    )
    fn = get_strategy(strategy) if isinstance(strategy, str) else strategy
    params = dict(params or {})
    if name == "centralised" and "plan" not in params:
        from circumnav.deploy.baselines import PLANNER_PARAMS, plan_for

        steps = plan_for(map_, robots, params).steps
        params = {k: v for k, v in params.items() if k not in PLANNER_PARAMS} | {"plan": steps}
    config = StrategyConfig(
        backtrack=backtrack, wait_timeout=wait_timeout, tolerant=tolerant, params=params
    )
    mission = Mission(targets or len(getattr(map_, "targets", ()) or ()), stop_when_found)
    return asyncio.run(
        _simulate(
            map_, settings, fn, config, recorder, lookahead, faults, inspect, session_out, mission
        )
    )


async def _simulate(
    map_: Any,
    settings: RunSettings,
    fn: Strategy,
    config: StrategyConfig,
    recorder: Any,
    lookahead: float | str | None,
    faults: FaultPlan | None = None,
    inspect: Callable[[WorldSession], None] | None = None,
    session_out: list[Any] | None = None,
    mission: Mission | None = None,
) -> dict[str, Any]:
    links: dict[int, ReliableLink] = {}
    session = WorldSession(
        map_,
        settings,
        send=lambda rid, p: links[rid].on_reply(p),
        recorder=recorder,
        faults=faults,
    )
    oracle = session.oracle
    if lookahead == "straight":  # the bound of maps too big for a distance matrix (tests)
        env = session.env
        xy = np.array([env.position(v) for v in range(env.n_vertices)], dtype=np.float64)
        session.clock.bound = StraightLineBound(xy, settings.speed)
    elif lookahead is not None:
        session.clock.bound = UniformBound(max(0.0, float(lookahead)))
    if session_out is not None:
        session_out.append(session)
    run = oracle.run_id
    # No loss in memory: the links need no retransmitter.
    for rid in range(settings.robots):
        key = keys.robot_cmd(run, rid)
        links[rid] = ReliableLink(rid, (lambda k: lambda p: oracle.on_command(k, p))(key), run=run)
    t0 = time.perf_counter()
    body = body_spec(settings)
    results = await asyncio.gather(
        *(
            run_robot(Robot(rid, links[rid], body=body, mission=mission), fn, config)
            for rid in range(settings.robots)
        )
    )
    metrics = session.metrics(wall_seconds=time.perf_counter() - t0)
    metrics["strategy_failures"] = sum(1 for ok in results if not ok)
    if inspect is not None:
        inspect(session)
    return metrics

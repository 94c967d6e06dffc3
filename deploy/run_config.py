"""A run's configuration, resolved once: ``RUN/run.yaml``, read by the oracle and every agent.

A scenario (file plus command-line flags, :mod:`.scenario`) says what the user asked for; a
:class:`RunConfig` is what it comes to for one run, in four sections::

    run_id: run4711
    out: runs/grid-h1
    world:     {map: /abs/map.json, robots: 50, seed: 3, clock: virtual, ...}   # RunSettings
    agents:    {strategy: distinguishable, backtrack: 1, processes: [[0, 24], [25, 49]], ...}
    transport: {endpoint: tcp/127.0.0.1:7447, mode: peer, deploy: null}   # deploy: --secure
    faults:    {radio_loss: 0.05, ...}    # or null; see circumnav.deploy.faults

``circumnav run`` writes it into the run folder and starts ``circumnav oracle --config
RUN/run.yaml`` and ``circumnav agents --config RUN/run.yaml --process K``: the launcher builds no
settings of its own into their command lines, so what each process runs is exactly what the file
says, and the file is the record of the run (``circumnav replay --verify`` reruns it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from circumnav.protocol.errors import ScenarioError
from circumnav.world.settings import POSE, RunSettings, default_distinguishable, radio_problem

if TYPE_CHECKING:
    from circumnav.agents.steering import BodySpec

FILE_NAME = "run.yaml"


@dataclass(frozen=True)
class AgentsSection:
    """What every agent process needs: the strategy, its settings, and who hosts which robots."""

    strategy: str
    backtrack: int = 0
    #: ``adaptive`` (default), ``none`` (wait forever) or virtual seconds: StrategyConfig's.
    wait_timeout: float | str | None = "adaptive"
    #: The fault-tolerant protocol from the start: the run injects faults (StrategyConfig).
    tolerant: bool = False
    strategy_params: dict[str, Any] = field(default_factory=dict)
    #: Inclusive robot-id ranges, one per agent process.
    processes: tuple[tuple[int, int], ...] = ()
    #: Retransmission timeout of the robots' links (wall s); ``None``: the default.
    retransmit: float | None = None
    #: Commands travel in envelopes, one per loop turn (``False``: one message per command).
    batch: bool = True
    #: A target search: how many targets there are (0: none), and whether the robots turn off
    #: once they know them all (docs/baselines.md).
    targets: int = 0
    stop_when_found: bool = False
    #: The centralised reference's plan (``RUN/plan.json``), made by the launcher.
    plan: str | None = None


@dataclass(frozen=True)
class TransportSection:
    """How the processes find each other."""

    endpoint: str
    mode: str = "peer"
    #: A folder made by ``circumnav deploy keys`` (``circumnav run --secure``): the oracle is
    #: the router of ``oracle.json5`` with the plan of ``plan.yaml``, agent process K the client
    #: of ``host-K.json5``, the launcher the client of ``operator.json5``. ``None``: no access
    #: control (peers on loopback).
    deploy: str | None = None


@dataclass(frozen=True)
class RunConfig:
    """One run, resolved."""

    run_id: str
    out: str
    #: The map file (absolute path).
    map: str
    #: The oracle's settings: everything that changes what happens in the world.
    world: RunSettings
    agents: AgentsSection
    transport: TransportSection
    faults: dict[str, Any] | None = None

    def write(self, folder: Path) -> Path:
        """Write ``folder/run.yaml``; return its path."""
        path = folder / FILE_NAME
        data = asdict(self)
        world = data.pop("world")
        world.pop("run_id")  # the run's, at the top
        data["world"] = {"map": data.pop("map"), **world}
        data["agents"]["processes"] = [list(p) for p in self.agents.processes]
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    def ids_of(self, process: int) -> list[int]:
        """The robot ids agent process ``process`` hosts."""
        n = len(self.agents.processes)
        if not 0 <= process < n:
            raise ScenarioError(f"--process {process}: this run has agent processes 0..{n - 1}")
        a, b = self.agents.processes[process]
        return list(range(a, b + 1))


def _section(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: must be a mapping")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(f"{where}: unknown setting {unknown[0]!r}")
    try:
        return cls(**data)
    except TypeError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def read_run_config(path: Path) -> RunConfig:
    """Read a ``run.yaml``; every problem is a :class:`ScenarioError` naming the file."""
    source = str(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such file") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"{source}: cannot read: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: not a run configuration")
    missing = sorted({"run_id", "out", "world", "agents", "transport"} - set(data))
    if missing:
        raise ScenarioError(f"{source}: missing {missing[0]!r}")
    agents = dict(data["agents"]) if isinstance(data["agents"], dict) else data["agents"]
    if isinstance(agents, dict) and "processes" in agents:
        agents["processes"] = tuple(tuple(p) for p in agents["processes"] or ())
    faults = data.get("faults")
    if faults is not None and not isinstance(faults, dict):
        raise ScenarioError(f"{source}: faults must be a mapping or null")
    world = dict(data["world"]) if isinstance(data["world"], dict) else data["world"]
    map_ = world.pop("map", None) if isinstance(world, dict) else None
    if isinstance(world, dict) and ("run_id" in world or map_ is None):
        raise ScenarioError(f"{source}: world: needs a map and no run_id of its own")
    run_id = str(data["run_id"])
    settings = _section(RunSettings, {**world, "run_id": run_id}, f"{source}: world")
    problem = radio_problem(settings)
    if problem is not None:
        raise ScenarioError(f"{source}: world: {problem}")
    return RunConfig(
        run_id=run_id,
        out=str(data["out"]),
        map=str(map_),
        world=settings,
        agents=_section(AgentsSection, agents, f"{source}: agents"),
        transport=_section(TransportSection, data["transport"], f"{source}: transport"),
        faults=faults,
    )


def check_faults(scenario: Any) -> Any:
    """The scenario's fault plan, checked against the run (``None`` without faults).

    Called before anything is written, so a bad plan costs the user no half-made run folder.
    """
    from circumnav.deploy.faults import parse_fault_plan
    from circumnav.deploy.split import agent_ranges

    plan = parse_fault_plan(scenario.faults) if scenario.faults is not None else None
    discs = float(scenario.robot_radius) > 0
    processes = len(agent_ranges(scenario.robots, scenario.robots_per_process, discs=discs))
    for k, _after in plan.kill if plan is not None else ():
        if k >= processes:
            raise ScenarioError(
                f"kill_process: there is no agent process {k} (this run has {processes}, "
                f"numbered from 0)"
            )
    return plan


def world_settings(scenario: Any, run_id: str, *, tolerant: bool = False) -> RunSettings:
    """The oracle's settings of ``scenario``, with the radio resolved (the record names the
    radio the run had). Checked: called before anything is written, it costs a bad setting no
    half-made run folder. ``tolerant``: the run injects faults, so the robots expect them."""
    s = scenario
    world = RunSettings(
        robots=s.robots,
        seed=s.seed,
        strategy=s.strategy,
        backtrack=s.backtrack,
        distinguishable=default_distinguishable(s.strategy),
        clock=s.clock,
        realtime_scale=s.realtime_scale,
        speed=s.speed,
        sensor_range=s.sensor_range,
        wait_timeout=s.wait_timeout,
        tolerant=tolerant,
        run_id=run_id,
        radio=s.radio,
        comm_range=s.comm_range,
        robot_radius=float(s.robot_radius),
        max_speed=float(s.max_speed),
        control_step=float(s.control_step),
        targets=s.targets,
        stop_when_found=s.stop_when_found,
        robot_model=POSE if s.strategy == "frontier" else "point",
        coverage_curve=s.coverage_curve,
    )
    problem = radio_problem(world)
    if problem is not None:
        raise ScenarioError(problem)
    return replace(world, radio=world.radio_kind)


def resolve_run(
    scenario: Any, map_path: Path, *, run_id: str, endpoint: str, out: Path
) -> RunConfig:
    """What ``scenario`` comes to for one run on ``map_path`` (written already), at
    ``endpoint``, in folder ``out``. The fault plan is checked here, before anything starts."""
    from circumnav.deploy.split import agent_ranges

    s = scenario
    plan = check_faults(s)
    listed = _listed_targets(map_path)
    if s.targets and listed:
        raise ScenarioError(
            f"targets: the map lists {listed} targets; give no targets setting, or a map without"
        )
    if s.stop_when_found and not (s.targets or listed):
        raise ScenarioError("stop_when_found needs targets (--targets N, or a map listing some)")
    ranges = tuple(agent_ranges(s.robots, s.robots_per_process, discs=float(s.robot_radius) > 0))
    retransmit = None
    if plan is not None and plan.link_active:
        # Lost commands stall the virtual clock's barrier until a robot retransmits: sooner
        # than the fault-free default.
        retransmit = plan.retransmit if plan.retransmit is not None else 0.25
    world = world_settings(s, run_id, tolerant=plan is not None and plan.active)
    from circumnav.deploy.baselines import check_params

    check_params(s.strategy, dict(s.strategy_params))
    plan_path = None
    if s.strategy == "centralised":
        from circumnav.deploy.baselines import write_plan

        plan_path = str(write_plan(map_path, s.robots, dict(s.strategy_params), out).resolve())
    agents = AgentsSection(
        strategy=s.strategy,
        backtrack=s.backtrack,
        wait_timeout=s.wait_timeout,
        tolerant=plan is not None and plan.active,  # the run injects faults: expect them
        strategy_params=dict(s.strategy_params),
        processes=ranges,
        retransmit=retransmit,
        targets=s.targets or listed,
        stop_when_found=s.stop_when_found,
        plan=plan_path,
    )
    return RunConfig(
        run_id=run_id,
        out=str(out),
        map=str(map_path.resolve()),
        world=world,
        agents=agents,
        transport=TransportSection(endpoint=endpoint),
        faults=plan.as_dict() if plan is not None else None,
    )


def _listed_targets(map_path: Path) -> int:
    """How many targets the map file lists (the robots are told the count, not the places);
    0 for a map not written yet (a run.yaml made ahead of its map)."""
    from circumnav.world.maps.io import load_map

    if not map_path.exists():
        return 0
    return len(load_map(map_path).targets)


def mission_of(agents: AgentsSection) -> Any:
    """The :class:`~circumnav.agents.mission.Mission` the robots of ``agents`` are on."""
    from circumnav.agents.mission import Mission

    return Mission(targets=agents.targets, stop_when_found=agents.stop_when_found)


def strategy_config(config: RunConfig) -> Any:
    """The :class:`~circumnav.agents.strategies.StrategyConfig` every robot of ``config`` gets."""
    return agents_strategy_config(config.agents)


def agents_strategy_config(a: AgentsSection) -> Any:
    """The :class:`~circumnav.agents.strategies.StrategyConfig` of an agents section."""
    from circumnav.agents.strategies import StrategyConfig
    from circumnav.agents.strategies.registry import parse_wait_timeout
    from circumnav.deploy.baselines import robot_params

    return StrategyConfig(
        backtrack=a.backtrack,
        wait_timeout=parse_wait_timeout(a.wait_timeout),
        tolerant=a.tolerant,
        params=robot_params(a.strategy, dict(a.strategy_params), a.plan),
    )


def body_spec(settings: RunSettings) -> BodySpec | None:
    """The robots' body, from a run's world settings (``None``: point robots).

    Here, not in :mod:`circumnav.deploy.sim`: an agent process needs it, and importing the
    in-process harness pulled the whole world (oracle, core, shapely) into every agent
    process, 0.37 s of start-up each."""
    if not settings.discs:
        return None
    from circumnav.agents.steering import BodySpec

    return BodySpec(settings.robot_radius, settings.max_speed, settings.control_step)

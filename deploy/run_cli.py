"""``circumnav run``, ``circumnav oracle`` and ``circumnav agents``."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Annotated, Any

import typer

from circumnav.deploy.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from circumnav.protocol.errors import UserError

# Options shared by `run` and `oracle` (the settings of a run).
MapOpt = Annotated[Path | None, typer.Option("--map", help="Map file (JSON, GeoJSON).")]
GenOpt = Annotated[
    str | None,
    typer.Option("--generate", help="Generate a map: grid, few, chain, world, random, room."),
]
ObstOpt = Annotated[
    int | None, typer.Option("--obstacles", help="Obstacles for --generate.", min=1)
]
RobotsOpt = Annotated[int | None, typer.Option("--robots", help="Number of robots.", min=1)]
StratOpt = Annotated[
    str | None,
    typer.Option("--strategy", help="distinguishable, indistinguishable or circumnavigate."),
]
BackOpt = Annotated[
    int | None, typer.Option("--backtrack", help="Backtracking height h (0: none).", min=0)
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Run seed.", min=0)]
ClockOpt = Annotated[str | None, typer.Option("--clock", help="virtual (default) or realtime.")]
ScaleOpt = Annotated[
    float | None, typer.Option("--realtime-scale", help="Virtual seconds per wall second.")
]
PerProcOpt = Annotated[
    int | None,
    typer.Option("--robots-per-process", help="Robots hosted by one agent process.", min=1),
]
WaitOpt = Annotated[
    str | None,
    typer.Option(
        "--wait-timeout",
        help="Waits for team mates: adaptive (default), a floor in virtual s, or none (forever).",
    ),
]
RangeOpt = Annotated[
    float | None,
    typer.Option(
        "--sensor-range", help="Bounded sensor range (Sec 6.4; default: unbounded).", min=0.0
    ),
]
OutOpt = Annotated[Path | None, typer.Option("--out", help="Run folder.")]
RadioOpt = Annotated[
    str | None,
    typer.Option(
        "--radio",
        help="rendezvous or line-of-sight (default: line of sight for discs, else rendezvous).",
    ),
]
CommRangeOpt = Annotated[
    float | None,
    typer.Option(
        "--comm-range",
        help="Line of sight, or the frontier's range radio: longest message (map units).",
    ),
]
# Disc robots (Sec 5.1, 6.3).
RadiusOpt = Annotated[
    float | None,
    typer.Option("--robot-radius", help="Disc robots of this radius (map units; 0: points)."),
]
MaxSpeedOpt = Annotated[
    float | None, typer.Option("--max-speed", help="Discs' top speed (map units per s).")
]
ControlStepOpt = Annotated[
    float | None, typer.Option("--control-step", help="Discs' control step (virtual s).")
]
# Fault injection (see circumnav.deploy.faults).
FaultPlanOpt = Annotated[
    Path | None, typer.Option("--fault-plan", help="Fault plan YAML file (faults: mapping).")
]
RadioLossOpt = Annotated[
    float | None, typer.Option("--radio-loss", help="Robot-to-robot message loss probability.")
]
LinkLossOpt = Annotated[
    float | None, typer.Option("--link-loss", help="Robot<->oracle message loss probability.")
]
DupOpt = Annotated[
    float | None,
    typer.Option("--duplicate", help="Duplication probability (radio and link)."),
]
DelayOpt = Annotated[
    float | None, typer.Option("--delay", help="Mean radio delay (virtual s, exponential).")
]
DelayDistOpt = Annotated[
    str | None,
    typer.Option("--delay-distribution", help="exponential (default), uniform or fixed."),
]
ReorderOpt = Annotated[
    float | None,
    typer.Option("--reorder", help="Probability that waiting messages come shuffled."),
]
CrashOpt = Annotated[
    list[str] | None,
    typer.Option("--crash", help="ID@T: robot ID crashes at virtual time T (repeatable)."),
]
KillOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--kill-process", help="K@SECONDS: SIGKILL agent process K after SECONDS (repeatable)."
    ),
]
FaultSeedOpt = Annotated[
    int | None, typer.Option("--fault-seed", help="Seed of the faults (default: run seed).", min=0)
]
GatherOpt = Annotated[
    str | None,
    typer.Option(
        "--gather",
        help="Sec 3.5's reading: root (gather at the start, the default) or subtree (at the "
        "round's root, which then moves down); the strategy parameter gather.",
    ),
]
ParamOpt = Annotated[
    list[str] | None,
    typer.Option("--param", help="KEY=VALUE strategy parameter (repeatable; strategy_params)."),
]
ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="A resolved run.yaml (what `run` writes).")
]
ListenOpt = Annotated[list[str], typer.Option("--listen", help="Zenoh endpoint to listen on.")]
ConnectOpt = Annotated[
    list[str], typer.Option("--connect", help="Zenoh endpoint to connect to, tcp/HOST:PORT.")
]
ModeOpt = Annotated[str | None, typer.Option("--mode", help="Zenoh mode: peer, client, router.")]
ZenohConfigOpt = Annotated[
    Path | None, typer.Option("--zenoh-config", help="Zenoh json5 config file.")
]
RunIdOpt = Annotated[str | None, typer.Option("--run-id", help="Run id scoping every key.")]
PlanOpt = Annotated[
    Path | None,
    typer.Option("--plan", help="Deployment plan (plan.yaml of `circumnav deploy keys`)."),
]
ScenarioArg = Annotated[
    Path | None, typer.Argument(help="Scenario YAML file (default: the bundled one).")
]


def _fault_flags(
    plan_file: Path | None,
    radio_loss: float | None,
    link_loss: float | None,
    duplicate: float | None,
    delay: float | None,
    delay_distribution: str | None,
    reorder: float | None,
    crash: list[str] | None,
    seed: int | None,
    *,
    kill_process: list[str] | None = None,
) -> dict[str, Any]:
    """The fault flags of `run` and `oracle`, keyed as :func:`build_scenario` expects them."""
    flags: dict[str, Any] = {
        "plan_file": plan_file,
        "radio_loss": radio_loss,
        "link_loss": link_loss,
        "duplicate": duplicate,
        "radio_delay": delay,
        "delay_distribution": delay_distribution,
        "radio_reorder": reorder,
        "crash": crash,
        "seed": seed,
    }
    if kill_process is not None:
        flags["kill_process"] = kill_process
    return flags


def build_scenario(
    scenario: Path | None,
    *,
    map_file: Path | None,
    generate: str | None,
    obstacles: int | None,
    faults: dict[str, Any] | None = None,
    **overrides: Any,
) -> Scenario:
    """The scenario file (or the bundled default) with the command line's overrides applied.

    ``faults``: the fault flags (see :func:`circumnav.deploy.faults.merge_faults`).
    """
    s = load_scenario(scenario) if scenario is not None else load_scenario(DEFAULT_SCENARIO)
    if overrides.get("strategy_params"):  # flags add to (and win over) the file's parameters
        overrides["strategy_params"] = {**s.strategy_params, **overrides["strategy_params"]}
    if faults:
        from circumnav.deploy.faults import merge_faults

        overrides["faults"] = merge_faults(s.faults, **faults)
    if scenario is None:
        s = Scenario(**{**s.__dict__, "base_dir": "."})
        if overrides.get("robots") is not None and overrides.get("robots_per_process") is None:
            # The bundled split (5 per process) is for its 10 robots: another team size gets
            # the default split rather than, say, 100 processes for 500 robots.
            s = Scenario(**{**s.__dict__, "robots_per_process": None})
    if map_file is not None and generate is not None:
        raise UserError("give --map or --generate, not both")
    if map_file is not None:
        overrides["map"] = _map_value(map_file)
    elif generate is not None:
        gen: dict[str, Any] = {"generate": generate}
        if obstacles is not None:
            gen["obstacles"] = obstacles
        overrides["map"] = gen
    elif obstacles is not None:
        if isinstance(s.map, dict) and "generate" in s.map:
            overrides["map"] = {**s.map, "obstacles": obstacles}
        else:
            raise UserError("--obstacles needs --generate (or a scenario whose map is generated)")
    return s.with_overrides(**overrides)


def _map_value(map_file: Path) -> Any:
    """A map file, or ``KIND[:OBSTACLES][@SEED]`` (as in ``sweep --map``) when no such file
    exists and KIND names a generator: ``--map grid:16`` is ``--generate grid --obstacles 16``."""
    text = str(map_file)
    if map_file.exists() or ":" not in text or "/" in text:
        return text
    from circumnav.deploy.sweep import MapSpec
    from circumnav.world.maps.generators import GENERATORS

    spec = MapSpec.parse(text)
    if spec.kind not in GENERATORS:
        return text
    gen: dict[str, Any] = {"generate": spec.kind}
    if spec.obstacles is not None:
        gen["obstacles"] = spec.obstacles
    if spec.seed is not None:
        gen["seed"] = spec.seed
    return gen


def _logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )


ViewRateOpt = Annotated[
    float | None,
    typer.Option(
        "--view-rate", help="Publish live-view frames, at most this many per wall second."
    ),
]


# Target search (docs/baselines.md).
TargetsOpt = Annotated[
    int | None, typer.Option("--targets", help="Target search: N seeded random targets.", min=0)
]
StopWhenFoundOpt = Annotated[
    bool | None,
    typer.Option("--stop-when-found", help="Robots turn off once they know every target."),
]
CoverageCurveOpt = Annotated[
    bool | None, typer.Option("--coverage-curve", help="Add coverage over time to metrics.json.")
]
# The oracle alone.
JoinTimeoutOpt = Annotated[float, typer.Option("--join-timeout", help="Wall s to wait for robots.")]
PictureOpt = Annotated[
    bool, typer.Option("--picture/--no-picture", help="Draw final.png at the end.")
]
WatchdogOpt = Annotated[
    float,
    typer.Option(
        "--watchdog",
        envvar="CIRCUMNAV_WATCHDOG",
        help="End the run after this many wall s without progress (0: never).",
    ),
]


def run_cmd(
    scenario: ScenarioArg = None,
    map_file: MapOpt = None,
    generate: GenOpt = None,
    obstacles: ObstOpt = None,
    robots: RobotsOpt = None,
    strategy: StratOpt = None,
    backtrack: BackOpt = None,
    seed: SeedOpt = None,
    clock: ClockOpt = None,
    realtime_scale: ScaleOpt = None,
    robots_per_process: PerProcOpt = None,
    wait_timeout: WaitOpt = None,
    sensor_range: RangeOpt = None,
    radio: RadioOpt = None,
    comm_range: CommRangeOpt = None,
    out: OutOpt = None,
    fault_plan: FaultPlanOpt = None,
    radio_loss: RadioLossOpt = None,
    link_loss: LinkLossOpt = None,
    duplicate: DupOpt = None,
    delay: DelayOpt = None,
    delay_distribution: DelayDistOpt = None,
    reorder: ReorderOpt = None,
    crash: CrashOpt = None,
    kill_process: KillOpt = None,
    fault_seed: FaultSeedOpt = None,
    param: ParamOpt = None,
    gather: GatherOpt = None,
    robot_radius: RadiusOpt = None,
    max_speed: MaxSpeedOpt = None,
    control_step: ControlStepOpt = None,
    targets: TargetsOpt = None,
    stop_when_found: StopWhenFoundOpt = None,
    coverage_curve: CoverageCurveOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    view: Annotated[
        bool, typer.Option("--view", help="Watch the run in a web page (prints its URL).")
    ] = False,
    port: Annotated[
        int | None, typer.Option("--port", help="Port of the --view page (default 8765).")
    ] = None,
    open_browser: Annotated[
        bool, typer.Option("--open", help="With --view: open the page in a browser.")
    ] = False,
    view_rate: ViewRateOpt = None,
    secure: Annotated[
        bool,
        typer.Option("--secure", help="Credentials and access control (DIR/deploy/)."),
    ] = False,
    tls: Annotated[bool, typer.Option("--tls", help="--secure over mutual TLS.")] = False,
) -> None:
    """Run the oracle and the agents as separate processes over Zenoh; write DIR/metrics.json,
    DIR/recording.mcap and DIR/final.png."""
    from circumnav.deploy.run_main import ViewRequest, run_scenario

    if not view and (port is not None or open_browser or view_rate is not None):
        raise UserError("--port, --open and --view-rate go with --view")
    watch = ViewRequest.checked(port, open_browser, view_rate) if view else None

    s = build_scenario(
        scenario,
        map_file=map_file,
        generate=generate,
        obstacles=obstacles,
        robots=robots,
        strategy=strategy,
        backtrack=backtrack,
        seed=seed,
        clock=clock,
        realtime_scale=realtime_scale,
        robots_per_process=robots_per_process,
        wait_timeout=wait_timeout,
        sensor_range=sensor_range,
        radio=radio,
        comm_range=comm_range,
        out=str(out) if out is not None else None,
        strategy_params=with_gather(parse_params(param), gather) or None,
        robot_radius=robot_radius,
        max_speed=max_speed,
        control_step=control_step,
        targets=targets,
        stop_when_found=stop_when_found,
        coverage_curve=coverage_curve,
        faults=_fault_flags(
            fault_plan,
            radio_loss,
            link_loss,
            duplicate,
            delay,
            delay_distribution,
            reorder,
            crash,
            fault_seed,
            kill_process=kill_process,
        ),
    )
    run_scenario(s, progress=not quiet, view=watch, secure=secure or tls, tls=tls, judge=True)


def oracle_cmd(
    scenario: ScenarioArg = None,
    config: ConfigOpt = None,
    listen: ListenOpt = [],  # noqa: B006
    connect: ConnectOpt = [],  # noqa: B006
    mode: ModeOpt = None,
    zenoh_config: ZenohConfigOpt = None,
    run_id: RunIdOpt = None,
    plan: PlanOpt = None,
    map_file: MapOpt = None,
    generate: GenOpt = None,
    obstacles: ObstOpt = None,
    robots: RobotsOpt = None,
    strategy: StratOpt = None,
    backtrack: BackOpt = None,
    seed: SeedOpt = None,
    clock: ClockOpt = None,
    realtime_scale: ScaleOpt = None,
    sensor_range: RangeOpt = None,
    join_timeout: JoinTimeoutOpt = 60.0,
    radio: RadioOpt = None,
    comm_range: CommRangeOpt = None,
    out: OutOpt = None,
    fault_plan: FaultPlanOpt = None,
    radio_loss: RadioLossOpt = None,
    link_loss: LinkLossOpt = None,
    duplicate: DupOpt = None,
    delay: DelayOpt = None,
    delay_distribution: DelayDistOpt = None,
    reorder: ReorderOpt = None,
    crash: CrashOpt = None,
    fault_seed: FaultSeedOpt = None,
    robot_radius: RadiusOpt = None,
    max_speed: MaxSpeedOpt = None,
    control_step: ControlStepOpt = None,
    picture: PictureOpt = True,
    view_rate: ViewRateOpt = None,
    watchdog: WatchdogOpt = 30.0,
    verbose: Annotated[bool, typer.Option("--verbose", "-v")] = False,
) -> None:
    """Start the world oracle alone (runs across hosts); agents join with `circumnav agents`.

    Either a scenario with flags (the run folder then gets map.json and run.yaml), or
    --config RUN/run.yaml, the resolved run that `circumnav run` writes. With --plan (and the
    router's --zenoh-config of `circumnav deploy keys`) each host may act only for its robots."""
    from circumnav.deploy import run_main as rm
    from circumnav.deploy.run_config import read_run_config

    _logging(verbose)
    deployment = _read_plan(plan, run_id, robots)
    owners: dict[int, list[int]] | None
    if config is not None:
        flags = (scenario, map_file, generate, robots, strategy, out, run_id, plan, sensor_range)
        _only_config("oracle", *flags, radio, comm_range)
        resolved = read_run_config(config)
        zenoh_config = zenoh_config or rm.deployment_file(resolved, "oracle.json5")
        owners = rm.owners_of(resolved)
    else:
        fault_flags = (fault_plan, radio_loss, link_loss, duplicate, delay, delay_distribution)
        s = build_scenario(
            scenario,
            map_file=map_file,
            generate=generate,
            obstacles=obstacles,
            robots=robots if deployment is None else deployment.robots,
            strategy=strategy,
            backtrack=backtrack,
            seed=seed,
            clock=clock,
            realtime_scale=realtime_scale,
            sensor_range=sensor_range,
            radio=radio,
            comm_range=comm_range,
            out=str(out) if out is not None else None,
            robot_radius=robot_radius,
            max_speed=max_speed,
            control_step=control_step,
            faults=_fault_flags(*fault_flags, reorder, crash, fault_seed),
        )
        endpoint, run_id = _where(listen, connect, run_id, deployment)
        resolved = rm.oracle_config(s, run_id=run_id or "default", endpoint=endpoint)
        owners = deployment.owners() if deployment is not None else None
    if zenoh_config is None and not listen and not connect:
        listen = [resolved.transport.endpoint]
    default_mode = None if zenoh_config is not None else resolved.transport.mode
    cfg = rm.transport_cfg(mode or default_mode, tuple(listen), tuple(connect), zenoh_config)
    rm.serve_oracle(
        resolved,
        cfg=cfg,
        join_timeout=join_timeout,
        picture=picture,
        view_rate=view_rate,
        owners=owners,
        watchdog=watchdog if watchdog > 0 else None,
    )


def _where(
    listen: list[str], connect: list[str], run_id: str | None, deployment: Any
) -> tuple[str, str | None]:
    """The oracle's endpoint and run id: the deployment plan's, or from the flags."""
    if deployment is not None:
        return deployment.endpoint, deployment.run_id
    return (listen or connect or ["tcp/127.0.0.1:7447"])[0], run_id


def _read_plan(plan: Path | None, run_id: str | None, robots: int | None) -> Any:
    """The oracle's deployment plan (``--plan``), checked against its flags; or ``None``."""
    if plan is None:
        return None
    from circumnav.deploy.plan import read_plan

    deployment = read_plan(plan)
    if run_id is not None and run_id != deployment.run_id:
        raise UserError(f"--run-id {run_id!r}: {plan} is for run {deployment.run_id!r}")
    if robots is not None and robots != deployment.robots:
        raise UserError(f"--robots {robots}: {plan} has {deployment.robots} robots")
    return deployment


def agents_cmd(
    ids: Annotated[
        str | None, typer.Option("--ids", help="Robot ids to host, e.g. 0-9 or 0-4,7.")
    ] = None,
    config: ConfigOpt = None,
    process: Annotated[
        int | None,
        typer.Option("--process", help="With --config: host agent process K's robots.", min=0),
    ] = None,
    connect: ConnectOpt = [],  # noqa: B006
    listen: ListenOpt = [],  # noqa: B006
    mode: ModeOpt = None,
    zenoh_config: ZenohConfigOpt = None,
    run_id: RunIdOpt = None,
    host: Annotated[
        int | None,
        typer.Option(
            "--host", help="This host's id (default: --process, the config's, min of --ids).", min=0
        ),
    ] = None,
    strategy: Annotated[str | None, typer.Option("--strategy")] = None,
    backtrack: Annotated[int | None, typer.Option("--backtrack", min=0)] = None,
    wait_timeout: WaitOpt = None,
    tolerant: Annotated[
        bool | None,
        typer.Option("--tolerant", help="Fault-tolerant protocol from the start (no --config)."),
    ] = None,
    param: ParamOpt = None,
    oracle_timeout: Annotated[
        float, typer.Option("--oracle-timeout", help="Wall s to wait for the oracle.")
    ] = 60.0,
    no_batch: Annotated[
        bool,
        typer.Option("--no-batch", help="One envelope per message, not one per loop turn."),
    ] = False,
    verbose: Annotated[bool, typer.Option("--verbose", "-v")] = False,
) -> None:
    """Host robots in this process; they find the oracle through Zenoh.

    Either --config RUN/run.yaml with --process K (or --ids), or --ids with the strategy
    flags and --run-id, for a run started elsewhere. With a host's --zenoh-config from
    `circumnav deploy keys` the run id and the host id default to the file's."""
    from circumnav.deploy.run_config import body_spec
    from circumnav.deploy.run_main import deployment_file, host_agents, transport_cfg

    _logging(verbose)
    meta = _zenoh_metadata(zenoh_config)
    if run_id is None and config is None and isinstance(meta.get("run_id"), str):
        run_id = str(meta["run_id"])
    resolved, ids_list = _agents_setup(
        config, process, ids, run_id, strategy, backtrack, wait_timeout, param, tolerant
    )
    host_id = _host_id(host, process, meta, ids_list)
    if zenoh_config is None and process is not None:
        zenoh_config = deployment_file(resolved, f"host-{host_id}.json5")
    if zenoh_config is not None:
        meta = _zenoh_metadata(zenoh_config)
        if meta.get("run_id", resolved.run_id) != resolved.run_id:
            raise UserError(
                f"{zenoh_config} is for run {meta['run_id']!r}, not {resolved.run_id!r}"
            )
        if meta.get("host", host_id) != host_id:
            raise UserError(f"{zenoh_config} is host {meta['host']}'s, not host {host_id}'s")
    agents = resolved.agents
    if no_batch:
        agents = dataclasses.replace(agents, batch=False)
    if zenoh_config is None and not listen and not connect:
        connect = [resolved.transport.endpoint]
    default_mode = None if zenoh_config is not None else resolved.transport.mode
    cfg = transport_cfg(mode or default_mode, tuple(listen), tuple(connect), zenoh_config)
    host_agents(
        ids_list,
        agents,
        run_id=resolved.run_id,
        host=host_id,
        cfg=cfg,
        oracle_timeout=oracle_timeout,
        faults=resolved.faults,
        run_seed=resolved.world.seed,
        body=body_spec(resolved.world),
    )


def _zenoh_metadata(path: Path | None) -> dict[str, Any]:
    """What ``circumnav deploy keys`` wrote into a Zenoh config about its owner (or ``{}``)."""
    if path is None:
        return {}
    from circumnav.protocol.zenoh_config import config_metadata, load_config_file

    load_config_file(str(path))  # a missing or broken file is a user error here
    return config_metadata(str(path))


def _host_id(host: int | None, process: int | None, meta: dict[str, Any], ids: list[int]) -> int:
    """This agent process's host id: --host, else --process, else the config's, else the
    lowest robot id it hosts."""
    if host is not None:
        if process is not None and host != process:
            raise UserError(f"--host {host} with --process {process}: agent process K is host K")
        return host
    if process is not None:
        return process
    value = meta.get("host")
    if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
        return value
    return min(ids)


def register(app: typer.Typer) -> None:
    """Attach the three commands to the main app."""
    app.command(
        "run",
        epilog="Exit status: 0 complete, 3 ended incomplete (one line says why), "
        "2 bad input, 130 interrupted.",
    )(run_cmd)
    app.command("oracle")(oracle_cmd)
    app.command("agents")(agents_cmd)


def _wait_spelling(text: str | None) -> float | str:
    """``--wait-timeout`` as run.yaml spells it (a bad value is one line, exit 2)."""
    from circumnav.agents.strategies.registry import parse_wait_timeout

    parsed = parse_wait_timeout(text)
    return "none" if parsed is None else parsed


def _only_config(command: str, *flags: Any) -> None:
    if any(f is not None for f in flags):
        raise UserError(f"{command}: --config holds the whole run; give it without run settings")


def _agents_setup(
    config: Path | None,
    process: int | None,
    ids: str | None,
    run_id: str | None,
    strategy: str | None,
    backtrack: int | None,
    wait_timeout: str | None,
    param: list[str] | None,
    tolerant: bool | None = None,
) -> tuple[Any, list[int]]:
    """The run configuration an agent process works from, and the robots it hosts."""
    from circumnav.deploy.run_config import (
        AgentsSection,
        RunConfig,
        TransportSection,
        read_run_config,
    )
    from circumnav.deploy.split import parse_ids
    from circumnav.world.settings import RunSettings

    if config is not None:
        _only_config("agents", run_id, strategy, backtrack, wait_timeout, param, tolerant)
        resolved = read_run_config(config)
        if (process is None) == (ids is None):
            raise UserError("agents: with --config give --process K or --ids, one of them")
        return resolved, resolved.ids_of(process) if process is not None else parse_ids(ids or "")
    if ids is None:
        raise UserError("agents: give --ids (or --config RUN/run.yaml with --process K)")
    if process is not None:
        raise UserError("agents: --process needs --config")
    name = strategy or "distinguishable"
    agents = AgentsSection(
        strategy=name,
        backtrack=backtrack or 0,
        wait_timeout=_wait_spelling(wait_timeout),
        tolerant=bool(tolerant),
        strategy_params=parse_params(param),
    )
    resolved = RunConfig(
        run_id=run_id or "default",
        out=".",
        map="",
        world=RunSettings(strategy=name, run_id=run_id or "default"),
        agents=agents,
        transport=TransportSection(endpoint="tcp/127.0.0.1:7447"),
    )
    return resolved, parse_ids(ids)


def with_gather(params: dict[str, Any], gather: str | None) -> dict[str, Any]:
    """``--gather`` is the strategy parameter ``gather`` (checked with the others)."""
    return {**params, "gather": gather} if gather is not None else params


def parse_params(items: list[str] | None) -> dict[str, Any]:
    """``--param KEY=VALUE`` flags as a mapping (each value read as YAML: numbers, booleans,
    lists, strings)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--param {item!r}: give KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UserError(f"--param {item!r}: the value is not valid YAML") from None
    return out

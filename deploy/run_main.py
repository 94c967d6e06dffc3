"""The bodies of ``circumnav run``, ``circumnav oracle`` and ``circumnav agents``."""

from __future__ import annotations

import asyncio
import dataclasses
import os
import time
from pathlib import Path
from typing import Any

from circumnav.deploy.run_config import (
    AgentsSection,
    RunConfig,
    mission_of,
    resolve_run,
    world_settings,
)
from circumnav.deploy.scenario import Scenario, resolve_map
from circumnav.protocol import event_loop
from circumnav.protocol import messages as m
from circumnav.protocol.errors import Incomplete, Interrupted, UserError
from circumnav.protocol.transport import TransportConfig


def transport_cfg(
    mode: str | None,
    listen: tuple[str, ...],
    connect: tuple[str, ...],
    zenoh_config: Path | None,
) -> TransportConfig:
    """A :class:`TransportConfig` from the command line's transport flags (``mode=None``: the
    Zenoh config file's mode)."""
    if mode is not None and mode not in ("peer", "client", "router"):
        raise UserError(f"--mode must be peer, client or router, got {mode!r}")
    return TransportConfig(
        mode=mode,  # type: ignore[arg-type]
        listen=listen,
        connect=connect,
        config_file=str(zenoh_config) if zenoh_config is not None else None,
    )


def deployment_file(config: RunConfig, name: str) -> Path | None:
    """``name`` in the run's deployment folder (``circumnav run --secure``), or ``None``."""
    folder = config.transport.deploy
    return Path(folder) / name if folder is not None else None


def owners_of(config: RunConfig) -> dict[int, list[int]]:
    """Which host owns which robots: the deployment's plan, or agent process K owns the K-th
    range of ``agents.processes``."""
    from circumnav.deploy.plan import read_plan, split_plan

    plan_file = deployment_file(config, "plan.yaml")
    if plan_file is not None:
        plan = read_plan(plan_file)
        if plan.run_id != config.run_id:
            raise UserError(f"{plan_file} is for run {plan.run_id!r}, not {config.run_id!r}")
        return plan.owners()
    ranges = list(config.agents.processes)
    if not ranges:
        return {}
    return split_plan(config.run_id, config.transport.endpoint, ranges).owners()


#: "1" or "0" in the environment forces the oracle's recorder process on or off (tests, and
#: measuring it on small machines); unset, the oracle decides by team size and cores.
RECORDER_PROCESS_ENV = "CIRCUMNAV_RECORDER_PROCESS"


def _recorder_process() -> bool | None:
    value = os.environ.get(RECORDER_PROCESS_ENV)
    if value is None:
        return None
    if value not in ("0", "1"):
        raise UserError(f"{RECORDER_PROCESS_ENV} must be 0 or 1, got {value!r}")
    return value == "1"


def _out_dir(s: Scenario) -> Path:
    if s.out:
        return Path(s.out)
    return Path("runs") / f"{s.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def check_bodies(world: Any, map_: Any) -> None:
    """Disc robots must fit: the start in free space (:class:`StartNotFree`) and room there for
    the whole team (the oracle's own placement). Checked before a run folder is made, so a
    radius too large is one line and status 2, not a failed oracle."""
    if world.robot_radius <= 0:
        return
    from circumnav.world.session import _build_environment, _motion

    _motion(_build_environment(map_, world), world)


def oracle_config(s: Scenario, *, run_id: str, endpoint: str) -> RunConfig:
    """``circumnav oracle SCENARIO ...``: resolve the scenario into its run folder (the map is
    saved there as ``map.json``, the configuration as ``run.yaml``)."""
    from circumnav.protocol import keys
    from circumnav.world.maps.io import save_map

    keys.check_run_id(run_id)
    world = world_settings(s, run_id)
    map_ = resolve_map(s)
    check_bodies(world, map_)
    out = _out_dir(s)
    out.mkdir(parents=True, exist_ok=True)
    map_path = out / "map.json"
    save_map(map_, map_path)
    config = resolve_run(s, map_path, run_id=run_id, endpoint=endpoint, out=out)
    config.write(out)
    return config


def serve_oracle(
    config: RunConfig,
    *,
    cfg: TransportConfig,
    join_timeout: float,
    picture: bool = True,
    view_rate: float | None = None,
    owners: dict[int, list[int]] | None = None,
    watchdog: float | None = 30.0,
) -> dict[str, Any]:
    """Run the oracle process of ``config`` until the run ends (``picture``: draw final.png;
    ``view_rate``: publish live-view frames at most that often per wall second).

    ``owners``: which host owns which robots (``None``: the first host to join a robot)."""
    from circumnav.deploy.faults import parse_fault_plan, plan_yaml
    from circumnav.protocol import keys
    from circumnav.world.maps.io import load_map
    from circumnav.world.service import ServiceOptions, serve

    keys.check_run_id(config.run_id)
    map_ = load_map(Path(config.map))
    out = Path(config.out)
    plan = parse_fault_plan(config.faults) if config.faults is not None else None
    if view_rate is not None and not view_rate > 0:
        raise UserError(f"--view-rate must be positive, got {view_rate}")
    options = ServiceOptions(
        join_timeout=join_timeout,
        picture=picture,
        view_rate=view_rate,
        watchdog=watchdog,
        recorder_process=_recorder_process(),
    )
    if plan is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "faults.yaml").write_text(plan_yaml(plan))
        if plan.link_active:
            # Lost messages stall the virtual clock's barrier: re-send sooner.
            options = dataclasses.replace(options, nudge_after=0.1)
    settings = config.world
    if owners:
        robots = sorted(r for ids in owners.values() for r in ids)
        if robots != list(range(settings.robots)):
            raise UserError(
                f"the plan's robots (0..{len(robots) - 1}) are not this run's "
                f"{settings.robots} robots"
            )
    return event_loop.run(  # type: ignore[no-any-return]
        serve(map_, settings, cfg, out, options, faults=plan, plan=owners or None)
    )


def host_agents(
    ids: list[int],
    agents: AgentsSection,
    *,
    run_id: str,
    host: int,
    cfg: TransportConfig,
    oracle_timeout: float,
    faults: dict[str, Any] | None = None,
    run_seed: int = 0,
    body: Any = None,
) -> None:
    """Run an agent process (host ``host``) hosting the robots ``ids`` as ``agents`` says.

    Robots the oracle would not let join (not this host's, not in the run, joined by another
    process already) end the process with one line and status 2 once the others are done.
    ``body``: disc robots' :class:`~circumnav.agents.steering.BodySpec`."""
    from circumnav.agents.host import LinkFaults, host_robots
    from circumnav.agents.strategies import get_strategy
    from circumnav.deploy.faults import parse_fault_plan
    from circumnav.deploy.run_config import agents_strategy_config
    from circumnav.protocol import keys

    keys.check_run_id(run_id)
    get_strategy(agents.strategy)  # a bad name is a user error before anything starts
    config = agents_strategy_config(agents)
    plan = parse_fault_plan(faults) if faults is not None else None
    link = None
    if plan is not None and plan.link_active:
        link = LinkFaults(plan.link_loss, plan.link_duplicate, plan.seed_for(run_seed))
    try:
        result = event_loop.run(
            host_robots(
                ids,
                run=run_id,
                host=host,
                strategy=agents.strategy,
                config=config,
                transport_cfg=cfg,
                oracle_timeout=oracle_timeout,
                batch=agents.batch,
                link_faults=link,
                retransmit=agents.retransmit if agents.retransmit is not None else 1.0,
                body=body,
                mission=mission_of(agents),
            )
        )
    except TimeoutError:
        raise UserError(
            f"no oracle for run {run_id!r} appeared within {oracle_timeout:.0f} s"
        ) from None
    if result.refused:
        robots = sorted(result.refused)
        code, reason = result.refused[robots[0]]
        raise UserError(
            f"host {host}: the oracle refused robots {format_ids(robots)} ({code}: {reason})"
        )


def agent_failures(rcs: list[int], logs: Path) -> list[str]:
    """One line for each agent process that did not end well (status, and its log's last line):
    the team may still complete without its robots, but the person must hear of it."""
    lines = []
    for k, rc in enumerate(rcs):
        if rc == 0:
            continue
        log = logs / f"agents-{k}.log"
        text = log.read_text(errors="replace").strip().splitlines() if log.exists() else []
        how = "was killed" if rc < 0 else f"exited with status {rc}"
        last = f": {text[-1]}" if text else ""
        lines.append(f"agent process {k} {how}{last} (see {log})")
    return lines


def format_ids(ids: list[int]) -> str:
    """``[0, 1, 2, 5]`` as ``0-2,5``."""
    parts: list[str] = []
    for i in sorted(ids):
        if parts and parts[-1].split("-")[-1] == str(i - 1):
            parts[-1] = f"{parts[-1].split('-')[0]}-{i}"
        else:
            parts.append(str(i))
    return ",".join(parts)


@dataclasses.dataclass(frozen=True)
class ViewRequest:
    """``circumnav run --view``: where to serve the page and how often the oracle publishes."""

    port: int
    open_browser: bool = False
    rate: float = 10.0

    @classmethod
    def checked(cls, port: int | None, open_browser: bool, rate: float | None) -> ViewRequest:
        """The flags, checked (one-line user errors); the port must be free right now."""
        from circumnav.deploy.view_server import DEFAULT_PORT, ensure_free

        port = DEFAULT_PORT if port is None else port
        if rate is not None and not rate > 0:
            raise UserError(f"--view-rate must be positive, got {rate}")
        ensure_free(port)
        return cls(port, open_browser, 10.0 if rate is None else rate)


def run_scenario(
    s: Scenario,
    *,
    progress: bool = True,
    view: ViewRequest | None = None,
    secure: bool = False,
    tls: bool = False,
    judge: bool = False,
) -> dict[str, Any]:
    """``circumnav run``: resolve the map, launch the processes, show progress, print a summary;
    with ``view``, serve the live view while the run goes; ``secure``: with credentials and
    access control (``RUN/deploy/``), ``tls``: and mutual TLS.

    ``judge``: raise :class:`~circumnav.protocol.errors.Incomplete` (exit status 3, one line
    saying why) when the run did not complete (:mod:`circumnav.deploy.outcome`)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from circumnav.agents.strategies.registry import check_strategy
    from circumnav.deploy.launch import launch
    from circumnav.deploy.run_config import check_faults
    from circumnav.deploy.summary import summary_table
    from circumnav.world.maps.io import save_map

    check_strategy(s.strategy)
    check_faults(s)
    world = world_settings(s, "")
    map_ = resolve_map(s)
    check_bodies(world, map_)
    out = _out_dir(s)
    out.mkdir(parents=True, exist_ok=True)
    map_path = out / "map.json"
    save_map(map_, map_path)
    console = Console(stderr=True)
    n_obstacles = len(map_.obstacles)
    live = None
    if view is not None:
        from circumnav.deploy.view_live import LiveView

        live = LiveView(
            view.port,
            rate=view.rate,
            open_browser=view.open_browser,
            announce=lambda url: console.print(f"live view: {url}"),
            title=f"{s.name}: {s.strategy}, {s.robots} robots",
        )

    if not progress:
        result = asyncio.run(launch(s, map_path, out, view=live, secure=secure, tls=tls))
    else:
        with Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} obstacles"),
            TextColumn("t={task.fields[vtime]:.1f}"),
            TextColumn("coverage {task.fields[coverage]:.1%}"),
            TextColumn("{task.fields[finished]}/{task.fields[robots]} finished"),
            TimeElapsedColumn(),
            console=console,
            transient=False,
        ) as bar:
            task = bar.add_task(
                s.name, total=n_obstacles, vtime=0.0, coverage=0.0, finished=0, robots=s.robots
            )

            def on_status(st: m.Status) -> None:
                bar.update(
                    task,
                    completed=st.obstacles_circumnavigated,
                    vtime=st.time,
                    coverage=st.coverage,
                    finished=st.robots_finished,
                )

            result = asyncio.run(
                launch(s, map_path, out, on_status=on_status, view=live, secure=secure, tls=tls)
            )
            bar.update(task, completed=result.metrics.get("obstacles_circumnavigated", 0))
    Console().print(summary_table(result.metrics, out))
    for line in agent_failures(result.agent_rcs, out / "logs"):
        console.print(f"[yellow]warning:[/yellow] {line}", highlight=False)
    if judge:
        from circumnav.deploy.outcome import INCOMPLETE, INTERRUPTED, incomplete_line
        from circumnav.deploy.outcome import judge as judge_run

        outcome = judge_run(result.metrics)
        if outcome.status == INCOMPLETE:
            raise Incomplete(incomplete_line(outcome, out / "metrics.json"))
        if outcome.status == INTERRUPTED:  # the oracle was stopped (SIGTERM) by someone else
            raise Interrupted(f"what was measured so far is in {out / 'metrics.json'}")
    return result.metrics

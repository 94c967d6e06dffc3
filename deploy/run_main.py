"""The bodies of ``circumnav run``, ``circumnav oracle`` and ``circumnav agents``."""

from __future__ import annotations

import asyncio
import dataclasses
import time
from pathlib import Path
from typing import Any

from circumnav.deploy.scenario import Scenario, resolve_map
from circumnav.protocol import event_loop
from circumnav.protocol import messages as m
from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import TransportConfig


def _transport_cfg(
    mode: str, listen: tuple[str, ...], connect: tuple[str, ...], zenoh_config: Path | None
) -> TransportConfig:
    if mode not in ("peer", "client", "router"):
        raise UserError(f"--mode must be peer, client or router, got {mode!r}")
    return TransportConfig(
        mode=mode,  # type: ignore[arg-type]
        listen=listen,
        connect=connect,
        config_file=str(zenoh_config) if zenoh_config is not None else None,
    )


def _out_dir(s: Scenario) -> Path:
    if s.out:
        return Path(s.out)
    return Path("runs") / f"{s.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def _settings(s: Scenario, run_id: str) -> Any:
    from circumnav.deploy.sim import default_distinguishable
    from circumnav.world.session import RunSettings

    return RunSettings(
        robots=s.robots,
        strategy=s.strategy,
        backtrack=s.backtrack,
        seed=s.seed,
        distinguishable=default_distinguishable(s.strategy),
        clock=s.clock,
        realtime_scale=s.realtime_scale,
        speed=s.speed,
        sensor_range=s.sensor_range,
        wait_timeout=s.wait_timeout,
        run_id=run_id,
    )


def serve_oracle(
    s: Scenario,
    *,
    run_id: str,
    listen: tuple[str, ...],
    connect: tuple[str, ...],
    mode: str,
    zenoh_config: Path | None,
    join_timeout: float,
    picture: bool = True,
) -> dict[str, Any]:
    """Run the oracle process until the run ends (``picture``: draw final.png)."""
    from circumnav.deploy.faults import parse_fault_plan, plan_yaml
    from circumnav.protocol import keys
    from circumnav.world.service import ServiceOptions, serve

    keys.check_run_id(run_id)
    map_ = resolve_map(s)
    cfg = _transport_cfg(mode, listen, connect, zenoh_config)
    out = _out_dir(s)
    plan = parse_fault_plan(s.faults) if s.faults is not None else None
    options = ServiceOptions(join_timeout=join_timeout, picture=picture)
    if plan is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "faults.yaml").write_text(plan_yaml(plan))
        if plan.link_active:
            # Lost messages stall the virtual clock's barrier: re-send sooner.
            options = dataclasses.replace(options, nudge_after=0.1)
    return event_loop.run(serve(map_, _settings(s, run_id), cfg, out, options, faults=plan))


def host_agents(
    ids_text: str,
    *,
    run_id: str,
    connect: tuple[str, ...],
    listen: tuple[str, ...],
    mode: str,
    zenoh_config: Path | None,
    strategy: str,
    backtrack: int,
    wait_timeout: float | None,
    oracle_timeout: float,
    batch: bool = True,
    link_loss: float = 0.0,
    link_duplicate: float = 0.0,
    fault_seed: int = 0,
    retransmit: float | None = None,
) -> None:
    """Run an agent process hosting the robots ``ids_text``."""
    from circumnav.agents.host import LinkFaults, host_robots
    from circumnav.agents.strategies import StrategyConfig, get_strategy
    from circumnav.deploy.launch import parse_ids
    from circumnav.protocol import keys

    ids = parse_ids(ids_text)
    keys.check_run_id(run_id)
    get_strategy(strategy)  # a bad name is a user error before anything starts
    cfg = _transport_cfg(mode, listen, connect, zenoh_config)
    config = StrategyConfig(backtrack=backtrack, wait_timeout=wait_timeout)
    for name, p in (("--link-loss", link_loss), ("--link-duplicate", link_duplicate)):
        if not 0.0 <= p <= 1.0:
            raise UserError(f"{name} must be a probability in [0, 1], got {p}")
    if retransmit is not None and not retransmit > 0:
        raise UserError(f"--retransmit must be positive, got {retransmit}")
    faults = (
        LinkFaults(link_loss, link_duplicate, fault_seed) if link_loss or link_duplicate else None
    )
    try:
        event_loop.run(
            host_robots(
                ids,
                run=run_id,
                strategy=strategy,
                config=config,
                transport_cfg=cfg,
                oracle_timeout=oracle_timeout,
                batch=batch,
                link_faults=faults,
                retransmit=retransmit if retransmit is not None else 1.0,
            )
        )
    except TimeoutError:
        raise UserError(
            f"no oracle for run {run_id!r} appeared within {oracle_timeout:.0f} s"
        ) from None


def run_scenario(s: Scenario, *, progress: bool = True) -> dict[str, Any]:
    """``circumnav run``: resolve the map, launch the processes, show progress, print a summary."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from circumnav.agents.strategies import get_strategy
    from circumnav.deploy.launch import check_faults, launch
    from circumnav.deploy.summary import summary_table
    from circumnav.world.maps.io import save_map

    get_strategy(s.strategy)
    check_faults(s)
    map_ = resolve_map(s)
    out = _out_dir(s)
    out.mkdir(parents=True, exist_ok=True)
    map_path = out / "map.json"
    save_map(map_, map_path)
    console = Console(stderr=True)
    n_obstacles = len(map_.obstacles)

    if not progress:
        result = asyncio.run(launch(s, map_path, out))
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

            result = asyncio.run(launch(s, map_path, out, on_status=on_status))
            bar.update(task, completed=result.metrics.get("obstacles_circumnavigated", 0))
    Console().print(summary_table(result.metrics, out))
    return result.metrics

"""One run of the world oracle, assembled: map -> environment -> motion, radio, scheduler ->
core -> clock -> oracle, with the faults plugged in where they act.

:class:`RunSettings` is the oracle's share of a scenario. :class:`WorldSession` wires the parts
together and computes the metrics at the end; the Zenoh service and the in-memory harness both
use it, so the two paths cannot drift apart. It is also the one place that picks the motion
model and the radio of a run.
"""

from __future__ import annotations

import hashlib
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from circumnav.world.clock import make_clock
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.core import WorldCore
from circumnav.world.environment import Environment
from circumnav.world.fault_log import FaultLog
from circumnav.world.faults import CrashSchedule, FaultPlan, RadioFaults
from circumnav.world.geometry.bounded_range import with_sensor_range
from circumnav.world.hosts import HostTable
from circumnav.world.metrics import compute_metrics
from circumnav.world.motion.base import MotionModel
from circumnav.world.motion.point import PointMotion
from circumnav.world.oracle import Oracle, RecordSink
from circumnav.world.radio.base import Radio
from circumnav.world.radio.faulty import FaultyRadio
from circumnav.world.radio.rendezvous import RendezvousRadio
from circumnav.world.settings import POSE, RENDEZVOUS, RunSettings, radio_problem

log = logging.getLogger(__name__)


def _build_environment(map_: Any, settings: RunSettings) -> Environment:
    if hasattr(map_, "bitangents_at"):
        return map_  # already an environment
    if settings.discs:
        from circumnav.world.geometry.cspace.environment import build_disc_environment

        return build_disc_environment(map_, settings.robot_radius)  # type: ignore[return-value]
    from circumnav.world.geometry.environment import build_environment

    return build_environment(map_)  # type: ignore[return-value]


def _motion(env: Any, settings: RunSettings) -> MotionModel:
    """The run's robot bodies: discs integrated in control steps, or points hopping."""
    if settings.discs:
        from circumnav.world.motion.disc.motion import DiscMotion

        return DiscMotion(
            env,
            robots=settings.robots,
            max_speed=settings.max_speed,
            control_step=settings.control_step,
            seed=settings.seed,
        )
    return PointMotion(env, settings.speed)


def default_run_id(settings: RunSettings, map_name: str) -> str:
    """A run id derived from the settings, so reruns of one scenario share it (deterministic)."""
    text = repr((map_name, settings.robots, settings.strategy, settings.backtrack, settings.seed))
    return "r" + hashlib.sha1(text.encode()).hexdigest()[:10]


#: Maps with at least this many vertices get a coverage worker when the caller leaves it open
#: (``coverage_worker=None``); on smaller maps a process costs more than it saves.
COVERAGE_WORKER_VERTICES = 200


class WorldSession:
    """The oracle of one run, with its environment, clock, coverage tracker and metrics.

    ``coverage_worker``: track coverage in a worker process (:mod:`.coverage_worker`); ``None``
    decides by the map's size (:data:`COVERAGE_WORKER_VERTICES`); ``False`` keeps it here.
    ``hosts``: who owns which robots (the Zenoh service; ``None`` in process), and ``send_host``
    how to answer a host that joined a robot it may not have.
    """

    def __init__(
        self,
        map_: Any,
        settings: RunSettings,
        *,
        send: Callable[[int, bytes], None],
        recorder: RecordSink | None = None,
        faults: FaultPlan | None = None,
        coverage_worker: bool | None = False,
        hosts: HostTable | None = None,
        send_host: Callable[[int, bytes], None] | None = None,
    ):
        self.settings = settings
        self.faults = faults
        self.map = map_
        # Sec 6.4: a bounded sensor reports only the bitangents in range.
        self.env = with_sensor_range(_build_environment(map_, settings), settings.sensor_range)
        if coverage_worker is None:
            coverage_worker = self.env.n_vertices >= COVERAGE_WORKER_VERTICES
        self.targets = _target_ledger(map_, settings, self.env)
        self.scheduler = Scheduler()
        motion: Any
        if settings.robot_model == POSE:
            motion, self.radio, self.coverage = _pose_robots(self.env, settings, self.targets)
        else:
            if settings.discs:
                coverage_worker = False  # disc coverage is from station points, in this process
            self.coverage = _coverage_tracker(self.env, settings.sensor_range, coverage_worker)
            motion = _motion(self.env, settings)
            self.radio = _radio(settings, self.env, motion)
        self.motion = motion
        radio: Radio = self.radio
        radio_faults = None
        if faults is not None and faults.radio_active:
            radio_faults = RadioFaults(faults, settings.seed)
            radio = FaultyRadio(radio, radio_faults, self.scheduler)
        self.core = WorldCore(
            self.env,
            settings.robots,
            distinguishable=settings.distinguishable,
            speed=settings.speed,
            seed=settings.seed,
            motion=motion,
            radio=radio,
            on_visit=self.coverage.visit if self.coverage is not None else None,
            targets=self.targets,
        )
        bind = getattr(motion, "bind", None)
        if bind is not None:
            bind(self.core, self.scheduler)
        crashes = CrashSchedule(faults, self.core, self.scheduler) if faults is not None else None
        self.clock = make_clock(
            settings.clock,
            self.core,
            self.scheduler,
            lambda: radio.influence_bound(motion.influence_bound()),
            scale=settings.realtime_scale,
        )
        run_id = settings.run_id or default_run_id(settings, getattr(map_, "name", "") or "")
        self.oracle = Oracle(
            self.core,
            self.clock,
            run_id=run_id,
            send=send,
            recorder=recorder,
            hosts=hosts,
            send_host=send_host,
        )
        self.fault_log: FaultLog | None = None
        if faults is not None:
            self.fault_log = FaultLog(
                faults,
                self.core,
                run_id=run_id,
                now=self.clock.now,
                radio=radio_faults,
                crashes=crashes,
            )
            self.fault_log.record = self.oracle.record
        self.started = time.perf_counter()
        self._bounds: dict[str, float] | None = None

    def close(self) -> None:
        """Release what the session holds outside this process (the coverage worker)."""
        close = getattr(self.coverage, "close", None)
        if close is not None:
            close()

    def coverage_now(self, budget: float | None = None) -> float:
        """Fraction of the free area seen so far (with a ``budget`` in seconds: a lower bound
        that may lag behind, for progress reports that must not stall the run)."""
        return self.coverage.coverage(budget) if self.coverage is not None else 0.0

    def lower_bounds(self) -> dict[str, float] | None:
        """Lower bounds on the cumulative distance (perimeters plus a spanning tree)."""
        if self._bounds is None:
            from circumnav.world.geometry.bounds import lower_bound

            lb = lower_bound(self.env)  # type: ignore[arg-type]
            self._bounds = {
                "perimeters": float(lb.perimeters),
                "spanning_tree": float(lb.spanning_tree),
                "total": float(lb.total),
            }
        return dict(self._bounds)

    def metrics(
        self, *, wall_seconds: float | None = None, extra: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """The run's measures, as written to ``metrics.json``."""
        s = self.settings
        stats = self.oracle.stats
        more: dict[str, Any] = {
            "stalled": self.oracle.stalled,
            "distinguishable": s.distinguishable,
            "wire": {
                "received": stats.received,
                "bad": stats.bad,
                "duplicates": stats.duplicates,
                "resent": stats.resent,
                "replies": stats.replies,
                # Boundary-chain steps: actions made without a command or reply of their own.
                "chained": self.clock.chained,
                "joins": stats.joins,
                "refused_foreign": stats.refused_foreign,
                "refused_run": stats.refused_run,
                "refused_session": stats.refused_session,
            },
        }
        more.update(self.clock.metrics())
        if stats.oversize:
            more["wire"]["oversize"] = stats.oversize
        if self.oracle.ended is not None:
            more["ended"] = self.oracle.ended
        radio_metrics = getattr(self.radio, "metrics", None)
        if radio_metrics is not None:  # not the rendezvous's: point runs' metrics stay as they were
            more["radio"] = radio_metrics()
        if self.fault_log is not None:
            more["faults"] = self.fault_log.as_dict()
        reachable = None
        if s.discs:
            more.update(self._disc_metrics())
            reachable = _disc_reachable
        if self.targets is not None:  # only searches: other runs' metrics keep their keys
            from circumnav.world.metrics import distance_by

            crashed = {r.id for r in self.core.robots.values() if r.phase.value == "crashed"}
            more.update(self.targets.metrics(crashed, lambda t: distance_by(self.core, t)))
        if s.coverage_curve:
            from circumnav.world.coverage_curve import coverage_curve

            more["coverage_curve"] = coverage_curve(self.core, self._fresh_coverage())
        kw: dict[str, Any] = {"reachable": reachable} if reachable is not None else {}
        if s.robot_model == POSE:  # nothing to circumnavigate: complete = every robot finished
            more["robot_model"] = POSE
            more["comm_range"] = s.comm_range
            kw["reachable"] = lambda env: set()
        if extra:
            more.update(extra)
        return compute_metrics(
            self.core,
            coverage=self.coverage_now(),
            wall_seconds=wall_seconds
            if wall_seconds is not None
            else time.perf_counter() - self.started,
            settings={
                "seed": s.seed,
                "robots": s.robots,
                "strategy": s.strategy,
                "backtrack": s.backtrack,
                "sensor_range": s.sensor_range,
                "clock": s.clock,
                "map": getattr(self.map, "name", None),
            },
            lower_bounds=self.lower_bounds(),
            extra=more,
            **kw,
        )

    def _disc_metrics(self) -> dict[str, Any]:
        from circumnav.world.geometry.cspace.space import cspace_components

        env: Any = self.env
        motion: Any = self.motion
        s = self.settings
        reach = env.reachable_obstacles()
        out: dict[str, Any] = dict(motion.metrics())
        out["cspace_components"] = cspace_components(env.cspace)
        out["obstacles_unreachable"] = sorted(o for o in range(env.n_obstacles) if o not in reach)
        out["robot_radius"] = s.robot_radius
        out["max_speed"] = s.max_speed
        out["control_step"] = s.control_step
        return out

    def _fresh_coverage(self) -> Any:
        """A new coverage tracker of this run's kind (for the coverage curve)."""
        if self.settings.robot_model == POSE:
            from circumnav.world.geometry.coverage_points import PlaceCoverage

            return PlaceCoverage(
                self.env.layout,  # type: ignore[attr-defined]
                self.motion.places,
                self.settings.sensor_range,
            )
        return _coverage_tracker(self.env, self.settings.sensor_range, False)


def _disc_reachable(env: Any) -> set[int]:
    return set(env.reachable_obstacles())


def _pose_robots(env: Environment, settings: RunSettings, targets: Any) -> tuple[Any, Any, Any]:
    """Motion, radio and coverage of pose-aware robots (the frontier baseline)."""
    from circumnav.world.geometry.coverage_points import PlaceCoverage
    from circumnav.world.geometry.view_polygon import ViewSensor
    from circumnav.world.motion.waypoints import WaypointMotion
    from circumnav.world.radio.range import RangeRadio

    layout = env.layout  # type: ignore[attr-defined]
    sensor = ViewSensor(layout, settings.sensor_range)
    motion = WaypointMotion(env, sensor, settings.speed, targets=targets)
    radio = RangeRadio(motion.position, settings.comm_range)
    return motion, radio, PlaceCoverage(layout, motion.places, settings.sensor_range)


def _radio(settings: RunSettings, env: Environment, motion: MotionModel) -> Radio:
    """The radio of the run (:attr:`RunSettings.radio_kind`)."""
    problem = radio_problem(settings)
    if problem is not None:
        raise ValueError(problem)
    if settings.radio_kind == RENDEZVOUS:
        return RendezvousRadio()
    from circumnav.world.radio.line_of_sight import LineOfSightRadio

    points = settings.robot_radius == 0
    places = (
        np.array([env.position(v) for v in range(env.n_vertices)], dtype=np.float64)
        if points
        else None
    )
    return LineOfSightRadio(
        env.layout,  # type: ignore[attr-defined]
        motion.position,
        robot_radius=settings.robot_radius,
        comm_range=settings.comm_range,
        n_robots=settings.robots,
        # Discs move at most at max_speed (the range lookahead's bound).
        speed=settings.max_speed if settings.discs else settings.speed,
        places=places,
    )


def _target_ledger(map_: Any, settings: RunSettings, env: Environment) -> Any:
    """The run's targets (``None`` when it has none): the map's own, or seeded random ones."""
    listed = tuple(getattr(map_, "targets", ()) or ())
    if settings.targets and listed:
        raise ValueError(
            f"the map lists {len(listed)} targets; give no targets setting, or a map without"
        )
    if not settings.targets and not listed:
        return None
    from circumnav.world.targets.ledger import TargetLedger
    from circumnav.world.targets.placement import allowed_region, place_targets
    from circumnav.world.targets.sight import TargetSight

    clearance = float(getattr(settings, "robot_radius", 0.0) or 0.0)
    points = listed or place_targets(
        map_, settings.targets, seed=settings.seed, clearance=clearance
    )
    sight = TargetSight(allowed_region(map_, 0.0), points, settings.sensor_range)
    return TargetLedger(
        points, sight, n_robots=settings.robots, stop_when_found=settings.stop_when_found
    )


def _coverage_tracker(env: Environment, sensor_range: float | None, worker: bool) -> Any:
    if not hasattr(env, "layout"):
        return None  # an abstract environment (a graph, in tests) has no area to cover
    try:
        from circumnav.world.geometry.coverage import CoverageTracker
    except ImportError:
        log.warning("coverage is not available: circumnav.world.geometry.coverage is missing")
        return None
    if hasattr(env, "touched_vertex"):  # discs sense from their centres at the stations
        from circumnav.world.geometry.coverage import StationCoverage

        return StationCoverage(env, sensor_range=sensor_range)
    if worker:
        from circumnav.world.coverage_worker import CoverageWorker

        return CoverageWorker(env.layout, sensor_range=sensor_range)  # type: ignore[attr-defined]
    return CoverageTracker(env, sensor_range=sensor_range)  # type: ignore[arg-type]

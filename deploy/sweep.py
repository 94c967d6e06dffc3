"""Parameter sweeps over the distributed system (the paper's Sec 6 experiments).

A :class:`SweepSpec` is the grid robots × backtracking height × strategy × map × seed. Every
:class:`Point` of it is one real run through :func:`circumnav.deploy.launch.launch` (an oracle
process and agent processes over Zenoh), kept in ``OUT/runs/<key>/`` and summarised as one row of
``OUT/results.csv``. A point's key is a pure function of the settings that decide its outcome, so a
second invocation finds the rows already written and runs nothing new (resuming). A run that fails
is recorded with ``status = failed`` and its error; it is never dropped.

Strategies that ignore the backtracking height (:data:`IGNORES_BACKTRACK`) are run at ``h = 0``
only: running them at every ``h`` would repeat the same experiment under different labels.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from circumnav.deploy.scenario import Scenario, resolve_map
from circumnav.deploy.table import ResultsTable
from circumnav.protocol.errors import Interrupted, ScenarioError, UserError

#: Strategies that never read ``backtrack`` (Sec 4's depth-first search has no height).
IGNORES_BACKTRACK = frozenset({"indistinguishable", "circumnavigate"})

#: The paper's settings (Sec 6): robot counts and backtracking heights.
PAPER_ROBOTS = (5, 10, 20, 50, 100, 200, 500)
PAPER_BACKTRACK = (0, 1, 2, 3)


@dataclass(frozen=True, order=True)
class MapSpec:
    """A generated map: ``kind[:obstacles][@seed]``.

    Without ``@seed`` the map is drawn with the run's seed, so seeds vary the map's realisation
    (e.g. which grid cells hold diamonds) as well as the obstacles' colours. ``@seed`` pins it.
    """

    kind: str
    obstacles: int | None = None
    seed: int | None = None

    @classmethod
    def parse(cls, text: str) -> MapSpec:
        t = text.strip()
        seed: int | None = None
        obstacles: int | None = None
        try:
            if "@" in t:
                t, s = t.split("@", 1)
                seed = int(s)
            if ":" in t:
                t, n = t.split(":", 1)
                obstacles = int(n)
        except ValueError:
            raise UserError(f"map {text!r}: write KIND[:OBSTACLES][@SEED], e.g. grid:144") from None
        if not t or (obstacles is not None and obstacles < 1) or (seed is not None and seed < 0):
            raise UserError(f"map {text!r}: write KIND[:OBSTACLES][@SEED], e.g. grid:144")
        return cls(t, obstacles, seed)

    @property
    def label(self) -> str:
        """The spec as written (also the table's ``map`` column)."""
        n = f":{self.obstacles}" if self.obstacles is not None else ""
        s = f"@{self.seed}" if self.seed is not None else ""
        return f"{self.kind}{n}{s}"

    def scenario_value(self, run_seed: int) -> dict[str, Any]:
        v: dict[str, Any] = {
            "generate": self.kind,
            "seed": self.seed if self.seed is not None else run_seed,
        }
        if self.obstacles is not None:
            v["obstacles"] = self.obstacles
        return v


Params = tuple[tuple[str, Any], ...]


def params_label(params: Params) -> str:
    """``key=value;key=value`` (the table's ``params`` column; empty for the defaults)."""
    return ";".join(f"{k}={v}" for k, v in params)


@dataclass(frozen=True)
class Point:
    """One run of a sweep: the settings that decide its outcome.

    ``sensor_range`` (Sec 6.4), ``params`` (the strategy's ``strategy_params``, sorted pairs),
    ``group`` (which experiment of a plan the run belongs to) and ``robot_radius`` (disc robots,
    Sec 5; 0: points) enter the table and, when they are not the defaults, the key;
    ``picture`` (draw final.png) decides nothing."""

    map: MapSpec
    robots: int
    strategy: str
    backtrack: int
    seed: int
    wait_timeout: float | None = None
    sensor_range: float | None = None
    params: Params = ()
    group: str = ""
    picture: bool = field(default=False, compare=False)
    robot_radius: float = 0.0

    def settings(self) -> dict[str, Any]:
        """The point's settings as table columns."""
        return {
            "map": self.map.label,
            "map_kind": self.map.kind,
            "robots": self.robots,
            "strategy": self.strategy,
            "backtrack": self.backtrack,
            "seed": self.seed,
            "wait_timeout": self.wait_timeout,
            "sensor_range": self.sensor_range,
            "params": params_label(self.params),
            "group": self.group,
            "robot_radius": self.robot_radius,
        }

    @property
    def key(self) -> str:
        """Deterministic, readable and unique: ``grid-144_dist_r10_h1_s0_<hash>``. The settings
        added later (range, params, group, radius) are hashed only when set, so older tables'
        keys stay valid."""
        canon_d = self.settings()
        defaults = (("sensor_range", None), ("params", ""), ("group", ""), ("robot_radius", 0.0))
        for k, default in defaults:
            if canon_d[k] == default:
                del canon_d[k]
        canon = json.dumps(canon_d, sort_keys=True)
        digest = hashlib.sha1(canon.encode()).hexdigest()[:8]
        m = self.map.label.replace(":", "-").replace("@", "-m")
        tag = f"{self.group}_" if self.group else ""
        disc = f"_R{self.robot_radius:g}" if self.robot_radius else ""
        return (
            f"{tag}{m}_{self.strategy[:5]}_r{self.robots}{disc}_h{self.backtrack}_s{self.seed}"
            f"_{digest}"
        )


def _ints(v: Any, name: str) -> tuple[int, ...]:
    if isinstance(v, int) and not isinstance(v, bool):
        return (v,)
    if isinstance(v, str):
        v = [p for p in v.split(",") if p.strip()]
    try:
        out = tuple(int(x) for x in v)
    except (TypeError, ValueError):
        raise UserError(f"{name}: give integers, e.g. 5,10,20 (got {v!r})") from None
    if not out or min(out) < 0:
        raise UserError(f"{name}: give at least one non-negative integer")
    return out


def _ranges(v: Any) -> tuple[float | None, ...]:
    items = v if isinstance(v, (list, tuple)) else [v]
    out: list[float | None] = []
    for x in items:
        if x is None or x == "none":
            out.append(None)
        elif isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0:
            out.append(float(x))
        else:
            raise UserError(f"sensor_range: give positive numbers or none (got {x!r})")
    return tuple(out)


def _radii(v: Any) -> tuple[float, ...]:
    if isinstance(v, str):
        v = [p for p in v.split(",") if p.strip()]
    items = v if isinstance(v, (list, tuple)) else [v]
    out: list[float] = []
    for x in items:
        try:
            r = float(x)
        except (TypeError, ValueError):
            r = float("nan")
        if isinstance(x, bool) or not (math.isfinite(r) and r >= 0):
            raise UserError(f"robot_radius: give non-negative numbers, e.g. 0,0.3 (got {x!r})")
        out.append(r)
    if not out:
        raise UserError("robot_radius: give at least one radius (0: point robots)")
    return tuple(out)


def _param_sets(v: Any, source: str) -> tuple[Mapping[str, Any], ...]:
    items = v if isinstance(v, (list, tuple)) else [v]
    if not all(isinstance(p, Mapping) and all(isinstance(k, str) for k in p) for p in items):
        raise ScenarioError(f"{source}: strategy_params must be a list of mappings")
    return tuple(dict(p) for p in items)


def _strs(v: Any, name: str) -> tuple[str, ...]:
    if isinstance(v, str):
        v = v.split(",")
    if not isinstance(v, (list, tuple)):
        raise UserError(f"{name}: give a list, e.g. distinguishable,indistinguishable")
    out = tuple(str(x).strip() for x in v if str(x).strip())
    if not out:
        raise UserError(f"{name}: give at least one value")
    return out


@dataclass(frozen=True)
class SweepSpec:
    """The grid of a sweep plus how to run it (process layout, time limit)."""

    robots: tuple[int, ...] = (5, 10, 20)
    backtrack: tuple[int, ...] = (0, 1, 2, 3)
    strategy: tuple[str, ...] = ("distinguishable", "indistinguishable")
    maps: tuple[MapSpec, ...] = (MapSpec("grid", 36),)
    seeds: tuple[int, ...] = (0, 1, 2)
    robots_per_process: int | None = None  # None: the launcher's default split
    timeout: float = 600.0
    wait_timeout: float | None = None
    #: Draw each run's final.png (off by default: hundreds of pictures cost minutes).
    pictures: bool = False
    #: Sensor ranges to run (``None``: unbounded, Sec 6.4).
    sensor_range: tuple[float | None, ...] = (None,)
    #: Strategy parameter sets to run, each a mapping (``{}``: the defaults).
    strategy_params: tuple[Mapping[str, Any], ...] = ({},)
    #: The experiment these points belong to (a plan's ``group`` column; empty: the main one).
    group: str = ""
    #: Robot radii to run (0: point robots; above 0: discs, Sec 5 and 6.3).
    robot_radius: tuple[float, ...] = (0.0,)

    _KEYS = (
        "robots",
        "backtrack",
        "strategy",
        "maps",
        "seeds",
        "robots_per_process",
        "timeout",
        "wait_timeout",
        "pictures",
        "sensor_range",
        "strategy_params",
        "group",
        "robot_radius",
    )

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], *, source: str = "sweep") -> SweepSpec:
        """Build from a YAML-style mapping; ``seeds`` is a count (``3``) or a list of seeds."""
        unknown = sorted(set(map(str, d)) - set(cls._KEYS))
        if unknown:
            raise ScenarioError(
                f"{source}: unknown setting {unknown[0]!r} (known: {', '.join(cls._KEYS)})"
            )
        s = cls()
        kw: dict[str, Any] = {}
        if d.get("robots") is not None:
            kw["robots"] = _ints(d["robots"], "robots")
            if min(kw["robots"]) < 1:
                raise UserError("robots: every robot count must be at least 1")
        if d.get("backtrack") is not None:
            kw["backtrack"] = _ints(d["backtrack"], "backtrack")
        if d.get("strategy") is not None:
            kw["strategy"] = _strs(d["strategy"], "strategy")
        if d.get("maps") is not None:
            kw["maps"] = tuple(MapSpec.parse(x) for x in _strs(d["maps"], "maps"))
        if d.get("seeds") is not None:
            seeds = d["seeds"]
            if isinstance(seeds, int) and not isinstance(seeds, bool):
                if seeds < 1:
                    raise UserError("seeds: give a count of at least 1 or a list of seeds")
                kw["seeds"] = tuple(range(seeds))
            else:
                kw["seeds"] = _ints(seeds, "seeds")
        for k in ("robots_per_process", "timeout", "wait_timeout", "pictures", "group"):
            if d.get(k) is not None:
                kw[k] = d[k]
        if d.get("sensor_range") is not None:
            kw["sensor_range"] = _ranges(d["sensor_range"])
        if d.get("strategy_params") is not None:
            kw["strategy_params"] = _param_sets(d["strategy_params"], source)
        if d.get("robot_radius") is not None:
            kw["robot_radius"] = _radii(d["robot_radius"])
        if not isinstance(kw.get("pictures", False), bool):
            raise UserError(f"{source}: pictures must be true or false, got {kw['pictures']!r}")
        return replace(s, **kw)

    @classmethod
    def load(cls, path: Path) -> SweepSpec:
        """Read a YAML sweep file (same keys as :meth:`from_mapping`)."""
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except FileNotFoundError:
            raise ScenarioError(f"{path}: no such file") from None
        except yaml.YAMLError:
            raise ScenarioError(f"{path}: not valid YAML") from None
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: a sweep file must be a mapping of settings")
        return cls.from_mapping(data, source=str(path))

    def points(self) -> list[Point]:
        """Every point without repeats, in a stable order: robots, map, strategy, h, seed.

        Small teams come first, so a partial sweep already covers every map and strategy."""
        seen: set[str] = set()
        out: list[Point] = []
        for n in self.robots:
            for mp in self.maps:
                for strat in self.strategy:
                    for p in self._points_of(n, mp, strat):
                        if p.key not in seen:
                            seen.add(p.key)
                            out.append(p)
        return out

    def _points_of(self, n: int, mp: MapSpec, strat: str) -> list[Point]:
        """The points of one team size, map and strategy, in the order of :meth:`points`."""
        hs = (0,) if strat in IGNORES_BACKTRACK else self.backtrack
        return [
            Point(
                mp,
                n,
                strat,
                h,
                seed,
                self.wait_timeout,
                sensor_range=r,
                params=tuple(sorted(params.items())),
                group=self.group,
                picture=self.pictures,
                robot_radius=radius,
            )
            for h in hs
            for seed in self.seeds
            for r in self.sensor_range
            for params in self.strategy_params
            for radius in self.robot_radius
        ]

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["maps"] = [m.label for m in self.maps]
        d["sensor_range"] = list(self.sensor_range)
        d["strategy_params"] = [dict(p) for p in self.strategy_params]
        d["robot_radius"] = list(self.robot_radius)
        return d


@dataclass
class PointResult:
    """What running one point produced (``row`` is the table row)."""

    point: Point
    row: dict[str, Any]
    status: str = field(init=False)

    def __post_init__(self) -> None:
        self.status = str(self.row.get("status"))


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts become ``a.b`` columns; lists become JSON text (or a count and mean)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, prefix=f"{name}."))
        elif isinstance(v, (list, tuple)):
            if v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                out[f"{name}.max"] = max(v)
                out[f"{name}.mean"] = sum(v) / len(v)
            else:
                out[f"{name}.count"] = len(v)
        else:
            out[name] = v
    return out


# Metrics keys that repeat a point's settings; the point's own values win in the row.
_SETTING_KEYS = {"map", "robots", "strategy", "backtrack", "seed"}


def metrics_row(point: Point, metrics: Mapping[str, Any], *, wall: float) -> dict[str, Any]:
    """The table row of a finished run: settings, status, then the flattened metrics."""
    flat = {k: v for k, v in flatten(metrics).items() if k not in _SETTING_KEYS}
    status = "ok" if metrics.get("complete") else "incomplete"
    return {
        "key": point.key,
        **point.settings(),
        "status": status,
        "error": "",
        "sweep_wall_seconds": round(wall, 3),
        "map_name": metrics.get("map"),
        **flat,
    }


def failed_row(point: Point, error: str, *, wall: float) -> dict[str, Any]:
    return {
        "key": point.key,
        **point.settings(),
        "status": "failed",
        "error": error.replace("\n", " ")[:500],
        "sweep_wall_seconds": round(wall, 3),
    }


async def run_point(
    point: Point,
    runs_dir: Path,
    *,
    robots_per_process: int | None = None,
    timeout: float | None = 600.0,
    env: dict[str, str] | None = None,
    picture: bool = False,
) -> dict[str, Any]:
    """Run one point through the distributed path; return its table row (never raises for a
    failed run: the failure is the row; Ctrl-C, :class:`Interrupted`, does propagate)."""
    from circumnav.deploy.launch import launch
    from circumnav.world.maps.io import save_map

    out = runs_dir / point.key
    t0 = time.perf_counter()
    try:
        scenario = Scenario(
            map=point.map.scenario_value(point.seed),
            robots=point.robots,
            strategy=point.strategy,
            backtrack=point.backtrack,
            seed=point.seed,
            robots_per_process=robots_per_process,
            wait_timeout=point.wait_timeout,
            sensor_range=point.sensor_range,
            strategy_params=dict(point.params),
            robot_radius=point.robot_radius,
            name=point.key,
            out=str(out),
        )
        map_ = resolve_map(scenario)
        out.mkdir(parents=True, exist_ok=True)
        map_path = out / "map.json"
        save_map(map_, map_path)
        result = await launch(scenario, map_path, out, env=env, timeout=timeout, picture=picture)
    except Interrupted:
        raise  # Ctrl-C stops the sweep; the point gets no row, so a resume runs it again
    except Exception as exc:  # a sweep records every failure as a row and goes on
        return failed_row(point, f"{type(exc).__name__}: {exc}", wall=time.perf_counter() - t0)
    return metrics_row(point, result.metrics, wall=time.perf_counter() - t0)


#: Teams at least this large run alone, not beside another run. Measured on 2 cores: two
#: 500-robot runs side by side took 99 s against 142 s one after the other (one run's oracle
#: fills one core, its agents little of the other), so only much larger teams, whose memory
#: adds up too, run alone.
HEAVY_ROBOTS = 1000


class Slots:
    """A counting semaphore whose holders take several slots at once (a heavy run takes all)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._free = capacity
        self._cond = asyncio.Condition()

    @contextlib.asynccontextmanager
    async def take(self, n: int) -> AsyncIterator[None]:
        n = min(n, self.capacity)
        async with self._cond:
            await self._cond.wait_for(lambda: self._free >= n)
            self._free -= n
        try:
            yield
        finally:
            async with self._cond:
                self._free += n
                self._cond.notify_all()


#: Runs one point into a runs folder and returns its table row.
Runner = Callable[[Point, Path], Awaitable[dict[str, Any]]]


async def run_sweep(
    spec: SweepSpec,
    out_dir: Path,
    *,
    jobs: int = 2,
    retry_failed: bool = False,
    on_start: Callable[[list[Point]], None] | None = None,
    on_done: Callable[[PointResult], None] | None = None,
    env: dict[str, str] | None = None,
    runner: Runner | None = None,
    points: Sequence[Point] | None = None,
) -> list[PointResult]:
    """Run every point of ``spec`` not yet in ``OUT/results.csv``, ``jobs`` at a time.

    Rows are appended as runs finish (an interrupted sweep keeps what it finished). Returns the
    results of the points run by this call. ``points`` replaces ``spec.points()`` (several
    specs' points in one sweep; ``spec`` then only gives the time limit and process layout).
    ``runner`` replaces :func:`run_point` (tests run the
    sweep machinery without processes that way).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    runs_dir = out_dir / "runs"
    table = ResultsTable(out_dir / "results.csv")
    done = table.finished_keys(include_failed=not retry_failed)
    if points is None:
        points = spec.points()
        (out_dir / "sweep.yaml").write_text(yaml.safe_dump(spec.as_dict(), sort_keys=False))
    todo = [p for p in points if p.key not in done]
    if on_start is not None:
        on_start(todo)
    slots = Slots(max(1, jobs))
    results: list[PointResult] = []

    async def one(p: Point) -> None:
        # A very large team runs alone (see HEAVY_ROBOTS).
        need = slots.capacity if p.robots >= HEAVY_ROBOTS else 1
        async with slots.take(need):
            if runner is not None:
                row = await runner(p, runs_dir)
            else:
                row = await run_point(
                    p,
                    runs_dir,
                    robots_per_process=spec.robots_per_process,
                    timeout=spec.timeout,
                    env=env,
                    picture=spec.pictures or p.picture,
                )
        table.append(row)
        r = PointResult(p, row)
        results.append(r)
        if on_done is not None:
            on_done(r)

    try:
        await asyncio.gather(*(one(p) for p in todo))
    except (Interrupted, asyncio.CancelledError):
        # Ctrl-C: the runs in progress stop cleanly (each launch does that) and get no row.
        raise Interrupted(
            f"{len(results)} of {len(todo)} runs finished, their rows are in "
            f"{out_dir / 'results.csv'}; the same command resumes the sweep"
        ) from None
    return results


def pending(spec: SweepSpec, out_dir: Path, *, retry_failed: bool = False) -> list[Point]:
    """Points of ``spec`` that a sweep into ``out_dir`` would run now."""
    done = ResultsTable(out_dir / "results.csv").finished_keys(include_failed=not retry_failed)
    return [p for p in spec.points() if p.key not in done]

"""Scenario files: one YAML file is a whole experiment (in the style of ir-sim's world files).

Example::

    map: {generate: grid, obstacles: 36, seed: 1}   # or a path, or an embedded map dict
    robots: 10
    strategy: distinguishable
    backtrack: 1
    seed: 7
    clock: virtual            # or realtime
    realtime_scale: 1.0
    robots_per_process: 50    # default: 50, but at most cores + 1 agent processes
    out: runs/grid36
    wait_timeout: adaptive    # the default; a number (virtual s) or none (wait forever)
    faults: {radio_loss: 0.05, crash: [3@40]}   # see circumnav.deploy.faults
    strategy_params: {}       # strategy-specific settings (StrategyConfig.params)
    radio: line-of-sight      # or rendezvous (default: line of sight for discs, else rendezvous)
    comm_range: 10.0          # line of sight (or the frontier's range radio): longest message

Command-line flags override the file. Every problem is a :class:`ScenarioError` naming the file
and the key.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from circumnav.protocol.errors import MapError, ScenarioError
from circumnav.world.settings import RADIOS, RENDEZVOUS

BUNDLED = Path(__file__).parent / "scenarios"
#: Strategies whose parameters are checked here (circumnav.agents.strategies.options).
BUILTIN_STRATEGIES = ("distinguishable", "indistinguishable")
DEFAULT_SCENARIO = BUNDLED / "default.yaml"

_KEYS = {
    "map",
    "robots",
    "strategy",
    "backtrack",
    "seed",
    "clock",
    "realtime_scale",
    "robots_per_process",
    "out",
    "speed",
    "sensor_range",
    "wait_timeout",
    "name",
    "faults",
    "strategy_params",
    "radio",
    "comm_range",
    "robot_radius",
    "max_speed",
    "control_step",
    "targets",
    "stop_when_found",
    "coverage_curve",
}


@dataclass(frozen=True)
class Scenario:
    """A resolved experiment: everything ``circumnav run`` needs."""

    map: Any = field(default_factory=lambda: {"generate": "grid", "obstacles": 16, "seed": 0})
    robots: int = 4
    strategy: str = "distinguishable"
    backtrack: int = 0
    seed: int = 0
    clock: str = "virtual"
    realtime_scale: float = 1.0
    #: ``None``: :func:`circumnav.deploy.launch.auto_robots_per_process`.
    robots_per_process: int | None = None
    out: str | None = None
    speed: float = 1.0
    sensor_range: float | None = None
    #: ``"adaptive"`` (default), a number of virtual seconds, or ``"none"`` (wait forever); see
    #: :class:`circumnav.agents.strategies.StrategyConfig`. ``null`` in a file is the default.
    wait_timeout: float | str | None = "adaptive"
    name: str = "scenario"
    faults: dict[str, Any] | None = None
    #: Strategy-specific settings, handed to every robot as ``StrategyConfig.params``.
    strategy_params: dict[str, Any] = field(default_factory=dict)
    #: ``rendezvous`` or ``line-of-sight`` (``None``: line of sight for discs, the rendezvous
    #: for points); ``comm_range``: the line of sight's range (``None``: unbounded), or the
    #: frontier baseline's range radio's.
    radio: str | None = None
    comm_range: float | None = None
    #: Disc robots (0: points), their top speed and control step (Sec 5.1, 6.3).
    robot_radius: float = 0.0
    max_speed: float = 1.0
    control_step: float = 0.1
    #: Target search: seeded random targets (0: the map's own, if any); turn off when found.
    targets: int = 0
    stop_when_found: bool = False
    #: Add coverage over time to the metrics (``coverage_curve``).
    coverage_curve: bool = False
    base_dir: str = "."

    def with_overrides(self, **kw: Any) -> Scenario:
        """A copy with every non-``None`` keyword applied, then checked."""
        changes = {k: v for k, v in kw.items() if v is not None}
        return check(replace(self, **changes), source="command line")

    def as_dict(self) -> dict[str, Any]:
        """The YAML-ready view (written into the run folder)."""
        d = asdict(self)
        d.pop("base_dir")
        return d


def _int(d: dict[str, Any], key: str, source: str, lo: int, hi: int | None = None) -> None:
    if key in d:
        v = d[key]
        if not isinstance(v, int) or isinstance(v, bool) or v < lo or (hi is not None and v > hi):
            rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            raise ScenarioError(f"{source}: {key} must be an integer {rng}, got {v!r}")


def _num(
    d: dict[str, Any], key: str, source: str, *, positive: bool, optional: bool = False
) -> None:
    if key in d:
        v = d[key]
        if v is None and optional:
            return
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (positive and v <= 0) or v < 0:
            want = "a positive number" if positive else "a non-negative number"
            raise ScenarioError(f"{source}: {key} must be {want}, got {v!r}")


def check(s: Scenario, *, source: str) -> Scenario:
    """Validate a scenario's values; raise :class:`ScenarioError` naming the bad key."""
    d = asdict(s)
    _int(d, "robots", source, 1, 100_000)
    _int(d, "backtrack", source, 0, 1000)
    _int(d, "seed", source, 0, 2**63 - 1)
    _int(d, "targets", source, 0, 10_000)
    if not isinstance(s.stop_when_found, bool):
        raise ScenarioError(f"{source}: stop_when_found must be true or false")
    if d.get("robots_per_process") is not None:
        _int(d, "robots_per_process", source, 1, 100_000)
    _num(d, "realtime_scale", source, positive=True)
    _num(d, "speed", source, positive=True)
    _num(d, "sensor_range", source, positive=True, optional=True)
    s = replace(s, wait_timeout=_wait_timeout(s.wait_timeout, source))
    if s.radio is not None and s.radio not in RADIOS:
        raise ScenarioError(f"{source}: radio must be one of {', '.join(RADIOS)}, got {s.radio!r}")
    _num(d, "comm_range", source, positive=True, optional=True)
    if s.comm_range is not None and s.radio == RENDEZVOUS:
        raise ScenarioError(f"{source}: comm_range is a setting of the line-of-sight radio")
    _num(d, "robot_radius", source, positive=False)
    _num(d, "max_speed", source, positive=True)
    _num(d, "control_step", source, positive=True)
    if not isinstance(s.coverage_curve, bool):
        raise ScenarioError(f"{source}: coverage_curve must be true or false")
    if s.clock not in ("virtual", "realtime"):
        raise ScenarioError(f"{source}: clock must be 'virtual' or 'realtime', got {s.clock!r}")
    if not isinstance(s.strategy, str) or not s.strategy:
        raise ScenarioError(f"{source}: strategy must be a name, got {s.strategy!r}")
    params = s.strategy_params
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise ScenarioError(f"{source}: strategy_params must be a mapping of names to values")
    if s.strategy in BUILTIN_STRATEGIES:
        from circumnav.agents.strategies.options import Options
        from circumnav.protocol.errors import UserError

        try:
            Options.parse(params)
        except UserError as exc:
            raise ScenarioError(f"{source}: strategy_params: {exc}") from None
    if s.faults is not None:
        from circumnav.deploy.faults import parse_fault_plan

        parse_fault_plan(s.faults, f"{source}: faults")
    return s


def _wait_timeout(value: Any, source: str) -> float | str:
    """The scenario's spelling of ``wait_timeout``: ``"adaptive"``, ``"none"`` or a number."""
    from circumnav.agents.strategies.registry import parse_wait_timeout
    from circumnav.protocol.errors import UserError

    try:
        parsed = parse_wait_timeout(value)
    except UserError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return "none" if parsed is None else parsed


def strategy_wait_timeout(s: Scenario) -> Any:
    """``s.wait_timeout`` as :class:`StrategyConfig` takes it (``"none"`` is ``None``)."""
    from circumnav.agents.strategies.registry import parse_wait_timeout

    return parse_wait_timeout(s.wait_timeout)


def load_scenario(path: str | Path) -> Scenario:
    """Read a YAML scenario file (the map is resolved later, by :func:`resolve_map`)."""
    p = Path(path)
    source = str(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{source}: not valid YAML{where}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping of settings")
    unknown = sorted(set(map(str, data)) - _KEYS)
    if unknown:
        raise ScenarioError(
            f"{source}: unknown setting {unknown[0]!r} (known: {', '.join(sorted(_KEYS))})"
        )
    base = Scenario()
    kwargs = {k: v for k, v in data.items() if k in _KEYS}
    kwargs.setdefault("name", p.stem)
    try:
        s = replace(base, **kwargs, base_dir=str(p.parent.resolve()))
    except TypeError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return check(s, source=source)


def resolve_map(s: Scenario) -> Any:
    """Turn the scenario's ``map`` value into a :class:`~circumnav.world.maps.model.Map`.

    ``map`` is a path (relative to the scenario file), an embedded map dict, or
    ``{generate: KIND, obstacles: N, seed: S}``.
    """
    value = s.map
    if isinstance(value, dict) and "generate" in value:
        from circumnav.world.maps.generators import generate

        extra = set(value) - {"generate", "obstacles", "seed"}
        if extra:
            raise ScenarioError(f"map: unknown generator setting {sorted(extra)[0]!r}")
        kind = value["generate"]
        n = value.get("obstacles")
        seed = value.get("seed", s.seed)
        if n is not None and (not isinstance(n, int) or isinstance(n, bool) or n < 1):
            raise ScenarioError(f"map: obstacles must be a positive integer, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ScenarioError(f"map: seed must be a non-negative integer, got {seed!r}")
        try:
            return (
                generate(str(kind), obstacles=n, seed=seed)
                if n is not None
                else generate(str(kind), seed=seed)
            )
        except MapError:
            raise
        except (KeyError, ValueError) as exc:
            raise ScenarioError(f"map: {exc}") from None
    from circumnav.world.maps.io import map_from_scenario_value

    return map_from_scenario_value(value, s.base_dir)

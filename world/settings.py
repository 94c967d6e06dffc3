"""The settings of a run that change what happens in the world (the oracle's share of a
scenario). A module of its own, without imports of the world's machinery, so that every process
can read a run's configuration cheaply."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


def default_distinguishable(strategy: str) -> bool:
    """Obstacle colours are sensed unless the strategy is the indistinguishable one."""
    return strategy != "indistinguishable"


@dataclass(frozen=True)
class RunSettings:
    """Settings that change what happens in a run (all recorded with it)."""

    robots: int = 1
    strategy: str = "circumnavigate"
    backtrack: int = 0
    seed: int = 0
    distinguishable: bool = True
    clock: str = "virtual"
    realtime_scale: float = 1.0
    speed: float = 1.0
    sensor_range: float | None = None
    #: ``"adaptive"`` (the default), ``"none"`` (wait forever) or virtual seconds: the robots'
    #: ``StrategyConfig.wait_timeout``, recorded with the run (``None`` in recordings made
    #: before the default became adaptive meant waiting forever).
    wait_timeout: float | str | None = "adaptive"
    #: The robots run the fault-tolerant protocol from the start (the run injects faults).
    tolerant: bool = False
    run_id: str = ""
    #: ``rendezvous`` or ``line-of-sight`` (:data:`RADIOS`); ``None``: by the body
    #: (:attr:`radio_kind`).
    radio: str | None = None
    #: With line of sight, the longest line a message travels (``None``: unbounded).
    comm_range: float | None = None
    #: Disc robots (Sec 5, 6.3): radius in map units (0: points, as in Sec 2), top speed
    #: (map units per virtual second) and control step (virtual seconds).
    robot_radius: float = 0.0
    max_speed: float = 1.0
    control_step: float = 0.1

    @property
    def discs(self) -> bool:
        """The robots are discs (``robot_radius > 0``)."""
        return self.robot_radius > 0.0

    #: Target search (docs/baselines.md): this many seeded random targets (0: the map's own,
    #: if it lists any); with ``stop_when_found`` the robots turn off once they know them all.
    targets: int = 0
    stop_when_found: bool = False
    #: ``point``: the paper's robots (Sec 2); ``pose``: robots that know their pose and drive
    #: waypoints, with a range radio of ``comm_range`` (the frontier baseline, docs/baselines.md).
    robot_model: str = "point"
    #: Add ``coverage_curve`` (coverage after each first visit) to the metrics (reports).
    coverage_curve: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return asdict(self)

    @property
    def radio_kind(self) -> str:
        """The radio of the run: the one asked for, else line of sight for discs and the
        rendezvous for points (Sec 5.1, Sec 2)."""
        if self.robot_model == POSE:
            return RANGE
        if self.radio is not None:
            return self.radio
        return LINE_OF_SIGHT if self.robot_radius > 0 else RENDEZVOUS


RENDEZVOUS = "rendezvous"
LINE_OF_SIGHT = "line-of-sight"
#: The radios a run can have (``--radio``).
RADIOS = (RENDEZVOUS, LINE_OF_SIGHT)
#: The pose-aware robots' radio (the frontier baseline's: every robot within ``comm_range``
#: hears, walls or not; :mod:`circumnav.world.radio.range`). Not a choice: it comes with them.
RANGE = "range"
#: The pose-aware robot model (:mod:`circumnav.world.motion.waypoints`).
POSE = "pose"


def radio_problem(settings: RunSettings) -> str | None:
    """What is wrong with the radio settings of ``settings``, in one line (``None``: nothing)."""
    pose = settings.robot_model == POSE
    if settings.radio is not None and settings.radio not in (*RADIOS, RANGE):
        return f"radio must be one of {', '.join(RADIOS)}, got {settings.radio!r}"
    if pose and settings.radio not in (None, RANGE):
        return "the frontier baseline's pose-aware robots have their own range radio (no radio)"
    if not pose and settings.radio == RANGE:
        return "the range radio comes with the frontier baseline's pose-aware robots"
    r = settings.comm_range
    if r is not None:
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            return f"comm_range must be a positive number, got {r!r}"
        if settings.radio_kind not in (LINE_OF_SIGHT, RANGE):
            return "comm_range is a setting of the line-of-sight radio (give --radio line-of-sight)"
    return None

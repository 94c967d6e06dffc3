"""The settings of a run that change what happens in the world (the oracle's share of a
scenario). A module of its own, without imports of the world's machinery, so that every process
can read a run's configuration cheaply."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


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

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return asdict(self)

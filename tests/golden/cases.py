"""The golden runs: a fixed set of maps, strategies, team sizes, seeds and faults.

Each case runs through :func:`circumnav.deploy.sim.simulate` (the real oracle, clock, rules and
strategies, in one process). Its metrics are stored in ``tests/golden/metrics/<case>.json`` and
``test_golden_metrics.py`` compares every run with them, so any change of behaviour -- a rule, the
scheduler, a strategy decision, a fault's draw -- shows up as a difference.

The maps are stored too (``tests/golden/maps/``), so that a deliberate change of a map generator
does not move these figures: the generators have tests of their own.

A change that alters behaviour on purpose regenerates the files in a commit of its own, saying why::

    python -m tests.golden.regenerate            # all cases
    python -m tests.golden.regenerate grid-dist  # the cases whose name contains this
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).parent
MAPS = HERE / "maps"
METRICS = HERE / "metrics"

#: Metrics that legitimately differ between two runs of the same case: wall time, the run id,
#: and the wire's retransmission counts (which depend on real-time timing over a real network).
VOLATILE = ("wall_seconds", "run_id")
VOLATILE_WIRE = ("resent", "duplicates")


@dataclass(frozen=True)
class Case:
    """One golden run."""

    name: str
    map: str  # a file in MAPS, made from (kind, obstacles, seed) by ``regenerate``
    strategy: str
    robots: int
    backtrack: int = 0
    seed: int = 0
    #: The default (``adaptive``): the fault-free cases prove that bounded, adaptive waits leave
    #: a fault-free run exactly as the paper's protocol with unbounded waits made it.
    wait_timeout: float | str | None = "adaptive"
    faults: dict[str, Any] | None = field(default=None)
    slow: bool = False


#: (file stem, generator kind, obstacles, seed): the maps the cases run on.
MAP_SOURCES = [
    ("grid-16", "grid", 16, 1),
    ("grid-36", "grid", 36, 0),
    ("few-10", "few", 10, 2),
    ("chain-8", "chain", 8, 0),
    ("world", "continents", None, 0),  # the 11-continent map (the `world` of before)
    ("random-20", "random", 20, 3),
    ("room-6", "room", 6, 1),
]

_RADIO = {"radio_loss": 0.2}
_CRASH = {"crash": [{"robot": 2, "at": 30.0}]}
_MIXED = {
    "radio_loss": 0.05,
    "radio_duplicate": 0.1,
    "radio_delay": 0.5,
    "delay_probability": 0.3,
    "radio_reorder": 0.3,
}

CASES = [
    Case("grid16-dist-n5-h0", "grid-16", "distinguishable", 5),
    Case("grid16-dist-n8-h1", "grid-16", "distinguishable", 8, backtrack=1, seed=4),
    Case("grid36-dist-n20-h2", "grid-36", "distinguishable", 20, backtrack=2, seed=1),
    Case("few10-dist-n6-h1", "few-10", "distinguishable", 6, backtrack=1, seed=2),
    Case("chain8-dist-n4-h1", "chain-8", "distinguishable", 4, backtrack=1),
    Case("world-dist-n10-h0", "world", "distinguishable", 10, seed=5),
    Case("random20-dist-n7-h1", "random-20", "distinguishable", 7, backtrack=1, seed=3),
    Case("room6-dist-n3-h0", "room-6", "distinguishable", 3, seed=1),
    Case("grid16-indist-n4", "grid-16", "indistinguishable", 4),
    Case("grid36-indist-n12", "grid-36", "indistinguishable", 12, seed=2),
    Case("few10-indist-n3", "few-10", "indistinguishable", 3, seed=2),
    Case("chain8-indist-n5", "chain-8", "indistinguishable", 5, seed=1),
    Case("world-indist-n6", "world", "indistinguishable", 6, seed=5),
    Case("random20-indist-n4", "random-20", "indistinguishable", 4, seed=3),
    Case("room6-indist-n2", "room-6", "indistinguishable", 2, seed=1),
    Case("grid16-circ-n3", "grid-16", "circumnavigate", 3),
    # Faults: the wait timeout turns the fault-tolerant protocol on.
    Case("grid16-dist-n6-radio", "grid-16", "distinguishable", 6, 1, 7, 60.0, _RADIO),
    Case("random20-dist-n6-crash", "random-20", "distinguishable", 6, 0, 3, 60.0, _CRASH),
    Case("grid16-dist-n6-mixed", "grid-16", "distinguishable", 6, 1, 8, 60.0, _MIXED),
    Case("grid16-indist-n5-radio", "grid-16", "indistinguishable", 5, 0, 7, 60.0, _RADIO),
    Case("random20-indist-n5-crash", "random-20", "indistinguishable", 5, 0, 3, 60.0, _CRASH),
    Case("room6-indist-n4-mixed", "room-6", "indistinguishable", 4, 0, 9, 60.0, _MIXED),
]


def load_map(stem: str) -> Any:
    """A stored golden map."""
    from circumnav.world.maps.io import load_map as _load

    return _load(MAPS / f"{stem}.json")


def run_case(case: Case) -> dict[str, Any]:
    """Run one case in process and return its metrics, volatile keys removed."""
    from circumnav.deploy.faults import parse_fault_plan
    from circumnav.deploy.sim import simulate

    plan = parse_fault_plan(case.faults) if case.faults is not None else None
    metrics = simulate(
        load_map(case.map),
        case.strategy,
        case.robots,
        backtrack=case.backtrack,
        seed=case.seed,
        wait_timeout=case.wait_timeout,
        faults=plan,
    )
    return stable(metrics)


def stable(metrics: dict[str, Any]) -> dict[str, Any]:
    """``metrics`` without what legitimately varies between two runs (see :data:`VOLATILE`),
    round-tripped through JSON so that it compares equal to a stored file."""
    out = {k: v for k, v in metrics.items() if k not in VOLATILE}
    wire = out.get("wire")
    if isinstance(wire, dict):
        out["wire"] = {k: v for k, v in wire.items() if k not in VOLATILE_WIRE}
    return json.loads(json.dumps(out, sort_keys=True))


def expected(case: Case) -> dict[str, Any]:
    """The stored metrics of ``case``."""
    return json.loads((METRICS / f"{case.name}.json").read_text())  # type: ignore[no-any-return]

"""Fault plans from YAML and from the command line (``--fault-plan FILE``, ``--radio-loss P``...).

A plan is a mapping, the same in a scenario's ``faults:`` key, in a ``--fault-plan`` file and in
the run folder's ``faults.yaml``::

    radio_loss: 0.05            # robot-to-robot messages lost
    radio_duplicate: 0.0        # ... delivered twice
    radio_delay: 0.5            # mean extra latency (virtual s) of a delayed message
    delay_probability: 1.0      # how likely a message is delayed
    delay_distribution: exponential   # or uniform (on [0, 2 mean]) or fixed
    radio_reorder: 0.0          # messages a wait returns come shuffled
    link_loss: 0.05             # robot <-> oracle commands and replies lost in the transport
    link_duplicate: 0.0         # ... sent twice
    duplicate: 0.5              # shorthand: radio_duplicate and link_duplicate
    crash: [3@12.5, {robot: 4, at: 30}]       # robot crashes at a virtual time
    kill_process: [{process: 1, after_wall: 2.0}]   # SIGKILL agent process 1 after 2 wall s
    seed: 7                     # seed of the fault generators (default: the run seed)
    retransmit: 0.2             # robots' retransmission timeout (wall s)

Every problem is a :class:`~circumnav.protocol.errors.ScenarioError` naming the key.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from circumnav.protocol.errors import ScenarioError
from circumnav.world.faults import DISTRIBUTIONS, FaultPlan

_PROBABILITIES = (
    "radio_loss",
    "radio_duplicate",
    "delay_probability",
    "radio_reorder",
    "link_loss",
    "link_duplicate",
    "duplicate",
)
_KEYS = {
    *_PROBABILITIES,
    "radio_delay",
    "delay_distribution",
    "crash",
    "kill_process",
    "seed",
    "retransmit",
}


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{what} must be a number, got {value!r}")
    return float(value)


def _probability(value: Any, what: str) -> float:
    p = _number(value, what)
    if not 0.0 <= p <= 1.0:
        raise ScenarioError(f"{what} must be a probability in [0, 1], got {value!r}")
    return p


def _pair(value: Any, what: str, names: tuple[str, str], example: str) -> tuple[int, float]:
    """``"ID@T"``, ``[ID, T]`` or ``{names[0]: ID, names[1]: T}`` -> (ID, T)."""
    if isinstance(value, str):
        head, sep, tail = value.partition("@")
        try:
            ident, t = int(head), float(tail)
        except ValueError:
            raise ScenarioError(f"{what}: {value!r} is not like {example}") from None
        if not sep:
            raise ScenarioError(f"{what}: {value!r} is not like {example}")
    elif isinstance(value, dict):
        extra = set(value) - set(names)
        if extra or set(names) - set(value):
            raise ScenarioError(f"{what}: give exactly {names[0]} and {names[1]}, got {value!r}")
        ident, t = value[names[0]], value[names[1]]
    elif isinstance(value, (list, tuple)) and len(value) == 2:
        ident, t = value
    else:
        raise ScenarioError(f"{what}: {value!r} is not like {example}")
    if isinstance(ident, bool) or not isinstance(ident, int) or ident < 0:
        raise ScenarioError(f"{what}: {names[0]} must be a non-negative integer, got {ident!r}")
    t = _number(t, f"{what}: {names[1]}")
    if t < 0:
        raise ScenarioError(f"{what}: {names[1]} must be non-negative, got {t!r}")
    return ident, t


def _pairs(value: Any, what: str, names: tuple[str, str], example: str) -> list[tuple[int, float]]:
    if value is None:
        return []
    if isinstance(value, (str, dict)):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{what} must be a list like [{example}], got {value!r}")
    if len(value) == 2 and not isinstance(value[0], (str, dict, list, tuple)):
        value = [value]  # a single [ID, T] pair
    return [_pair(v, what, names, example) for v in value]


def parse_fault_plan(data: Any, source: str = "faults") -> FaultPlan:
    """Check a ``faults:`` mapping and turn it into a :class:`FaultPlan`."""
    if data is None:
        return FaultPlan()
    if isinstance(data, FaultPlan):
        return data
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a fault plan must be a mapping, got {data!r}")
    unknown = sorted(set(map(str, data)) - _KEYS)
    if unknown:
        raise ScenarioError(
            f"{source}: unknown fault {unknown[0]!r} (known: {', '.join(sorted(_KEYS))})"
        )
    kw: dict[str, Any] = {}
    for key in _PROBABILITIES:
        if data.get(key) is not None:
            kw[key] = _probability(data[key], f"{source}: {key}")
    both = kw.pop("duplicate", None)
    if both is not None:
        kw.setdefault("radio_duplicate", both)
        kw.setdefault("link_duplicate", both)
    if data.get("radio_delay") is not None:
        d = _number(data["radio_delay"], f"{source}: radio_delay")
        if d < 0:
            raise ScenarioError(f"{source}: radio_delay must be non-negative, got {d!r}")
        kw["radio_delay"] = d
    dist = data.get("delay_distribution")
    if dist is not None:
        if dist not in DISTRIBUTIONS:
            raise ScenarioError(
                f"{source}: delay_distribution must be one of {', '.join(DISTRIBUTIONS)}, "
                f"got {dist!r}"
            )
        kw["delay_distribution"] = dist
    crashes = _pairs(data.get("crash"), f"{source}: crash", ("robot", "at"), "ID@T")
    kw["crashes"] = tuple(sorted(crashes, key=lambda c: (c[1], c[0])))
    kills = _pairs(
        data.get("kill_process"),
        f"{source}: kill_process",
        ("process", "after_wall"),
        "K@SECONDS",
    )
    kw["kill"] = tuple(kills)
    seed = data.get("seed")
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"{source}: seed must be a non-negative integer, got {seed!r}")
        kw["seed"] = seed
    if data.get("retransmit") is not None:
        r = _number(data["retransmit"], f"{source}: retransmit")
        if r <= 0:
            raise ScenarioError(f"{source}: retransmit must be positive, got {r!r}")
        kw["retransmit"] = r
    return FaultPlan(**kw)


def load_fault_plan(path: str | Path) -> dict[str, Any]:
    """Read a ``--fault-plan`` YAML file (checked); return its mapping."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such fault plan") from None
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError:
        raise ScenarioError(f"{p}: not valid YAML") from None
    if isinstance(data, dict) and set(data) == {"faults"}:
        data = data["faults"]  # a scenario-style file with only a faults: key
    parse_fault_plan(data, str(p))
    return dict(data or {})


def merge_faults(
    base: dict[str, Any] | None,
    *,
    plan_file: Path | None = None,
    crash: list[str] | None = None,
    kill_process: list[str] | None = None,
    **flags: Any,
) -> dict[str, Any] | None:
    """The scenario's ``faults:`` mapping, then ``--fault-plan``'s, then the flags (checked).

    ``--crash`` and ``--kill-process`` add to the lists from the files; the other flags replace
    the files' values. Returns ``None`` when no fault is asked for at all.
    """
    merged: dict[str, Any] = dict(base or {})
    if plan_file is not None:
        merged.update(load_fault_plan(plan_file))
    for key, value in flags.items():
        if value is not None:
            merged[key] = value
    if crash:
        merged["crash"] = [*_as_list(merged.get("crash")), *crash]
    if kill_process:
        merged["kill_process"] = [*_as_list(merged.get("kill_process")), *kill_process]
    if not merged:
        return None
    parse_fault_plan(merged, "command line" if (flags or crash or kill_process) else "faults")
    return merged


def _as_list(value: Any) -> list[Any]:
    if value is None:
        return []
    if isinstance(value, (str, dict)):
        return [value]
    return list(value)


def plan_yaml(plan: FaultPlan) -> str:
    """The plan as written into the run folder's ``faults.yaml``."""
    return yaml.safe_dump(plan.as_dict(), sort_keys=True)

"""Which agent process hosts which robots (the default split, and ``--ids`` lists)."""

from __future__ import annotations

import math
import os

from circumnav.protocol.errors import UserError

#: Robots per agent process when the scenario does not say.
ROBOTS_PER_PROCESS = 50


def auto_robots_per_process(robots: int, cores: int | None = None, *, discs: bool = False) -> int:
    """The default split: 50 robots per agent process, but no more processes than cores + 1;
    disc robots (``discs``) spread over one process per core.

    Every agent process costs a Python start-up (1-2 s of CPU) and its share of the machine;
    one more process than cores keeps the cores busy while one waits on the network. Measured
    on 2 cores (``bench/bench_runtime.py``): 576 robots run fastest in 3 processes of 192.
    A disc's velocity decisions (about 0.36 ms each, every control step near others) are most
    of its agents' work, and the robots of one step decide in parallel across processes while
    the oracle waits: 50 discs on ``grid:81`` took 409.7 and 340.9 s in 2 processes against
    432.0 and 425.5 s in one (``bench/bench_discs.py``, interleaved pairs, the same run).
    """
    cores = cores if cores is not None else (os.cpu_count() or 1)
    if discs:
        return math.ceil(robots / max(1, min(robots, cores)))
    processes = max(1, min(math.ceil(robots / ROBOTS_PER_PROCESS), cores + 1))
    return math.ceil(robots / processes)


def agent_ranges(
    robots: int, per_process: int | None, *, discs: bool = False
) -> list[tuple[int, int]]:
    """The robot ids of each agent process (``per_process=None``: the default split)."""
    return id_ranges(robots, per_process or auto_robots_per_process(robots, discs=discs))


def id_ranges(n: int, per_process: int) -> list[tuple[int, int]]:
    """Split robot ids ``0..n-1`` into inclusive ranges of at most ``per_process`` ids."""
    return [(a, min(n, a + per_process) - 1) for a in range(0, n, per_process)]


def parse_ids(text: str) -> list[int]:
    """Parse ``"0-9,12,20-21"`` into a sorted list of robot ids."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if lo > hi:
                    raise ValueError
                ids.update(range(lo, hi + 1))
            else:
                ids.add(int(part))
        except ValueError:
            raise UserError(f"--ids: {part!r} is not an id or a range like 0-9") from None
    if not ids or min(ids) < 0:
        raise UserError("--ids: give at least one non-negative robot id, e.g. 0-9")
    return sorted(ids)

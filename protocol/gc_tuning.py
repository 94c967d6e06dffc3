"""Garbage-collector settings for the long-running processes (oracle and agent hosts)."""

from __future__ import annotations

import gc

#: Allocations between young-generation collections once set-up is done (CPython's default is
#: 700): most of a run's objects die young by reference counting anyway.
YOUNG_THRESHOLD = 50_000


def freeze_long_lived() -> None:
    """Call once set-up is done: move what lives for the whole run (map, environment, lookahead
    matrix, links) out of the collector's generations, and collect less often.

    Full collections over those objects were pauses of milliseconds on the critical path of the
    virtual clock's batches (measured with ``bench/bench_runtime.py``).
    """
    gc.collect()
    gc.freeze()
    gc.set_threshold(YOUNG_THRESHOLD, 20, 20)

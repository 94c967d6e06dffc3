"""How far ahead the virtual clock may release events without changing the outcome.

A robot whose event happens at time ``t_x`` at vertex ``v_x`` can influence vertex ``v`` (place
a marker there, speak there, stand there) no earlier than ``t_x + d(v_x, v)``, where ``d`` is the
shortest travel time over the actions robots have: boundary steps (directed, counter-clockwise)
and bitangents (both ways). So an event at ``(t, v)`` can be released together with the earlier
ones when every other pending event ``(t_x, v_x)`` with ``t_x < t`` has ``t_x + d(v_x, v) > t``.
This is conservative parallel discrete-event simulation with a lookahead per pair of vertices;
the uniform lookahead (the shortest edge) is its special case and the fallback for maps too big
for a distance matrix.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import Environment

#: Above this many vertices the matrix (float32, n^2) is not worth its memory.
MAX_VERTICES = 3000


def travel_times(env: Environment, speed: float) -> NDArray[np.float32] | None:
    """All-pairs shortest travel times (``None`` if the map is too big for a matrix)."""
    n = env.n_vertices
    if n > MAX_VERTICES or n == 0:
        return None
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    for v in range(n):
        rows.append(v)
        cols.append(env.next_vertex(v))
        vals.append(env.edge_length(v) / speed)
        for b in env.bitangents_at(v):
            rows.append(v)
            cols.append(b.target)
            vals.append(b.length / speed)
    graph = csr_matrix((vals, (rows, cols)), shape=(n, n))
    dist = dijkstra(graph, directed=True)
    # Round down a hair so float error can only make the clock more careful, never less.
    return np.nextafter(dist.astype(np.float32), np.float32(0.0))


#: How many of the earliest events are tested against every event first (see releasable).
PREFILTER = 8


def releasable(
    times: NDArray[np.float64], vertices: NDArray[np.int64], dist: NDArray[np.float32]
) -> NDArray[np.bool_]:
    """Which of the pending events (sorted by time) can be released now.

    Event ``j`` is releasable when no other event ``i`` with ``times[i] < times[j]`` can reach
    ``vertices[j]`` by ``times[j]``. The earliest event is always releasable.

    The test is the full pairwise one, done in two stages so that it is not O(K^2) on every
    batch: the few earliest events already block most of the later ones, so they are tested
    against everything first, and only the survivors are tested against the remaining events
    earlier than them. The answer is the same as the pairwise test's (a test checks it against
    the plain matrix).
    """
    k = times.shape[0]
    if k <= 1:
        return np.ones(k, dtype=np.bool_)
    t = times
    h = min(k, PREFILTER)
    reach = t[:h, None] + dist[np.ix_(vertices[:h], vertices)]
    blocked: NDArray[np.bool_] = np.asarray(
        ((t[:h, None] < t[None, :]) & (reach <= t[None, :])).any(axis=0), dtype=np.bool_
    )
    cand = np.flatnonzero(~blocked)
    # Events at or after the latest survivor's time cannot block any survivor.
    n_blockers = int(np.searchsorted(t, t[cand].max(), side="left"))
    if n_blockers > h:
        tc = t[cand]
        tb = t[h:n_blockers]
        reach = tb[:, None] + dist[np.ix_(vertices[h:n_blockers], vertices[cand])]
        late = ((tb[:, None] < tc[None, :]) & (reach <= tc[None, :])).any(axis=0)
        blocked[cand[late]] = True
    return np.asarray(~blocked, dtype=np.bool_)

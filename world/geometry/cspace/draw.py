"""Drawing the configuration space with matplotlib: grown obstacles, components, disc bitangents.

``python -m circumnav.world.geometry.cspace.draw OUT.png`` redraws the figure in
``docs/geometry.md`` (the ``courtyard`` map with two radii).
"""

from __future__ import annotations

import sys
from typing import Any

from circumnav.world.geometry.cspace.curves import Path, Segment, sample
from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.geometry.cspace.space import CSpace
from circumnav.world.geometry.cspace.stations import piece_curve
from circumnav.world.maps.draw import draw_map

_COLOURS = ["tab:orange", "tab:purple", "tab:cyan", "tab:olive", "tab:pink", "tab:brown"]


def loop_path(space: CSpace, loop: int) -> Path:
    """A loop's curves in walking order."""
    walk = space.walks[loop]
    return tuple(piece_curve(space.rings, space.loops, int(p), walk.forward) for p in walk.pieces)


def draw_cspace(ax: Any, env: DiscEnvironment, bitangents: bool = True) -> None:
    """The map, every loop of the free boundary (the start component's in red, the others in
    one colour per component), the stations (dots) and, with ``bitangents``, the straight part
    of every disc bitangent (thin blue; corner segments green)."""
    space = env.cspace
    draw_map(ax, env.map)
    step = max(env.contact_radius, 1e-3) / 8.0
    start = space.start_component
    others = [c for c in range(space.n_components) if c != start]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for k in range(len(space.loops.loops)):
        comp = int(space.component_of_loop[k])
        colour = "tab:red" if comp == start else _COLOURS[others.index(comp) % len(_COLOURS)]
        xy = sample(loop_path(space, k), step)
        xs, ys = [p[0] for p in xy], [p[1] for p in xy]
        ax.plot(xs, ys, color=colour, linewidth=0.9)
        x0, x1, y0, y1 = min(x0, *xs), max(x1, *xs), min(y0, *ys), max(y1, *ys)
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    if bitangents:
        from matplotlib.collections import LineCollection

        segs: dict[str, list[Any]] = {"bitangent": [], "corner": []}
        for u, _w, kind in env.bitangent_pairs():
            for b in env.bitangents_at(u):
                if b.target == _w:
                    seg = next(c for c in env.bitangent_path(u, b.rank) if isinstance(c, Segment))
                    segs[kind].append([seg.start, seg.end])
        ax.add_collection(LineCollection(segs["bitangent"], colors="tab:blue", linewidths=0.3))
        ax.add_collection(LineCollection(segs["corner"], colors="tab:green", linewidths=0.3))
    xs = [env.position(v)[0] for v in range(env.n_vertices)]
    ys = [env.position(v)[1] for v in range(env.n_vertices)]
    ax.plot(xs, ys, ".", color="black", markersize=2.5)
    sx, sy = env.position(env.start_vertex)
    ax.plot([sx], [sy], "o", color="red", markersize=5, zorder=6)
    ax.set_title(
        f"{env.map.name}, R = {env.radius:g}: free components {space.n_components}, "
        f"reachable obstacles {len(env.reachable_obstacles())} of {env.map.n_obstacles}"
    )


def main(out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from circumnav.world.maps.generators import generate

    m = generate("courtyard", obstacles=8, seed=0)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    for ax, radius in zip(axes, (0.3, 0.7), strict=True):
        draw_cspace(ax, DiscEnvironment(m, radius))
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "cspace.png")

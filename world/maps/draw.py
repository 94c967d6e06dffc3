"""Drawing a map with matplotlib (the runtime draws robot paths on top for final.png)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from circumnav.world.maps.model import Map

if TYPE_CHECKING:
    from circumnav.world.geometry.environment import GeometricEnvironment


def draw_map(
    ax: Any, m: Map, env: GeometricEnvironment | None = None, bitangents: bool = False
) -> None:
    """Draw obstacles (grey), the boundary (black outline) and the start vertex (red star) on a
    matplotlib ``Axes``; with ``bitangents=True`` also the bitangents (thin blue) and corner
    segments (thin green), computing the environment if ``env`` is not given."""
    from matplotlib.patches import Polygon as Patch

    if m.boundary is not None:
        ax.add_patch(Patch(m.boundary, closed=True, fill=False, edgecolor="black", linewidth=1.2))
    for ring in m.obstacles:
        ax.add_patch(Patch(ring, closed=True, facecolor="0.6", edgecolor="0.25", linewidth=0.6))
    if bitangents:
        if env is None:
            from circumnav.world.geometry.environment import build_environment

            env = build_environment(m)
        from matplotlib.collections import LineCollection

        segs = {"bitangent": [], "corner": []}  # type: dict[str, list[Any]]
        for u, w, kind in env.bitangent_pairs():
            segs[kind].append([env.position(u), env.position(w)])
        ax.add_collection(
            LineCollection(segs["bitangent"], colors="tab:blue", linewidths=0.3, alpha=0.6)
        )
        ax.add_collection(
            LineCollection(segs["corner"], colors="tab:green", linewidths=0.3, alpha=0.6)
        )
    sx, sy = m.start_point
    ax.plot([sx], [sy], marker="*", color="red", markersize=12, zorder=5)
    xmin, ymin, xmax, ymax = m.bounding_box()
    pad = 0.05 * max(xmax - xmin, ymax - ymin, 1e-9)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_title(m.name)

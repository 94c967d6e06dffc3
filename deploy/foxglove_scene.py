"""A recorded run as a Foxglove scene: ``circumnav view RUN_DIR --foxglove scene.mcap``.

The run's recording holds wire messages, not positions. This writes a separate MCAP file, with
foxglove-sdk, holding one ``foxglove.SceneUpdate`` channel, ``/circumnav/scene``: one message
per frame of the replay (:mod:`circumnav.deploy.view_replay`), each complete by itself (the
obstacles, the boundary, every robot, the markers, the bitangents traveled so far), so that
seeking in Foxglove or Lichtblick needs no earlier message. Log and entity times are the run's
**virtual** time (nanoseconds from 0, so the timeline reads as seconds of virtual time after
1970-01-01). All entities are in frame ``world`` (the map's plane, z = 0).

Entities: ``obstacles`` (triangles and outlines), ``boundary``, ``bitangents``, ``markers``
and ``robot/<id>`` per robot (a sphere, its id as text, metadata ``state`` and ``team``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

TOPIC = "/circumnav/scene"
FRAME_ID = "world"


def _colour(team: int, fm: Any, alpha: float = 1.0) -> Any:
    import colorsys

    r, g, b = colorsys.hls_to_rgb(((team * 137.508) % 360) / 360, 0.45, 0.72)
    return fm.Color(r=r, g=g, b=b, a=alpha)


def _triangles(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The polygon as a list of triangle corners (constrained Delaunay, so concave is fine)."""
    import shapely

    poly = shapely.Polygon(points)
    if not poly.is_valid or poly.area <= 0:
        return []
    out: list[tuple[float, float]] = []
    for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
        xy = list(tri.exterior.coords)[:3]
        out.extend((float(x), float(y)) for x, y in xy)
    return out


class _Static:
    """The entities that never change, built once."""

    def __init__(self, scene: dict[str, Any], fm: Any):
        xy = scene["vertices"]
        self.fm = fm
        self.points = [(xy[2 * i], xy[2 * i + 1]) for i in range(len(xy) // 2)]
        self.next = [-1] * len(self.points)
        self.polygons = scene["polygons"]
        for _o, ids in self.polygons:
            for i, v in enumerate(ids):
                self.next[v] = ids[(i + 1) % len(ids)]
        x0, y0, x1, y1 = scene["bounds"]
        span = max(x1 - x0, y1 - y0, 1e-9)
        radius = scene.get("radius")
        #: Sphere diameter: to scale for disc robots, a visible dot for point robots.
        self.robot_size = 2 * radius if radius else 0.015 * span
        self.states = scene["states"]

    def p3(self, x: float, y: float, z: float = 0.0) -> Any:
        return self.fm.Point3(x=x, y=y, z=z)

    def entities(self, stamp: Any) -> list[Any]:
        fm = self.fm
        triangles, outlines, boundary = [], [], []
        grey = fm.Color(r=96 / 255, g=104 / 255, b=120 / 255, a=1.0)
        for obstacle, ids in self.polygons:
            ring = [self.points[v] for v in ids]
            loop = fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineLoop,
                thickness=2.0,
                scale_invariant=True,
                points=[self.p3(x, y) for x, y in ring],
                color=fm.Color(r=0.07, g=0.09, b=0.15, a=1.0),
            )
            if obstacle < 0:
                boundary.append(loop)
                continue
            outlines.append(loop)
            corners = _triangles(ring)
            if corners:
                triangles.append(
                    fm.TriangleListPrimitive(points=[self.p3(x, y) for x, y in corners], color=grey)
                )
        out = [
            fm.SceneEntity(
                timestamp=stamp,
                frame_id=FRAME_ID,
                id="obstacles",
                triangles=triangles,
                lines=outlines,
            )
        ]
        if boundary:
            out.append(
                fm.SceneEntity(timestamp=stamp, frame_id=FRAME_ID, id="boundary", lines=boundary)
            )
        return out


def _stamp(fm: Any, t: float) -> Any:
    ns = round(t * 1e9)
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _robots(static: _Static, frame: dict[str, Any], stamp: Any) -> list[Any]:
    fm = static.fm
    size = static.robot_size
    identity = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    out = []
    for rid, (x, y, state, team, vertex, distance) in enumerate(frame["robots"]):
        name = static.states[state]
        colour = (
            fm.Color(r=0.86, g=0.15, b=0.15, a=1.0)
            if name == "crashed"
            else fm.Color(r=0.82, g=0.84, b=0.86, a=1.0)
            if name == "finished"
            else _colour(team, fm)
        )
        pose = fm.Pose(position=fm.Vector3(x=x, y=y, z=size / 2), orientation=identity)
        label_pose = fm.Pose(position=fm.Vector3(x=x, y=y, z=size * 1.5), orientation=identity)
        out.append(
            fm.SceneEntity(
                timestamp=stamp,
                frame_id=FRAME_ID,
                id=f"robot/{rid}",
                metadata=[
                    fm.KeyValuePair(key="state", value=name),
                    fm.KeyValuePair(key="team", value=str(team)),
                    fm.KeyValuePair(key="vertex", value=str(vertex)),
                    fm.KeyValuePair(key="distance", value=f"{distance:.3f}"),
                ],
                spheres=[
                    fm.SpherePrimitive(
                        pose=pose, size=fm.Vector3(x=size, y=size, z=size), color=colour
                    )
                ],
                texts=[
                    fm.TextPrimitive(
                        pose=label_pose,
                        billboard=True,
                        font_size=12.0,
                        scale_invariant=True,
                        color=fm.Color(r=0.07, g=0.09, b=0.15, a=1.0),
                        text=str(rid),
                    )
                ],
            )
        )
    return out


def _bitangents(static: _Static, paths: list[list[Any]], t: float, stamp: Any) -> Any:
    """Path steps up to ``t`` that are not boundary edges: the bitangents traveled."""
    fm = static.fm
    seen: set[tuple[int, int]] = set()
    for _rid, _first, flat in paths:
        prev = None
        for i in range(0, len(flat), 2):
            if flat[i] > t:
                break
            v = int(flat[i + 1])
            if prev is not None and prev != v and static.next[prev] != v:
                seen.add((min(prev, v), max(prev, v)))
            prev = v
    points = []
    for a, b in sorted(seen):
        points += [static.p3(*static.points[a]), static.p3(*static.points[b])]
    line = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineList,
        thickness=2.0,
        scale_invariant=True,
        points=points,
        color=fm.Color(r=0.22, g=0.74, b=0.97, a=1.0),
    )
    return fm.SceneEntity(
        timestamp=stamp, frame_id=FRAME_ID, id="bitangents", lines=[line] if points else []
    )


def _markers(static: _Static, frame: dict[str, Any], stamp: Any) -> Any:
    fm = static.fm
    size = static.robot_size * 0.8
    identity = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    cubes = []
    for v, kind, _owner in frame["markers"]:
        x, y = static.points[v]
        colour = (
            fm.Color(r=0.92, g=0.70, b=0.03, a=1.0)
            if kind == 0
            else fm.Color(r=0.09, g=0.64, b=0.29, a=1.0)
        )
        cubes.append(
            fm.CubePrimitive(
                pose=fm.Pose(position=fm.Vector3(x=x, y=y, z=size / 2), orientation=identity),
                size=fm.Vector3(x=size, y=size, z=size),
                color=colour,
            )
        )
    return fm.SceneEntity(timestamp=stamp, frame_id=FRAME_ID, id="markers", cubes=cubes)


def write_scene(view: Any, path: Path) -> int:
    """Write ``view`` (a :class:`~circumnav.deploy.view_replay.ReplayView`) to ``path`` as a
    foxglove.SceneUpdate MCAP; return the number of messages."""
    import foxglove
    import foxglove.messages as fm
    from foxglove.channels import SceneUpdateChannel

    static = _Static(view.scene, fm)
    context = foxglove.Context()
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=context)
    channel = SceneUpdateChannel(TOPIC, context=context)
    n = 0
    try:
        for text in view.frames:
            frame = json.loads(text)
            t = float(frame["t"])
            if not math.isfinite(t):
                continue
            stamp = _stamp(fm, t)
            entities = [
                *static.entities(stamp),
                _bitangents(static, view.paths, t, stamp),
                _markers(static, frame, stamp),
                *_robots(static, frame, stamp),
            ]
            channel.log(fm.SceneUpdate(entities=entities), log_time=round(t * 1e9))
            n += 1
    finally:
        writer.close()
    return n

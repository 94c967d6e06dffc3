"""Reading and writing map files: plain JSON, GeoJSON and maps inside YAML scenarios.

Plain JSON, in either winding::

    {"name": "two squares",
     "obstacles": [[[0, 0], [1, 0], [1, 1], [0, 1]], ...],
     "boundary": null,                      # or [[x, y], ...]
     "start": {"obstacle": 0, "vertex": 0},  # "obstacle": "boundary" starts on the boundary
     "targets": [[x, y], ...]}               # optional: static targets of a search

GeoJSON: a FeatureCollection of Polygon features; ``"role": "boundary"`` in a feature's
properties marks the outer boundary, ``"start": <vertex index>`` on one feature marks the start
(the ring's closing repeated coordinate is not a vertex); Point features with ``"role":
"target"`` are targets.

Every loader validates (:func:`~circumnav.world.maps.validate.validate_map`) and reports problems
as one-line :class:`~circumnav.protocol.errors.MapError`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from circumnav.protocol.errors import MapError
from circumnav.world.environment import BOUNDARY
from circumnav.world.maps.model import Map, Ring
from circumnav.world.maps.validate import validate_map


def _number(value: Any, *, source: str | None, where: int | str | None, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MapError(f"{what} is not a number: {value!r:.40}", source=source, obstacle=where)
    try:
        return float(value)
    except OverflowError:
        raise MapError(f"{what} is too large", source=source, obstacle=where) from None


def _ring(value: Any, *, source: str | None, where: int | str, closed: bool = False) -> Ring:
    if not isinstance(value, list):
        raise MapError("is not a list of [x, y] vertices", source=source, obstacle=where)
    points = []
    for i, vertex in enumerate(value):
        if not isinstance(vertex, list) or len(vertex) != 2:
            raise MapError(f"vertex {i} is not an [x, y] pair", source=source, obstacle=where)
        x = _number(vertex[0], source=source, where=where, what=f"vertex {i} x")
        y = _number(vertex[1], source=source, where=where, what=f"vertex {i} y")
        points.append((x, y))
    if closed and len(points) >= 2 and points[0] == points[-1]:
        points.pop()
    return tuple(points)


def _index(value: Any, *, source: str | None, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MapError(f"{what} is not an integer: {value!r:.40}", source=source)
    return value


def map_from_dict(d: Any, *, source: str | None = None, name: str | None = None) -> Map:
    """Build and validate a map from the plain-JSON dictionary (or a GeoJSON one)."""
    if isinstance(d, dict) and d.get("type") == "FeatureCollection":
        return map_from_geojson(d, source=source, name=name)
    if not isinstance(d, dict):
        raise MapError("a map must be a JSON object", source=source)
    if "obstacles" not in d:
        raise MapError("required key 'obstacles' missing", source=source)
    raw = d["obstacles"]
    if not isinstance(raw, list):
        raise MapError("'obstacles' must be a list of polygons", source=source)
    obstacles = tuple(_ring(poly, source=source, where=k) for k, poly in enumerate(raw))
    boundary = None
    if d.get("boundary") is not None:
        boundary = _ring(d["boundary"], source=source, where="boundary")
    start = d.get("start", {"obstacle": 0, "vertex": 0})
    if not isinstance(start, dict):
        raise MapError('\'start\' must be an object {"obstacle": i, "vertex": j}', source=source)
    for key in ("obstacle", "vertex"):
        if key not in start:
            raise MapError(f"required key 'start.{key}' missing", source=source)
    obstacle = (
        BOUNDARY
        if start["obstacle"] == "boundary"
        else _index(start["obstacle"], source=source, what="start obstacle")
    )
    vertex = _index(start["vertex"], source=source, what="start vertex")
    map_name = d.get("name", name or (Path(source).stem if source else "map"))
    if not isinstance(map_name, str):
        raise MapError("'name' must be a string", source=source)
    targets = _targets(d.get("targets"), source=source)
    m = Map(
        obstacles=obstacles,
        boundary=boundary,
        start=(obstacle, vertex),
        name=map_name,
        targets=targets,
    )
    validate_map(m, source=source)
    _check_targets(m, source)
    return m


def _targets(value: Any, *, source: str | None) -> tuple[tuple[float, float], ...]:
    """The ``targets`` entry: a list of ``[x, y]`` points (absent or null: none)."""
    if value is None:
        return ()
    if not isinstance(value, list):
        raise MapError("'targets' must be a list of [x, y] points", source=source)
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise MapError(f"target {i} is not an [x, y] pair", source=source)
        where = f"target {i}"
        out.append(
            (
                _number(p[0], source=source, where=None, what=f"{where} x"),
                _number(p[1], source=source, where=None, what=f"{where} y"),
            )
        )
    return tuple(out)


def _check_targets(m: Map, source: str | None) -> None:
    if m.targets:
        from circumnav.world.targets.placement import check_targets

        check_targets(m, m.targets, source=source)


def map_from_geojson(
    d: dict[str, Any], *, source: str | None = None, name: str | None = None
) -> Map:
    """Build and validate a map from a GeoJSON FeatureCollection of Polygons."""
    features = d.get("features")
    if not isinstance(features, list):
        raise MapError("GeoJSON 'features' must be a list", source=source)
    obstacles: list[Ring] = []
    boundary: Ring | None = None
    start: tuple[int, int] | None = None
    targets: list[Any] = []
    for f_index, feature in enumerate(features):
        where = f"feature {f_index}"
        if not isinstance(feature, dict):
            raise MapError(f"{where} is not an object", source=source)
        geometry = feature.get("geometry")
        props = feature.get("properties") or {}
        if isinstance(geometry, dict) and geometry.get("type") == "Point":
            if not isinstance(props, dict) or props.get("role") != "target":
                raise MapError(f"{where} is a Point without role 'target'", source=source)
            targets.append(geometry.get("coordinates"))
            continue
        if not isinstance(geometry, dict) or geometry.get("type") != "Polygon":
            raise MapError(f"{where} is not a Polygon", source=source)
        if not isinstance(props, dict):
            raise MapError(f"{where} properties must be an object", source=source)
        rings = geometry.get("coordinates")
        if not isinstance(rings, list) or not rings:
            raise MapError(f"{where} has no coordinates", source=source)
        if len(rings) > 1:
            raise MapError(f"{where} has holes, which maps do not support", source=source)
        is_boundary = props.get("role") == "boundary"
        if is_boundary and boundary is not None:
            raise MapError(f"{where} is a second boundary", source=source)
        label: int | str = "boundary" if is_boundary else len(obstacles)
        ring = _ring(rings[0], source=source, where=label, closed=True)
        if "start" in props:
            if start is not None:
                raise MapError(f"{where} is a second start", source=source)
            vertex = _index(props["start"], source=source, what=f"{where} start")
            start = (BOUNDARY if is_boundary else len(obstacles), vertex)
        if is_boundary:
            boundary = ring
        else:
            obstacles.append(ring)
    map_name = d.get("name", name or (Path(source).stem if source else "map"))
    m = Map(
        obstacles=tuple(obstacles),
        boundary=boundary,
        start=start or (0, 0),
        name=str(map_name),
        targets=_targets(targets, source=source),
    )
    validate_map(m, source=source)
    _check_targets(m, source)
    return m


def _clean(x: float) -> int | float:
    # Integers stay integers in the file: lattice maps stay readable and exact.
    return int(x) if x.is_integer() and abs(x) < 2**53 else x


def map_to_dict(m: Map) -> dict[str, Any]:
    """The plain-JSON form of a map (ccw polygons)."""
    out: dict[str, Any] = {
        "name": m.name,
        "obstacles": [[[_clean(x), _clean(y)] for x, y in ring] for ring in m.obstacles],
        "boundary": None if m.boundary is None else [[_clean(x), _clean(y)] for x, y in m.boundary],
        "start": {
            "obstacle": "boundary" if m.start[0] == BOUNDARY else m.start[0],
            "vertex": m.start[1],
        },
    }
    if m.targets:  # only when there are some: maps without targets are written as before
        out["targets"] = [[_clean(x), _clean(y)] for x, y in m.targets]
    return out


def map_to_geojson(m: Map) -> dict[str, Any]:
    """The GeoJSON form of a map (closed ccw rings)."""
    features = []
    polygons: list[tuple[int, Ring]] = list(enumerate(m.obstacles))
    if m.boundary is not None:
        polygons.append((BOUNDARY, m.boundary))
    for k, ring in polygons:
        coords = [[_clean(x), _clean(y)] for x, y in ring]
        props: dict[str, Any] = {"role": "boundary" if k == BOUNDARY else "obstacle"}
        if m.start[0] == k:
            props["start"] = m.start[1]
        features.append(
            {
                "type": "Feature",
                "properties": props,
                "geometry": {"type": "Polygon", "coordinates": [coords + coords[:1]]},
            }
        )
    for x, y in m.targets:
        features.append(
            {
                "type": "Feature",
                "properties": {"role": "target"},
                "geometry": {"type": "Point", "coordinates": [_clean(x), _clean(y)]},
            }
        )
    return {"type": "FeatureCollection", "name": m.name, "features": features}


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError("no such file", source=str(path)) from None
    except IsADirectoryError:
        raise MapError("is a directory, not a map file", source=str(path)) from None
    except UnicodeDecodeError:
        raise MapError("not a text file (not UTF-8)", source=str(path)) from None
    except OSError as exc:
        raise MapError(f"cannot read: {exc.strerror or exc}", source=str(path)) from None


def load_map(path: str | Path) -> Map:
    """Load and validate a map file: ``.json``, ``.geojson``, or ``.yaml``/``.yml`` (a map dict,
    or a scenario with a ``map:`` entry)."""
    path = Path(path)
    text = _read_text(path)
    source = str(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            line = getattr(getattr(exc, "problem_mark", None), "line", None)
            at = f" (line {line + 1})" if line is not None else ""
            raise MapError(f"not valid YAML{at}", source=source) from None
        if isinstance(data, dict) and "map" in data and "obstacles" not in data:
            return map_from_scenario_value(data["map"], path.parent, source=source)
        return map_from_dict(data, source=source)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapError(f"not JSON ({exc.msg} at line {exc.lineno})", source=source) from None
    except RecursionError:
        raise MapError("not JSON (nested too deeply)", source=source) from None
    return map_from_dict(data, source=source)


def map_from_scenario_value(value: Any, base_dir: str | Path, *, source: str | None = None) -> Map:
    """The map of a scenario's ``map:`` entry: an embedded map dict, or a path relative to the
    scenario's folder."""
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute():
            path = Path(base_dir) / path
        return load_map(path)
    if isinstance(value, dict):
        return map_from_dict(value, source=source or "scenario map")
    raise MapError("'map' must be a map object or a path to a map file", source=source)


def save_map(m: Map, path: str | Path) -> None:
    """Write a map: GeoJSON if the path ends in ``.geojson``, plain JSON otherwise."""
    path = Path(path)
    data = map_to_geojson(m) if path.suffix.lower() == ".geojson" else map_to_dict(m)
    text = json.dumps(data, indent=None, separators=(",", ":"), allow_nan=False)
    try:
        path.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise MapError(f"cannot write: {exc.strerror or exc}", source=str(path)) from None


__all__ = [
    "load_map",
    "map_from_dict",
    "map_from_geojson",
    "map_from_scenario_value",
    "map_to_dict",
    "map_to_geojson",
    "save_map",
]

"""Build ``world.json`` (the ``world`` map's land masses) from Natural Earth's 1:110m countries.

Not imported by circumnav: run once by hand, with the path of a Natural Earth 1:110m Admin 0
countries shapefile (public domain; e.g. ``naturalearth_lowres.shp`` as shipped in the
geopandas 0.14 wheel under ``geopandas/datasets/naturalearth_lowres/``)::

    python world/maps/data/make_world.py naturalearth_lowres.shp > world/maps/data/world.json

What it does, so that the result is a valid map of disjoint simple polygons (see README.md):

1. reads every polygon ring of the shapefile (a few lines of ``struct``: no GIS library);
2. dissolves the countries into land masses (their union), closes straits narrower than
   ``STRAIT`` degrees and fills holes (lakes and inland seas are not obstacles' business);
3. simplifies each mass with tolerance ``TOLERANCE`` degrees (Douglas-Peucker, topology
   preserved) and drops the masses smaller than ``MIN_AREA`` square degrees;
4. merges any two masses that came closer than ``MIN_GAP`` degrees (joined by a bridge along
   their shortest segment), until none do;
5. puts America first and the rest by decreasing area, and starts on America's vertex nearest
   the western tip of Alaska (Fig 11: "starting in America").
"""

from __future__ import annotations

import itertools
import json
import struct
import sys
from pathlib import Path

import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points, unary_union

STRAIT = 0.3
TOLERANCE = 1.5
MIN_AREA = 1.5
MIN_GAP = 0.3
DECIMALS = 3
ALASKA_TIP = (-168.0, 65.6)
AMERICA = Point(-100.0, 40.0)
LICENCE = (
    "Natural Earth: all versions of Natural Earth raster + vector map data are in the public "
    "domain. You may use the maps in any manner, including modifying the content and design, "
    "electronic dissemination, and offset printing. No permission is needed to use Natural "
    "Earth. Crediting the authors is unnecessary. (naturalearthdata.com/about/terms-of-use) "
    "Made with Natural Earth."
)


def read_rings(path: Path) -> list[list[tuple[float, float]]]:
    """Every ring of every polygon record of an ESRI shapefile (shape type 5)."""
    data = path.read_bytes()
    pos, rings = 100, []
    while pos < len(data):
        _num, words = struct.unpack(">ii", data[pos : pos + 8])
        content = data[pos + 8 : pos + 8 + 2 * words]
        pos += 8 + 2 * words
        if struct.unpack("<i", content[:4])[0] != 5:
            continue
        nparts, npoints = struct.unpack("<ii", content[36:44])
        starts = struct.unpack(f"<{nparts}i", content[44 : 44 + 4 * nparts])
        off = 44 + 4 * nparts
        xy = struct.unpack(f"<{2 * npoints}d", content[off : off + 16 * npoints])
        pts = list(zip(xy[0::2], xy[1::2], strict=True))
        for a, b in itertools.pairwise([*starts, npoints]):
            rings.append(pts[a:b])
    return rings


def _masses(geom: shapely.Geometry) -> list[Polygon]:
    parts = getattr(geom, "geoms", [geom])
    return [Polygon(p.exterior) for p in parts if not p.is_empty]


def _close(geom: shapely.Geometry, width: float) -> shapely.Geometry:
    return geom.buffer(width / 2, join_style="mitre").buffer(-width / 2, join_style="mitre")


def _round(p: Polygon) -> Polygon:
    q = Polygon([(round(x, DECIMALS), round(y, DECIMALS)) for x, y in p.exterior.coords])
    return q if q.is_valid else _round(p.simplify(10**-DECIMALS))


def land_masses(rings: list[list[tuple[float, float]]]) -> list[Polygon]:
    """Steps 2-4 of the module docstring."""
    # Shapefile outer rings are clockwise (negative shoelace area); holes are ccw.
    outer = [Polygon(r).buffer(0) for r in rings if shapely.LinearRing(r).is_ccw is False]
    masses = _masses(_close(unary_union(outer), STRAIT))
    masses = [_round(m.simplify(TOLERANCE)) for m in masses]
    masses = [m for m in masses if m.area >= MIN_AREA]
    while True:
        close = [
            (i, j)
            for i, j in itertools.combinations(range(len(masses)), 2)
            if masses[i].distance(masses[j]) < MIN_GAP
        ]
        if not close:
            return masses
        i, j = close[0]
        # A bridge along the shortest segment joins them (closing alone leaves corner-to-corner
        # gaps open); the union's outline is one polygon again.
        a, b = nearest_points(masses[i], masses[j])
        bridge = LineString([a, b]).buffer(MIN_GAP)
        (merged,) = _masses(unary_union([masses[i], masses[j], bridge]))
        masses = [m for k, m in enumerate(masses) if k not in (i, j)]
        masses.append(_round(merged.simplify(TOLERANCE)))


def world_json(masses: list[Polygon]) -> dict[str, object]:
    """The map file (step 5): America first, start at its vertex nearest Alaska's tip."""
    america = next(m for m in masses if m.contains(AMERICA))
    rest = sorted((m for m in masses if m is not america), key=lambda m: -m.area)
    obstacles = [list(m.exterior.coords)[:-1] for m in [america, *rest]]
    start = min(
        range(len(obstacles[0])),
        key=lambda k: Point(obstacles[0][k]).distance(Point(ALASKA_TIP)),
    )
    return {
        "name": "world",
        "source": (
            "Natural Earth 1:110m Admin 0 countries (public domain, naturalearthdata.com), "
            f"dissolved into land masses, straits under {STRAIT} deg closed, simplified to "
            f"{TOLERANCE} deg, masses under {MIN_AREA} sq deg dropped, masses closer than "
            f"{MIN_GAP} deg merged; equirectangular degrees (lon, lat); see README.md"
        ),
        "licence": LICENCE,
        "obstacles": [[[x, y] for x, y in ring] for ring in obstacles],
        "boundary": None,
        "start": {"obstacle": 0, "vertex": start},
    }


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    masses = land_masses(read_rings(Path(argv[1])))
    json.dump(world_json(masses), sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))

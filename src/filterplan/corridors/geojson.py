"""Corridor plans as RFC 7946 GeoJSON: valid polygons from the corridor cells, medians, end regions.

Each corridor's polygon is the union of the cells the plan assigns to it
(``CorridorPlan.corridor_partition``, the nearest median cell, tidied: a detached fragment of a
corridor's cells goes to the neighbour corridor it touches most, see :func:`tidy_partition`),
built from square cells with shapely on the integer lattice of cell corners, so it is valid by
construction; obstacle cells inside a corridor (when a
grid is given) and cells outside the navigation region become holes. Exteriors are
counter-clockwise and holes clockwise, as RFC 7946 asks. A map with a CRS gives WGS84 longitude /
latitude (pyproj); a map without one gives local metres in the map frame, with a ``frame``
property on every feature (and on the collection) naming it.

>>> from filterplan.corridors.geojson import cells_polygon
>>> import numpy as np
>>> cells_polygon(np.array([[1, 1], [1, 0]], dtype=bool)).area
3.0
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from filterplan.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.model import CorridorPlan, MapInfo

__all__ = [
    "plan_to_geojson",
    "corridor_geometries",
    "cells_polygon",
    "tidy_partition",
    "corner_to_world",
    "to_wgs84",
    "wgs84_transformer",
]


def cells_polygon(mask: np.ndarray) -> Any:
    """The union of the True cells of ``mask`` as a shapely (Multi)Polygon, in cell-corner
    coordinates (x right, y down: cell (x, y) is the square [x, x+1] x [y, y+1]).

    Built from each row's runs of cells merged by a unary union: exact on the integer lattice,
    valid, cells touching only at a corner stay separate polygons (or a hole touching its
    exterior at one point, as OGC validity allows). Empty mask: an empty Polygon.
    """
    import shapely

    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return shapely.Polygon()
    h, w = m.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = m
    d = np.diff(padded, axis=1)
    ys, x0 = np.nonzero(d == 1)
    _, x1 = np.nonzero(d == -1)  # same row order as the starts: one end per start
    boxes = shapely.box(x0, ys, x1, ys + 1)
    union = shapely.unary_union(boxes)
    # drop the vertices the row boxes left on straight edges (exactly collinear on the lattice)
    return shapely.simplify(union, 0.0, preserve_topology=True)


def tidy_partition(part: np.ndarray, medians: list[np.ndarray]) -> np.ndarray:
    """``part`` (labels, -1 outside) with each label's detached fragments given to a neighbour.

    The nearest-median partition ignores obstacles, so a corridor can own a few cells across a
    wall or touching it only diagonally. Per corridor, the 4-connected piece holding most of
    its median (``medians[k]``: cells (x, y)) stays; any other piece joins the corridor it
    shares most cell sides with, and stays where it is when it touches no other corridor.
    """
    from scipy import ndimage

    out = np.array(part, dtype=np.int32, copy=True)
    h, w = out.shape
    for k, med in enumerate(medians):
        ys, xs = np.nonzero(out == k)
        if ys.size == 0:
            continue
        y0, y1 = max(ys.min() - 1, 0), min(ys.max() + 2, h)
        x0, x1 = max(xs.min() - 1, 0), min(xs.max() + 2, w)
        win = out[y0:y1, x0:x1]  # a view: assignments below write into out
        lab, n = ndimage.label(win == k)
        if n <= 1:
            continue
        med = np.asarray(med, dtype=np.int64).reshape(-1, 2)
        on = lab[med[:, 1] - y0, med[:, 0] - x0] if med.size else np.zeros(0, dtype=np.int32)
        on = on[on > 0]
        keep = np.bincount(on).argmax() if on.size else np.bincount(lab.ravel())[1:].argmax() + 1
        for piece in range(1, n + 1):
            if piece == keep:
                continue
            cells = lab == piece
            ring = ndimage.binary_dilation(cells) & ~cells
            around = win[ring]
            around = around[(around >= 0) & (around != k)]
            if around.size:
                win[cells] = np.bincount(around).argmax()
    return out


def corner_to_world(info: MapInfo, xy: np.ndarray) -> np.ndarray:
    """World metres of cell-corner coordinates (n, 2) on the map ``info`` describes."""
    xy = np.asarray(xy, dtype=np.float64)
    lx = xy[:, 0] * info.resolution
    ly = (info.height - xy[:, 1]) * info.resolution
    if info.yaw == 0.0:
        return np.stack([info.origin[0] + lx, info.origin[1] + ly], axis=1)
    c, s = math.cos(info.yaw), math.sin(info.yaw)
    return np.stack([info.origin[0] + c * lx - s * ly, info.origin[1] + s * lx + c * ly], axis=1)


def wgs84_transformer(crs: str) -> Any:
    """A pyproj transformer from ``crs`` to WGS84 longitude / latitude; InputError if unknown."""
    from pyproj import Transformer
    from pyproj.exceptions import CRSError

    try:
        return Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    except CRSError:
        raise InputError(f"unknown coordinate reference system {crs!r}") from None


def to_wgs84(transformer: Any, xy: np.ndarray) -> np.ndarray:
    """Longitude / latitude of projected points (n, 2)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    lon, lat = transformer.transform(xy[:, 0], xy[:, 1])
    out = np.stack([np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)], axis=1)
    if not np.isfinite(out).all():
        raise InputError("map coordinates fall outside the area of its coordinate reference system")
    return out


def corridor_geometries(plan: CorridorPlan, grid: Any = None) -> list[Any]:
    """One shapely geometry per corridor (plan order), in map-frame metres, oriented as
    RFC 7946 wants; empty where a corridor has no cells. ``grid``: obstacle cells become holes."""
    import shapely
    from shapely.geometry.polygon import orient

    part = tidy_partition(plan.corridor_partition(), [np.asarray(c.median) for c in plan.corridors])
    if grid is not None:
        if tuple(grid.shape) != part.shape:
            raise InputError(
                f"grid is {grid.width} x {grid.height} cells, the plan's map "
                f"{plan.map.width} x {plan.map.height}"
            )
        part = np.where(grid.obstacles, -1, part)
    out = []
    for k in range(len(plan.corridors)):
        g = cells_polygon(part == k)
        g = shapely.transform(g, lambda xy: corner_to_world(plan.map, xy))
        out.append(_oriented(g, orient))
    return out


def _oriented(g: Any, orient: Any) -> Any:
    import shapely

    if g.is_empty:
        return g
    if g.geom_type == "Polygon":
        return orient(g, sign=1.0)
    return shapely.MultiPolygon([orient(p, sign=1.0) for p in g.geoms])


def plan_to_geojson(plan: CorridorPlan, *, grid: Any = None, frame: str = "map") -> dict[str, Any]:
    """The plan as a GeoJSON FeatureCollection (see the module docstring).

    Features: one ``corridor`` (Polygon / MultiPolygon) and one ``median`` (LineString) per
    corridor, one ``end_region`` (Point) per end region. WGS84 coordinates when the map has a
    CRS, else local metres with a ``frame`` property; ``grid`` cuts obstacle cells out.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors, plan_to_geojson
    >>> from filterplan.maps import CostGrid
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> sorted({f["properties"]["feature"] for f in plan_to_geojson(plan)["features"]})
    ['corridor', 'end_region', 'median']
    """
    import shapely

    geoms = corridor_geometries(plan, grid)
    crs = plan.map.crs
    transformer = wgs84_transformer(crs) if crs else None

    def coords(xy: Any) -> np.ndarray:
        a = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return a if transformer is None else to_wgs84(transformer, a)

    if transformer is not None:
        geoms = [shapely.transform(g, lambda xy: to_wgs84(transformer, xy)) for g in geoms]
        # a projection keeps orientation, but re-orient in case a CRS has flipped axes
        from shapely.geometry.polygon import orient

        geoms = [_oriented(g, orient) for g in geoms]
    where: dict[str, Any] = {} if crs else {"frame": frame}
    feats: list[dict[str, Any]] = []
    for c, g in zip(plan.corridors, geoms, strict=True):
        props = {
            "id": c.id,
            "entry": c.entry,
            "exit": c.exit,
            "cost_s": c.cost,
            "backward_cost_s": c.backward_cost,
            "length_m": c.length,
            "min_width_m": c.min_width,
            "mean_width_m": c.mean_width,
            "bidirectional": c.bidirectional,
            "redundancy": c.redundancy,
            "critical": c.critical,
            "unknown_fraction": c.unknown_fraction,
            **where,
        }
        median = coords(c.median_world).tolist()
        feats.append(_feature({"type": "LineString", "coordinates": median}, props, "median"))
        feats.append(_feature(_geometry(g), props, "corridor"))
    for r in plan.end_regions:
        point = coords(r.world)[0].tolist()
        props = {"id": r.id, "kind": r.kind, **where}
        feats.append(_feature({"type": "Point", "coordinates": point}, props, "end_region"))
    out: dict[str, Any] = {"type": "FeatureCollection", "features": feats}
    # foreign members (RFC 7946 section 6.1): where the coordinates come from
    out["filterplan"] = {"map": plan.map.name, "source_crs": crs, **where}
    return out


def _feature(geometry: dict[str, Any] | None, props: dict[str, Any], kind: str) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": {**props, "feature": kind}}


def _geometry(g: Any) -> dict[str, Any] | None:
    """GeoJSON geometry of a shapely (Multi)Polygon with lists, None (null) when empty."""
    if g.is_empty:
        return None

    def ring(r: Any) -> list[list[float]]:
        return np.asarray(r.coords, dtype=np.float64).tolist()

    def poly(p: Any) -> list[list[list[float]]]:
        return [ring(p.exterior), *(ring(i) for i in p.interiors)]

    if g.geom_type == "Polygon":
        return {"type": "Polygon", "coordinates": poly(g)}
    return {"type": "MultiPolygon", "coordinates": [poly(p) for p in g.geoms]}

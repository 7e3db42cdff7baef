"""GeoJSON as RFC 7946 wants it: valid polygons built from the corridor cells, counter-clockwise
exteriors and clockwise holes, WGS84 when the map has a CRS, local metres with a frame otherwise;
checked on the DFKI, outdoor and MovingAI plans."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import shape

from filterplan.cli import main
from filterplan.corridors.geojson import cells_polygon, plan_to_geojson, tidy_partition
from filterplan.corridors.plan import plan_corridors_full
from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, default_map_path, load_default_map
from filterplan.maps.grid import CostGrid
from filterplan.maps.io import load_map


def _polygons(gj: dict) -> list:
    return [f for f in gj["features"] if f["properties"]["feature"] == "corridor"]


def _check_rfc7946(gj: dict) -> None:
    """Every corridor polygon valid, exteriors counter-clockwise, holes clockwise."""
    for f in _polygons(gj):
        assert f["geometry"] is not None, f["properties"]["id"]
        g = shape(f["geometry"])
        assert g.is_valid, (f["properties"]["id"], shapely.is_valid_reason(g))
        for p in [g] if g.geom_type == "Polygon" else list(g.geoms):
            assert p.exterior.is_ccw
            assert not any(r.is_ccw for r in p.interiors)


def _check_tiling(plan, grid, gj) -> None:
    """The polygons cover exactly the corridors' passable cells, without overlaps."""
    geoms = [shape(f["geometry"]) for f in _polygons(gj)]
    cell_area = grid.resolution**2
    expected = ((plan.corridor_partition() >= 0) & grid.passable).sum() * cell_area
    assert sum(g.area for g in geoms) == pytest.approx(expected, rel=1e-9)
    assert shapely.union_all(geoms).area == pytest.approx(expected, rel=1e-9)


# -- polygons from cells -----------------------------------------------------------------------
def test_cells_polygon_shapes():
    square = cells_polygon(np.ones((3, 3), dtype=bool))
    assert square.geom_type == "Polygon" and square.area == 9 and len(square.exterior.coords) == 5
    ring = np.ones((3, 3), dtype=bool)
    ring[1, 1] = False
    donut = cells_polygon(ring)
    assert donut.is_valid and len(donut.interiors) == 1 and donut.area == 8
    diagonal = cells_polygon(np.eye(2, dtype=bool))
    assert diagonal.is_valid and diagonal.geom_type == "MultiPolygon" and diagonal.area == 2
    # a hole that touches the outside at a corner only
    pinch = np.ones((3, 3), dtype=bool)
    pinch[1, 1] = pinch[2, 2] = False
    assert cells_polygon(pinch).is_valid and cells_polygon(pinch).area == 7
    assert cells_polygon(np.zeros((2, 2), dtype=bool)).is_empty


def test_random_masks_give_valid_exact_polygons():
    rng = np.random.default_rng(13)
    for _ in range(150):
        mask = rng.random((rng.integers(1, 12), rng.integers(1, 12))) < rng.uniform(0.2, 0.9)
        g = cells_polygon(mask)
        assert g.is_valid and g.area == mask.sum()
        # every cell centre is inside and every empty cell's centre outside
        ys, xs = np.mgrid[: mask.shape[0], : mask.shape[1]]
        inside = shapely.contains_xy(g, xs + 0.5, ys + 0.5)
        np.testing.assert_array_equal(inside, mask)


def test_tidy_partition_moves_detached_fragments_to_their_neighbour():
    part = np.array(
        [
            [0, 0, 0, 1, 1],
            [0, 0, 1, 1, 0],  # the 0 at the right touches corridor 1 only
            [0, 0, 1, 1, -1],
        ]
    )
    out = tidy_partition(part, [np.array([[0, 1]]), np.array([[3, 1]])])
    assert out[1, 4] == 1 and (out[part == 1] == 1).all()
    assert (out == 0).sum() == (part == 0).sum() - 1 and out[2, 4] == -1


# -- plans -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def outdoor():
    grid = load_default_map()
    return grid, plan_corridors_full(grid, DEFAULT_START, DEFAULT_GOAL, "10%").plan


def test_outdoor_plan_polygons_valid_ccw_and_tiling(outdoor):
    grid, plan = outdoor
    gj = json.loads(json.dumps(plan_to_geojson(plan, grid=grid), allow_nan=False))
    assert len(_polygons(gj)) == len(plan.corridors) > 3
    _check_rfc7946(gj)
    _check_tiling(plan, grid, gj)
    assert all(shape(f["geometry"]).geom_type == "Polygon" for f in _polygons(gj))
    # local metres: every feature names its frame, and so does the collection
    assert all(f["properties"]["frame"] == "map" for f in gj["features"])
    assert gj["filterplan"] == {"map": plan.map.name, "source_crs": None, "frame": "map"}
    # medians and end regions keep the plan's world coordinates
    c = plan.corridors[0]
    median = next(
        f
        for f in gj["features"]
        if f["properties"]["id"] == c.id and f["properties"]["feature"] == "median"
    )
    assert median["geometry"]["coordinates"] == [list(p) for p in c.median_world]
    # without the grid the polygons are the corridors' cells, obstacles included
    plain = plan_to_geojson(plan, frame="odom")
    _check_rfc7946(plain)
    assert plain["features"][0]["properties"]["frame"] == "odom"
    area = sum(shape(f["geometry"]).area for f in _polygons(plain))
    assert area == pytest.approx((plan.corridor_partition() >= 0).sum() * grid.resolution**2)


def test_obstacles_inside_a_corridor_become_clockwise_holes():
    cost = np.ones((30, 60))
    cost[14:16, 29:31] = np.inf  # a rock in the middle of the only corridor: no route choice
    grid = CostGrid(cost, resolution=0.5)
    plan = plan_corridors_full(grid, (2, 15), (57, 15), "10%").plan
    assert len(plan.corridors) == 1 and plan.corridor_partition()[15, 30] == 0
    gj = plan_to_geojson(plan, grid=grid)
    _check_rfc7946(gj)
    (poly,) = [shape(f["geometry"]) for f in _polygons(gj)]
    assert len(poly.interiors) == 1
    assert shapely.Polygon(poly.interiors[0]).area == pytest.approx(4 * 0.25)
    _check_tiling(plan, grid, gj)
    # without the grid the plan alone keeps the rock inside the corridor
    (plain,) = [shape(f["geometry"]) for f in _polygons(plan_to_geojson(plan))]
    assert not plain.interiors


def test_dfki_plan_polygons(shared_data):
    d = shared_data / "dfki_test_track"
    grid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
    plan = plan_corridors_full(grid, (865, 285), (76, 71), "10%").plan
    gj = plan_to_geojson(plan, grid=grid)
    assert len(_polygons(gj)) == len(plan.corridors) > 10
    _check_rfc7946(gj)
    _check_tiling(plan, grid, gj)


def test_movingai_plan_polygons(shared_data):
    from filterplan.maps.movingai import read_movingai_map

    grid = read_movingai_map(shared_data / "movingai" / "AcrosstheCape.map")
    plan = plan_corridors_full(grid, (666, 737), (10, 5), "3%").plan
    gj = plan_to_geojson(plan, grid=grid)
    _check_rfc7946(gj)
    _check_tiling(plan, grid, gj)


def test_map_with_a_crs_gives_wgs84(outdoor):
    from pyproj import Transformer

    grid, _ = outdoor
    utm = grid.copy(origin=(690000.0, 5330000.0), yaw=0.3, crs="EPSG:32632")
    plan = plan_corridors_full(utm, DEFAULT_START, DEFAULT_GOAL, "10%").plan
    assert (plan.map.crs, plan.map.yaw) == ("EPSG:32632", 0.3)
    gj = plan_to_geojson(plan, grid=utm)
    _check_rfc7946(gj)
    to_wgs84 = Transformer.from_crs("EPSG:32632", "EPSG:4326", always_xy=True)
    r = plan.end_regions[0]
    point = next(f for f in gj["features"] if f["properties"].get("kind") == r.kind)
    assert point["geometry"]["coordinates"] == pytest.approx(list(to_wgs84.transform(*r.world)))
    lon, lat = point["geometry"]["coordinates"]
    assert 11 < lon < 12 and 48 < lat < 48.2  # Bavaria, east of the zone's meridian
    assert "frame" not in point["properties"] and gj["filterplan"]["source_crs"] == "EPSG:32632"
    # every polygon vertex is the projection of a cell corner of the rotated map
    g = shape(_polygons(gj)[0]["geometry"])
    lon, lat = np.asarray(g.exterior.coords).T
    x, y = to_wgs84.transform(lon, lat, direction="INVERSE")
    frac = utm.world_to_cell_coords(np.stack([x, y], axis=1)) + 0.5
    np.testing.assert_allclose(frac, np.round(frac), atol=1e-5)


def test_cli_plan_geojson_cuts_obstacles(tmp_path, capsys):
    out = tmp_path / "plan.geojson"
    args = ["plan", str(default_map_path()), "--resolution", "0.5", "--margin", "10%"]
    args += [
        "--start",
        ",".join(map(str, DEFAULT_START)),
        "--goal",
        ",".join(map(str, DEFAULT_GOAL)),
    ]
    assert main([*args, "--geojson", str(out)]) == 0
    capsys.readouterr()
    gj = json.loads(out.read_text())
    _check_rfc7946(gj)
    grid = load_default_map()
    cells = np.argwhere(grid.obstacles)[:, ::-1]
    world = grid.cell_to_world(cells)
    for f in _polygons(gj):
        g = shape(f["geometry"])
        assert not shapely.contains_xy(g, world[:, 0], world[:, 1]).any()

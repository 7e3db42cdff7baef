"""Georeferenced maps: CostGrid yaw and CRS, ROS map yaw, GeoTIFF georeferencing read and written,
and what ``filterplan info --json`` reports."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import tifffile

from filterplan.cli import main
from filterplan.errors import InputError
from filterplan.maps.classes import load_class_raster, write_class_raster
from filterplan.maps.geotiff import read_georeference
from filterplan.maps.grid import CostGrid
from filterplan.maps.io import load_map
from filterplan.maps.ros import load_ros_map, write_ros_map

TABLE = "# greyscale class max_speed name\n0 0 0 rock\n10 1 1.0 grass\n20 2 0.5 mud\n"


def _raster(h: int = 5, w: int = 7) -> np.ndarray:
    rng = np.random.default_rng(4)
    return rng.choice(np.array([0, 10, 20], dtype=np.uint8), size=(h, w))


def _geotiff(path, img, *, transformation=None, scale=None, tiepoints=None, keys=None):
    tags = []
    if transformation is not None:
        tags.append((34264, "d", 16, tuple(transformation), True))
    if scale is not None:
        tags.append((33550, "d", 3, tuple(scale), True))
    if tiepoints is not None:
        tags.append((33922, "d", len(tiepoints), tuple(tiepoints), True))
    if keys is not None:
        directory = [1, 1, 0, len(keys)] + [v for k, val in keys for v in (k, 0, 1, val)]
        tags.append((34735, "H", len(directory), tuple(directory), True))
    tifffile.imwrite(path, img, photometric="minisblack", extratags=tags)
    (path.parent / f"{path.stem}.classes.txt").write_text(TABLE)
    return path


def _matrix(a, b, d, e, f, h):
    return (a, b, 0.0, d, e, f, 0.0, h, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


UTM32 = [(1024, 1), (1025, 1), (3072, 32632), (3076, 9001)]


# -- CostGrid ----------------------------------------------------------------------------------
def test_yaw_rotates_world_coordinates_about_the_lower_left_corner():
    g = CostGrid(np.ones((4, 6)), resolution=0.5, origin=(10.0, -2.0), yaw=math.pi / 2)
    # the lower-left cell's centre is half a cell right and up of the origin, turned 90 deg
    np.testing.assert_allclose(g.cell_to_world((0, 3)), [10.0 - 0.25, -2.0 + 0.25])
    np.testing.assert_allclose(g.cell_to_world((5, 3)), [10.0 - 0.25, -2.0 + 2.75])
    cells = np.array([[x, y] for y in range(4) for x in range(6)])
    np.testing.assert_array_equal(g.world_to_cell(g.cell_to_world(cells)), cells)
    frac = g.world_to_cell_coords(g.cell_to_world(cells + 0.3))
    np.testing.assert_allclose(frac, cells + 0.3, atol=1e-12)
    # an unrotated grid keeps its exact arithmetic
    h = CostGrid(np.ones((4, 6)), resolution=0.5, origin=(10.0, -2.0))
    assert h.cell_to_world((0, 3)).tolist() == [10.25, -1.75]
    assert h.world_to_cell((10.25, -1.75)).tolist() == [0, 3]


def test_yaw_and_crs_survive_copy_and_show_in_summary():
    g = CostGrid(np.ones((2, 2)), origin=(1.0, 2.0), yaw=0.25, crs="EPSG:32632")
    c = g.copy(cost=np.full((2, 2), 2.0))
    assert (c.yaw, c.crs, c.origin) == (0.25, "EPSG:32632", (1.0, 2.0))
    s = g.summary()
    assert s["origin"] == [1.0, 2.0, 0.25] and s["crs"] == "EPSG:32632"
    assert "yaw=0.25" in repr(g) and "EPSG:32632" in repr(g)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"yaw": float("nan")}, "yaw must be finite"),
        ({"yaw": "north"}, "yaw must be a number"),
        ({"crs": ""}, "crs must be a non-empty string"),
        ({"crs": 32632}, "crs must be a non-empty string"),
        ({"origin": (1.0,)}, "origin must be two numbers"),
        ({"origin": (1.0, float("inf"))}, "origin must be finite"),
    ],
)
def test_bad_georeferencing_arguments(kw, message):
    with pytest.raises(InputError, match=message):
        CostGrid(np.ones((2, 2)), **kw)


# -- ROS map YAML ------------------------------------------------------------------------------
def test_ros_map_yaw_is_read_and_written(tmp_path):
    cost = np.array([[1.0, np.inf, 1.0], [1.0, 1.0, np.inf]])
    g = CostGrid(cost, resolution=0.05, origin=(3.0, -1.5), yaw=-0.7)
    yp, _ = write_ros_map(g, tmp_path / "m.yaml")
    assert "origin: [3.0, -1.5, -0.7]" in yp.read_text()
    h = load_ros_map(yp)
    assert (h.origin, h.yaw, h.resolution) == ((3.0, -1.5), -0.7, 0.05)
    np.testing.assert_allclose(h.cell_to_world((2, 0)), g.cell_to_world((2, 0)))
    np.testing.assert_array_equal(h.obstacles, g.obstacles)


# -- GeoTIFF -----------------------------------------------------------------------------------
def test_dfki_dem_grid_reads_at_quarter_metre_with_rotation_and_crs(shared_data):
    d = shared_data / "dfki_test_track"
    g = load_map(d / "dem-grid105.tif", classes=d / "dem_terrain_classes.txt")
    assert g.resolution == pytest.approx(0.25, rel=1e-12)
    assert math.degrees(g.yaw) == pytest.approx(-27.0, abs=1e-9)
    assert g.crs == "EPSG:32632"
    with tifffile.TiffFile(d / "dem-grid105.tif") as tif:
        raw = tif.pages[0].asarray()
        t = np.array(tif.pages[0].tags["ModelTransformationTag"].value).reshape(4, 4)
    # its rows run up (positive determinant): flipped so that row 0 is the top
    np.testing.assert_array_equal(g.classes, raw[::-1])
    h = g.height
    for col, row in [(0, 0), (79, 0), (0, 339), (41, 200)]:
        model = t[:2, :2] @ [col + 0.5, row + 0.5] + t[:2, 3]
        np.testing.assert_allclose(g.cell_to_world((col, h - 1 - row)), model, atol=1e-9)
        assert g.world_to_cell(model).tolist() == [col, h - 1 - row]


def test_north_up_pixel_scale_and_tiepoint(tmp_path):
    img = _raster()
    p = _geotiff(
        tmp_path / "n.tif",
        img,
        scale=(0.5, 0.5, 0.0),
        tiepoints=(0, 0, 0, 500000.0, 5400000.0, 0),
        keys=UTM32,
    )
    g = load_map(p)
    assert (g.resolution, g.yaw, g.crs) == (0.5, 0.0, "EPSG:32632")
    # the origin is the lower-left corner: five rows of half a metre below the tie point
    assert g.origin == (500000.0, 5400000.0 - 2.5)
    np.testing.assert_array_equal(g.classes, img)  # north up: no flip
    assert g.cell_to_world((0, 0)).tolist() == [500000.25, 5400000.0 - 0.25]
    # --resolution still overrides the file's pixel size; the rest is kept
    r = load_map(p, resolution=2.0)
    assert (r.resolution, r.origin, r.crs) == (2.0, g.origin, "EPSG:32632")


def test_pixel_is_point_shifts_by_half_a_pixel(tmp_path):
    keys = [(1024, 1), (1025, 2), (3072, 32632)]
    p = _geotiff(
        tmp_path / "p.tif",
        _raster(),
        scale=(1, 1, 0),
        tiepoints=(0,) * 3 + (100.0, 50.0, 0),
        keys=keys,
    )
    g = load_map(p)
    # the tie point is the centre of the top-left pixel
    assert g.cell_to_world((0, 0)).tolist() == [100.0, 50.0]


def test_rotated_transformation_rows_down(tmp_path):
    yaw, res = math.radians(30.0), 0.2
    c, s = math.cos(yaw), math.sin(yaw)
    img = _raster()
    m = _matrix(res * c, res * s, 10.0, res * s, -res * c, 20.0)
    g = load_map(_geotiff(tmp_path / "r.tif", img, transformation=m, keys=UTM32))
    assert g.resolution == pytest.approx(res) and g.yaw == pytest.approx(yaw)
    np.testing.assert_array_equal(g.classes, img)
    t = np.array(m).reshape(4, 4)
    np.testing.assert_allclose(g.cell_to_world((3, 2)), t[:2, :2] @ [3.5, 2.5] + t[:2, 3])


def test_geotiff_written_and_read_back(tmp_path):
    for yaw in (0.0, -1.1):
        src = load_class_raster(_geotiff(tmp_path / "a.tif", _raster()), tmp_path / "a.classes.txt")
        g = src.copy(resolution=0.3, origin=(690000.0, 5330000.0), yaw=yaw, crs="EPSG:32632")
        write_class_raster(g, tmp_path / "w.tif")
        h = load_map(tmp_path / "w.tif")
        assert h.resolution == pytest.approx(0.3, rel=1e-12) and h.crs == "EPSG:32632"
        assert h.yaw == pytest.approx(yaw, abs=1e-12)
        np.testing.assert_allclose(h.origin, g.origin, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(h.cost, g.cost)
    # a grid at the defaults is written as a plain TIFF
    write_class_raster(src, tmp_path / "plain.tif")
    assert read_georeference(tmp_path / "plain.tif") is None
    with pytest.raises(InputError, match="only EPSG codes"):
        write_class_raster(src.copy(crs="+proj=utm +zone=32"), tmp_path / "x.tif")


@pytest.mark.parametrize(
    ("tags", "message"),
    [
        ({"transformation": _matrix(0.2, 0.12, 0, 0.0, -0.16, 0)}, "sheared"),
        ({"transformation": _matrix(0.2, 0, 0, 0, -0.3, 0)}, "not square"),
        ({"transformation": _matrix(0, 0, 0, 0, -0.3, 0)}, "degenerate"),
        ({"scale": (1, 1, 0), "tiepoints": (0,) * 6 + (5, 5, 0, 5, -5, 0)}, "ground control"),
        ({"tiepoints": (0,) * 6}, "no ModelPixelScale"),
        ({"scale": (1, 1, 0), "tiepoints": (0,) * 6, "keys": [(1024, 2)]}, "degrees"),
        ({"scale": (1, 1, 0), "tiepoints": (0,) * 6, "keys": [(1024, 3)]}, "geocentric"),
        (
            {"scale": (1, 1, 0), "tiepoints": (0,) * 6, "keys": [(1024, 1), (3076, 9002)]},
            "not metres",
        ),
        (
            {"scale": (1, 1, 0), "tiepoints": (0,) * 6, "keys": [(1024, 1), (3072, 2263)]},
            "not metres",
        ),
        (
            {"scale": (1, 1, 0), "tiepoints": (0,) * 6, "keys": [(1024, 1), (3072, 999)]},
            "unknown",
        ),
    ],
)
def test_unrepresentable_georeferencing_is_refused_in_one_line(tmp_path, tags, message):
    p = _geotiff(tmp_path / "bad.tif", _raster(), **tags)
    with pytest.raises(InputError, match=message) as exc:
        load_map(p)
    assert "\n" not in str(exc.value) and "bad.tif" in str(exc.value)


def test_user_defined_crs_keeps_the_local_metric_frame(tmp_path):
    keys = [(1024, 1), (3072, 32767)]
    p = _geotiff(
        tmp_path / "u.tif", _raster(), scale=(2, 2, 0), tiepoints=(0,) * 3 + (7, 9, 0), keys=keys
    )
    g = load_map(p)
    assert (g.resolution, g.crs, g.origin) == (2.0, None, (7.0, 9.0 - 10.0))


# -- CLI ---------------------------------------------------------------------------------------
def test_info_json_reports_resolution_origin_yaw_and_crs(shared_data, capsys):
    d = shared_data / "dfki_test_track"
    code = main(
        [
            "info",
            str(d / "dem-grid105.tif"),
            "--classes",
            str(d / "dem_terrain_classes.txt"),
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert out["resolution"] == pytest.approx(0.25) and out["crs"] == "EPSG:32632"
    x, y, yaw = out["origin"]
    assert (x, y) == (-9.0, -3.0) and math.degrees(yaw) == pytest.approx(-27.0)
    code = main(
        ["info", str(d / "dem-grid105.tif"), "--classes", str(d / "dem_terrain_classes.txt")]
    )
    text = capsys.readouterr().out
    assert code == 0 and "yaw -27 deg" in text and "EPSG:32632" in text

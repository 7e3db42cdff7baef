"""load_map / save_map dispatch, class-table lookup, overrides and bad paths."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
from PIL import Image

import filterplan.maps as maps
from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.maps.io import find_class_table, load_map, save_map


@pytest.fixture
def dfki(shared_data):
    return shared_data / "dfki_test_track"


def _raster(tmp_path, name="r.png"):
    p = tmp_path / name
    Image.fromarray(np.array([[0, 100], [200, 100]], np.uint8)).save(p)
    return p


TABLE = "0 0 0 obstacle\n100 1 0.5 slow\n200 2 2.0 fast\n"


def test_dfki_tif_finds_terrain_classes(dfki):
    g = load_map(dfki / "terrain.tif", resolution=0.1)
    assert (g.width, g.height, g.resolution) == (1000, 341, 0.1)
    assert int((g.classes == 149).sum()) == 37655
    assert find_class_table(dfki / "terrain-small.tif") == dfki / "terrain_classes.txt"


def test_wrong_sibling_table_is_reported(dfki):
    # dem-grid105.tif sits next to terrain_classes.txt, which is not its table
    with pytest.raises(InputError) as err:
        load_map(dfki / "dem-grid105.tif")
    assert "not in terrain_classes.txt" in str(err.value)
    assert "--classes" in str(err.value)
    g = load_map(dfki / "dem-grid105.tif", classes=dfki / "dem_terrain_classes.txt")
    assert int(g.unknown_mask.sum()) == 11814


def test_table_lookup_order(tmp_path):
    img = _raster(tmp_path)
    with pytest.raises(InputError) as err:
        load_map(img)
    assert "r.png is a class raster and needs a class table: pass --classes" in str(err.value)
    (tmp_path / "terrain_classes.txt").write_text(TABLE.replace("0.5", "0.25"))
    assert load_map(img).cost[0, 1] == 4.0
    (tmp_path / "r_classes.txt").write_text(TABLE.replace("0.5", "0.1"))
    assert load_map(img).cost[0, 1] == pytest.approx(10.0)
    (tmp_path / "r.classes.txt").write_text(TABLE)
    assert load_map(img).cost[0, 1] == 2.0
    other = tmp_path / "other.txt"
    other.write_text(TABLE.replace("2.0", "4.0"))
    assert load_map(img, classes=other).cost[1, 0] == 0.25
    assert load_map(img, classes=maps.read_class_table(other)).cost[1, 0] == 0.25


def test_raster_options(tmp_path):
    img = _raster(tmp_path)
    (tmp_path / "r.classes.txt").write_text(TABLE + "50 9 0 unknown\n")
    g = load_map(img, unknown_cost=5.0, free_cost=None)  # None options are ignored
    assert g.unknown_cost == 5.0
    with pytest.raises(InputError, match="option\\(s\\) free_cost do not apply to .png maps"):
        load_map(img, free_cost=2.0)


def test_ros_and_npy_dispatch(tmp_path):
    g = CostGrid([[1.0, np.inf], [1.0, 1.0]], resolution=0.5, origin=(1.0, 2.0))
    written = save_map(g, tmp_path / "m.yaml")
    assert written == [tmp_path / "m.yaml", tmp_path / "m.pgm"]
    r = load_map(tmp_path / "m.yaml", free_cost=0.5)
    assert r.resolution == 0.5 and r.origin == (1.0, 2.0)
    assert r.cost.tolist() == [[0.5, np.inf], [0.5, 0.5]]
    assert load_map(tmp_path / "m.yaml", resolution=2.0).resolution == 2.0

    assert save_map(g, tmp_path / "m.npy") == [tmp_path / "m.npy"]
    n = load_map(tmp_path / "m.npy", resolution=0.5)
    np.testing.assert_array_equal(n.cost, g.cost)
    assert n.resolution == 0.5
    assert load_map(tmp_path / "m.npy").resolution == 1.0
    with pytest.raises(InputError, match="class table only applies to class rasters"):
        load_map(tmp_path / "m.npy", classes=tmp_path / "t.txt")
    with pytest.raises(
        InputError, match="do not apply to .npy maps \\(options for this format: none"
    ):
        load_map(tmp_path / "m.npy", unknown_cost=2.0)


def test_save_class_raster_round_trip(dfki, tmp_path):
    g = load_map(dfki / "terrain-small.tif", resolution=0.1)
    written = save_map(g, tmp_path / "small.png")
    assert written == [tmp_path / "small.png", tmp_path / "small.classes.txt"]
    h = load_map(tmp_path / "small.png", resolution=0.1)  # table found as small.classes.txt
    np.testing.assert_array_equal(h.classes, g.classes)
    np.testing.assert_array_equal(h.cost, g.cost)


@pytest.mark.parametrize("bad", [0, -0.5, float("nan"), float("inf"), "fine"])
def test_bad_resolution(dfki, bad):
    with pytest.raises(InputError, match="resolution must be"):
        load_map(dfki / "terrain-detail.tif", resolution=bad)


def test_bad_paths(tmp_path):
    with pytest.raises(InputError, match="map file not found"):
        load_map(tmp_path / "missing.png")
    (tmp_path / "d.png").mkdir()
    with pytest.raises(InputError, match="map path is a directory"):
        load_map(tmp_path / "d.png")
    (tmp_path / "x.jpg").write_bytes(b"")
    with pytest.raises(InputError, match="x.jpg: unknown map format '.jpg'; expected one of .map"):
        load_map(tmp_path / "x.jpg")
    with pytest.raises(InputError, match="unknown map format '\\(no suffix\\)'"):
        load_map(tmp_path / "noext")
    with pytest.raises(InputError, match="unknown map format"):
        save_map(CostGrid([[1.0]]), tmp_path / "x.bmp")
    with pytest.raises(InputError, match="directory .* does not exist"):
        save_map(CostGrid([[1.0]]), tmp_path / "nodir" / "x.npy")


@pytest.mark.skipif(os.geteuid() == 0, reason="root can read any file")
def test_unreadable_file(tmp_path):
    p = tmp_path / "m.npy"
    np.save(p, np.ones((2, 2)))
    p.chmod(0)
    try:
        with pytest.raises(InputError, match="map file is not readable"):
            load_map(p)
    finally:
        p.chmod(0o644)


def test_movingai_dispatch(shared_data, tmp_path):
    pytest.importorskip("filterplan.maps.movingai")
    src = shared_data / "movingai" / "rmtst01.map"
    header = src.read_text().splitlines()[:3]
    height = int(header[1].split()[1])
    width = int(header[2].split()[1])
    g = load_map(src, resolution=0.25)
    assert (g.width, g.height) == (width, height)
    assert g.resolution == 0.25
    with pytest.raises(InputError, match="do not apply to .map maps"):
        load_map(src, unknown_cost=2.0)
    shutil.copy(src, tmp_path / "copy.map")
    assert save_map(g, tmp_path / "again.map") == [tmp_path / "again.map"]
    np.testing.assert_array_equal(load_map(tmp_path / "again.map").obstacles, g.obstacles)


def test_package_exports():
    assert maps.load_map is load_map
    assert maps.CostGrid is CostGrid
    assert {"read_movingai_map", "read_scenarios", "load_ros_map", "load_npy"} <= set(maps.__all__)
    with pytest.raises(AttributeError):
        _ = maps.no_such_name

"""Class tables and class rasters: the DFKI test-track files and every bad input."""

from __future__ import annotations

import numpy as np
import pytest
import tifffile
from PIL import Image

from filterplan.errors import InputError
from filterplan.maps.classes import (
    default_unknown_cost,
    load_class_raster,
    read_class_table,
    write_class_raster,
)
from filterplan.maps.grid import ClassTable, CostGrid, TerrainClass


@pytest.fixture
def dfki(shared_data):
    return shared_data / "dfki_test_track"


def _table(tmp_path, text, name="t.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


SIMPLE = "# greyscale class max_speed name\n0 0 0 obstacle\n100 1 0.5 slow ground\n200 2 2.0 road\n"


# -- class tables -------------------------------------------------------------------------------
def test_read_dfki_table(dfki):
    t = read_class_table(dfki / "terrain_classes.txt")
    assert len(t.classes) == 11
    deep = t.by_greyscale(219)
    assert (deep.id, deep.max_speed, deep.name) == (3, 0.2, "deep water")
    assert t.by_greyscale(149).name == "soft ground"
    # class ids need not be unique: id 2 is both wood_flat and hard ground
    assert sorted(c.greyscale for c in t.classes if c.id == 2) == [119, 249]
    assert t.by_greyscale(0).is_obstacle


def test_read_dem_table(dfki):
    t = read_class_table(dfki / "dem_terrain_classes.txt")
    assert [c.greyscale for c in t.classes] == [0, 1, 2, 3, 4, 5, 6, 255]
    assert [c.name for c in t.classes if c.is_unknown] == ["unknown"]
    assert {c.id for c in t.classes if c.greyscale >= 3} == {4}
    assert default_unknown_cost(t) == pytest.approx(100.0)  # slowest passable: hard, 0.01 m/s


def test_table_comments_and_name_spaces(tmp_path):
    t = read_class_table(_table(tmp_path, "\n# c\n  7 1 1.5   very   soft  ground  # note\n\n"))
    assert t.classes == [TerrainClass(greyscale=7, id=1, max_speed=1.5, name="very soft ground")]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0 0 0 obstacle\n1 1 0.5\n", "t.txt line 2: expected 'greyscale class max_speed name'"),
        ("x 1 0.5 grass\n", "t.txt line 1: greyscale value must be an integer, got 'x'"),
        ("-3 1 0.5 grass\n", "t.txt line 1: greyscale value must be >= 0"),
        ("70000 1 0.5 grass\n", "t.txt line 1: greyscale value 70000 is over 65535"),
        ("3 1.5 0.5 grass\n", "t.txt line 1: class id must be an integer"),
        ("3 -1 0.5 grass\n", "t.txt line 1: class id must be >= 0"),
        ("# h\n3 1 -0.5 grass\n", "t.txt line 2: max_speed must be finite and >= 0, got '-0.5'"),
        ("3 1 nan grass\n", "t.txt line 1: max_speed must be finite"),
        ("3 1 fast grass\n", "t.txt line 1: max_speed must be a number, got 'fast'"),
        ("3 1 1 a\n\n3 2 1 b\n", "t.txt line 3: greyscale value 3 is already defined on line 1"),
        ("# only comments\n\n", "t.txt: class table has no classes"),
    ],
)
def test_bad_table(tmp_path, text, expected):
    with pytest.raises(InputError) as err:
        read_class_table(_table(tmp_path, text))
    assert expected in str(err.value)
    assert "\n" not in str(err.value)


def test_table_file_errors(tmp_path):
    with pytest.raises(InputError, match="class table file not found"):
        read_class_table(tmp_path / "nope.txt")
    with pytest.raises(InputError, match="is a directory"):
        read_class_table(tmp_path)
    (tmp_path / "bin.txt").write_bytes(b"\xff\xfe\x00\x81 1 1 x\n")
    with pytest.raises(InputError, match="bin.txt: class table is not a UTF-8 text file"):
        read_class_table(tmp_path / "bin.txt")


# -- DFKI rasters -------------------------------------------------------------------------------
def test_dfki_terrain(dfki):
    g = load_class_raster(dfki / "terrain.tif", dfki / "terrain_classes.txt", resolution=0.1)
    assert (g.width, g.height) == (1000, 341)
    assert g.resolution == 0.1
    assert g.name == "terrain"
    assert int((g.classes == 149).sum()) == 37655
    assert int((g.classes == 119).sum()) == 25666
    assert int(g.obstacles.sum()) == 258619  # greyscale 0 is the only obstacle class
    assert np.all(g.cost[g.classes == 149] == 1.0)  # soft ground 1.0 m/s
    assert np.all(g.cost[g.classes == 79] == pytest.approx(10.0))  # hard terrain 0.1 m/s
    assert g.unknown is None and g.unknown_cost is None
    assert g.class_table is not None and len(g.class_table.classes) == 11
    counts = {c["name"]: c["cells"] for c in g.summary()["classes"]}
    assert counts["deep water"] == 2047 and counts["stairs"] == 900


def test_cost_is_per_metre_not_per_cell(dfki):
    fine = load_class_raster(dfki / "terrain.tif", dfki / "terrain_classes.txt", resolution=0.1)
    default = load_class_raster(dfki / "terrain.tif", dfki / "terrain_classes.txt")
    assert default.resolution == 1.0
    np.testing.assert_array_equal(fine.cost, default.cost)


@pytest.mark.parametrize(
    ("name", "size", "grey", "count"),
    [
        ("terrain-blocked.tif", (1000, 341), 0, 258829),
        ("terrain-small.tif", (500, 171), 149, 9455),
        ("terrain-detail.tif", (138, 65), 149, 2185),  # RGBA, grey and opaque
    ],
)
def test_other_dfki_rasters(dfki, name, size, grey, count):
    g = load_class_raster(dfki / name, dfki / "terrain_classes.txt", resolution=0.1)
    assert (g.width, g.height) == size
    assert int((g.classes == grey).sum()) == count
    assert g.classes.ndim == 2


def test_dfki_dem_with_unknown(dfki):
    g = load_class_raster(dfki / "dem-grid105.tif", dfki / "dem_terrain_classes.txt")
    assert (g.width, g.height) == (80, 340)
    # palette TIFF: the raw indices are the classes
    assert sorted(np.unique(g.classes).tolist()) == [0, 1, 2, 3, 4, 5, 6, 255]
    assert int(g.unknown_mask.sum()) == 11814
    assert g.unknown_cost == pytest.approx(100.0)
    assert np.all(g.cost[g.unknown_mask] == pytest.approx(100.0))
    # greyscales 3, 4, 5 and 255 all map to the obstacle id 4
    assert int(g.obstacles.sum()) == 852 + 850 + 3394 + 836
    assert np.all(g.cost[g.classes == 0] == 2.0)

    g2 = load_class_raster(
        dfki / "dem-grid105.tif", dfki / "dem_terrain_classes.txt", unknown_cost=3.5
    )
    assert g2.unknown_cost == 3.5
    assert np.all(g2.cost[g2.unknown_mask] == 3.5)


def test_missing_greyscale_values_are_listed(dfki, tmp_path):
    lines = (dfki / "terrain_classes.txt").read_text().splitlines()
    table = _table(tmp_path, "\n".join(ln for ln in lines if not ln.startswith(("39 ", "59 "))))
    with pytest.raises(InputError) as err:
        load_class_raster(dfki / "terrain.tif", table)
    msg = str(err.value)
    assert msg.startswith("terrain.tif: 2 greyscale value(s) not in t.txt:")
    assert "39 (900 cells)" in msg and "59 (523 cells)" in msg


def test_many_missing_values_are_cut_short(tmp_path):
    img = tmp_path / "m.png"
    Image.fromarray(np.arange(64, dtype=np.uint8).reshape(8, 8)).save(img)
    with pytest.raises(InputError, match=r"64 greyscale value\(s\) .* and 59 more"):
        load_class_raster(img, _table(tmp_path, "200 1 1 x\n"))


# -- unknown cells -----------------------------------------------------------------------------
def _png(tmp_path, arr, name="r.png"):
    p = tmp_path / name
    Image.fromarray(np.asarray(arr)).save(p)
    return p


def test_unknown_class_with_speed_gives_prior(tmp_path):
    table = _table(tmp_path, SIMPLE + "50 3 0.8 Unknown\n")
    g = load_class_raster(_png(tmp_path, np.array([[0, 50], [100, 200]], np.uint8)), table)
    assert g.unknown_mask.tolist() == [[False, True], [False, False]]
    assert g.unknown_cost == pytest.approx(1 / 0.8)
    assert g.cost.tolist() == [[np.inf, 1.25], [2.0, 0.5]]


def test_unknown_without_speed_gets_slowest_passable(tmp_path):
    table = _table(tmp_path, SIMPLE + "50 3 0 unknown\n")
    g = load_class_raster(_png(tmp_path, np.array([[50, 200]], np.uint8)), table)
    assert g.unknown_cost == pytest.approx(2.0)  # slow ground, 0.5 m/s
    assert g.cost.tolist() == [[2.0, 0.5]]


def test_unknown_without_any_passable_class(tmp_path):
    table = _table(tmp_path, "0 0 0 obstacle\n50 3 0 unknown\n")
    img = _png(tmp_path, np.array([[50, 0]], np.uint8))
    with pytest.raises(InputError, match="cannot choose a cost for unknown cells"):
        load_class_raster(img, table)
    assert load_class_raster(img, table, unknown_cost=4.0).cost.tolist() == [[4.0, np.inf]]


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "2", True])
def test_bad_unknown_cost(tmp_path, bad):
    img = _png(tmp_path, np.array([[0]], np.uint8))
    with pytest.raises(InputError, match="unknown_cost must be a finite number > 0"):
        load_class_raster(img, _table(tmp_path, SIMPLE), unknown_cost=bad)


# -- image kinds --------------------------------------------------------------------------------
def test_grey_rgb_accepted_colour_refused(tmp_path):
    table = _table(tmp_path, SIMPLE)
    grey = np.array([[0, 100], [200, 100]], np.uint8)
    g = load_class_raster(_png(tmp_path, np.stack([grey] * 3, axis=-1)), table)
    assert g.classes.tolist() == grey.tolist()
    colour = np.stack([grey] * 3, axis=-1)
    colour[1, 0] = (200, 10, 200)
    with pytest.raises(InputError) as err:
        load_class_raster(_png(tmp_path, colour, "c.png"), table)
    assert "c.png: colour image (1 pixel(s)" in str(err.value)
    assert "cell (0, 1) = (200, 10, 200)" in str(err.value)


def test_transparency_refused(tmp_path):
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 3] = 255
    rgba[0, 1, 3] = 0
    with pytest.raises(InputError, match=r"1 transparent pixel\(s\)"):
        load_class_raster(_png(tmp_path, rgba), _table(tmp_path, SIMPLE))


def test_sixteen_bit_png_and_tiff(tmp_path):
    table = _table(tmp_path, "1000 1 1 a\n40000 2 0.5 b\n")
    arr = np.array([[1000, 40000, 40000]], np.uint16)
    png = tmp_path / "w.png"
    Image.fromarray(arr).save(png)
    tif = tmp_path / "w.tif"
    tifffile.imwrite(tif, arr)
    for p in (png, tif):
        g = load_class_raster(p, table)
        assert g.classes.tolist() == [[1000, 40000, 40000]]
        assert g.cost.tolist() == [[1.0, 2.0, 2.0]]


def test_palette_png_gives_indices(tmp_path):
    img = Image.fromarray(np.array([[0, 1], [2, 1]], np.uint8)).convert("P")
    img.putdata([0, 1, 2, 1])
    img.putpalette([255, 0, 0, 0, 255, 0, 0, 0, 255])
    p = tmp_path / "pal.png"
    img.save(p)
    assert Image.open(p).mode == "P"
    g = load_class_raster(p, _table(tmp_path, "0 0 0 wall\n1 1 1 a\n2 2 2 b\n"))
    assert g.classes.tolist() == [[0, 1], [2, 1]]


def test_float_tiff(tmp_path):
    table = _table(tmp_path, SIMPLE)
    ok = tmp_path / "ok.tif"
    tifffile.imwrite(ok, np.array([[0.0, 100.0]], np.float32))
    assert load_class_raster(ok, table).classes.tolist() == [[0, 100]]
    bad = tmp_path / "bad.tif"
    tifffile.imwrite(bad, np.array([[0.0, 100.5]], np.float32))
    with pytest.raises(InputError, match="bad.tif: class raster has non-integer pixel values"):
        load_class_raster(bad, table)


def test_unreadable_images(tmp_path):
    table = _table(tmp_path, SIMPLE)
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    with pytest.raises(InputError, match="junk.png: cannot read image"):
        load_class_raster(tmp_path / "junk.png", table)
    (tmp_path / "junk.tif").write_bytes(b"II*\x00garbage")
    with pytest.raises(InputError, match="junk.tif: TIFF file has no image"):
        load_class_raster(tmp_path / "junk.tif", table)
    (tmp_path / "bad.tif").write_bytes(b"MM\x00\x2bgarbage")
    with pytest.raises(InputError, match="bad.tif: cannot read TIFF image"):
        load_class_raster(tmp_path / "bad.tif", table)
    good = _png(tmp_path, np.zeros((50, 50), np.uint8), "cut.png")
    data = good.read_bytes()
    good.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="cut.png: cannot read image"):
        load_class_raster(good, table)
    with pytest.raises(InputError, match="image file not found"):
        load_class_raster(tmp_path / "none.png", table)


def test_max_cells(dfki):
    with pytest.raises(
        InputError, match="terrain.tif: map has 341000 cells, over the limit of 1000"
    ):
        load_class_raster(dfki / "terrain.tif", dfki / "terrain_classes.txt", max_cells=1000)


# -- writing ------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".png", ".tif", ".pgm"])
def test_write_dfki_round_trip(dfki, tmp_path, suffix):
    g = load_class_raster(dfki / "dem-grid105.tif", dfki / "dem_terrain_classes.txt")
    raster, table = write_class_raster(g, tmp_path / f"out{suffix}")
    assert table == tmp_path / "out.classes.txt"
    assert read_class_table(table) == g.class_table
    h = load_class_raster(raster, table)
    np.testing.assert_array_equal(h.classes, g.classes)
    np.testing.assert_array_equal(h.cost, g.cost)
    np.testing.assert_array_equal(h.unknown_mask, g.unknown_mask)


def test_write_grid_without_classes(tmp_path):
    cost = np.array([[1.0, 2.5, np.inf], [0.3, 1.0, 7.0]])
    g = CostGrid(cost, unknown=[[False, False, False], [False, False, True]], unknown_cost=7.0)
    raster, table = write_class_raster(g, tmp_path / "g.png", table_path=tmp_path / "tab.txt")
    t = read_class_table(table)
    assert t.by_greyscale(0).name == "obstacle" and t.by_greyscale(1).name == "unknown"
    h = load_class_raster(raster, t)
    np.testing.assert_allclose(h.cost, cost, rtol=1e-12)
    assert h.unknown_mask.tolist() == g.unknown.tolist()
    assert h.unknown_cost == pytest.approx(7.0)


def test_write_many_costs_uses_16_bit(tmp_path):
    cost = np.linspace(1.0, 5.0, 600).reshape(20, 30)
    raster, table = write_class_raster(CostGrid(cost), tmp_path / "many.png")
    assert Image.open(raster).mode.startswith("I")
    np.testing.assert_allclose(load_class_raster(raster, table).cost, cost, rtol=1e-12)


def test_write_after_cost_change_does_not_keep_stale_table(tmp_path):
    table = ClassTable(
        classes=[
            TerrainClass(greyscale=0, id=0, max_speed=0, name="wall"),
            TerrainClass(greyscale=9, id=1, max_speed=1.0, name="floor"),
        ]
    )
    g = CostGrid([[1.0, np.inf]], classes=np.array([[9, 0]], np.uint8), class_table=table)
    changed = g.copy(cost=[[3.0, np.inf]])
    raster, tab = write_class_raster(changed, tmp_path / "c.png")
    assert load_class_raster(raster, tab).cost.tolist() == [[3.0, np.inf]]
    raster, tab = write_class_raster(g, tmp_path / "same.png")
    assert read_class_table(tab) == table


def test_write_bad_suffix(tmp_path):
    with pytest.raises(InputError, match="x.jpg: class rasters are written as"):
        write_class_raster(CostGrid([[1.0]]), tmp_path / "x.jpg")

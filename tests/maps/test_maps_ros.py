"""ROS map_server maps: hand-made PGM/PNG + YAML files, a map made from the DFKI raster."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from filterplan.errors import InputError
from filterplan.maps.classes import load_class_raster
from filterplan.maps.grid import CostGrid
from filterplan.maps.ros import load_ros_map, occupancy_from_image, write_ros_map

YAML = """image: {image}
resolution: {resolution}
origin: {origin}
negate: {negate}
occupied_thresh: 0.65
free_thresh: 0.196
"""


def _map(tmp_path, pixels, *, name="m", image=None, mode=None, negate=0, extra="", **kw):
    """Write ``pixels`` as an image and a YAML next to it; return the YAML path."""
    image = image or f"{name}.pgm"
    ip = tmp_path / image
    ip.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(ip)
    text = YAML.format(
        image=image,
        resolution=kw.get("resolution", 0.05),
        origin=kw.get("origin", "[-1.0, 2.0, 0.0]"),
        negate=negate,
    )
    if mode is not None:
        text += f"mode: {mode}\n"
    yp = tmp_path / f"{name}.yaml"
    yp.write_text(text + extra)
    return yp


# 254 free, 0 occupied, 205 unknown (map_saver's values); 100 -> p = 0.608, unknown.
PIXELS = np.array([[254, 0, 205], [100, 254, 230]], dtype=np.uint8)


def test_trinary(tmp_path):
    g = load_ros_map(_map(tmp_path, PIXELS))
    assert (g.width, g.height) == (3, 2)
    assert g.resolution == 0.05
    assert g.origin == (-1.0, 2.0)
    assert g.obstacles.tolist() == [[False, True, False], [False, False, False]]
    assert g.unknown_mask.tolist() == [[False, False, True], [True, False, False]]
    assert g.cost.tolist() == [[1.0, np.inf, 2.0], [2.0, 1.0, 1.0]]  # 230: p = 0.098 < 0.196
    assert g.unknown_cost == 2.0
    assert g.name == "m"


def test_origin_is_lower_left_corner(tmp_path):
    g = load_ros_map(_map(tmp_path, PIXELS))
    # image row 1 is the bottom row: its first cell's centre is half a cell from the origin
    np.testing.assert_allclose(g.cell_to_world((0, 1)), (-1.0 + 0.025, 2.0 + 0.025))
    np.testing.assert_allclose(g.cell_to_world((2, 0)), (-1.0 + 0.125, 2.0 + 0.075))


def test_negate(tmp_path):
    g = load_ros_map(_map(tmp_path, 255 - PIXELS, negate=1))
    assert g.obstacles.tolist() == [[False, True, False], [False, False, False]]
    assert g.unknown_mask.tolist() == [[False, False, True], [True, False, False]]
    yp = _map(tmp_path, 255 - PIXELS, name="b", extra="").read_text()
    (tmp_path / "b.yaml").write_text(yp.replace("negate: 0", "negate: true"))
    assert load_ros_map(tmp_path / "b.yaml").obstacles[0, 1]


def test_costs_and_priors(tmp_path):
    g = load_ros_map(_map(tmp_path, PIXELS), free_cost=0.5, unknown_cost=4.0)
    assert g.cost.tolist() == [[0.5, np.inf, 4.0], [4.0, 0.5, 0.5]]
    assert load_ros_map(_map(tmp_path, PIXELS), free_cost=0.5).unknown_cost == 1.0


def test_scale_mode(tmp_path):
    # 128: p = 127/255 = 0.498, occupancy rint((0.498 - 0.196) / (0.65 - 0.196) * 100) = 67
    g = load_ros_map(_map(tmp_path, [[254, 128, 0]], mode="scale"))
    assert g.cost[0, 0] == 1.0
    assert g.cost[0, 1] == pytest.approx(1.0 + 9.0 * 0.67)
    assert g.cost[0, 2] == np.inf
    assert not g.unknown_mask.any()
    g = load_ros_map(_map(tmp_path, [[254, 128]], mode="scale"), max_cost=3.0)
    assert g.cost[0, 1] == pytest.approx(1.0 + 2.0 * 0.67)


def test_scale_mode_transparent_is_unknown(tmp_path):
    la = np.array([[[254, 255], [128, 0], [0, 255]]], dtype=np.uint8)
    Image.fromarray(la).save(tmp_path / "a.png")
    yp = tmp_path / "a.yaml"
    yp.write_text(YAML.format(image="a.png", resolution=1, origin="[0, 0, 0]", negate=0))
    yp.write_text(yp.read_text() + "mode: scale\n")
    g = load_ros_map(yp)
    assert g.unknown_mask.tolist() == [[False, True, False]]
    assert g.obstacles.tolist() == [[False, False, True]]


def test_trinary_averages_alpha_in():
    # map_server quirk: in trinary mode alpha is averaged with R, G, B
    rgba = np.array([[[254, 254, 254, 255], [254, 254, 254, 0]]], dtype=np.uint8)
    occ = occupancy_from_image(rgba, mode="trinary", free_thresh=0.196, occupied_thresh=0.65)
    assert occ.tolist() == [[0, -1]]  # (3 * 254 + 0) / 4 = 190.5 -> p = 0.25


def test_raw_mode(tmp_path):
    g = load_ros_map(_map(tmp_path, [[0, 50, 100, 150, 255]], mode="raw"))
    assert g.cost[0, 0] == 1.0
    assert g.cost[0, 1] == pytest.approx(1.0 + 9.0 * 0.5)
    assert g.cost[0, 2] == np.inf
    assert g.unknown_mask.tolist() == [[False, False, False, True, True]]


def test_rgb_image(tmp_path):
    rgb = np.zeros((1, 2, 3), dtype=np.uint8)
    rgb[0, 0] = (254, 254, 254)
    rgb[0, 1] = (255, 0, 0)  # mean 85: p = 0.667 -> occupied
    Image.fromarray(rgb).save(tmp_path / "c.png")
    yp = tmp_path / "c.yaml"
    yp.write_text(YAML.format(image="c.png", resolution=1, origin="[0, 0, 0]", negate=0))
    assert load_ros_map(yp).obstacles.tolist() == [[False, True]]


def test_image_paths(tmp_path):
    yp = _map(tmp_path, PIXELS, image="maps/sub.pgm")
    assert load_ros_map(yp).shape == (2, 3)
    absolute = tmp_path / "elsewhere.yaml"
    absolute.write_text(yp.read_text().replace("maps/sub.pgm", str(tmp_path / "maps/sub.pgm")))
    assert load_ros_map(absolute).shape == (2, 3)


def test_write_round_trip(tmp_path):
    cost = np.array([[1.0, np.inf, 3.0], [0.5, 2.0, np.inf]])
    unknown = np.array([[False, False, True], [False, False, False]])
    g = CostGrid(cost, unknown=unknown, unknown_cost=3.0, resolution=0.25, origin=(4.5, -2.0))
    yp, ip = write_ros_map(g, tmp_path / "out.yaml")
    assert ip == tmp_path / "out.pgm"
    assert np.array(Image.open(ip)).tolist() == [[254, 0, 205], [254, 254, 0]]
    h = load_ros_map(yp)
    assert h.resolution == 0.25 and h.origin == (4.5, -2.0)
    assert h.obstacles.tolist() == g.obstacles.tolist()
    assert h.unknown_mask.tolist() == unknown.tolist()
    with pytest.raises(InputError, match="written as .yaml"):
        write_ros_map(g, tmp_path / "out.pgm")


def test_ros_map_made_from_dfki_raster(shared_data, tmp_path):
    dfki = shared_data / "dfki_test_track"
    terrain = load_class_raster(dfki / "terrain.tif", dfki / "terrain_classes.txt", resolution=0.1)
    # A map as a ROS user would draw it: obstacles black, water unknown grey, the rest white.
    img = np.full(terrain.shape, 254, dtype=np.uint8)
    img[np.isin(terrain.classes, (209, 219))] = 205
    img[terrain.obstacles] = 0
    Image.fromarray(img).save(tmp_path / "track.pgm")
    (tmp_path / "track.yaml").write_text(
        "image: track.pgm\nresolution: 0.1\norigin: [10.0, -3.5, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    g = load_ros_map(tmp_path / "track.yaml")
    assert (g.width, g.height) == (1000, 341)
    assert int(g.obstacles.sum()) == 258619
    assert int(g.unknown_mask.sum()) == 2880 + 2047
    np.testing.assert_array_equal(g.obstacles, terrain.obstacles)
    # and through the writer: obstacles and passable cells survive
    yp, _ = write_ros_map(terrain, tmp_path / "w.yaml")
    h = load_ros_map(yp)
    np.testing.assert_array_equal(h.obstacles, terrain.obstacles)
    assert h.resolution == 0.1 and not h.unknown_mask.any()


# -- bad input ---------------------------------------------------------------------------------
GOOD = {
    "image": "m.pgm",
    "resolution": "0.05",
    "origin": "[0.0, 0.0, 0.0]",
    "negate": "0",
    "occupied_thresh": "0.65",
    "free_thresh": "0.196",
}


def _yaml(tmp_path, **changes):
    Image.fromarray(PIXELS).save(tmp_path / "m.pgm")
    keys = {**GOOD, **changes}
    text = "".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None)
    yp = tmp_path / "bad.yaml"
    yp.write_text(text)
    return yp


@pytest.mark.parametrize("key", sorted(GOOD))
def test_missing_key(tmp_path, key):
    with pytest.raises(InputError, match=f"bad.yaml: missing key\\(s\\) '{key}'"):
        load_ros_map(_yaml(tmp_path, **{key: None}))


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"resolution": "-0.1"}, "key 'resolution' must be a number > 0"),
        ({"resolution": "0"}, "key 'resolution' must be a number > 0"),
        ({"resolution": "fine"}, "key 'resolution' must be a number > 0"),
        ({"resolution": ".nan"}, "key 'resolution' must be a number > 0"),
        ({"origin": "[1.0, 2.0]"}, "key 'origin' must be a list [x, y, yaw]"),
        ({"origin": "[1.0, a, 0]"}, "key 'origin' must be a list of three numbers"),
        ({"origin": "[0.0, 0.0, .inf]"}, "key 'origin' must be a list of three numbers"),
        ({"negate": "2"}, "key 'negate' must be 0 or 1, got 2"),
        ({"negate": "maybe"}, "key 'negate' must be 0 or 1"),
        ({"occupied_thresh": "1.5"}, "key 'occupied_thresh' must be a number in [0, 1]"),
        ({"free_thresh": "-0.1"}, "key 'free_thresh' must be a number in [0, 1]"),
        ({"free_thresh": "0.7"}, "free_thresh (0.7) must be below occupied_thresh (0.65)"),
        ({"mode": "ternary"}, "key 'mode' must be one of trinary, scale, raw, got 'ternary'"),
        ({"image": "''"}, "key 'image' must be an image file name"),
        ({"image": "nothere.pgm"}, "key 'image': file "),
        ({"image": "bad.yaml"}, "key 'image': 'bad.yaml' is not a map image file"),
        ({"image": "m.pgm/.."}, "key 'image': 'm.pgm/..' is not a map image file"),
    ],
)
def test_bad_values(tmp_path, changes, expected):
    with pytest.raises(InputError) as err:
        load_ros_map(_yaml(tmp_path, **changes))
    assert expected in str(err.value)
    assert str(err.value).startswith("bad.yaml")


def test_bad_yaml_files(tmp_path):
    yp = tmp_path / "s.yaml"
    yp.write_text("image: m.pgm\nresolution: [0.05\n")
    with pytest.raises(InputError, match=r"s.yaml line \d+: not valid YAML"):
        load_ros_map(yp)
    yp.write_text("- just\n- a list\n")
    with pytest.raises(InputError, match="s.yaml: expected a YAML mapping"):
        load_ros_map(yp)
    yp.write_text("")
    with pytest.raises(InputError, match="s.yaml: expected a YAML mapping"):
        load_ros_map(yp)
    with pytest.raises(InputError, match="ROS map YAML file not found"):
        load_ros_map(tmp_path / "none.yaml")


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        ({"free_cost": 0}, "free_cost must be a finite number > 0"),
        ({"unknown_cost": float("inf")}, "unknown_cost must be a finite number > 0"),
        ({"max_cost": 0.5}, "max_cost (0.5) must be >= free_cost (1.0)"),
    ],
)
def test_bad_cost_parameters(tmp_path, kw, expected):
    with pytest.raises(InputError) as err:
        load_ros_map(_yaml(tmp_path), **kw)
    assert expected in str(err.value)


def test_max_cells(tmp_path):
    with pytest.raises(InputError, match="m.pgm: map has 6 cells, over the limit of 5"):
        load_ros_map(_yaml(tmp_path), max_cells=5)

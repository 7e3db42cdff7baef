"""The generated outdoor terrain and the committed default map."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from skimage.graph import MCP_Geometric

from filterplan.errors import InputError
from filterplan.maps import generate as gen
from filterplan.maps.classes import read_class_table
from filterplan.maps.io import load_map


@pytest.fixture(scope="module")
def committed():
    return gen.load_default_map()


def test_regenerating_gives_the_committed_files(tmp_path):
    written = gen.write_outdoor_domain(tmp_path)
    assert [p.name for p in written] == ["outdoor.png", "outdoor_classes.txt", "README.md"]
    here = gen.default_map_path().parent
    np.testing.assert_array_equal(
        np.array(Image.open(tmp_path / "outdoor.png")), np.array(Image.open(here / "outdoor.png"))
    )
    for name in ("outdoor_classes.txt", "README.md"):
        assert (tmp_path / name).read_text() == (here / name).read_text(), name


def test_cli_entry_point(tmp_path, capsys):
    assert gen.main(["--out", str(tmp_path / "o"), "--width", "120", "--height", "90"]) == 0
    assert "outdoor.png" in capsys.readouterr().out
    g = load_map(tmp_path / "o" / "outdoor.png")
    assert (g.width, g.height) == (120, 90)
    assert "--width 120 --height 90" in (tmp_path / "o" / "README.md").read_text()
    assert gen.main(["--out", str(tmp_path / "p"), "--width", "10"]) == 2


def test_load_map_finds_the_table(committed):
    g = load_map(gen.default_map_path())  # sibling outdoor_classes.txt
    assert g.class_table == gen.OUTDOOR_CLASSES
    assert g.resolution == 1.0  # images carry no resolution
    assert committed.resolution == gen.DEFAULT_RESOLUTION == 0.5
    assert (committed.width, committed.height) == (400, 300)
    np.testing.assert_array_equal(g.cost, committed.cost)
    table = read_class_table(gen.default_map_path().with_name("outdoor_classes.txt"))
    assert table == gen.OUTDOOR_CLASSES


def test_classes_distinct_and_all_present(committed):
    greys = [c.greyscale for c in gen.OUTDOOR_CLASSES.classes]
    assert len(set(greys)) == len(greys) == 9
    counts = {c["name"]: c["cells"] for c in committed.summary()["classes"]}
    assert all(n > 0 for n in counts.values()), counts
    assert counts["grass"] > 0.4 * committed.cost.size
    assert counts["water"] > 4000  # the lake
    assert {c.name for c in gen.OUTDOOR_CLASSES.classes if c.is_obstacle} == {
        "water",
        "rock",
        "building",
    }


def test_deterministic_per_seed():
    a = gen.generate_terrain(160, 120, seed=3)
    b = gen.generate_terrain(160, 120, seed=3)
    c = gen.generate_terrain(160, 120, seed=4)
    np.testing.assert_array_equal(a.classes, b.classes)
    assert (a.classes != c.classes).sum() > 1000


def test_bad_sizes():
    with pytest.raises(InputError, match="at least 60 x 60"):
        gen.generate_terrain(40, 300)
    with pytest.raises(InputError, match="must be integers"):
        gen.generate_terrain(400.5, 300)


def _travel_time(cost, start, goal, resolution):
    mcp = MCP_Geometric(cost, fully_connected=True)
    times, _ = mcp.find_costs([(start[1], start[0])])
    return times[goal[1], goal[0]] * resolution


def test_several_near_equal_routes(committed):
    """Routes through different ridge gaps and round either side of the lake take about the
    same time: the map is worth planning corridors on."""
    start, goal = gen.DEFAULT_START, gen.DEFAULT_GOAL
    assert committed.is_passable(start) and committed.is_passable(goal)
    best = _travel_time(committed.cost, start, goal, committed.resolution)
    assert np.isfinite(best)
    straight = np.hypot(goal[0] - start[0], goal[1] - start[1]) * committed.resolution
    assert best > straight  # terrain and obstacles matter

    s, along, across, _, _ = gen._frame(committed.width, committed.height)
    ridge_band = np.abs(along - gen._RIDGE_AT * s) < (gen._RIDGE_HALF + 12) * s
    times = {}
    for gap in gen._GAPS:
        for side in ("north-west", "south-east"):
            cost = committed.cost.copy()
            cost[ridge_band & (np.abs(across - gap * s) > (gen._GAP_HALF + 10) * s)] = np.inf
            # close the other way round the lake
            cost[(np.abs(along) < 2) & ((across > 0) if side == "north-west" else (across < 0))] = (
                np.inf
            )
            times[(gap, side)] = _travel_time(cost, start, goal, committed.resolution)
    fastest = min(times.values())
    assert fastest == pytest.approx(best, rel=0.05)
    near = [k for k, t in times.items() if t <= 1.10 * fastest]
    assert len(near) >= 3, times
    assert len({gap for gap, _ in near}) >= 2  # through different gaps
    assert len({side for _, side in near}) == 2  # and round both sides of the lake

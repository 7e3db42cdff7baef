"""Scenario files: the shipped scenarios, their uncertain corridors, and one-line errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from filterplan.errors import InputError
from filterplan.files import locate_data_path
from filterplan.maps.io import load_map
from filterplan.missions.scenario import (
    CROSSROADS_CLASSES,
    Scenario,
    corridor_cells,
    crossroads_raster,
    load_scenario,
    uncertain_corridors,
)

SCENARIOS = Path(__file__).resolve().parents[2] / "domains" / "scenarios"


@pytest.fixture(scope="module")
def crossroads():
    sc = load_scenario(SCENARIOS / "crossroads.yaml")
    return sc, sc.plan()


def _files(sc: Scenario) -> tuple[Path, Path | None]:
    """The scenario's map and class table, found as the scenario finds them (``data:`` paths
    in the external data folder)."""
    here = sc.base_dir / "scenario.yaml"
    classes = None if sc.classes is None else locate_data_path(sc.classes, here)
    return locate_data_path(sc.map, here), classes


def _check_uncertain_cells(sc: Scenario) -> None:
    grid = sc.load_grid()
    map_file, classes = _files(sc)
    raw = load_map(map_file, classes=classes, resolution=sc.resolution)
    for region in sc.uncertain:
        x0, y0, x1, y1 = region.rect
        assert grid.unknown_mask[y0:y1, x0:x1].all()
    # the uncertain cells keep the map's costs: only the unknown mask changes
    np.testing.assert_array_equal(grid.cost, raw.cost)
    outside = np.ones(grid.shape, dtype=bool)
    for region in sc.uncertain:
        outside &= ~region.mask(grid.shape)
    np.testing.assert_array_equal(grid.unknown_mask[outside], raw.unknown_mask[outside])


def test_crossroads_map_is_the_generated_one():
    from PIL import Image

    committed = np.asarray(Image.open(SCENARIOS / "crossroads.png"))
    np.testing.assert_array_equal(committed, crossroads_raster())
    assert (SCENARIOS / "crossroads_classes.txt").read_text() == CROSSROADS_CLASSES


def test_crossroads_two_routes_one_uncertain(crossroads):
    sc, result = crossroads
    plan = result.plan
    assert sc.name == "crossroads" and sc.rover_name == "rover" and list(sc.uavs) == ["uav"]
    _check_uncertain_cells(sc)
    seqs = list(plan.sequences())
    assert len(seqs) == 2
    unc = uncertain_corridors(sc, result)
    assert unc["north-channel"], "the uncertain region must meet a corridor"
    hit = [s for s in seqs if set(s.corridors) & set(unc["north-channel"])]
    free = [s for s in seqs if not set(s.corridors) & set(unc["north-channel"])]
    assert len(hit) == 1 and len(free) == 1
    # the uncertain route is the shorter one, and the two are within 20 % of each other
    assert hit[0].cost < free[0].cost < 1.2 * hit[0].cost
    # each sequence costs what the grid says: the optimum, and the optimum with the north
    # channel closed (an independent Dijkstra)
    from filterplan import CostGrid
    from filterplan.navigation import shortest_path

    grid = sc.load_grid()
    start, goal = sc.rover.start, sc.goal.at
    closed = np.where(sc.region["north-channel"].mask(grid.shape), np.inf, grid.cost)
    south = shortest_path(CostGrid(closed, resolution=grid.resolution), start, goal).cost
    tol = 2 * len(free[0].corridors) / plan.cost_scale
    assert hit[0].cost == pytest.approx(shortest_path(grid, start, goal).cost, abs=tol)
    assert free[0].cost == pytest.approx(south, abs=tol)
    # the region lies in the northern channel: every uncertain corridor passes north of the rock
    for cid in unc["north-channel"]:
        assert min(y for _, y in plan.corridor[cid].median) < 20


def test_corridor_cells_from_a_plan_alone(crossroads):
    sc, result = crossroads
    plan = result.plan
    cells = corridor_cells(plan)
    assert cells.shape == (plan.map.height, plan.map.width)
    np.testing.assert_array_equal(cells >= 0, plan.region_mask())
    for k, c in enumerate(plan.corridors):
        x, y = c.median[len(c.median) // 2]
        assert cells[y, x] == k
    assert uncertain_corridors(sc, plan) == uncertain_corridors(sc, result)


def test_outdoor_scenario_patch_on_the_best_route():
    """The patch lies on the best route; blocked, the plan keeps a way round inside its
    corridors (the update operator), and that route is the grid optimum with the patch blocked."""
    from filterplan.navigation import shortest_path

    sc = load_scenario(SCENARIOS / "outdoor.yaml")
    assert sc.map_path == (SCENARIOS.parent / "outdoor" / "outdoor.png").resolve()
    assert sc.rover.start == (20, 279) and sc.goal.at == (379, 20)
    _check_uncertain_cells(sc)
    result = sc.plan()
    plan, grid = result.plan, sc.load_grid()
    assert uncertain_corridors(sc, result)["east-patch"]
    patch = sc.region["east-patch"].mask(grid.shape)
    cells = np.asarray(plan.route(plan.best(), grid).cells)
    assert patch[cells[:, 1], cells[:, 0]].any()
    closed = grid.copy(cost=np.where(patch, np.inf, grid.cost))
    updated = plan.update(patch, grid)
    assert updated.num_sequences >= 1 and updated.bound == plan.bound
    way_round = updated.route(updated.best(), closed)
    assert way_round.cost == pytest.approx(shortest_path(closed, sc.rover.start, sc.goal.at).cost)
    assert not patch[tuple(np.asarray(way_round.cells)[:, ::-1].T)].any()


def test_dfki_scenario_blocked_cells_inside_the_rect(shared_data):
    sc = load_scenario(SCENARIOS / "dfki.yaml")
    track = shared_data / "dfki_test_track"
    # a data: path, in the external data folder: found from an installed wheel too
    assert sc.map == "data:dfki_test_track/terrain.tif"
    assert _files(sc) == (track / "terrain.tif", track / "terrain_classes.txt")
    _check_uncertain_cells(sc)
    free = load_map(track / "terrain.tif", resolution=0.1)
    blocked = load_map(track / "terrain-blocked.tif", resolution=0.1)
    changed = free.classes != blocked.classes
    assert changed.sum() > 100
    rect = sc.region["bottom-lane"].mask(free.shape)
    assert not (changed & ~rect).any(), "terrain-blocked.tif blocks cells outside the rect"
    assert np.isinf(blocked.cost[changed]).all()
    result = sc.plan()
    unc = uncertain_corridors(sc, result)["bottom-lane"]
    assert unc
    best = result.plan.best()
    assert best is not None and set(best.corridors) & set(unc)


# -- bad input -------------------------------------------------------------------------------
def _write(tmp_path: Path, data: object, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


def _base() -> dict:
    return {
        "name": "t",
        "map": str(SCENARIOS / "crossroads.png"),
        "classes": str(SCENARIOS / "crossroads_classes.txt"),
        "resolution": 0.5,
        "margin": "20%",
        "robots": {
            "rover": {"kind": "rover", "start": [8, 50]},
            "uav": {"kind": "uav", "start": [8, 50], "speed": 10.0},
        },
        "goal": {"robot": "rover", "at": [151, 50]},
        "uncertain": [{"name": "north", "rect": [70, 8, 90, 20], "p_blocked": 0.3}],
    }


def test_a_valid_file_with_defaults(tmp_path):
    data = _base()
    del data["margin"], data["uncertain"][0]["p_blocked"]
    sc = load_scenario(_write(tmp_path, data))
    assert sc.margin == "10%"
    assert sc.uncertain[0].p_blocked == 0.5
    assert sc.rover.sensing_range == 2.0
    assert sc.uavs["uav"].survey_time == 5.0
    assert sc.flight_time("uav", "north") == pytest.approx(
        np.hypot(79.5 - 8, 13.5 - 50) * 0.5 / 10.0
    )
    spec = sc.uav_specs()["uav"]
    assert spec.flight_budget == math.inf and spec.miss_rate == 0.0


def test_several_regions_budget_and_miss_rate(tmp_path):
    data = _base()
    data["robots"]["uav"].update(flight_budget=60, miss_rate=0.2)
    data["uncertain"].append({"name": "south", "rect": [70, 80, 90, 92], "p_blocked": 0.4})
    sc = load_scenario(_write(tmp_path, data))
    assert [r.name for r in sc.uncertain] == ["north", "south"]
    spec = sc.uav_specs()["uav"]
    assert spec.flight_budget == 60.0 and spec.miss_rate == 0.2


def test_relative_paths_are_relative_to_the_file(tmp_path):
    (tmp_path / "maps").mkdir()
    for f in ("crossroads.png", "crossroads_classes.txt"):
        (tmp_path / "maps" / f).write_bytes((SCENARIOS / f).read_bytes())
    (tmp_path / "sub").mkdir()
    data = {**_base(), "map": "../maps/crossroads.png", "classes": "../maps/crossroads_classes.txt"}
    sc = load_scenario(_write(tmp_path / "sub", data))
    assert sc.map_path == (tmp_path / "maps" / "crossroads.png").resolve()
    assert sc.load_grid().shape == (100, 160)


def test_data_paths_are_in_the_external_data_folder(tmp_path, monkeypatch):
    data_folder = tmp_path / "external"
    (data_folder / "maps").mkdir(parents=True)
    for f in ("crossroads.png", "crossroads_classes.txt"):
        (data_folder / "maps" / f).write_bytes((SCENARIOS / f).read_bytes())
    data = {**_base(), "map": "data:maps/crossroads.png", "classes": "data:maps/classes.txt"}
    (data_folder / "maps" / "crossroads_classes.txt").rename(data_folder / "maps" / "classes.txt")
    path = _write(tmp_path, data)
    monkeypatch.setenv("FILTERPLAN_DATA", str(data_folder))
    assert load_scenario(path).load_grid().shape == (100, 160)
    # a missing file, a wrong or absent folder, a path out of the folder: one line each
    head = r"^s.yaml: map: 'data:maps/crossroads.png'"
    monkeypatch.setenv("FILTERPLAN_DATA", str(tmp_path))
    with pytest.raises(InputError, match=head + " not found in the external data folder .*"):
        load_scenario(path)
    monkeypatch.setenv("FILTERPLAN_DATA", str(tmp_path / "nope"))
    with pytest.raises(InputError, match=head + ": FILTERPLAN_DATA=.*nope is not a folder$"):
        load_scenario(path)
    monkeypatch.delenv("FILTERPLAN_DATA")
    monkeypatch.setattr("filterplan.files.data_dir", lambda: None)
    absent = " is in the external data folder, which is not here: set FILTERPLAN_DATA"
    with pytest.raises(InputError, match=head + absent):
        load_scenario(path)
    monkeypatch.setenv("FILTERPLAN_DATA", str(data_folder))
    for bad in ("data:../maps/crossroads.png", "data:/maps/crossroads.png", "data:"):
        with pytest.raises(InputError, match="write data:<path inside the external data folder>"):
            load_scenario(_write(tmp_path, {**data, "map": bad}))


def _set(path: str, value: object):
    def change(d: dict) -> None:
        keys = path.split(".")
        for k in keys[:-1]:
            d = d[int(k)] if isinstance(d, list) else d[k]
        if value is _DELETE:
            del d[keys[-1]]
        elif isinstance(d, list):
            d[int(keys[-1])] = value
        else:
            d[keys[-1]] = value

    return change


_DELETE = object()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_set("map", "nowhere.png"), "s.yaml: map: file "),
        (_set("classes", "nowhere.txt"), "s.yaml: classes: file "),
        (
            _set("robots.rover.start", [0, 0]),
            "s.yaml: robots.rover.start: (0, 0) is inside an obstacle",
        ),
        (
            _set("robots.rover.start", [500, 5]),
            "s.yaml: robots.rover.start: (500, 5) is outside the map",
        ),
        (_set("robots.uav.start", [-1, 5]), "s.yaml: robots.uav.start: (-1, 5) is outside the map"),
        (_set("goal.at", [60, 50]), "s.yaml: goal.at: (60, 50) is inside an obstacle"),
        (_set("goal.robot", "bob"), "goal.robot 'bob' is not one of the robots (rover, uav)"),
        (_set("goal.robot", "uav"), "goal.robot 'uav' is a uav, not a rover"),
        (
            _set("uncertain.0.rect", [150, 8, 170, 20]),
            "s.yaml: uncertain.0.rect: [150, 8, 170, 20] is outside",
        ),
        (
            _set("uncertain.0.rect", [70, 8, 70, 20]),
            "s.yaml: uncertain.0.rect: rect [70, 8, 70, 20] is empty",
        ),
        (
            _set("uncertain.0.rect", [70, 8, 90]),
            "s.yaml: uncertain.0.rect: must be [x0, y0, x1, y1] (four integers, cells), got",
        ),
        (
            _set("uncertain.0.p_blocked", 1.5),
            "s.yaml: uncertain.0.p_blocked: must be <= 1, got 1.5",
        ),
        (_set("uncertain.0.p_blocked", -0.1), "s.yaml: uncertain.0.p_blocked: must be >= 0"),
        (_set("margin", "lots"), "s.yaml: margin: margin 'lots' does not parse"),
        (_set("margin", "-5%"), "s.yaml: margin: margin must be > 0"),
        (_set("robots.uav.speed", -1), "s.yaml: robots.uav.speed: must be > 0, got -1"),
        (_set("robots.uav.speed", _DELETE), "s.yaml: robots.uav: a uav needs speed (m/s)"),
        (_set("robots.uav.survey_time", -2), "s.yaml: robots.uav.survey_time: must be >= 0"),
        (_set("robots.rover.speed", 1.0), "s.yaml: robots.rover: speed applies to uavs only"),
        (_set("robots.uav.flight_budget", 0), "s.yaml: robots.uav.flight_budget: must be > 0"),
        (
            _set("robots.uav.flight_budget", "lots"),
            "s.yaml: robots.uav.flight_budget: input should be a valid number",
        ),
        (
            _set("robots.uav.flight_budget", float("inf")),
            "s.yaml: robots.uav: flight_budget must be a finite number of seconds",
        ),
        (_set("robots.uav.miss_rate", 1.5), "s.yaml: robots.uav.miss_rate: must be <= 1, got 1.5"),
        (_set("robots.uav.miss_rate", -0.1), "s.yaml: robots.uav.miss_rate: must be >= 0"),
        (
            _set("robots.rover.flight_budget", 10),
            "s.yaml: robots.rover: flight_budget applies to uavs only",
        ),
        (
            _set("robots.rover.miss_rate", 0.1),
            "s.yaml: robots.rover: miss_rate applies to uavs only",
        ),
        (_set("robots.rover.kind", "boat"), "s.yaml: robots.rover.kind: must be 'rover' or 'uav'"),
        (
            _set("robots.rover.start", [1.5, 2]),
            "s.yaml: robots.rover.start: must be [x, y] (two integers, a cell), got [1.5, 2]",
        ),
        (_set("goal.at", "here"), "s.yaml: goal.at: must be [x, y] (two integers, a cell)"),
        (_set("resolution", 0), "s.yaml: resolution: must be > 0, got 0"),
        (_set("goal", _DELETE), "s.yaml: goal: is required"),
        (_set("colour", "red"), "s.yaml: colour: is not a known field"),
        (_set("robots", {}), "s.yaml: robots: "),
        (_set("uncertain.0.name", "two words"), "s.yaml: uncertain.0.name: "),
    ],
)
def test_bad_scenarios_say_what_is_wrong_in_one_line(tmp_path, change, message):
    data = _base()
    change(data)
    with pytest.raises(InputError) as exc:
        load_scenario(_write(tmp_path, data))
    text = str(exc.value)
    assert message in text
    assert "\n" not in text


def test_duplicate_region_names(tmp_path):
    data = _base()
    data["uncertain"].append(dict(data["uncertain"][0]))
    with pytest.raises(InputError, match="uncertain region name 'north' is used twice"):
        load_scenario(_write(tmp_path, data))
    data["uncertain"][0]["name"] = "north-east"
    data["uncertain"][1]["name"] = "North_east"
    with pytest.raises(InputError, match="'north-east' and 'North_east' are too alike"):
        load_scenario(_write(tmp_path, data))
    data = _base()
    data["robots"]["Rover"] = dict(data["robots"]["rover"])
    with pytest.raises(InputError, match="robot names '[Rr]over' and '[Rr]over' are too alike"):
        load_scenario(_write(tmp_path, data))


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="scenario file not found"):
        load_scenario(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="is a directory"):
        load_scenario(tmp_path)
    with pytest.raises(InputError, match=r"s\.yaml line 3: "):
        load_scenario(_write(tmp_path, "name: x\nrobots: [a, b\n"))
    with pytest.raises(InputError, match="a scenario must be a mapping of fields"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(InputError, match="a scenario must be a mapping of fields"):
        load_scenario(_write(tmp_path, ""))


def test_derive_changes_one_field(crossroads):
    sc, _ = crossroads
    slow = sc.derive(robots={"uav": {"speed": 0.5}})
    assert slow.uavs["uav"].speed == 0.5
    assert slow.uavs["uav"].survey_time == sc.uavs["uav"].survey_time
    assert slow.rover == sc.rover and slow.base_dir == sc.base_dir
    with pytest.raises(InputError, match="robots.uav.speed: must be > 0"):
        sc.derive(robots={"uav": {"speed": 0}})
    again = Scenario.from_dict(sc.to_dict(), base_dir=sc.base_dir)
    assert again.model_dump() == sc.model_dump()

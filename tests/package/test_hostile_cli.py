"""Hostile and careless command lines, each in a subprocess capped at 60 s and 2 GB.

Every case must end with its one-line error and exit 2 (130 for Ctrl-C), inside the caps, with
every file that existed before the command unchanged. Bombs are made at test time and small.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from _hostile import (
    cli,
    interrupt_when_busy,
    npy_bomb,
    one_line_error,
    png_bomb,
    snapshot,
    start,
    tiff_bomb,
    yaml_laughs,
)

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "domains" / "scenarios"
SECRET = "SECRET-7f3a-do-not-print"
# the crossroads map: 160 x 100 cells, two channels round a rock block (plans in about a second)
MAP_ARGS = ["--resolution", "0.5", "--start", "8,50", "--goal", "151,50", "--margin", "20%"]


@pytest.fixture
def work(tmp_path: Path) -> Path:
    """A folder with the crossroads map and its class table."""
    for name in ("crossroads.png", "crossroads_classes.txt"):
        shutil.copy(SCENARIOS / name, tmp_path / name)
    return tmp_path


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """A real corridor plan of the crossroads map, as JSON data."""
    d = tmp_path_factory.mktemp("plan")
    for name in ("crossroads.png", "crossroads_classes.txt"):
        shutil.copy(SCENARIOS / name, d / name)
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "plan.json", cwd=d)
    assert r.code == 0, r.err
    return json.loads((d / "plan.json").read_text())


def _scenario(folder: Path, **changes: object) -> Path:
    text = (SCENARIOS / "crossroads.yaml").read_text()
    data = __import__("yaml").safe_load(text)
    data.update(changes)
    p = folder / "s.yaml"
    p.write_text(__import__("yaml").safe_dump(data))
    return p


# -- a tiny input must not cost gigabytes or never end --------------------------------------
def test_yaml_billion_laughs_scenario(work):
    (work / "s.yaml").write_text(yaml_laughs() + (SCENARIOS / "crossroads.yaml").read_text())
    line = one_line_error(cli("mission", "s.yaml", cwd=work))
    assert "s.yaml" in line and "expands to more than" in line


def test_yaml_billion_laughs_ros_map(work):
    (work / "m.yaml").write_text(
        yaml_laughs() + "image: crossroads.png\nresolution: 0.5\norigin: [0, 0, 0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
    )
    assert "expands to more than" in one_line_error(cli("info", "m.yaml", cwd=work))


def test_recursive_yaml_alias(work):
    (work / "s.yaml").write_text("name: &a [x, *a]\n")
    assert "recursive alias" in one_line_error(cli("mission", "s.yaml", cwd=work))


@pytest.mark.parametrize("command", ["info", "plan"])
def test_png_declaring_10000_squared_cells(work, command):
    png_bomb(work / "big.png", 10000, 10000)
    assert (work / "big.png").stat().st_size < 200_000
    args = ["--classes", "crossroads_classes.txt"]
    if command == "plan":
        args += ["--start", "1,1", "--goal", "9,9"]
    line = one_line_error(cli(command, "big.png", *args, cwd=work))
    assert "100000000 cells, over the limit" in line


def test_raised_cell_limit_still_checks_memory(work):
    # the user allowed 10^8 cells, but decoding them does not fit in the 2 GB cap
    png_bomb(work / "big.png", 10000, 10000)
    r = cli(
        "info", "big.png", "--classes", "crossroads_classes.txt", "--max-cells", "1e9", cwd=work
    )
    one_line_error(r)  # a usage error: --max-cells is an integer
    r = cli(
        "info", "big.png", "--classes", "crossroads_classes.txt", "--max-cells", "200000000",
        cwd=work,
    )  # fmt: skip
    assert "of memory available" in one_line_error(r)


@pytest.mark.parametrize("kind", ["tif", "npy", "map"])
def test_headers_declaring_huge_maps(work, kind):
    if kind == "tif":
        tiff_bomb(work / "big.tif", 100_000, 100_000)
        args = ["big.tif", "--classes", "crossroads_classes.txt"]
    elif kind == "npy":
        npy_bomb(work / "big.npy", (100_000, 100_000))
        args = ["big.npy"]
    else:
        (work / "big.map").write_text("type octile\nheight 100000\nwidth 100000\nmap\n")
        args = ["big.map"]
    assert "10000000000 cells, over the limit" in one_line_error(cli("info", *args, cwd=work))


@pytest.mark.parametrize(
    ("margin", "expected"),
    [
        ("1e15", "over the limit of 2e+09 s"),
        ("50000%", "over the limit of 1000% of the optimum"),
        ("1e6", "over 10 times the optimal cost"),
    ],
)
def test_margins_out_of_range(work, margin, expected):
    args = [a if a != "20%" else margin for a in MAP_ARGS]
    assert expected in one_line_error(cli("plan", "crossroads.png", *args, cwd=work))


def test_plan_json_declaring_a_huge_map(work, plan_json):
    data = dict(plan_json, map={**plan_json["map"], "width": 10**6, "height": 10**6})
    data["region_rle"] = [10**12]
    (work / "plan.json").write_text(json.dumps(data))
    line = one_line_error(cli("export", "plan.json", "--out", "out", cwd=work))
    assert "plan.json: map:" in line and "over the limit" in line
    assert not (work / "out").exists()


# -- errors must not leak the content of other files ----------------------------------------
@pytest.fixture
def secret(work: Path) -> Path:
    p = work / "private.txt"
    p.write_text(f"{SECRET}:x:0:0:root\nmore {SECRET}\n")
    return p


def test_scen_map_column_naming_another_file(work, secret):
    (work / "secret.map").symlink_to(secret)
    (work / "a.scen").write_text("version 1\n0\tsecret.map\t10\t10\t1\t1\t2\t2\t1.41421\n")
    line = one_line_error(cli("scen", "a.scen", cwd=work))
    assert SECRET not in line and "content not shown" in line
    (work / "b.scen").write_text(f"version 1\n0\t{secret}\t10\t10\t1\t1\t2\t2\t1.41421\n")
    line = one_line_error(cli("scen", "b.scen", cwd=work))
    assert SECRET not in line and "must name a .map file" in line


@pytest.mark.parametrize("field", ["map", "classes"])
def test_scenario_paths_naming_another_file(work, secret, field):
    if field == "map":
        (work / "secret.map").symlink_to(secret)
        p = _scenario(work, map="secret.map", classes=None)
    else:
        p = _scenario(work, classes="private.txt")
    line = one_line_error(cli("mission", p.name, cwd=work))
    assert SECRET not in line and f"s.yaml: {field if field == 'map' else 'map'}:" in line


def test_scenario_map_outside_the_expected_kinds(work, secret):
    line = one_line_error(cli("mission", _scenario(work, map=str(secret)).name, cwd=work))
    assert SECRET not in line and "is not a map file" in line
    os.mkfifo(work / "pipe.png")  # a FIFO would block a reader forever
    line = one_line_error(cli("mission", _scenario(work, map="pipe.png").name, cwd=work))
    assert "FIFO" in line
    (work / "dir.png").mkdir()
    line = one_line_error(cli("mission", _scenario(work, map="dir.png").name, cwd=work))
    assert "directory" in line


def test_scenario_paths_relative_to_the_file_dotdot_allowed(work):
    sub = work / "sub"
    sub.mkdir()
    p = _scenario(sub, map="../crossroads.png", classes="../crossroads_classes.txt")
    r = cli("mission", str(p), "--strategy", "moveto", "--json", cwd=REPO)
    assert r.code == 0, r.err
    assert json.loads(r.out)["success"] in (True, False)


def test_ros_image_naming_another_file(work, secret):
    (work / "m.yaml").write_text(
        "image: private.txt\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.2\n"
    )
    line = one_line_error(cli("info", "m.yaml", cwd=work))
    assert SECRET not in line and "is not a map image file" in line


# -- outputs are atomic, all or nothing, and never an input ---------------------------------
def test_failed_plan_leaves_existing_outputs_and_writes_none(work):
    (work / "plan.json").write_text("the plan of yesterday\n")
    before = snapshot(work)
    # refused before any work: a figure format matplotlib does not write
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "plan.json", "--plot", "x.xyz", cwd=work)
    assert "--plot" in one_line_error(r)
    # fails while planning: the goal is inside the rock
    args = [a if a != "151,50" else "80,50" for a in MAP_ARGS]
    r = cli(
        "plan", "crossroads.png", *args, "--out", "plan.json", "--geojson", "new.geojson",
        cwd=work,
    )  # fmt: skip
    assert "inside an obstacle" in one_line_error(r)
    assert snapshot(work) == before


def test_outputs_that_are_inputs_are_refused(work):
    before = snapshot(work)
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "crossroads.png", cwd=work)
    assert "is an input of this command" in one_line_error(r)
    # the class table was found next to the map, not named: still an input
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--geojson", "crossroads_classes.txt", cwd=work)
    assert "is an input of this command" in one_line_error(r)
    (work / "link.json").symlink_to(work / "crossroads.png")
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "link.json", cwd=work)
    assert "is an input of this command" in one_line_error(r)
    assert snapshot(work) == before


def test_output_folder_missing_or_name_too_long(work):
    before = snapshot(work)
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "ok.json", "--geojson", "no/g.json",
            cwd=work)  # fmt: skip
    assert "does not exist" in one_line_error(r)
    r = cli("plan", "crossroads.png", *MAP_ARGS, "--out", "a" * 300 + ".json", cwd=work)
    assert "too long" in one_line_error(r)
    assert snapshot(work) == before


def test_export_does_not_mix_or_half_write_exports(work, plan_json):
    (work / "plan.json").write_text(json.dumps(plan_json))
    r = cli("export", "plan.json", "--out", "out", cwd=work)
    assert r.code == 0, r.err
    (work / "out" / "names.json").write_text('{"corridors": {}, "places": {}}\n')
    before = snapshot(work)
    r = cli("export", "plan.json", "--format", "hddl", "--out", "out", cwd=work)
    assert "holds a PDDL export" in one_line_error(r)
    # problem.pddl cannot be replaced (a folder there): domain.pddl must stay the old one
    (work / "out" / "problem.pddl").unlink()
    (work / "out" / "problem.pddl").mkdir()
    before = snapshot(work)
    r = cli("export", "plan.json", "--kind", "temporal", "--out", "out", cwd=work)
    one_line_error(r)
    assert snapshot(work) == before
    assert not [p for p in (work / "out").iterdir() if p.name.startswith(".")]


# -- nothing ends in a traceback -------------------------------------------------------------
def test_speeds_and_costs_out_of_range(work):
    (work / "fast.txt").write_text("170 1 1e300 grass\n140 2 0.8 rough\n35 3 0 rock\n")
    r = cli("info", "crossroads.png", "--classes", "fast.txt", cwd=work)
    assert "fast.txt line 1: max_speed must be 0 (obstacle) or within" in one_line_error(r)
    import numpy as np

    np.save(work / "huge.npy", np.full((20, 20), 1e300))
    r = cli("plan", "huge.npy", "--start", "1,1", "--goal", "18,18", cwd=work)
    assert "must be <= 1e+09 s/m" in one_line_error(r)
    np.save(work / "tiny.npy", np.full((20, 20), 1e-300))
    r = cli("plan", "tiny.npy", "--start", "1,1", "--goal", "18,18", cwd=work)
    assert "below the finest plan unit" in one_line_error(r)
    for res in ("1e300", "1e-300", "nan", "inf", "-1"):
        r = cli("plan", "crossroads.png", *MAP_ARGS[2:], "--resolution", res, cwd=work)
        assert "resolution must be" in one_line_error(r)


def test_bad_scheduler_address(work):
    r = cli("bench", "stability", "--quick", "--out", "b", "--scheduler", "tcp://h:port", cwd=work)
    assert "--scheduler" in one_line_error(r)
    assert not (work / "b").exists()


def test_deeply_nested_and_huge_plan_files(work, plan_json):
    (work / "deep.json").write_text("[" * 200_000 + "]" * 200_000)
    assert "nested" in one_line_error(cli("export", "deep.json", "--out", "o", cwd=work))
    with (work / "huge.json").open("wb") as f:  # sparse: no disk used
        f.truncate(100 << 20)
    assert "larger than the limit" in one_line_error(
        cli("solve", "huge.json", "--planner", "pyperplan", cwd=work)
    )
    (work / "trunc.json").write_text(json.dumps(plan_json)[:5000])
    one_line_error(cli("export", "trunc.json", "--out", "o", cwd=work))
    assert not (work / "o").exists()


def _link(data: dict, from_corridor: str) -> dict:
    """A connection from ``from_corridor`` into the plan's first corridor."""
    first = data["corridors"][0]
    return {
        "region": first["entry"],
        "from_corridor": from_corridor,
        "from_direction": 1,
        "to_corridor": first["id"],
        "to_direction": first["directions"][0],
        "usage": 1,
        "turn_angle": 0.0,
    }


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["corridors"][1].update(id=d["corridors"][0]["id"]), "corridors.1.id"),
        (lambda d: d.update(connections=[_link(d, "c999")]), "connections.0.from_corridor"),
        (lambda d: d["corridors"][0].update(cost_units=-5), "corridors.0.cost_units"),
        (lambda d: d["corridors"][0].update(cost_units=10**30), "corridors.0.cost_units"),
        (lambda d: d["corridors"][0].update(cost=float("nan")), "corridors.0.cost"),
        (lambda d: d.update(cost_scale=0), "cost_scale"),
        (lambda d: d["corridors"][0].update(directions=[7]), "corridors.0.directions"),
        (lambda d: d["end_regions"][0].update(corridors=["zz"]), "end_regions.0.corridors"),
        (lambda d: d.update(sequence_bound_units=10**12), "sequence_bound_units"),
        (lambda d: d.update(start=[-3, 5]), "start"),
    ],
)
def test_inconsistent_plan_files_are_refused(work, plan_json, mutate, field):
    data = json.loads(json.dumps(plan_json))
    mutate(data)
    (work / "plan.json").write_text(json.dumps(data))  # NaN written as NaN, as Python does
    line = one_line_error(cli("export", "plan.json", "--out", "o", cwd=work))
    assert f"plan.json: {field}:" in line
    assert not (work / "o").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["plan", "crossroads.png", "--gol", "1,1"],
        ["plan"],
        ["info", "crossroads.png", "--max-cells", "many"],
        ["nonsense"],
        ["mission", "x.yaml", "--seed", "1.5"],
    ],
)
def test_usage_errors_are_one_line(work, args):
    line = one_line_error(cli(*args, cwd=work))
    assert line.startswith("error: ") and "--help" in line


def test_help_still_works(work):
    r = cli("plan", "--help", cwd=work)
    assert r.code == 0 and "--margin" in r.out


# -- Ctrl-C ----------------------------------------------------------------------------------
def _big_map(folder: Path) -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    cost = 1.0 + rng.random((1500, 1500))
    cost[rng.random(cost.shape) < 0.02] = np.inf
    cost[0, 0] = cost[-1, -1] = 1.0
    np.save(folder / "big.npy", cost)


def test_ctrl_c_during_plan(work):
    _big_map(work)
    (work / "plan.json").write_text("keep me\n")
    before = snapshot(work)
    proc = start(
        "plan", "big.npy", "--start", "0,0", "--goal", "1499,1499", "--margin", "30%",
        "--out", "plan.json", "--plot", "p.png", cwd=work,
    )  # fmt: skip
    r = interrupt_when_busy(proc, cpu_seconds=2.5)
    assert one_line_error(r, code=130) == "interrupted"
    assert snapshot(work) == before


def test_ctrl_c_during_bench(work):
    pytest.importorskip("distributed")
    proc = start("bench", "stability", "--quick", "--out", "b", "--workers", "1", cwd=work)
    r = interrupt_when_busy(proc, cpu_seconds=1.2)
    assert one_line_error(r, code=130) == "interrupted"
    assert not (work / "b").exists() and not [p for p in work.iterdir() if p.name[0] == "."]

"""Hostile and careless inputs through the Python API: wrong types, out-of-range numbers,
damaged files (hypothesis), atomic writes under a racing reader, all-or-nothing outputs."""

from __future__ import annotations

import json
import math
import os
import stat
import threading
from pathlib import Path

import numpy as np
import pytest
from _hostile import yaml_laughs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from filterplan import files, limits
from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid, parse_cell
from filterplan.maps.io import load_map

REPO = Path(__file__).resolve().parents[2]
CROSSROADS = REPO / "domains" / "scenarios" / "crossroads.png"
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def plan():
    from filterplan.corridors.plan import plan_corridors

    grid = load_map(CROSSROADS, resolution=0.5)
    return plan_corridors(grid, (8, 50), (151, 50), "20%")


# -- wrong types and nonsense values name the field -------------------------------------------
@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: load_map(None), "map path"),
        (lambda: load_map(123), "map path"),
        (lambda: load_map(CROSSROADS, classes=3.5), "classes"),
        (lambda: load_map(CROSSROADS, resolution=True), "resolution"),
        (lambda: load_map(CROSSROADS, resolution="0.5"), "resolution"),
        (lambda: load_map(CROSSROADS, max_cells="many"), "max_cells"),
        (lambda: CostGrid("abc"), "cost grid"),
        (lambda: CostGrid(None), "cost grid"),
        (lambda: CostGrid(np.ones((3, 3)) * (1 + 1j)), "real numbers"),
        (lambda: CostGrid([[1, 2], [3]]), "cost grid"),
        (lambda: CostGrid(np.ones((3, 3)), origin=(math.nan, 0)), "origin must be finite"),
        (lambda: CostGrid(np.ones((3, 3)), origin=5), "origin"),
        (lambda: CostGrid(np.ones((3, 3)), resolution=True), "resolution"),
        (lambda: CostGrid(np.ones((3, 3)), resolution=1e300), "resolution"),
        (lambda: CostGrid(np.ones((3, 3)), unknown_cost="x"), "unknown_cost"),
        (lambda: CostGrid(np.ones((3, 3)), unknown=np.full((3, 3), 2.0)), "unknown mask"),
        (lambda: CostGrid(np.ones((3, 3)), cost_std=np.full((3, 3), np.inf)), "cost_std"),
        (lambda: CostGrid(np.full((3, 3), 1e300)), "<= 1e+09 s/m"),
        (lambda: CostGrid(np.ones((3, 3)), class_table="t.txt"), "class_table"),
        (lambda: parse_cell((True, 50), "start"), "start"),
        (lambda: parse_cell((1.5, 2), "goal"), "goal"),
        (lambda: parse_cell("1;2", "start"), "start"),
    ],
)
def test_api_type_errors_name_the_field(call, field):
    with pytest.raises(InputError, match=field if field[0] != "<" else "s/m") as err:
        call()
    assert "\n" not in str(err.value)


def test_plan_corridors_bad_arguments():
    from filterplan.corridors.plan import plan_corridors

    grid = CostGrid(np.ones((20, 20)))
    with pytest.raises(InputError, match="min_hole_area"):
        plan_corridors(grid, (1, 1), (18, 18), min_hole_area="x")
    with pytest.raises(InputError, match="start"):
        plan_corridors(grid, (True, 5), (18, 18))


def test_numbers_and_cells_accept_numpy_and_refuse_bools():
    assert limits.number(np.float32(0.5), "x") == 0.5
    assert limits.integer(np.int64(7), "n") == 7 and limits.integer(3.0, "n") == 3
    assert parse_cell(np.array([3, 4])) == (3, 4) and parse_cell("3, 4") == (3, 4)
    for bad in (True, np.bool_(True), "1", 1 + 0j, math.inf, None):
        with pytest.raises(InputError, match="x must be"):
            limits.number(bad, "x")
    with pytest.raises(InputError, match="x must be <= 2"):
        limits.number(3, "x", hi=2)
    with pytest.raises(InputError, match="n must be an integer"):
        limits.integer(2.5, "n")


@pytest.mark.parametrize(
    ("optimal", "margin", "message"),
    [
        (300.0, 3e9, r"over the limit of 2e\+09 s"),
        (300.0, 3001.0, "over 10 times the optimal cost"),
        (1e-5, 1e-6, "below the finest plan unit"),
    ],
)
def test_plan_range(optimal, margin, message):
    with pytest.raises(InputError, match=message):
        limits.check_plan_range(optimal, margin)
    limits.check_plan_range(300.0, 30.0)
    limits.check_plan_range(0.0, 1.0)  # start == goal


def test_margin_limits():
    limits.check_margin("10%")
    limits.check_margin(25.0)
    for margin, message in (("1e15", "2e\\+09 s"), ("2000%", "1000%"), ("x", "does not parse")):
        with pytest.raises(InputError, match=message):
            limits.check_margin(margin)
    with pytest.raises(InputError, match="too large for a corridor plan"):
        limits.check_margin("10%", optimal_at_least=1e11)


def test_memory_check_refuses_what_cannot_fit(monkeypatch):
    have = limits.available_memory()
    assert have is None or have > 0
    monkeypatch.setattr(limits, "available_memory", lambda: 1 << 30)
    limits.check_stage_memory(1000, "plan")
    with pytest.raises(InputError, match="plan: the map has 100000000 cells and needs about"):
        limits.check_stage_memory(10**8, "plan")
    monkeypatch.setenv("FILTERPLAN_MEMORY_CHECK", "0")
    limits.check_stage_memory(10**8, "plan")


# -- damaged files: InputError, nothing else (hypothesis) ------------------------------------
@FUZZ
@given(st.binary(max_size=400))
def test_fuzz_class_table_and_map_readers(tmp_path_factory, data):
    from filterplan.maps.classes import read_class_table
    from filterplan.maps.movingai import read_movingai_map, read_scenarios

    d = tmp_path_factory.mktemp("fuzz")
    for name, reader in (
        ("t.txt", read_class_table),
        ("m.map", read_movingai_map),
        ("s.scen", read_scenarios),
    ):
        p = d / name
        p.write_bytes(data)
        try:
            reader(p)
        except InputError as e:
            assert "\n" not in str(e)


@FUZZ
@given(st.text(alphabet=st.sampled_from(list("ab: -[]{}&*!,'\"\n0123456789.#|>")), max_size=200))
def test_fuzz_yaml(tmp_path_factory, text):
    from filterplan.maps.ros import load_ros_map
    from filterplan.missions.scenario import load_scenario

    p = tmp_path_factory.mktemp("y") / "f.yaml"
    p.write_text(text)
    for reader in (files.load_yaml, load_ros_map, load_scenario):
        try:
            reader(p, "doc") if reader is files.load_yaml else reader(p)
        except InputError as e:
            assert "\n" not in str(e)


@FUZZ
@given(st.one_of(st.text(max_size=20), st.floats(allow_nan=True), st.integers(), st.booleans()))
def test_fuzz_margins(value):
    try:
        limits.check_margin(value)
    except InputError as e:
        assert "\n" not in str(e)


def test_yaml_anchors_within_bounds_are_fine(tmp_path):
    p = tmp_path / "a.yaml"
    p.write_text("base: &b {x: 1, y: [1, 2]}\nother:\n  <<: *b\n  z: 3\nlist: [*b, *b]\n")
    data = files.load_yaml(p, "doc")
    assert data["other"] == {"x": 1, "y": [1, 2], "z": 3} and data["list"][1]["x"] == 1
    p.write_text(yaml_laughs(levels=4))  # 9^4 = 6561 nodes: allowed
    assert len(files.load_yaml(p, "doc")["l4"]) == 9
    p.write_text(yaml_laughs(levels=6))  # half a million: refused
    with pytest.raises(InputError, match="expands to more than 100000 nodes"):
        files.load_yaml(p, "doc")
    p.write_text("a: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(InputError, match="not valid YAML"):
        files.load_yaml(p, "doc")
    p.write_text("a: " + "1" * 5000 + "\n")
    with pytest.raises(InputError, match="not valid YAML"):
        files.load_yaml(p, "doc")
    p.write_text("x" * (files.MAX_YAML_BYTES + 1))
    with pytest.raises(InputError, match="larger than the limit"):
        files.load_yaml(p, "doc")


def test_checked_reads_refuse_fifos_devices_and_folders(tmp_path):
    os.mkfifo(tmp_path / "f.map")
    for path, kind in ((tmp_path / "f.map", "FIFO"), (Path("/dev/zero"), "character device")):
        with pytest.raises(InputError, match=kind):
            files.read_bytes(path, "map")
    (tmp_path / "x.map").mkdir()
    with pytest.raises(InputError, match="directory"):
        load_map(tmp_path / "x.map")


def test_referenced_files_are_not_quoted(tmp_path):
    from filterplan.maps.classes import read_class_table

    p = tmp_path / "t.txt"
    p.write_text("root:x:0:0:secret\n")
    with pytest.raises(InputError, match="root:x"):
        read_class_table(p)  # the user named it: quoting helps
    with files.referenced("s.yaml: classes"), pytest.raises(InputError) as err:
        read_class_table(p)
    assert "root" not in str(err.value) and "content not shown" in str(err.value)


# -- atomic, all-or-nothing outputs ---------------------------------------------------------
def test_reader_racing_save_never_sees_a_partial_plan(tmp_path, plan):
    target = tmp_path / "plan.json"
    plan.save(target)
    other = plan.model_copy(update={"margin": "x" * 1000})
    stop = threading.Event()
    bad: list[str] = []

    def reader() -> None:
        while not stop.is_set():
            try:
                json.loads(target.read_text())
            except ValueError as e:
                bad.append(str(e))

    t = threading.Thread(target=reader)
    t.start()
    try:
        for k in range(150):
            (plan if k % 2 else other).save(target)
    finally:
        stop.set()
        t.join()
    assert bad == []
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_outputs_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    os.chmod(a, 0o640)
    with pytest.raises(RuntimeError), files.Outputs() as outs:
        outs.write(a, "new a")
        outs.write(b, "new b")
        raise RuntimeError("the command failed after staging")
    assert a.read_text() == "old a" and not b.exists()
    with files.Outputs() as outs:
        outs.write(a, "new a")
        outs.write(b, "new b")
    assert a.read_text() == "new a" and b.read_text() == "new b"
    assert stat.S_IMODE(a.stat().st_mode) == 0o640  # the old file's mode is kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_outputs_refuse_inputs_folders_and_twice_the_same(tmp_path):
    src = tmp_path / "in.txt"
    src.write_text("input")
    with files.tracking_inputs():
        files.read_bytes(src, "input")
        outs = files.Outputs()
        with pytest.raises(InputError, match="is an input"):
            outs.claim(tmp_path / "." / "in.txt", "--out")
        with pytest.raises(InputError, match="is a directory"):
            outs.claim(tmp_path, "--out")
        outs.claim(tmp_path / "x.json", "--out")
        with pytest.raises(InputError, match="name the same file"):
            outs.claim(tmp_path / "x.json", "--geojson")
    assert src.read_text() == "input"


def test_interrupted_process_commits_nothing(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    try:
        files.mark_interrupted()
        with pytest.raises(KeyboardInterrupt), files.Outputs() as outs:
            outs.write(target, "new")
    finally:
        files.mark_interrupted(False)
    assert target.read_text() == "old" and len(list(tmp_path.iterdir())) == 1


def test_staged_folder_merges_only_on_success(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.md").write_text("mine")
    (out / "results.csv").write_text("old")
    with pytest.raises(RuntimeError), files.staged_folder(out, "--out") as tmp:
        (tmp / "results.csv").write_text("half")
        raise RuntimeError
    assert (out / "results.csv").read_text() == "old"
    with files.staged_folder(out, "--out") as tmp:
        (tmp / "figures").mkdir()
        (tmp / "figures" / "f.png").write_text("png")
        (tmp / "results.csv").write_text("new")
    assert (out / "results.csv").read_text() == "new" and (out / "notes.md").read_text() == "mine"
    assert (out / "figures" / "f.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    with files.staged_folder(tmp_path / "fresh", "--out") as tmp:
        (tmp / "r.csv").write_text("r")
    assert (tmp_path / "fresh" / "r.csv").read_text() == "r"


def test_map_writers_are_atomic_pairs(tmp_path):
    from filterplan.maps.io import save_map

    grid = load_map(CROSSROADS, resolution=0.5)
    written = save_map(grid, tmp_path / "m.png")
    assert [p.name for p in written] == ["m.png", "m.classes.txt"]
    table = (tmp_path / "m.classes.txt").read_text()
    (tmp_path / "m.classes.txt").unlink()
    (tmp_path / "m.classes.txt").mkdir()  # the table cannot be written: the raster stays old
    old = (tmp_path / "m.png").read_bytes()
    with pytest.raises(InputError):
        save_map(grid.copy(cost=grid.cost * 2), tmp_path / "m.png")
    assert (tmp_path / "m.png").read_bytes() == old and table
    save_map(grid, tmp_path / "r.yaml")
    assert {p.name for p in tmp_path.iterdir()} >= {"r.yaml", "r.pgm"}


# -- plan files checked on load --------------------------------------------------------------
def test_real_plans_pass_the_checks(tmp_path, plan):
    from filterplan.corridors.model import read_plan
    from filterplan.planfile import check_plan

    assert check_plan(plan) is plan
    plan.save(tmp_path / "p.json")
    assert read_plan(tmp_path / "p.json").num_sequences == plan.num_sequences


@pytest.mark.parametrize(
    ("update", "field"),
    [
        ({"cost_scale": float("nan")}, "cost_scale"),
        ({"bound": 1e12}, "bound"),
        ({"goal_region": "nowhere"}, "goal_region"),
        ({"region_rle": [5]}, "region_rle"),
        ({"corridor_cells": [1, 2, 3]}, "corridor_cells"),
    ],
)
def test_inconsistent_plans_name_the_field(plan, update, field):
    from filterplan.planfile import check_plan

    with pytest.raises(InputError, match=f"p.json: {field}:"):
        check_plan(plan.model_copy(update=update), source="p.json")


def test_plan_file_size_cap(tmp_path, plan, monkeypatch):
    from filterplan import planfile
    from filterplan.corridors.model import read_plan

    plan.save(tmp_path / "p.json")
    monkeypatch.setattr(planfile, "MAX_PLAN_BYTES", 1000)
    with pytest.raises(InputError, match="p.json: corridor plan is larger than the limit"):
        read_plan(tmp_path / "p.json")

"""MovingAI maps and scenarios: reading, writing, bad input, and exact optima on real benchmarks."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.maps.movingai import (
    Scenario,
    read_movingai_map,
    read_scenarios,
    write_movingai_map,
    write_scenarios,
)
from filterplan.navigation import navigation_function

MAPS = {"AcrosstheCape": (768, 768, 2940), "rmtst01": (182, 50, 470)}


def write(tmp_path: Path, text: str, name: str = "m.map") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# -- real maps -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MAPS))
def test_read_real_map(shared_data, name):
    path = shared_data / "movingai" / f"{name}.map"
    width, height, _ = MAPS[name]
    grid = read_movingai_map(path)
    assert grid.shape == (height, width)
    assert grid.name == name and grid.resolution == 1.0
    # Independent count straight from the text.
    rows = path.read_text().splitlines()[4:]
    assert len(rows) == height
    free = sum(row.count(".") + row.count("G") + row.count("S") for row in rows)
    assert int(grid.passable.sum()) == free
    assert set(np.unique(grid.cost[grid.passable])) == {1.0}
    for y in (0, height // 2, height - 1):
        for x in (0, width // 3, width - 1):
            assert grid.is_passable((x, y)) == (rows[y][x] in ".GS")


@pytest.mark.parametrize("name", sorted(MAPS))
def test_real_map_round_trip(shared_data, tmp_path, name):
    grid = read_movingai_map(shared_data / "movingai" / f"{name}.map")
    out = tmp_path / f"{name}.map"
    write_movingai_map(grid, out)
    again = read_movingai_map(out)
    assert np.array_equal(again.cost, grid.cost)
    assert again.name == name


def test_write_marks_obstacles_and_drops_costs(tmp_path):
    grid = CostGrid([[1.0, math.inf, 2.5], [0.5, 1.0, math.inf]])
    p = tmp_path / "w.map"
    write_movingai_map(grid, p)
    assert p.read_text() == "type octile\nheight 2\nwidth 3\nmap\n.@.\n..@\n"
    again = read_movingai_map(p)
    assert np.array_equal(again.passable, grid.passable)


def test_symbols_and_water(tmp_path):
    p = write(tmp_path, "type octile\nheight 2\nwidth 4\nmap\n.GSW\n@OTW\n")
    grid = read_movingai_map(p)
    assert grid.passable.tolist() == [[True, True, True, False], [False, False, False, False]]
    wet = read_movingai_map(p, water_passable=True)
    assert wet.passable.tolist() == [[True, True, True, True], [False, False, False, True]]
    assert wet.cost[0, 3] == 1.0


def test_crlf_and_trailing_blank_lines_are_fine(tmp_path):
    p = tmp_path / "crlf.map"
    p.write_bytes(b"type octile\r\nheight 1\r\nwidth 2\r\nmap\r\n.@\r\n\r\n")
    assert read_movingai_map(p).passable.tolist() == [[True, False]]


# -- bad maps --------------------------------------------------------------------------------

GOOD_HEADER = "type octile\nheight 2\nwidth 3\nmap\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"m\.map: header ends before the 'map' line"),
        ("type octile\nheight 2\nwidth 3\n", "header ends before the 'map' line"),
        ("type octile\nheight 2\nmap\n...\n...\n", r"m\.map: header has no 'width' line"),
        ("type tile\nheight 2\nwidth 3\nmap\n...\n...\n", r"m\.map:1: map type 'tile'"),
        ("type octile\nheight two\nwidth 3\nmap\n", r"m\.map:2: height must be an integer"),
        ("type octile\nheight 2\nwidth 0\nmap\n", r"m\.map:3: width must be > 0, got 0"),
        ("type octile\nheight -4\nwidth 3\nmap\n", r"m\.map:2: height must be > 0, got -4"),
        ("type octile\nheight 2 3\nwidth 3\nmap\n", r"m\.map:2: malformed header line"),
        ("type octile\ncolour red\nwidth 3\nmap\n", r"m\.map:2: malformed header line"),
        ("type octile\nheight 2\nheight 2\nmap\n", r"m\.map:3: duplicate header field"),
        (GOOD_HEADER + "...\n", r"expected 2 map rows after the header, found 1"),
        (GOOD_HEADER, r"expected 2 map rows after the header, found 0"),
        (GOOD_HEADER + "...\n...\n...\n", r"m\.map:7: extra line after the 2 map rows"),
        (GOOD_HEADER + "...\n....\n", r"m\.map:6: map row 1 has 4 symbols, width says 3"),
        (GOOD_HEADER + "...\n..\n", r"m\.map:6: map row 1 has 2 symbols"),
        (
            GOOD_HEADER + "...\n.X.\n",
            r"m\.map:6: unknown map symbol 'X' at column 2 \(cell \(1, 1\)\)",
        ),
        (GOOD_HEADER + ".\t.\n...\n", r"m\.map:5: unknown map symbol '\\t' at column 2"),
    ],
)
def test_bad_map_files(tmp_path, text, message):
    p = write(tmp_path, text)
    with pytest.raises(InputError, match=message):
        read_movingai_map(p)


def test_bad_map_bytes_and_paths(tmp_path):
    p = tmp_path / "bin.map"
    p.write_bytes(b"type octile\nheight 1\nwidth 2\nmap\n.\xff\n")
    with pytest.raises(InputError, match=r"bin\.map:5: unknown map symbol '\xff' at column 2"):
        read_movingai_map(p)
    with pytest.raises(InputError, match=r"map file not found: .*nothere\.map"):
        read_movingai_map(tmp_path / "nothere.map")
    with pytest.raises(InputError, match="is a directory"):
        read_movingai_map(tmp_path)


def test_map_over_max_cells(tmp_path):
    p = write(tmp_path, "type octile\nheight 1000\nwidth 1000\nmap\n")
    # Refused from the header alone, before any row is read.
    with pytest.raises(InputError, match=r"1000000 cells, over the limit of 999999"):
        read_movingai_map(p, max_cells=999_999)


# -- scenarios -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MAPS))
def test_read_real_scenarios(shared_data, name):
    width, height, count = MAPS[name]
    path = shared_data / "movingai" / f"{name}.map.scen"
    scens = read_scenarios(path)
    assert len(scens) == count
    assert all(s.map == f"{name}.map" for s in scens)
    assert all((s.width, s.height) == (width, height) for s in scens)
    assert scens[0].map_path == (shared_data / "movingai" / f"{name}.map").resolve()
    assert scens[0].map_path.is_file()
    first = path.read_text().splitlines()[1].split("\t")
    assert scens[0].start == (int(first[4]), int(first[5]))
    assert scens[0].goal == (int(first[6]), int(first[7]))
    assert scens[0].optimal_length == float(first[8])


def test_no_path_property():
    base = dict(bucket=0, map="m.map", width=5, height=5, start=(0, 0))
    assert Scenario(**base, goal=(1, 1), optimal_length=0.0).no_path
    assert not Scenario(**base, goal=(0, 0), optimal_length=0.0).no_path
    assert not Scenario(**base, goal=(1, 1), optimal_length=1.41421).no_path


def test_scenario_round_trip(tmp_path):
    scens = [
        Scenario(
            bucket=3,
            map="a.map",
            width=9,
            height=4,
            start=(1, 2),
            goal=(8, 3),
            optimal_length=12.3456789,
        ),
        Scenario(
            bucket=0,
            map="sub/b.map",
            width=2,
            height=2,
            start=(0, 0),
            goal=(1, 1),
            optimal_length=0.0,
        ),
    ]
    p = tmp_path / "x.scen"
    write_scenarios(scens, p)
    assert p.read_text().splitlines()[1] == "3\ta.map\t9\t4\t1\t2\t8\t3\t12.3457"
    back = read_scenarios(p)
    assert [(s.bucket, s.map, s.start, s.goal) for s in back] == [
        (s.bucket, s.map, s.start, s.goal) for s in scens
    ]
    assert back[0].optimal_length == 12.3457 and back[1].no_path
    assert back[1].map_path == (tmp_path / "sub" / "b.map").resolve()


def test_space_separated_scenarios(tmp_path):
    p = write(tmp_path, "version 1\n\n2 m.map 4 4 0 0 3 3 4.24264\n", "s.scen")
    (s,) = read_scenarios(p)
    assert s.goal == (3, 3) and s.optimal_length == 4.24264


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"s\.scen: empty scenario file"),
        ("version 2\n", r"s\.scen:1: expected 'version 1', got 'version 2'"),
        ("0\tm.map\t4\t4\t0\t0\t1\t1\t1\n", r"s\.scen:1: expected 'version 1'"),
        ("version 1\n0\tm.map\t4\t4\t0\t0\t1\t1\n", r"s\.scen:2: expected 9 columns, found 8"),
        ("version 1\n0\tm.map\t4\t4\t0\tz\t1\t1\t1\n", r"s\.scen:2: start y must be an integer"),
        ("version 1\nx\tm.map\t4\t4\t0\t0\t1\t1\t1\n", r"s\.scen:2: bucket must be an integer"),
        ("version 1\n0\tm.map\t4\t4\t0\t0\t1\t1\tfar\n", r"s\.scen:2: optimal length must be a"),
        ("version 1\n0\tm.map\t4\t4\t0\t0\t1\t1\t-1\n", r"s\.scen:2: optimal length must be >= 0"),
        ("version 1\n0\tm.map\t4\t4\t0\t0\t1\t1\tnan\n", r"s\.scen:2: optimal length must be >= 0"),
        ("version 1\n0\tm.map\t4\t4\t0\t0\t4\t1\t3\n", r"s\.scen:2: goal \(4, 1\) is outside"),
        ("version 1\n0\tm.map\t0\t4\t0\t0\t0\t1\t3\n", r"s\.scen:2: map size 0x4 must be positive"),
        ("version 1\n\n0\t\t4\t4\t0\t0\t1\t1\t1\n", r"s\.scen:3: empty map name"),
    ],
)
def test_bad_scenario_files(tmp_path, text, message):
    p = write(tmp_path, text, "s.scen")
    with pytest.raises(InputError, match=message):
        read_scenarios(p)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(InputError, match=r"scenario file not found: .*none\.scen"):
        read_scenarios(tmp_path / "none.scen")


# -- exact optima on the benchmark -----------------------------------------------------------


def last_digit_unit(text_value: float) -> float:
    """One unit in the 6th significant digit, the precision the .scen files are written with."""
    return 10.0 ** (math.floor(math.log10(text_value)) - 5)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MAPS))
def test_every_scenario_optimum(shared_data, name):
    """The navigation function reproduces every published optimum of the benchmark.

    Values are printed with 6 significant digits and are sometimes truncated rather than
    rounded (234.7645... is listed as 234.764), so the tolerance is one unit in the 6th digit
    (at most 1e-5 relative), tighter than 1e-4 relative. Start cells are nearly all distinct
    (2930 of 2940 on AcrosstheCape), so each optimum is found by meeting in the middle: one
    navigation function per start and one per goal, both bounded at half the optimum plus one
    step, whose sum is minimal exactly on optimal paths.
    """
    grid = read_movingai_map(shared_data / "movingai" / f"{name}.map")
    scens = read_scenarios(shared_data / "movingai" / f"{name}.map.scen")
    assert len(scens) == MAPS[name][2]
    by_start: dict[tuple[int, int], list[Scenario]] = defaultdict(list)
    for s in scens:
        by_start[s.start].append(s)
    step = math.sqrt(2.0)  # the dearest step on a unit-cost map
    both = np.empty(grid.shape)
    checked = unreachable = 0
    for start, group in by_start.items():
        solvable = [s for s in group if not s.no_path]
        if len(solvable) < len(group):
            # A no-path claim needs the whole component of the start.
            nav = navigation_function(grid, start)
            for s in group:
                if s.no_path:
                    assert nav[s.goal[1], s.goal[0]] == math.inf, s
                    unreachable += 1
        if not solvable:
            continue
        half = max(s.optimal_length for s in solvable) / 2
        from_start = navigation_function(grid, start, bound=half * (1 + 1e-5) + step)
        for s in solvable:
            if s.optimal_length == 0:
                assert s.start == s.goal
                checked += 1
                continue
            b = s.optimal_length / 2 * (1 + 1e-5) + step
            from_goal = navigation_function(grid, s.goal, bound=b)
            value = float(np.add(from_start, from_goal, out=both).min())
            assert math.isfinite(value), s
            unit = last_digit_unit(s.optimal_length)
            assert abs(value - s.optimal_length) <= unit * (1 + 1e-9), (s, value)
            assert value == pytest.approx(s.optimal_length, rel=1e-4)
            checked += 1
    assert checked + unreachable == len(scens)
    if name == "rmtst01":
        assert unreachable == 2

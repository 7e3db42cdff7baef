"""Route distinctness (bench.metrics.route_distinctness): sharing, enclosed obstacles, counts."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from filterplan.bench import metrics as M
from filterplan.bench.baselines import penalty_paths
from filterplan.corridors.plan import plan_corridors
from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.maps.synthetic import blob_terrain, corner_cells


def _winding(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Winding number of a closed polygon round each point (Sunday's crossing rule)."""
    x0, y0 = poly[:-1, 0][None, :], poly[:-1, 1][None, :]
    x1, y1 = poly[1:, 0][None, :], poly[1:, 1][None, :]
    px, py = pts[:, 0][:, None], pts[:, 1][:, None]
    side = (x1 - x0) * (py - y0) - (px - x0) * (y1 - y0)
    up = (y0 <= py) & (y1 > py) & (side > 0)
    down = (y0 > py) & (y1 <= py) & (side < 0)
    return up.sum(axis=1) - down.sum(axis=1)


def _line(x0: int, x1: int, y: int) -> list[tuple[int, int]]:
    return [(x, y) for x in range(x0, x1 + 1)]


def _detour(y_out: int, y_far: int, x0: int, x1: int, w: int) -> list[tuple[int, int]]:
    """Along row y_out from column 0 to x0, over to row y_far, along it to x1, back, to w - 1."""
    step = 1 if y_far > y_out else -1
    down = [(x0, y) for y in range(y_out + step, y_far + step, step)]
    up = [(x1, y) for y in range(y_far - step, y_out - step, -step)]
    return _line(0, x0, y_out) + down + _line(x0 + 1, x1, y_far) + up + _line(x1 + 1, w - 1, y_out)


# -- sharing ---------------------------------------------------------------------------------
def test_shared_length_counts_the_steps_on_the_other_route():
    a = np.array([(0, 0), (1, 1), (2, 1), (3, 1), (4, 2)])
    b = np.array([(0, 0), (1, 1), (2, 1), (3, 2), (4, 2)])
    assert M.shared_length(a, b) == pytest.approx(math.sqrt(2) + 1)  # (0,0)-(1,1)-(2,1)
    assert M.shared_length(a, a) == pytest.approx(2 * math.sqrt(2) + 2)
    # one row apart: nothing in common exactly, everything within one cell
    c = a + [0, 5]
    assert M.shared_length(a, c) == 0.0
    assert M.shared_length(a, a + [0, 1], tolerance=1) == pytest.approx(2 * math.sqrt(2) + 2)
    assert M.shared_length(a, a + [0, 2], tolerance=1) == 0.0


# -- enclosure -------------------------------------------------------------------------------
def test_encloses_obstacle_inside_and_outside_the_loop():
    blocked = np.zeros((9, 20), dtype=bool)
    above, below = _detour(4, 1, 5, 14, 20), _detour(4, 7, 5, 14, 20)
    a, b = np.array(above), np.array(below)
    blocked[4, 9] = True  # between the detours (rows 1 and 7 at column 9)
    assert M.encloses_obstacle(blocked, a, b)
    blocked[:] = False
    blocked[8, 9] = True  # below both
    assert not M.encloses_obstacle(blocked, a, b)
    blocked[0, 2] = True  # above both, near the start
    assert not M.encloses_obstacle(blocked, a, b)
    assert not M.encloses_obstacle(blocked | True, a, a)  # a route with itself encloses nothing


def test_enclosure_agrees_with_the_winding_number_on_random_maps():
    checked = simple = 0
    for seed in range(6):
        cost = blob_terrain(64, seed=seed, coverage=0.12)
        s, t = corner_cells(cost)
        grid = CostGrid(cost)
        paths = penalty_paths(grid, s, t, iterations=6, factor=1.3).paths
        blocked = ~np.isfinite(cost)
        oy, ox = np.nonzero(blocked)
        centres = np.stack([ox, oy], axis=1).astype(float)
        for p, q in itertools.combinations(paths, 2):
            a, b = np.asarray(p.cells), np.asarray(q.cells)
            poly = np.concatenate([a, b[::-1]]).astype(float)
            wind = _winding(poly, centres) != 0
            # every cell of nonzero winding is inside; for loops whose routes meet only at
            # their ends the two definitions agree exactly
            if wind.any():
                assert M.encloses_obstacle(blocked, a, b)
            inner = {tuple(c) for c in a[1:-1]} & {tuple(c) for c in b[1:-1]}
            if not inner:
                simple += 1
                assert M.encloses_obstacle(blocked, a, b) == bool(wind.any())
            checked += 1
    assert checked >= 30 and simple >= 1


# -- largest set -----------------------------------------------------------------------------
def test_largest_distinct_set_is_exact_and_can_beat_greedy():
    # greedy in order keeps 0, then only 3; the largest set is {1, 2, 3}
    assert M.largest_distinct_set(4, [(0, 3), (1, 2), (1, 3), (2, 3)]) == [1, 2, 3]
    assert M.largest_distinct_set(3, []) == [0]
    assert M.largest_distinct_set(0, []) == []
    rng = np.random.default_rng(5)
    for _ in range(40):
        n = int(rng.integers(1, 9))
        pairs = [(i, j) for i, j in itertools.combinations(range(n), 2) if rng.random() < 0.5]
        linked = set(pairs)
        best = max(
            (
                c
                for r in range(n + 1)
                for c in itertools.combinations(range(n), r)
                if all(p in linked for p in itertools.combinations(c, 2))
            ),
            key=len,
        )
        got = M.largest_distinct_set(n, pairs)
        assert len(got) == len(best)
        assert all(p in linked for p in itertools.combinations(got, 2))


# -- the metric ------------------------------------------------------------------------------
def _wall_and_rock() -> CostGrid:
    """40 x 21: a wall in rows 7-13 (columns 12-27), a rock at (20, 3) just above row 4."""
    cost = np.ones((21, 40))
    cost[7:14, 12:28] = np.inf
    cost[3, 20] = np.inf
    return CostGrid(cost)


def _routes() -> dict[str, list[tuple[int, int]]]:
    north = _detour(10, 4, 10, 29, 40)  # over the wall along row 4, under the rock
    south = _detour(10, 17, 10, 29, 40)
    k = north.index((18, 4))
    rock = north[: k + 1] + [(19, 3), (19, 2), (20, 2), (21, 2), (21, 3)] + north[k + 4 :]
    k = north.index((10, 5))  # one row inside north, nothing between them
    parallel = north[: k + 1] + [(x, 5) for x in range(11, 30)] + north[north.index((29, 5)) + 1 :]
    return {"north": north, "south": south, "rock": rock, "parallel": parallel}


def test_round_the_wall_is_different_round_the_rock_is_not():
    g = _wall_and_rock()
    r = _routes()
    north, south, rock, parallel = r["north"], r["south"], r["rock"], r["parallel"]
    for route in r.values():
        assert all(np.isfinite(g.cost[y, x]) for x, y in route)
        assert (np.abs(np.diff(route, axis=0)).max(axis=1) == 1).all()
    d = M.route_distinctness(g, [north, south])
    assert (d.count, d.pairs, d.members) == (2, [(0, 1)], [0, 1])
    # round the rock on its other side: the loop holds the rock, but they share over 80 %
    assert M.encloses_obstacle(~np.isfinite(g.cost), np.array(north), np.array(rock))
    assert M.route_distinctness(g, [north, rock]).count == 1
    # one row apart: under 80 % in common, but the loop holds no obstacle
    assert M.shared_length(np.array(north), np.array(parallel)) < 0.8 * len(north)
    assert M.route_distinctness(g, [north, parallel]).count == 1
    assert M.route_distinctness(g, [north, south], tolerance=1).count == 2


def test_greedy_and_exact_counts_and_the_tolerance():
    g = _wall_and_rock()
    r = _routes()
    routes = [r["north"], r["rock"], r["parallel"], r["south"], r["north"]]
    # exact cells: "parallel" and "rock" share under 80 % and their loop holds the rock, so
    # {rock, parallel, south} is a set of three; greedy keeps north and south only
    d = M.route_distinctness(g, routes)
    assert d.pairs == [(0, 3), (1, 2), (1, 3), (2, 3), (3, 4)]
    assert (d.count, d.greedy, d.members) == (3, 2, [1, 2, 3])
    # within one cell, parallel shares nearly all of rock: only the two sides of the wall remain
    d = M.route_distinctness(g, routes, tolerance=1)
    assert (d.count, d.greedy, d.members) == (2, 2, [0, 3])


def test_plan_routes_and_penalty_paths_on_three_lanes():
    # three equal lanes between two long walls: the plan's routes are three different routes
    cost = np.ones((45, 120))
    cost[14:17, 20:100] = np.inf
    cost[28:31, 20:100] = np.inf
    g = CostGrid(cost)
    s, t = (2, 22), (117, 22)
    plan = plan_corridors(g, s, t, "20%")
    routes = [plan.route(q, g) for q in plan.sequences(limit=12)]
    r = M.route_distinctness(g, routes)
    assert r.count == 3
    assert r.members == [0, 1, 2]
    pen = M.route_distinctness(g, penalty_paths(g, s, t, iterations=12).paths)
    assert 1 <= pen.count <= 3


def test_route_distinctness_refuses_bad_input():
    g = _wall_and_rock()
    north, south = _routes()["north"], _routes()["south"]
    with pytest.raises(InputError, match="same start and goal"):
        M.route_distinctness(g, [north, south[:-1]])
    with pytest.raises(InputError, match="outside"):
        M.route_distinctness(g, [north, [*south, (40, 10)]])
    with pytest.raises(InputError, match="obstacle"):
        M.route_distinctness(g, [north, _line(0, 39, 10)])
    with pytest.raises(InputError, match="8-connected"):
        M.route_distinctness(g, [north, [(0, 10), (5, 10), (39, 10)]])
    with pytest.raises(InputError, match="at least two"):
        M.route_distinctness(g, [north, [(0, 10)]])
    with pytest.raises(InputError, match="max_sharing"):
        M.route_distinctness(g, [north, south], max_sharing=0)
    with pytest.raises(InputError, match="tolerance"):
        M.route_distinctness(g, [north, south], tolerance=float("nan"))
    with pytest.raises(InputError, match="at most"):
        M.route_distinctness(g, [north] * (M.MAX_DISTINCT_ROUTES + 1))
    assert M.route_distinctness(g, []).count == 0

"""Navigation functions and paths against an independent heapq Dijkstra and scipy."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from filterplan.errors import InputError, NoPathError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import (
    GridPath,
    extract_path,
    navigation_function,
    path_cost,
    shortest_path,
    step_costs,
    warm_up,
)

INF = math.inf
QUEUES = ("buckets", "heap")


def reference_dijkstra(cost: np.ndarray, resolution: float, sources: list[tuple[int, int]]):
    """Plain heapq Dijkstra written from the convention, independent of the package."""
    h, w = cost.shape
    dist = np.full((h, w), INF)
    heap = []
    for x, y in sources:
        dist[y, x] = 0.0
        heap.append((0.0, x, y))
    heapq.heapify(heap)
    done = np.zeros((h, w), dtype=bool)
    while heap:
        d, x, y = heapq.heappop(heap)
        if done[y, x]:
            continue
        done[y, x] = True
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or not math.isfinite(cost[ny, nx]):
                    continue
                if dx and dy and not (math.isfinite(cost[y, nx]) and math.isfinite(cost[ny, x])):
                    continue  # no corner cutting
                length = resolution * math.sqrt(2) if dx and dy else resolution
                nd = d + length * (cost[y, x] + cost[ny, nx]) / 2
                if nd < dist[ny, nx]:
                    dist[ny, nx] = nd
                    heapq.heappush(heap, (nd, nx, ny))
    return dist


@st.composite
def grids(draw, max_side: int = 10, wide_costs: bool = False):
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    hi = 1e3 if wide_costs else 5.0
    costs = draw(
        st.lists(
            st.one_of(st.floats(0.05, hi), st.sampled_from([1.0, 2.0, INF])),
            min_size=h * w,
            max_size=h * w,
        )
    )
    arr = np.array(costs, dtype=float).reshape(h, w)
    sx = draw(st.integers(0, w - 1))
    sy = draw(st.integers(0, h - 1))
    if not math.isfinite(arr[sy, sx]):
        arr[sy, sx] = 1.0
    res = draw(st.sampled_from([1.0, 0.1, 0.25, 2.5]))
    return CostGrid(arr, resolution=res), (sx, sy)


def random_grid(n: int, seed: int, *, res: float = 1.0, p_obstacle: float = 0.2) -> CostGrid:
    rng = np.random.default_rng(seed)
    c = rng.uniform(1.0, 3.0, (n, n))
    c[rng.random((n, n)) < p_obstacle] = INF
    c[0, 0] = 1.0
    return CostGrid(c, resolution=res)


# -- exactness -------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grids())
def test_matches_reference_dijkstra(case):
    grid, source = case
    ref = reference_dijkstra(grid.cost, grid.resolution, [source])
    for queue in QUEUES:
        nav = navigation_function(grid, source, queue=queue)
        assert nav.shape == grid.shape and nav.dtype == np.float64
        assert np.array_equal(np.isinf(nav), np.isinf(ref))
        np.testing.assert_allclose(nav, ref, rtol=1e-12, atol=0)


@settings(max_examples=60, deadline=None)
@given(grids(wide_costs=True))
def test_wide_cost_range_matches_reference(case):
    # Cost ratios up to 2e4 push "auto" to the heap; the bucket queue must still be exact.
    grid, source = case
    ref = reference_dijkstra(grid.cost, grid.resolution, [source])
    for queue in ("auto", *QUEUES):
        nav = navigation_function(grid, source, queue=queue)
        np.testing.assert_allclose(nav, ref, rtol=1e-12, atol=0)


def test_matches_scipy_on_a_larger_grid():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    grid = random_grid(60, seed=3, res=0.5)
    h, w = grid.shape
    c = grid.cost
    rows, cols, vals = [], [], []
    for y in range(h):
        for x in range(w):
            if not np.isfinite(c[y, x]):
                continue
            for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or not np.isfinite(c[ny, nx]):
                    continue
                if dx and dy and not (np.isfinite(c[y, nx]) and np.isfinite(c[ny, x])):
                    continue
                length = 0.5 * (math.sqrt(2) if dx and dy else 1.0)
                rows.append(y * w + x)
                cols.append(ny * w + nx)
                vals.append(length * (c[y, x] + c[ny, nx]) / 2)
    graph = coo_matrix((vals, (rows, cols)), shape=(h * w, h * w)).tocsr()
    ref = dijkstra(graph, directed=False, indices=0).reshape(h, w)
    for queue in QUEUES:
        np.testing.assert_allclose(navigation_function(grid, (0, 0), queue=queue), ref, rtol=1e-12)


def test_queues_agree_bit_for_bit():
    grid = random_grid(120, seed=7)
    a = navigation_function(grid, (0, 0), queue="buckets")
    b = navigation_function(grid, (0, 0), queue="heap")
    assert np.array_equal(a, b)
    assert np.isfinite(a).sum() > 0.5 * a.size  # the test means something


def test_hand_computed_values():
    # 3x3 with the centre blocked, resolution 2: the block also closes every diagonal.
    grid = CostGrid([[1, 1, 3], [1, INF, 1], [1, 1, 1]], resolution=2.0)
    nav = navigation_function(grid, (0, 0))
    assert nav[0, 1] == 2.0
    assert nav[0, 2] == 2.0 + 2.0 * (1 + 3) / 2
    assert nav[2, 2] == 8.0  # four orthogonal steps of cost 2
    assert nav[1, 2] == 10.0  # 6 + 4 over the top, 8 + 2 from below: both 10
    assert nav[1, 1] == INF


def test_no_corner_cutting():
    # Two obstacles touching at a corner: the diagonal between them is closed.
    grid = CostGrid([[1, INF], [INF, 1]])
    assert navigation_function(grid, (0, 0))[1, 1] == INF
    # One obstacle: the diagonal is closed too, the detour costs 2 instead of sqrt(2).
    grid = CostGrid([[1, INF], [1, 1]])
    assert navigation_function(grid, (0, 0))[1, 1] == pytest.approx(2.0)
    grid = CostGrid([[1, 1], [1, 1]])
    assert navigation_function(grid, (0, 0))[1, 1] == pytest.approx(math.sqrt(2))


def test_map_edges_and_single_rows():
    row = CostGrid([[1.0, 2.0, 1.0, 4.0]])
    np.testing.assert_allclose(navigation_function(row, (0, 0)), [[0, 1.5, 3.0, 5.5]])
    col = CostGrid([[1.0], [3.0], [1.0]], resolution=0.5)
    np.testing.assert_allclose(navigation_function(col, (0, 2)), [[2.0], [1.0], [0.0]])
    single = CostGrid([[7.0]])
    assert navigation_function(single, (0, 0)).tolist() == [[0.0]]


def test_multi_source_is_min_of_single_sources():
    grid = random_grid(40, seed=11)
    cells = [(0, 0), (39, 39), (20, 5)]
    for c in cells:
        grid.cost[c[1], c[0]] = 1.0
    multi = navigation_function(grid, sources=cells)
    assert np.array_equal(navigation_function(grid, sources=np.array(cells)), multi)
    single = np.minimum.reduce([navigation_function(grid, c) for c in cells])
    np.testing.assert_allclose(multi, single, rtol=1e-12)
    ref = reference_dijkstra(grid.cost, grid.resolution, cells)
    np.testing.assert_allclose(multi, ref, rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(grids(max_side=8), st.data())
def test_symmetry(case, data):
    grid, a = case
    free = np.argwhere(np.isfinite(grid.cost))
    y, x = free[data.draw(st.integers(0, len(free) - 1))]
    b = (int(x), int(y))
    ab = navigation_function(grid, a)[b[1], b[0]]
    ba = navigation_function(grid, b)[a[1], a[0]]
    assert ab == pytest.approx(ba, rel=1e-12) or (ab == INF and ba == INF)


# -- bound ---------------------------------------------------------------------------------


@pytest.mark.parametrize("queue", QUEUES)
def test_bound_semantics(queue):
    grid = random_grid(80, seed=5, res=0.3)
    full = navigation_function(grid, (0, 0), queue=queue)
    finite = full[np.isfinite(full)]
    for bound in (0.0, 0.3, float(np.median(finite)), float(finite.max()), 1e9):
        nav = navigation_function(grid, (0, 0), bound=bound, queue=queue)
        inside = full <= bound
        assert np.array_equal(nav[inside], full[inside])
        assert np.all(np.isinf(nav[~inside]))
    # A bound exactly on a cell's value keeps that cell.
    b = float(np.sort(finite)[len(finite) // 3])
    nav = navigation_function(grid, (0, 0), bound=b, queue=queue)
    assert np.isfinite(nav[full == b]).all() and (full == b).any()


@settings(max_examples=60, deadline=None)
@given(grids(), st.floats(0.0, 40.0))
def test_bound_matches_unbounded(case, bound):
    grid, source = case
    full = navigation_function(grid, source)
    for queue in QUEUES:
        nav = navigation_function(grid, source, bound=bound, queue=queue)
        expected = np.where(full <= bound, full, INF)
        assert np.array_equal(nav, expected)


# -- paths ---------------------------------------------------------------------------------


@settings(max_examples=80, deadline=None)
@given(grids(), st.data())
def test_extract_path_cost_equals_nav(case, data):
    grid, source = case
    nav = navigation_function(grid, source)
    reach = np.argwhere(np.isfinite(nav))
    y, x = reach[data.draw(st.integers(0, len(reach) - 1))]
    path = extract_path(grid, nav, (int(x), int(y)))
    assert path.cells[0] == source and path.cells[-1] == (x, y)
    assert path.cost == nav[y, x]
    # Summed in path order, the step costs reproduce the navigation value exactly.
    assert path_cost(grid, path.cells) == pytest.approx(nav[y, x], rel=1e-12, abs=0)
    assert len(set(path.cells)) == len(path.cells)


def test_shortest_path_known_route():
    # A wall with one gap forces the path through (2, 2).
    c = np.ones((5, 5))
    c[:, 2] = INF
    c[2, 2] = 1.0
    grid = CostGrid(c, resolution=0.5)
    p = shortest_path(grid, (0, 0), (4, 0))
    assert (1, 2) in p.cells and (2, 2) in p.cells and (3, 2) in p.cells
    assert p.cells[0] == (0, 0) and p.cells[-1] == (4, 0)
    # The gap is entered and left orthogonally (diagonals would cut the wall's corners):
    # (0,0) -> (1,2) is one diagonal + one straight step, (1,2) -> (3,2) two straight steps,
    # (3,2) -> (4,0) again one diagonal + one straight.
    assert p.cost == pytest.approx(0.5 * (4 + 2 * math.sqrt(2)))
    assert p.length_cells == 7
    assert p.cost == pytest.approx(path_cost(grid, p.cells))
    # Same cost from the full navigation function.
    assert navigation_function(grid, (0, 0))[0, 4] == pytest.approx(p.cost)


def test_shortest_path_matches_full_navigation():
    grid = random_grid(70, seed=21)
    nav = navigation_function(grid, (0, 0))
    reach = np.argwhere(np.isfinite(nav))
    rng = np.random.default_rng(0)
    for y, x in reach[rng.choice(len(reach), 15, replace=False)]:
        p = shortest_path(grid, (0, 0), (int(x), int(y)))
        assert p.cost == nav[y, x]
        assert path_cost(grid, p.cells) == pytest.approx(p.cost, rel=1e-12)


def test_shortest_path_edge_cases():
    grid = CostGrid([[1, INF, 1], [1, INF, 1]])
    assert shortest_path(grid, (0, 0), (0, 0)) == GridPath(cells=[(0, 0)], cost=0.0)
    with pytest.raises(NoPathError, match=r"goal \(2, 0\) cannot be reached"):
        shortest_path(grid, (0, 0), (2, 0))
    open_grid = CostGrid(np.ones((1, 10)))
    with pytest.raises(NoPathError, match="within cost bound 3"):
        shortest_path(open_grid, (0, 0), (9, 0), bound=3)
    assert shortest_path(open_grid, (0, 0), (9, 0), bound=9).cost == pytest.approx(9.0)


def test_gridpath_world_coordinates():
    grid = CostGrid(np.ones((4, 3)), resolution=0.5, origin=(10.0, 20.0))
    p = shortest_path(grid, (0, 3), (2, 3))
    np.testing.assert_allclose(p.world(grid), [[10.25, 20.25], [10.75, 20.25], [11.25, 20.25]])


def test_step_costs_values():
    grid = CostGrid([[1, 3], [2, 1]], resolution=2.0)
    steps = step_costs(grid, [(0, 0), (1, 0), (1, 1), (0, 0)])
    np.testing.assert_allclose(steps, [2 * 2, 2 * 2, 2 * math.sqrt(2) * 1])
    assert path_cost(grid, [(0, 0)]) == 0.0
    assert step_costs(grid, []).shape == (0,)


# -- bad input -----------------------------------------------------------------------------


def test_bad_sources():
    grid = CostGrid([[1, INF], [1, 1]])
    with pytest.raises(InputError, match=r"source \(5, 0\) is outside the map"):
        navigation_function(grid, (5, 0))
    with pytest.raises(InputError, match=r"source \(-1, 0\) is outside"):
        navigation_function(grid, (-1, 0))
    with pytest.raises(InputError, match=r"source \(1, 0\) is inside an obstacle"):
        navigation_function(grid, (1, 0))
    for bad in ((1, 2, 3), "1;2", (0.5, 1), None, "a,b", 7):
        with pytest.raises(InputError):
            navigation_function(grid, bad)
    with pytest.raises(InputError, match="exactly one of source or sources"):
        navigation_function(grid, (0, 0), sources=[(0, 1)])
    with pytest.raises(InputError, match="sources is empty"):
        navigation_function(grid, sources=[])
    with pytest.raises(InputError, match=r"sources\[1\] \(1, 0\) is inside an obstacle"):
        navigation_function(grid, sources=[(0, 0), (1, 0)])
    assert navigation_function(grid, "0,1")[1, 1] == 1.0


def test_bad_bound_and_queue():
    grid = CostGrid(np.ones((2, 2)))
    for bad in (-1.0, float("nan"), "far"):
        with pytest.raises(InputError, match="bound must be"):
            navigation_function(grid, (0, 0), bound=bad)
    with pytest.raises(InputError, match="queue must be"):
        navigation_function(grid, (0, 0), queue="fibonacci")
    with pytest.raises(InputError, match="must be a CostGrid"):
        navigation_function(np.ones((2, 2)), (0, 0))
    with pytest.raises(InputError, match="then must be a pair"):
        navigation_function(grid, (0, 0), stop_at=(1, 1), then=3)
    # The bucket queue refuses cost ranges it cannot hold; "auto" takes the heap.
    wide = CostGrid([[1e-6, 1e3]])
    with pytest.raises(InputError, match="too wide for the bucket queue"):
        navigation_function(wide, (0, 0), queue="buckets")
    assert navigation_function(wide, (0, 0))[0, 1] == pytest.approx((1e-6 + 1e3) / 2)
    tiny = CostGrid([[5e-324, 5e-324, 1.0]])  # subnormal: bucket numbers would overflow
    np.testing.assert_allclose(navigation_function(tiny, (0, 0)), [[0.0, 5e-324, 0.5]])


def test_extract_path_bad_input():
    grid = CostGrid([[1, INF, 1], [1, INF, 1]])
    nav = navigation_function(grid, (0, 0))
    with pytest.raises(NoPathError, match=r"target \(2, 1\) cannot be reached"):
        extract_path(grid, nav, (2, 1))
    with pytest.raises(InputError, match="navigation function has shape"):
        extract_path(grid, nav[:, :2], (0, 1))
    with pytest.raises(InputError, match=r"target \(1, 0\) is inside an obstacle"):
        extract_path(grid, nav, (1, 0))
    with pytest.raises(InputError, match="does not belong to this grid"):
        extract_path(grid, np.full(grid.shape, 5.0), (0, 1))


@pytest.mark.parametrize(
    ("cells", "message"),
    [
        ([(0, 0), (2, 1)], r"cells 0 \(0, 0\) and 1 \(2, 1\) are not 8-neighbours"),
        ([(0, 0), (0, 0)], "are not 8-neighbours"),
        ([(0, 0), (1, 1)], r"diagonal step from cell 0 \(0, 0\) to \(1, 1\) cuts the corner"),
        ([(0, 1), (1, 1), (2, 1), (2, 0)], r"cell 3 \(2, 0\) is inside an obstacle"),
        ([(0, 0), (-1, 0)], r"cell 1 \(-1, 0\) is outside the map"),
        ([(0, 0, 0)], "sequence of \\(x, y\\) integer pairs"),
        ([(0.5, 0)], "integer pairs"),
        ("abc", "integer pairs"),
    ],
)
def test_step_costs_bad_input(cells, message):
    grid = CostGrid([[1, INF, INF], [1, 1, 1]])
    with pytest.raises(InputError, match=message):
        step_costs(grid, cells)


def test_warm_up_runs():
    warm_up()

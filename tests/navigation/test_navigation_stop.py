"""stop_at / then: a sweep that ends at a target, or goes on to a bound relative to its cost."""

from __future__ import annotations

import numpy as np
import pytest

from filterplan import CostGrid
from filterplan.errors import InputError
from filterplan.navigation import navigation_function


@pytest.mark.parametrize("queue", ["buckets", "heap"])
@pytest.mark.parametrize("then", [(1.0, 0.0), (1.1, 0.0), (1.0, 7.5), (1.3, 2.0)])
def test_then_bound_is_exact(queue, then):
    rng = np.random.default_rng(3)
    cost = rng.uniform(1, 3, (60, 80))
    cost[rng.random(cost.shape) < 0.2] = np.inf
    cost[0, 0] = cost[59, 79] = 1.0
    grid = CostGrid(cost, resolution=0.5)
    full = navigation_function(grid, (0, 0), queue=queue)
    d = full[59, 79]
    assert np.isfinite(d)
    got = navigation_function(grid, (0, 0), stop_at=(79, 59), then=then, queue=queue)
    limit = then[0] * d + then[1]
    inside = full <= limit
    np.testing.assert_array_equal(got[inside], full[inside])
    # beyond the limit a cell is +inf, or exact when its bucket was settled with the target's
    beyond = got[~inside]
    finite = np.isfinite(beyond)
    np.testing.assert_array_equal(beyond[finite], full[~inside][finite])
    assert finite.mean() < 0.05


def test_then_rejects_shrinking_bounds():
    with pytest.raises(InputError, match="then"):
        navigation_function(CostGrid(np.ones((4, 4))), (0, 0), stop_at=(3, 3), then=(0.5, 0.0))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_initial_costs_are_a_minimum_over_seeded_sources(seed):
    """Seeded sources: every cell costs min over sources of (seed + cost from that source)."""
    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, 4.0, size=(23, 31))
    cost[rng.random(cost.shape) < 0.15] = np.inf
    cost[0, :3] = cost[10, 10:13] = cost[20, 28:] = 1.0
    grid = CostGrid(cost, resolution=0.5)
    sources = np.array([(0, 0), (11, 10), (29, 20), (2, 0)])
    initial = np.array([3.0, 0.0, 7.25, 0.5])
    seeded = navigation_function(grid, sources=sources, initial=initial)
    each = [navigation_function(grid, tuple(s)) + v for s, v in zip(sources, initial, strict=True)]
    np.testing.assert_allclose(seeded, np.minimum.reduce(each), rtol=0, atol=1e-9)
    # a bound applies to the seeded totals; lists of cells work like arrays
    bounded = navigation_function(grid, sources=sources.tolist(), initial=initial, bound=9.0)
    ref = np.minimum.reduce(each)
    np.testing.assert_array_equal(np.isfinite(bounded), ref <= 9.0)


def test_initial_costs_bad_input():
    grid = CostGrid(np.ones((5, 5)))
    cells = np.array([(0, 0), (4, 4)])
    with pytest.raises(InputError, match="initial costs need sources"):
        navigation_function(grid, (0, 0), initial=[0.0])
    with pytest.raises(InputError, match="initial has 1 values for 2 sources"):
        navigation_function(grid, sources=cells, initial=[0.0])
    for bad in ([0.0, -1.0], [0.0, float("nan")], [0.0, float("inf")]):
        with pytest.raises(InputError, match="finite and >= 0"):
            navigation_function(grid, sources=cells, initial=bad)
    with pytest.raises(InputError, match="initial must be numbers"):
        navigation_function(grid, sources=cells, initial=["a", "b"])
    with pytest.raises(InputError, match="queue='heap' or 'auto'"):
        navigation_function(grid, sources=cells, initial=[0.0, 1.0], queue="buckets")
    # array sources are checked like any others
    with pytest.raises(InputError, match=r"sources\[1\] \(9, 9\) is outside the map"):
        navigation_function(grid, sources=np.array([(0, 0), (9, 9)]))
    blocked = CostGrid(np.where(np.eye(5, dtype=bool), np.inf, 1.0))
    with pytest.raises(InputError, match=r"sources\[0\] \(0, 0\) is inside an obstacle"):
        navigation_function(blocked, sources=np.array([(0, 0), (1, 0)]))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_cheapest_to_targets_is_the_minimum_over_targets(seed):
    """A* with an exact cost to goal: the cheapest (cost + heuristic) over target cells."""
    from filterplan.navigation import cheapest_to_targets

    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, 3.0, size=(27, 33))
    cost[rng.random(cost.shape) < 0.2] = np.inf
    cost[1, 1:4] = cost[25, 29:32] = 1.0
    grid = CostGrid(cost, resolution=0.25)
    to_goal = navigation_function(grid, (30, 25))
    # a restriction of the grid keeps the heuristic consistent
    sub = CostGrid(np.where(rng.random(cost.shape) < 0.1, np.inf, cost), resolution=0.25)
    sub.cost[1, 1:4] = 1.0
    targets = rng.random(cost.shape) < 0.05
    sources = np.array([(1, 1), (3, 1)])
    initial = np.array([0.0, 0.75])
    d = navigation_function(sub, sources=sources, initial=initial)
    want = float(np.min(np.where(targets, d + to_goal, np.inf)))
    got = cheapest_to_targets(sub, sources, targets, to_goal, initial=initial)
    assert got == pytest.approx(want, rel=1e-12) or (np.isinf(got) and np.isinf(want))
    # nothing within the bound: +inf
    if np.isfinite(want):
        assert cheapest_to_targets(sub, sources, targets, to_goal, initial=initial, bound=want) == (
            pytest.approx(want)
        )
        assert np.isinf(
            cheapest_to_targets(sub, sources, targets, to_goal, initial=initial, bound=want * 0.99)
        )


def test_cheapest_to_targets_bad_input():
    from filterplan.navigation import cheapest_to_targets

    grid = CostGrid(np.ones((4, 4)))
    t = np.zeros((4, 4), bool)
    with pytest.raises(InputError, match="targets must have the grid's shape"):
        cheapest_to_targets(grid, [(0, 0)], np.zeros((3, 3), bool), np.zeros((4, 4)))
    with pytest.raises(InputError, match="heuristic must be >= 0"):
        cheapest_to_targets(grid, [(0, 0)], t, np.full((4, 4), -1.0))
    with pytest.raises(InputError, match="grid must be a CostGrid"):
        cheapest_to_targets(np.ones((4, 4)), [(0, 0)], t, np.zeros((4, 4)))
    assert np.isinf(cheapest_to_targets(grid, [(0, 0)], t, np.zeros((4, 4))))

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

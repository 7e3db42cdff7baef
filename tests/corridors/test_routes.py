"""CorridorPlan.route: the best grid path inside a sequence's corridors."""

from __future__ import annotations

import numpy as np
import pytest
from test_corridors import H, staged_map

from filterplan import CostGrid, plan_corridors
from filterplan.corridors.routes import tube_mask
from filterplan.errors import InputError
from filterplan.navigation import path_cost, shortest_path


def test_route_of_each_sequence_is_a_valid_path_in_its_tube():
    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1]])
    grid = CostGrid(cost)
    start, goal = (2, H // 2), (cost.shape[1] - 3, H // 2)
    plan = plan_corridors(grid, start, goal, "40%")
    best = shortest_path(grid, start, goal).cost
    routes = [plan.route(s, grid) for s in plan.sequences()]
    assert routes[0].cost == pytest.approx(best, rel=1e-9)
    for s, r in zip(plan.sequences(), routes, strict=True):
        assert r.cells[0] == start and r.cells[-1] == goal
        assert path_cost(grid, r.cells) == pytest.approx(r.cost, rel=1e-9)
        tube = tube_mask(plan, s)
        assert all(tube[y, x] for x, y in r.cells)
    # four tunnel combinations, four different routes
    assert len({tuple(r.cells) for r in routes}) == len(routes) == 4


def test_route_from_a_later_cell_and_bad_inputs():
    cost, _ = staged_map([[1.0, 1.2]])
    grid = CostGrid(cost)
    start, goal = (2, H // 2), (cost.shape[1] - 3, H // 2)
    plan = plan_corridors(grid, start, goal, "40%")
    seq = plan.best()
    r = plan.route(seq, grid)
    mid = r.cells[len(r.cells) // 2]
    rest = plan.route(seq, grid, start=mid)
    assert rest.cells[0] == mid and rest.cells[-1] == goal
    assert rest.cost < r.cost
    with pytest.raises(InputError, match="corridor"):
        plan.route([("c999", 1)], grid)
    with pytest.raises(InputError, match="map"):
        plan.route(seq, CostGrid(np.ones((5, 5))))


def test_sequences_with_the_map_report_their_routes_costs():
    """With the grid each sequence's ``cost`` is its route's; ``crossing_cost`` (the order of
    enumeration, what a symbolic planner adds up) stays the sum of its crossing costs."""
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(160, 1, 0.12)
    grid = CostGrid(cost)
    plan = plan_corridors(grid, *corner_cells(cost), "10%")
    bare = list(plan.sequences(limit=8))
    timed = plan.k_best(8, grid=grid)
    assert [s.corridors for s in bare] == [s.corridors for s in timed]
    for b, t in zip(bare, timed, strict=True):
        assert b.cost == b.crossing_cost == t.crossing_cost == t.cost_units / plan.cost_scale
        assert t.cost == pytest.approx(plan.route(t, grid).cost, rel=1e-12)
    assert plan.best(grid=grid).cost == pytest.approx(shortest_path(grid, *corner_cells(cost)).cost)
    assert any(abs(t.cost - t.crossing_cost) > 1e-6 for t in timed)  # they do differ


def test_a_route_from_a_cell_of_the_route_past_its_first_cut_carries_on():
    """A rover under way stands past its corridor's cut, perhaps outside that corridor's own
    cells (in a junction's zone, a neighbour's cells): its route on must not go back to cross
    the cut again. From any cell of the best route between its first and second cut the route
    of the same sequence costs what the rest of the best route costs."""
    from filterplan.corridors.routes import SOFT, _room
    from filterplan.maps.synthetic import blob_terrain, corner_cells, forest_terrain

    checked = 0
    for make, seed in ((blob_terrain, 0), (blob_terrain, 1), (forest_terrain, 0)):
        cost = make(160, seed, 0.12)
        grid = CostGrid(cost)
        plan = plan_corridors(grid, *corner_cells(cost), "10%")
        for seq in plan.k_best(3):
            pairs = list(zip(seq.corridors, seq.directions, strict=True))
            _, layer = _room(plan, pairs)
            route = plan.route(seq, grid)
            lay = np.array([layer[y, x] for x, y in route.cells]) % SOFT
            hits = [int(np.argmax(lay == k)) for k in (0, 1) if (lay == k).any()]
            if len(hits) < 2:
                continue
            steps = np.concatenate(
                [
                    [0.0],
                    np.cumsum(
                        np.diff(
                            np.array(
                                [
                                    path_cost(grid, route.cells[: i + 1])
                                    for i in range(len(route.cells))
                                ]
                            )
                        )
                    ),
                ]
            )
            for i in range(hits[0] + 2, hits[1] - 1, max(1, (hits[1] - hits[0]) // 4)):
                on = plan.route(seq, grid, start=route.cells[i])
                assert on.cost <= route.cost - steps[i] + 1e-6, (seq.corridors, i)
                checked += 1
    assert checked >= 10

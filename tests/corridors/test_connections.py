"""Connection costs: a sequence's cost without the map is its route's where neighbouring
crossings interact (filterplan.corridors.connections)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from filterplan import CorridorPlan, CostGrid, plan_corridors


def _two_in_a_row():
    """Two obstacles in a row, the second nearer the north side: going south round the first
    and north round the second zig-zags, which the crossings' own regrets do not see."""
    cost = np.ones((60, 220))
    cost[18:42, 50:70] = np.inf
    cost[10:36, 140:160] = np.inf
    grid = CostGrid(cost)
    return grid, plan_corridors(grid, (3, 30), (216, 30), "30%")


def test_the_cost_without_the_map_is_the_routes_where_crossings_interact():
    grid, plan = _two_in_a_row()
    seqs = list(plan.sequences())
    assert len(seqs) == 4
    routes = [plan.route(q, grid).cost for q in seqs]
    for q, r in zip(seqs, routes, strict=True):
        assert q.cost == pytest.approx(r, rel=1e-3)
    # crossing costs alone miss the zig-zag by 2-4 %: the connections are what fixes it
    off = [abs(q.crossing_cost - r) / r for q, r in zip(seqs, routes, strict=True)]
    assert sum(e > 0.02 for e in off) == 2
    assert any(k.cost > 5 for k in plan.connections)
    assert any(k.cost < -5 for k in plan.connections)


def test_connection_costs_leave_counting_and_order_alone():
    grid, plan = _two_in_a_row()
    units = [q.cost_units for q in plan.sequences()]
    assert units == sorted(units) and units[0] == plan.best_cost_units
    assert plan.recount() == plan.num_sequences == 4
    # with the map each sequence's cost is its route's, whatever the connections say
    for q in plan.sequences(grid=grid):
        assert q.cost == plan.route(q, grid).cost


def test_connection_costs_round_trip_and_old_files_read_as_unmeasured():
    grid, plan = _two_in_a_row()
    back = CorridorPlan.from_json(plan.to_json())
    assert [k.cost for k in back.connections] == [k.cost for k in plan.connections]
    assert [q.cost for q in back.sequences()] == [q.cost for q in plan.sequences()]
    data = json.loads(plan.to_json())
    for k in data["connections"]:
        del k["cost"]  # a file written before connection costs
    old = CorridorPlan.from_json(json.dumps(data))
    assert [q.cost for q in old.sequences()] == [q.crossing_cost for q in plan.sequences()]


def test_an_update_measures_the_connections_again():
    grid, plan = _two_in_a_row()
    blocked = np.zeros(grid.shape, bool)
    blocked[42:, 58:60] = True  # the way south round the first obstacle is cut
    up = plan.update(blocked, grid)
    inner = grid.copy(cost=np.where(blocked, np.inf, grid.cost))
    seqs = list(up.sequences())
    assert len(seqs) == 2
    for q in seqs:
        assert q.cost == pytest.approx(up.route(q, inner).cost, rel=1e-3)


def test_regions_past_the_limit_get_no_connection_costs(monkeypatch):
    """Measuring connection costs costs about a quarter of a 4096² plan: regions larger than
    MAX_REGION_CELLS are left unmeasured, and their sequences' cost is their crossing cost."""
    import filterplan.corridors.connections as connections

    monkeypatch.setattr(connections, "MAX_REGION_CELLS", 100)
    grid, plan = _two_in_a_row()
    assert all(k.cost == 0.0 for k in plan.connections)
    assert [q.cost for q in plan.sequences()] == [q.crossing_cost for q in plan.sequences()]
    assert plan.num_sequences == 4

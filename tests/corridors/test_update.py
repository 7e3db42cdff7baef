"""CorridorPlan.update: re-costed for a blockage, against a full replan with the same bound."""

from __future__ import annotations

import numpy as np
import pytest
from test_corridors import H, staged_map

from filterplan import CorridorPlan, CostGrid, plan_corridors
from filterplan.errors import InputError, NoPathError
from filterplan.navigation import shortest_path


def _replan(
    plan: CorridorPlan, grid: CostGrid, blocked: np.ndarray
) -> tuple[CorridorPlan, CostGrid]:
    """A full replan on the blocked grid restricted to the old region, with the same bound."""
    cost = np.where(blocked | ~plan.region_mask(), np.inf, grid.cost)
    inner = CostGrid(cost, resolution=grid.resolution)
    opt = shortest_path(inner, plan.start, plan.goal).cost
    return plan_corridors(inner, plan.start, plan.goal, plan.bound - opt), inner


def _routes(plan: CorridorPlan, grid: CostGrid) -> dict[tuple, float]:
    return {tuple(plan.route(s, grid).cells): s.cost for s in plan.sequences()}


def _staged():
    cost, boxes = staged_map([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]])
    grid = CostGrid(cost)
    plan = plan_corridors(grid, (2, H // 2), (cost.shape[1] - 3, H // 2), "40%")
    return grid, boxes, plan


@pytest.mark.parametrize(("wall", "tunnel"), [(0, 0), (1, 0), (1, 1), (2, 1)])
def test_a_cut_tunnel_drops_its_corridor_and_matches_a_replan(wall, tunnel):
    grid, boxes, plan = _staged()
    blocked = np.zeros(grid.shape, bool)
    x0, _, y0, y1 = boxes[wall][tunnel]
    blocked[y0:y1, x0 + 8 : x0 + 10] = True
    up = plan.update(blocked, grid)
    re, inner = _replan(plan, grid, blocked)
    assert up.num_sequences == re.num_sequences < plan.num_sequences
    assert up.bound == plan.bound and up.region_rle == plan.region_rle
    mine, theirs = _routes(up, inner), _routes(re, inner)
    assert set(mine) == set(theirs)  # the same routes, cell by cell
    for cells, cost in mine.items():
        assert cost == pytest.approx(theirs[cells], abs=0.1)  # plan units of 0.1 s
    for s in up.sequences():  # and no route goes through the blockage
        assert not any(blocked[y, x] for x, y in up.route(s, inner).cells)


def test_a_partial_blockage_keeps_the_corridor_and_raises_its_cost():
    grid, boxes, plan = _staged()
    blocked = np.zeros(grid.shape, bool)
    x0, _, y0, y1 = boxes[1][0]
    blocked[y0 + 2 : y1, x0 + 8 : x0 + 10] = True  # the tunnel narrows to two cells
    up = plan.update(blocked, grid)
    re, inner = _replan(plan, grid, blocked)
    assert up.num_sequences == plan.num_sequences == re.num_sequences
    assert up.best_cost > plan.best_cost
    mine, theirs = _routes(up, inner), _routes(re, inner)
    assert set(mine) == set(theirs)
    for cells, cost in mine.items():
        assert cost == pytest.approx(theirs[cells], abs=0.1)


def test_update_from_a_plan_file_and_bad_inputs(tmp_path):
    grid, boxes, plan = _staged()
    back = CorridorPlan.from_json(plan.to_json())
    blocked = np.zeros(grid.shape, bool)
    x0, _, y0, y1 = boxes[0][0]
    blocked[y0:y1, x0 + 5] = True
    assert back.update(blocked, grid) == plan.update(blocked, grid)
    everything = np.zeros(grid.shape, bool)
    for b in boxes[1]:
        everything[b[2] : b[3], b[0] + 5] = True
    with pytest.raises(NoPathError, match="no way to the goal"):
        plan.update(everything, grid)
    with pytest.raises(InputError, match="boolean array"):
        plan.update(np.zeros((3, 3), bool), grid)
    with pytest.raises(InputError, match="CostGrid"):
        plan.update(blocked, "grid")


@pytest.mark.parametrize("index", [164, 230])
def test_update_where_a_median_ends_outside_its_corridors_cells(shared_data, index):
    """Worlds of the default mission family (rmtst01, DFKI) whose plans have corridors with a
    median that ends outside the box of their own cells: updating for a blocked patch once
    raised IndexError there; now it gives a plan (or says in one line that none is left)."""
    from filterplan.missions.family import DEFAULT_FAMILY, load_family, sample_world_of

    w = sample_world_of(load_family(DEFAULT_FAMILY), index)
    plan, grid = w.plan.plan, w.mission.grid
    for r in w.mission.regions:
        try:
            up = plan.update(r.mask(grid.shape), grid)
        except (InputError, NoPathError):
            continue
        assert up.num_sequences >= 1 and up.bound == plan.bound


def test_renamed_follows_corridors_whose_ids_shift_when_one_is_dropped():
    from filterplan.corridors.update import renamed

    grid, boxes, plan = _staged()
    blocked = np.zeros(grid.shape, bool)
    x0, _, y0, y1 = boxes[0][0]
    blocked[y0:y1, x0 + 8 : x0 + 10] = True  # cuts a tunnel of the first wall
    up = plan.update(blocked, grid)
    names = renamed(plan, up)
    assert len(names) == len(up.corridors) < len(plan.corridors)
    assert any(old != new for old, new in names.items())  # the numbering moved
    for old, new in names.items():
        assert plan.corridor[old].median == up.corridor[new].median
    assert renamed(up, plan) == {v: k for k, v in names.items()}


def test_a_corridor_cut_away_leaves_its_twin_without_a_cut():
    """Two corridors from the start's region to the next one, a blockage cuts one: the other
    is on no cycle any more, so (as in a replan) its cut no longer binds its route, and the
    dropped corridor's cut no longer blocks what is left of its cells. Before, the updated
    plan's first route was 4 % above the blocked map's optimum (a cut that the optimum goes
    round), and its cost 4 % above its route."""
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(200, seed=18, coverage=0.1)
    start, goal = corner_cells(cost)
    grid = CostGrid(cost)
    plan = plan_corridors(grid, start, goal, "10%")
    assert [(c.entry, c.exit) for c in plan.corridors] == [
        ("rstart", "r1"), ("rstart", "r1"), ("r1", "rgoal")
    ]  # fmt: skip
    yy, xx = np.mgrid[0:200, 0:200]
    blocked = (xx - 50) ** 2 + (yy - 75) ** 2 <= 49
    up = plan.update(blocked, grid)
    assert len(up.corridors) == 2
    inner = CostGrid(np.where(blocked | ~plan.region_mask(), np.inf, cost))
    optimum = shortest_path(inner, start, goal).cost
    best = up.best()
    route = up.route(best, inner)
    assert route.cost == pytest.approx(optimum, rel=1e-9)
    assert best.cost == pytest.approx(route.cost, rel=1e-3)
    assert not any(blocked[y, x] for x, y in route.cells)
    re, _ = _replan(plan, grid, blocked)
    assert re.best().cost == pytest.approx(best.cost, rel=1e-3)

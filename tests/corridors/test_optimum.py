"""The optimum's own sequence comes first (filterplan.corridors.optimum)."""

from __future__ import annotations

import numpy as np
import pytest

from filterplan.corridors import plan_corridors
from filterplan.corridors.costs import crossing_costs
from filterplan.corridors.optimum import optimum_first, optimum_sequence
from filterplan.corridors.recount import plan_topology, recounted
from filterplan.maps import CostGrid
from filterplan.maps.synthetic import blob_terrain, corner_cells, forest_terrain
from filterplan.navigation import navigation_function, shortest_path


@pytest.mark.parametrize("world", [89, 259, 299, 302])
def test_the_optimum_goes_first_where_a_cut_misread_it(shared_data, world):
    """In these worlds of the default mission family the optimal path slips round the end of a
    cut (a corridor's partition cells past it; a goal inside another corridor's cells), so its
    own sequence showed regrets and came second or third, +0.7, +4.8 and +2.3 % above the
    optimum (in 89 it tied with one whose route is +0.3 %). Its regrets are now 0, its
    crossing cost is the optimum's and its route the optimum, by either rule."""
    from filterplan.missions.family import DEFAULT_FAMILY, load_family, sample_world_of

    w = sample_world_of(load_family(DEFAULT_FAMILY), world)
    plan, grid = w.plan.plan, w.mission.grid
    optimum = shortest_path(grid, tuple(w.mission.start), tuple(w.mission.goal)).cost
    best = plan.best()
    assert best.cost == pytest.approx(optimum, rel=1e-3)
    for by in ("cuts", "homotopy"):
        assert plan.route(best, grid, by=by).cost == pytest.approx(optimum, rel=1e-3)
    assert plan.recount() == plan.num_sequences


def _planned(make, seed: int, margin: str = "10%"):
    cost = make(120, seed, 0.1)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    return grid, start, goal, plan_corridors(grid, start, goal, margin)


@pytest.mark.parametrize("make", [blob_terrain, forest_terrain])
def test_a_plan_recounted_with_its_own_regrets_is_the_same_plan(make):
    """The mending recounts from the corridors' regrets (recount.recounted): with nothing
    changed it gives back the plan's sequences at the same costs, its count and bound. (The
    potentials may differ: the plan's were made with corridors that no sequence kept.)"""
    for seed in range(3):
        grid, start, goal, plan = _planned(make, seed)
        h = navigation_function(grid, goal)
        topo, _ = plan_topology(plan)
        regrets = [(c.regret, c.backward_regret) for c in plan.corridors]
        portals = np.array([r.rep for r in topo.regions], dtype=np.int64).reshape(-1, 2)
        margin = int(np.floor(plan.margin_s * plan.cost_scale + 1e-9))
        costs, _ = crossing_costs(topo, regrets, portals, h, plan.cost_scale, margin)
        again = recounted(plan, topo, costs, h, plan.optimal_cost)
        seqs = [(s.corridors, s.directions, s.cost_units) for s in again.sequences(limit=60)]
        assert seqs == [(s.corridors, s.directions, s.cost_units) for s in plan.sequences(limit=60)]
        assert again.num_sequences == plan.num_sequences
        assert again.sequence_bound_units == plan.sequence_bound_units


@pytest.mark.parametrize("make", [blob_terrain, forest_terrain])
def test_the_first_sequence_is_the_optimal_paths_own(make):
    """On cluttered maps the first sequence goes round the route choices as the optimal path
    does, and mending a plan whose first sequence is the optimum's changes nothing."""
    for seed in range(3):
        grid, start, goal, plan = _planned(make, seed)
        path = np.asarray(shortest_path(grid, start, goal).cells)
        seq = optimum_sequence(plan, path)
        assert seq is not None and seq.corridors == plan.best().corridors
        h = navigation_function(grid, goal)
        assert optimum_first(plan, grid, path, h) is plan


def test_a_tie_at_regret_zero_goes_the_optimums_way():
    """A 200² forest (seed 9, 15 % trees, corner to corner, 10 %): the cut of c2 read the
    optimum as crossing it, so [c1, c2, c4] tied with the optimum's [c1, c3, c4] at regret 0
    and came first, its route 0.5 % dearer. It is now charged that excess: the optimum's
    sequence comes first, and the other's crossing cost is its route's."""
    cost = forest_terrain(200, 9, 0.15)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    optimum = shortest_path(grid, start, goal).cost
    plan = plan_corridors(grid, start, goal, "10%")
    first, second = plan.k_best(2)
    for by in ("cuts", "homotopy"):
        assert plan.route(first, grid, by=by).cost == pytest.approx(optimum, rel=1e-3)
    assert second.cost == pytest.approx(plan.route(second, grid).cost, rel=1e-3)


def test_where_the_cuts_and_the_class_disagree_the_optimums_sequence_goes_first():
    """Blob clutter 1024², 20 %, corner to corner, 5 %: the optimum's own sequence (by its
    word) has a tube route 1.3 % above the optimum, the first sequence by the cuts 0.4 %. While
    ``route``'s default was the tube route, mending it first would have made the first route
    worse, and the plan stayed as the cuts made it. With the cheaper of the tube route and the
    route by homotopy class as the default its route is the optimum, so it is mended first:
    first route and first crossing cost are the optimum's."""
    cost = blob_terrain(1024, seed=0, coverage=0.2)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    optimum = shortest_path(grid, start, goal).cost
    plan = plan_corridors(grid, start, goal, "5%")
    path = np.asarray(shortest_path(grid, start, goal).cells)
    best = plan.best()
    seq = optimum_sequence(plan, path)
    assert seq is not None and seq.corridors == best.corridors
    assert plan.route(best, grid, by="cuts").cost > optimum * 1.005
    assert plan.route(best, grid).cost == pytest.approx(optimum, rel=1e-9)
    assert abs(best.crossing_cost - optimum) <= len(best.corridors) / plan.cost_scale


@pytest.mark.parametrize(("seed", "margin"), [(12, "10%"), (4, "20%"), (23, "10%")])
def test_the_first_sequence_costs_the_optimum_where_its_cuts_overcharged_it(seed, margin):
    """Blob clutter 160², 15 % (8 % for seed 23), corner to corner: the optimal path steps on
    the cuts of the first sequence's corridors and on no other, yet that sequence was charged
    regrets (+3.85, +1.56, +1.0 % above the optimum: the optimum touches a merged corridor's
    cuts several times, passing one's end). By the cuts' own account it is the optimum's
    sequence, so its regrets are 0 and its crossing cost is the optimum's, as is its route by
    homotopy class. (Its tube route is not, for seed 12: 457.7 s against 420.5 s, before this
    mending too — the optimum steps on those cuts but not once each in the sequence's order.)"""
    cost = blob_terrain(160, seed=seed, coverage=0.08 if seed == 23 else 0.15)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    optimum = shortest_path(grid, start, goal).cost
    plan = plan_corridors(grid, start, goal, margin)
    best = plan.best()
    tolerance = len(best.corridors) / plan.cost_scale  # each crossing rounded to a unit
    assert abs(best.crossing_cost - optimum) <= tolerance
    assert plan.route(best, grid, by="homotopy").cost == pytest.approx(optimum, rel=1e-3)
    assert plan.recount() == plan.num_sequences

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
    """With the grid each sequence's ``cost`` is its route's (without, its crossing and
    connection costs); ``crossing_cost`` (the order of enumeration, what a symbolic planner
    adds up) stays the sum of its crossing costs."""
    from filterplan.corridors.connections import sequence_estimate
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(160, 1, 0.12)
    grid = CostGrid(cost)
    plan = plan_corridors(grid, *corner_cells(cost), "10%")
    bare = list(plan.sequences(limit=8))
    timed = plan.k_best(8, grid=grid)
    assert [s.corridors for s in bare] == [s.corridors for s in timed]
    for b, t in zip(bare, timed, strict=True):
        assert b.crossing_cost == t.crossing_cost == t.cost_units / plan.cost_scale
        steps = list(zip(b.corridors, b.directions, strict=True))
        assert b.cost == sequence_estimate(plan, steps, b.crossing_cost)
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


def test_routes_by_homotopy_go_round_the_choices_as_their_chains_do():
    """``by="homotopy"``: each route is a valid path whose word of ray crossings is its
    sequence's chain's; different sequences, different routes; the tunnel map's four
    combinations keep four routes, and the first is the optimum."""
    from filterplan.corridors.homotopy import chain_word, reduced, word_of

    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1]])
    grid = CostGrid(cost)
    start, goal = (2, H // 2), (cost.shape[1] - 3, H // 2)
    plan = plan_corridors(grid, start, goal, "40%")
    routes = [plan.route(s, grid, by="homotopy") for s in plan.sequences()]
    assert routes[0].cost == pytest.approx(shortest_path(grid, start, goal).cost, rel=1e-9)
    words = set()
    for s, r in zip(plan.sequences(), routes, strict=True):
        assert r.cells[0] == start and r.cells[-1] == goal
        assert path_cost(grid, r.cells) == pytest.approx(r.cost, rel=1e-9)
        chain = chain_word(plan, list(zip(s.corridors, s.directions, strict=True)), plan.rays)
        assert reduced(word_of(r.cells, plan.rays)) == chain
        words.add(tuple(chain))
    assert len(words) == len({tuple(r.cells) for r in routes}) == len(routes) == 4
    with pytest.raises(InputError, match="by must be"):
        plan.route(plan.best(), grid, by="tube")


@pytest.mark.parametrize("world", [205, 241])
def test_homotopy_routes_cross_a_link_whose_cut_walls_off_the_optimum(shared_data, world):
    """The defect routes by homotopy mend (docs/corridors.md, "Accuracy"): in these two worlds
    of the default mission family (AcrosstheCape) the optimum runs through the cells of a short
    link across an open junction that the cheapest sequence does not use, across that link's
    cut, so the tube's route is dearer (+0.6 and +1.7 %); by homotopy it is the optimum."""
    from filterplan.missions.family import DEFAULT_FAMILY, load_family, sample_world_of

    w = sample_world_of(load_family(DEFAULT_FAMILY), world)
    plan, grid = w.plan.plan, w.mission.grid
    optimum = shortest_path(grid, tuple(w.mission.start), tuple(w.mission.goal)).cost
    best = plan.best()
    assert plan.route(best, grid, by="cuts").cost > optimum * 1.005  # the tube's
    assert plan.route(best, grid, by="homotopy").cost == pytest.approx(optimum, rel=1e-9)
    assert plan.route(best, grid).cost == pytest.approx(optimum, rel=1e-9)  # the default's


@pytest.mark.parametrize(("seed", "margin", "k"), [(12, "10%", 6), (37, "20%", 10)])
def test_the_default_route_is_the_cheaper_of_the_tube_and_the_homotopy_class(seed, margin, k):
    """Blob clutter, 160², 15 %. Seed 12 at 10 %: the optimum passes c4's end regions without
    entering c4's cells, so it steps on no cut of c4 or c5 and the first sequence's tube route
    is 8.9 % dearer; its route by homotopy class is the optimum, and that is the route
    ``route`` gives. Seed 37 at 20 %: c7 and c8 run side by side with no ray between them, so
    [c2, c7, c9] and [c2, c8, c9] have one class route; it crosses c8's cut instead of c7's,
    so it is [c2, c8, c9]'s, and [c2, c7, c9] keeps its tube route. Every route is one of the
    two, never dearer than the tube's, the first is the optimum and no two share one."""
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(160, seed=seed, coverage=0.15)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    plan = plan_corridors(grid, start, goal, margin)
    optimum = shortest_path(grid, start, goal).cost
    seqs = plan.k_best(k)
    assert plan.route(seqs[0], grid).cost == pytest.approx(optimum, rel=1e-9)
    routes, cheaper_class = [], 0
    for q in seqs:
        tube, hom = (plan.route(q, grid, by=b) for b in ("cuts", "homotopy"))
        r = plan.route(q, grid)
        assert r.cells in (tube.cells, hom.cells) and r.cost <= tube.cost
        cheaper_class += hom.cost < tube.cost * (1 - 1e-9)
        routes.append(r)
    assert cheaper_class > 0
    assert len({tuple(r.cells) for r in routes}) == len(routes)


@pytest.mark.parametrize("world", [137, 243, 246])
def test_a_corridor_whose_cells_ring_an_obstacle_is_measured_across_its_cut(shared_data, world):
    """In these worlds of the default mission family a corridor's cells go right round an
    obstacle that its cut does not reach, so the cut left them in one piece and the crossing's
    regret was not measured: the median's travel time stood in and put a sequence first whose
    route was +1.4 %, +25.9 % and +10.8 % above the optimum. The ring is now split along the
    median (costs._split_along) and the first sequence's route is the optimum."""
    from filterplan.missions.family import DEFAULT_FAMILY, load_family, sample_world_of

    w = sample_world_of(load_family(DEFAULT_FAMILY), world)
    plan, grid = w.plan.plan, w.mission.grid
    optimum = shortest_path(grid, tuple(w.mission.start), tuple(w.mission.goal)).cost
    for by in ("cuts", "homotopy"):
        assert plan.route(plan.best(), grid, by=by).cost == pytest.approx(optimum, rel=1e-3)


def test_a_homotopy_route_from_a_cell_of_the_route_carries_on():
    """A rover under way on a route by homotopy, anywhere along it (in a junction's zone, a
    neighbour's cells): the route on costs what the rest of the route costs."""
    from filterplan.manager.routing import route_cost
    from filterplan.maps.synthetic import blob_terrain, corner_cells, forest_terrain

    checked = 0
    for make, seed in ((blob_terrain, 0), (blob_terrain, 1), (forest_terrain, 0)):
        cost = make(160, seed, 0.12)
        grid = CostGrid(cost)
        plan = plan_corridors(grid, *corner_cells(cost), "10%")
        for seq in plan.k_best(3):
            route = plan.route(seq, grid, by="homotopy")
            done = route_cost(grid, np.asarray(route.cells))
            for i in range(1, len(route.cells) - 1, max(1, len(route.cells) // 9)):
                on = plan.route(seq, grid, start=route.cells[i], by="homotopy")
                assert on.cost <= route.cost - done[i] + 1e-6, (seq.corridors, i)
                checked += 1
    assert checked >= 60


def test_joins_of_an_end_region_are_its_single_joins():
    """One search per end region gives the same arms as one join per corridor end, also for
    ends outside the zone (off its box too) and for the region's own cell."""
    from filterplan.corridors.homotopy import join, joins
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(200, seed=3, coverage=0.12)
    start, goal = corner_cells(cost)
    plan = plan_corridors(CostGrid(cost), start, goal, "20%")
    filled = plan.corridor_partition() >= 0
    checked = 0
    for r in plan.end_regions:
        a = tuple(r.cell)
        ends = [tuple(c.median[0]) for c in plan.corridors if c.entry == r.id]
        ends += [tuple(c.median[-1]) for c in plan.corridors if c.exit == r.id]
        ends += [a, (0, 0), (199, 199)]  # itself; far corners, off the zone's box
        got = joins(a, ends, filled, plan.zones[r.id])
        for b, path in zip(ends, got, strict=True):
            np.testing.assert_array_equal(path, join(a, b, filled, plan.zones[r.id]))
            checked += 1
    assert checked >= 3 * len(plan.end_regions) + 2


def test_a_route_by_homotopy_makes_the_excursions_its_chain_makes():
    """Blob clutter 160² (seed 3, 15 %, corner to corner, 10 %): the chain of [c1, c3, c7, c8,
    c10, c12] crosses a ray and comes back (its letters 2 0 4 8 9), and the region leaves no
    way to read 2 0 4 without that excursion. The route search once allowed only the letters
    of the reduced word, found no path, and the rover lost that alternative (NoPathError);
    every sequence now has a route, whose word is its chain's."""
    from filterplan.corridors.homotopy import chain_word, reduced, word_of
    from filterplan.maps.synthetic import blob_terrain, corner_cells

    cost = blob_terrain(160, seed=3, coverage=0.15)
    grid = CostGrid(cost)
    start, goal = corner_cells(cost)
    plan = plan_corridors(grid, start, goal, "10%")
    for seq in plan.k_best(10):
        pairs = list(zip(seq.corridors, seq.directions, strict=True))
        route = plan.route(seq, grid, by="homotopy")
        cells = np.asarray(route.cells)
        assert reduced(word_of(cells, plan.rays)) == chain_word(plan, pairs, plan.rays)
        assert route.cost == pytest.approx(path_cost(grid, route.cells))

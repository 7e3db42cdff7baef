"""Corridor plans on real and random maps: coverage of independent near-optimal paths,
properties on random maps, and the DFKI track at several margins."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from filterplan import CostGrid
from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError, NoPathError
from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map
from filterplan.navigation import path_cost, shortest_path


def route_of(corridor_of_cell: np.ndarray, cells, min_run: int = 3) -> list[int]:
    """Corridor indices a path passes through, in order (short brushes with a corridor dropped)."""
    labels = [int(corridor_of_cell[y, x]) for x, y in cells]
    runs: list[list[int]] = []
    for lab in labels:
        if runs and runs[-1][0] == lab:
            runs[-1][1] += 1
        else:
            runs.append([lab, 1])
    kept = [lab for lab, n in runs if lab >= 0 and n >= min_run]
    out: list[int] = []
    for lab in kept:
        if not out or out[-1] != lab:
            out.append(lab)
    return out


def test_independent_near_optimal_paths_follow_plan_sequences():
    grid = load_default_map()
    res = plan_corridors_full(grid, DEFAULT_START, DEFAULT_GOAL, "10%")
    plan = res.plan
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    # the cells of each sequence: those of its corridors, a few cells of slack around them
    seq_cells = []
    for s in plan.sequences():
        m = np.isin(res.corridor_of_cell, [index[c] for c in s.corridors])
        seq_cells.append(ndimage.binary_dilation(m, iterations=3))
    rng = np.random.default_rng(7)
    checked = covered = 0
    for _ in range(25):
        noisy = grid.cost * rng.uniform(0.85, 1.15, grid.shape)
        p = shortest_path(CostGrid(noisy, resolution=grid.resolution), DEFAULT_START, DEFAULT_GOAL)
        if path_cost(grid, p.cells) > plan.bound:
            continue
        checked += 1
        xy = np.asarray(p.cells)
        assert res.region.mask[xy[:, 1], xy[:, 0]].all(), "a near-optimal path left the region"
        owner = res.corridor_of_cell[xy[:, 1], xy[:, 0]]
        assert (owner >= 0).mean() > 0.95, "the corridors' cells do not cover the region"
        # the path follows a sequence when most of it runs through that sequence's cells (a
        # path cuts across the corners of neighbouring corridors at crossroads: 80-90 % is
        # typical here; a route missing from the plan gives far less)
        if max(m[xy[:, 1], xy[:, 0]].mean() for m in seq_cells) >= 0.75:
            covered += 1
    assert checked >= 10
    assert covered / checked >= 0.9, f"only {covered} of {checked} paths follow a plan sequence"


def _is_subsequence(a, b) -> bool:
    it = iter(b)
    return all(x in it for x in a)


@st.composite
def random_map(draw):
    seed = draw(st.integers(0, 10_000))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(30, 70))
    cost = ndimage.gaussian_filter(rng.random((n, n)), 3)
    cost = 1.0 + 2.0 * (cost - cost.min()) / (np.ptp(cost) or 1)
    blobs = ndimage.gaussian_filter(rng.random((n, n)), 2.5)
    cost[blobs > np.quantile(blobs, draw(st.sampled_from([0.8, 0.9, 0.95])))] = np.inf
    cost[:3, :3] = 1.0
    cost[-3:, -3:] = 1.0
    margin = draw(st.sampled_from(["3%", "8%", "15%", 5.0]))
    return cost, margin


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_map())
def test_properties_on_random_maps(case):
    cost, margin = case
    grid = CostGrid(cost)
    n = cost.shape[0]
    try:
        res = plan_corridors_full(grid, (1, 1), (n - 2, n - 2), margin)
    except InputError as exc:  # too cluttered to count exactly is an honest answer
        assert "cluttered" in str(exc)
        assume(False)  # rejected, not passed: hypothesis fails if most examples end here
    except NoPathError:
        assume(False)
    plan = res.plan
    assert plan.num_sequences >= 1
    assert plan.recount() == plan.num_sequences
    seqs = list(plan.sequences(limit=500))
    if plan.num_sequences <= 500:
        assert len(seqs) == plan.num_sequences
    costs = [s.cost_units for s in seqs]
    assert costs == sorted(costs) and costs[0] == plan.best_cost_units
    for s in seqs:
        assert s.cost_units <= plan.sequence_bound_units
        assert len(set(s.places)) == len(s.places)
    for c in plan.corridors:
        med = np.asarray(c.median)
        assert np.isfinite(cost[med[:, 1], med[:, 0]]).all(), "a median crosses an obstacle"
        steps = np.abs(np.diff(med, axis=0)).max(axis=1)
        assert (steps == 1).all(), "a median is not 8-connected"
    assert res.region.mask[plan.start[1], plan.start[0]]
    assert res.region.mask[plan.goal[1], plan.goal[0]]


@pytest.mark.parametrize("margin", ["2%", "5%", "10%", "20%"])
def test_dfki_track_margins(shared_data, margin):
    from filterplan.maps.io import load_map

    d = shared_data / "dfki_test_track"
    grid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
    res = plan_corridors_full(grid, (865, 285), (76, 71), margin)
    plan = res.plan
    assert plan.optimal_cost == pytest.approx(shortest_path(grid, (865, 285), (76, 71)).cost)
    assert plan.bound == pytest.approx(plan.optimal_cost * (1 + float(margin[:-1]) / 100))
    assert plan.num_sequences >= 1 and plan.recount() == plan.num_sequences
    # sequence costs telescope to the optimum plus regrets: the best sequence is the optimal
    # route (never cheaper than the optimum, up to the rounding of its crossings to units)
    best = plan.best()
    slack = len(best.corridors) / plan.cost_scale
    assert plan.optimal_cost - slack <= plan.best_cost <= plan.optimal_cost * 1.005 + slack
    assert plan.sequence_bound == pytest.approx(plan.bound, abs=1.0 / plan.cost_scale)
    assert all(c.terrain for c in plan.corridors)
    assert all(abs(sum(c.terrain.values()) - 1) < 1e-9 for c in plan.corridors)
    assert plan.to_json() == type(plan).from_json(plan.to_json()).to_json()


def test_dfki_more_margin_more_alternatives(shared_data):
    from filterplan.maps.io import load_map

    d = shared_data / "dfki_test_track"
    grid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
    counts = [
        plan_corridors_full(grid, (865, 285), (76, 71), m).region.mask.sum()
        for m in ("2%", "10%", "20%")
    ]
    assert counts[0] < counts[1] < counts[2]


def test_schema_file_is_current():
    import json
    from pathlib import Path

    from filterplan import CorridorPlan

    p = Path(__file__).resolve().parents[2] / "docs" / "plan-schema.json"
    assert json.loads(p.read_text()) == json.loads(
        json.dumps(CorridorPlan.model_json_schema(), sort_keys=True)
    )


def _restricted_optimum(grid, res, seq):
    """Grid optimum inside one sequence: its corridors' cells and its end regions' discs."""
    from scipy import ndimage

    from filterplan import CostGrid
    from filterplan.corridors.skeleton import BorderDistance
    from filterplan.navigation import navigation_function

    plan = res.plan
    idx = {c.id: n for n, c in enumerate(plan.corridors)}
    allowed = np.isin(res.corridor_of_cell, [idx[c] for c in seq.corridors])
    allowed = ndimage.binary_dilation(allowed, iterations=2)
    border = BorderDistance(res.region.mask)
    yy, xx = np.mgrid[0 : grid.height, 0 : grid.width]
    for r in seq.places:
        cells = np.asarray(plan.end_region[r].cells)
        for (cx, cy), rad in zip(cells, border(cells) + 2, strict=True):
            allowed |= (xx - cx) ** 2 + (yy - cy) ** 2 <= rad * rad
    allowed &= res.region.mask
    inside = CostGrid(np.where(allowed, grid.cost, np.inf), resolution=grid.resolution)
    nav = navigation_function(inside, plan.start)
    return float(nav[plan.goal[1], plan.goal[0]])


def test_sequence_costs_match_the_grid_paths_they_stand_for(shared_data):
    """A sequence's cost is close to the best grid path through its corridors (not a bound)."""
    from filterplan.maps.io import load_map

    d = shared_data / "dfki_test_track"
    grid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
    res = plan_corridors_full(grid, (865, 285), (76, 71), "10%")
    errors = [s.cost / _restricted_optimum(grid, res, s) - 1.0 for s in res.plan.k_best(12)]
    # measured: median 1.1 %, max 6.7 % (the zones of the end regions are approximations)
    assert np.median(np.abs(errors)) < 0.03
    assert np.max(np.abs(errors)) < 0.10


def test_usage_counts_match_the_enumerated_sequences(shared_data):
    """Redundancy and connection usage (carried through simplification) = enumeration."""
    from collections import Counter

    from filterplan.maps.io import load_map

    d = shared_data / "dfki_test_track"
    grid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
    plan = plan_corridors_full(grid, (865, 285), (76, 71), "5%").plan
    seqs = list(plan.sequences())
    assert len(seqs) == plan.num_sequences == plan.recount() > 10
    links: Counter = Counter()
    for s in seqs:
        steps = list(zip(s.corridors, s.directions, strict=True))
        for (c1, d1), (c2, d2), place in zip(steps, steps[1:], s.places[1:], strict=False):
            links[(place, c1, d1, c2, d2)] += 1
    got = {
        (k.region, k.from_corridor, k.from_direction, k.to_corridor, k.to_direction): k.usage
        for k in plan.connections
    }
    assert got == dict(links)
    for c in plan.corridors:
        assert c.redundancy == sum(c.id in s.corridors for s in seqs)


@pytest.mark.slow
def test_gppc_queries_every_sequence_has_a_route_and_the_first_is_optimal(shared_data):
    """Queries of the GPPC scenario files (nobody here chose them), evenly through each file,
    and the mission family's world 10 (AcrosstheCape, the goal's spur ran past the cross-cut
    of its corridor, so that the optimum's corridor got no crossing and the one sequence left
    had no route)."""
    from filterplan.corridors.plan import plan_corridors
    from filterplan.maps.movingai import read_movingai_map, read_scenarios

    d = shared_data / "movingai"
    cape = read_movingai_map(d / "AcrosstheCape.map")
    queries = [(cape, (13, 352), (467, 340), "13.69%")]
    for name in ("AcrosstheCape", "rmtst01"):
        grid = cape if name == "AcrosstheCape" else read_movingai_map(d / f"{name}.map")
        scen = read_scenarios(d / f"{name}.map.scen")
        for q in scen[:: max(1, len(scen) // 10)]:
            queries += [(grid, q.start, q.goal, m) for m in ("5%", "20%")]
    checked = 0
    for grid, start, goal, margin in queries:
        try:
            optimum = shortest_path(grid, start, goal).cost
        except NoPathError:
            continue
        plan = plan_corridors(grid, start, goal, margin)
        routes = [plan.route(s, grid) for s in plan.sequences(limit=10)]
        case = (grid.shape, start, goal, margin)
        assert routes[0].cost == pytest.approx(optimum, rel=1e-3), case
        assert all(r.cells[0] == start and r.cells[-1] == goal for r in routes), case
        checked += 1
    assert checked >= 30

"""Contingency plans (determinisation) and the task planner as a filter (SymK choice trees)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from filterplan.corridors.model import Sequence
from filterplan.errors import InputError
from filterplan.missions.contingency import ContingencyPlan, contingency_plan
from filterplan.missions.scenario import load_scenario, uncertain_corridors
from filterplan.missions.survey import build_survey_problem, solve_survey
from filterplan.missions.task_filter import build_choice_tree, task_alternatives
from filterplan.navigation import navigation_function

SCENARIOS = Path(__file__).resolve().parents[2] / "domains" / "scenarios"


@pytest.fixture(scope="module")
def crossroads():
    sc = load_scenario(SCENARIOS / "crossroads.yaml")
    return sc, sc.plan()


@pytest.fixture(scope="module")
def outdoor():
    sc = load_scenario(SCENARIOS / "outdoor.yaml")
    return sc, sc.plan()


def _cost(plan, corridors, start=None) -> float:
    """Cost of crossing ``corridors`` in turn from ``start`` (default: the start region)."""
    place, total = start or plan.start_region, 0.0
    for cid in corridors:
        c = plan.corridor[cid]
        d = 1 if c.entry == place else -1
        assert c.ends(d)[0] == place
        total += c.cost_of(d)
        place = c.ends(d)[1]
    return total


def test_crossroads_blocked_north_takes_the_plans_south_route(crossroads):
    sc, result = crossroads
    plan = result.plan
    cp = contingency_plan(sc, result)
    best = plan.best()
    assert cp.nominal.corridors == best.corridors
    unc = uncertain_corridors(sc, result)["north-channel"]
    south = next(s for s in plan.sequences() if not set(s.corridors) & set(unc))
    (alt,) = cp.alternatives
    assert alt.region == "north-channel" and alt.source == "plan"
    # the north channel is the first corridor: detected at the start, nothing driven before
    assert alt.detected_at == plan.start_region and alt.prefix == [] and alt.prefix_cost == 0
    assert alt.detected_cell == plan.start
    assert alt.corridors == south.corridors and alt.directions == south.directions
    assert alt.cost == pytest.approx(_cost(plan, south.corridors))
    p = 0.3
    assert alt.probability == pytest.approx(p) and cp.nominal.probability == pytest.approx(1 - p)
    expected = (1 - p) * _cost(plan, best.corridors) + p * _cost(plan, south.corridors)
    assert cp.expected_cost == pytest.approx(expected)
    again = ContingencyPlan.model_validate_json(cp.to_json())
    assert again == cp
    assert json.loads(cp.to_json())["alternatives"][0]["blocked_corridors"] == sorted(unc)
    # the plan alone gives the same answer
    assert contingency_plan(sc, plan).model_dump() == cp.model_dump()


def test_two_regions_on_the_nominal_branch(crossroads):
    sc, result = crossroads
    plan = result.plan
    extra = {"name": "north-east", "rect": [100, 8, 110, 20], "p_blocked": 0.5}
    two = sc.derive(uncertain=[*sc.to_dict()["uncertain"], extra])
    cp = contingency_plan(two, result)
    assert [b.region for b in cp.alternatives] == ["north-channel", "north-east"]
    p1, p2 = 0.3, 0.5
    probs = [b.probability for b in cp.alternatives]
    assert probs == pytest.approx([p1, (1 - p1) * p2])
    assert cp.nominal.probability == pytest.approx((1 - p1) * (1 - p2))
    assert sum(probs) + cp.nominal.probability == pytest.approx(1.0)
    nominal = _cost(plan, cp.nominal.corridors)
    expected = cp.nominal.probability * nominal + sum(
        b.probability * (b.prefix_cost + _cost(plan, b.corridors, b.detected_at))
        for b in cp.alternatives
    )
    assert cp.expected_cost == pytest.approx(expected)


def test_no_alternative_left_in_the_plan_replans_on_the_grid(crossroads):
    sc, _ = crossroads
    tight = sc.derive(margin="5%")
    result = tight.plan()
    plan = result.plan
    assert plan.num_sequences == 1  # only the northern route is near-optimal at 5 %
    cp = contingency_plan(tight, result)
    (alt,) = cp.alternatives
    assert alt.source == "replan"
    assert alt.replan is not None and alt.path is not None
    assert alt.replan.start == alt.detected_cell and alt.replan.goal == plan.goal
    rb = alt.replan.best()
    assert alt.corridors == rb.corridors and alt.alternative_cost == pytest.approx(rb.cost)
    # the new route goes south, round the rock, through no cell of the blocked rect
    rect = sc.region["north-channel"].mask((plan.map.height, plan.map.width))
    cells = np.asarray(alt.path)
    assert not rect[cells[:, 1], cells[:, 0]].any()
    assert cells[:, 1].max() >= 80
    assert alt.path[0] == alt.detected_cell and alt.path[-1] == plan.goal
    # blocking the north makes the grid optimum from there dearer, never cheaper
    free = navigation_function(tight.load_grid(), plan.goal)
    x, y = alt.detected_cell
    assert alt.path_cost > free[y, x] + 5.0
    p = 0.3
    expected = (1 - p) * _cost(plan, cp.nominal.corridors) + p * (alt.prefix_cost + rb.cost)
    assert cp.expected_cost == pytest.approx(expected)
    assert alt.cost > cp.nominal.cost
    ContingencyPlan.model_validate_json(cp.to_json())


def test_no_way_round_a_region_across_the_map(crossroads):
    sc, result = crossroads
    wall = sc.derive(uncertain=[{"name": "wall", "rect": [70, 0, 90, 100], "p_blocked": 0.2}])
    cp = contingency_plan(wall, result)
    (alt,) = cp.alternatives
    assert alt.source == "none" and alt.cost is None and alt.corridors == []
    assert cp.expected_cost is None
    assert json.loads(cp.to_json())["expected_cost"] is None
    # impossible but certain not to happen: the expectation stays finite
    never = sc.derive(uncertain=[{"name": "wall", "rect": [70, 0, 90, 100], "p_blocked": 0.0}])
    cp0 = contingency_plan(never, result)
    assert cp0.expected_cost == pytest.approx(cp0.nominal.cost)


def test_outdoor_detour_from_the_patch_entry(outdoor):
    """On the route-level plan the outdoor patch touches a corridor of every sequence (c4, c6 and
    c7), so the detour is a new corridor plan from where the rover meets the patch."""
    sc, result = outdoor
    plan = result.plan
    cp = contingency_plan(sc, result)
    (alt,) = cp.alternatives
    unc = set(uncertain_corridors(sc, result)["east-patch"])
    assert all(set(s.corridors) & unc for s in plan.sequences())
    assert alt.source == "replan" and set(alt.blocked_corridors) == unc
    k = cp.nominal.corridors.index(alt.detected_corridor)
    assert alt.prefix == cp.nominal.corridors[:k] and k > 0
    assert alt.prefix_cost == pytest.approx(_cost(plan, alt.prefix), abs=0.05)
    assert alt.detected_at == plan.corridor[alt.detected_corridor].ends(cp.nominal.directions[k])[0]
    # the detour is the grid optimum from the detection cell with the patch blocked
    region = next(r for r in sc.uncertain if r.name == "east-patch")
    grid = sc.load_grid()
    blocked = grid.cost.copy()
    blocked[region.mask(blocked.shape)] = np.inf
    from filterplan.maps.grid import CostGrid

    nav = navigation_function(CostGrid(blocked, resolution=grid.resolution), sc.goal.at)
    x, y = alt.detected_cell
    assert alt.path_cost == pytest.approx(nav[y, x], rel=1e-6)
    assert tuple(alt.path[0]) == (x, y) and tuple(alt.path[-1]) == tuple(sc.goal.at)
    assert alt.cost == pytest.approx(alt.prefix_cost + alt.alternative_cost)
    p = 0.4
    assert cp.expected_cost == pytest.approx((1 - p) * cp.nominal.cost + p * alt.cost)


def test_nominal_from_a_task_plan_or_a_sequence(crossroads):
    sc, result = crossroads
    plan = result.plan
    tp = solve_survey(build_survey_problem(sc, result))
    cp = contingency_plan(sc, result, nominal=tp)
    assert cp.nominal.corridors == tp.corridors
    seqs = list(plan.sequences())
    south = seqs[1]
    cps = contingency_plan(sc, result, nominal=south)
    assert cps.nominal.corridors == south.corridors and cps.alternatives == []
    assert cps.expected_cost == pytest.approx(_cost(plan, south.corridors))
    cut = {"corridors": south.corridors[1:], "directions": south.directions[1:]}
    broken = Sequence(**{**south.model_dump(), **cut})
    with pytest.raises(InputError, match="nominal: (crossing|the sequence ends)"):
        contingency_plan(sc, result, nominal=broken)
    with pytest.raises(InputError, match="nominal must be a Sequence or a TaskPlan"):
        contingency_plan(sc, result, nominal=["c1"])


# -- the task planner as a filter --------------------------------------------------------------
def test_choice_tree_merges_shared_prefixes():
    tree = build_choice_tree(
        [(["a", "b", "d"], 5.0, None), (["a", "b", "c"], 3.0, None), (["a", "e"], 4.0, None)],
        cost_bound=5.0,
    )
    assert [p.cost for p in tree.plans] == [3.0, 4.0, 5.0]
    assert len(tree.nodes) == 6  # root, a, b, c, e, d
    assert sorted(n.action for n in tree.choices()) == ["a", "b"]
    assert [tree.nodes[n].action for n in tree.root.children] == ["a"]
    for k, p in enumerate(tree.plans):
        assert tree.path(p.leaf) == p.actions
        assert tree.nodes[p.leaf].plan == k and not tree.nodes[p.leaf].children
    a = tree.nodes[tree.root.children[0]]
    assert a.plans == [0, 1, 2] and a.depth == 1
    assert "digraph" in tree.to_dot()
    with pytest.raises(InputError, match="at least one plan"):
        build_choice_tree([])


def test_task_alternatives_are_the_plans_sequences_within_the_bound(outdoor):
    from filterplan.symbolic import to_problem

    _, result = outdoor
    plan = result.plan
    ratio = 0.05
    tree = task_alternatives(to_problem(plan, kind="classical"), cost_bound_ratio=ratio)
    assert tree.engine == "symk" and tree.complete
    assert tree.optimal_cost == plan.best_cost_units
    bound = int(plan.best_cost_units * (1 + ratio))
    assert tree.cost_bound == bound
    within = [s for s in plan.sequences() if s.cost_units <= bound]
    assert 1 < len(within) < plan.num_sequences
    got = {(tuple(p.corridors), p.cost) for p in tree.plans}
    assert got == {(tuple(s.corridors), float(s.cost_units)) for s in within}
    costs = [p.cost for p in tree.plans]
    assert costs == sorted(costs)
    # shared prefixes stored once: fewer nodes than actions in all plans together
    assert len(tree.nodes) - 1 < sum(len(p.actions) for p in tree.plans)
    assert tree.choices()
    for p in tree.plans:
        assert tree.path(p.leaf) == p.actions


def test_task_alternatives_bad_input(crossroads):
    from filterplan.symbolic import to_problem

    _, result = crossroads
    problem = to_problem(result.plan, kind="classical")
    with pytest.raises(InputError, match="cost_bound_ratio must be >= 0"):
        task_alternatives(problem, cost_bound_ratio=-0.1)
    with pytest.raises(InputError, match="max_plans must be a positive integer"):
        task_alternatives(problem, max_plans=0)
    # one plan asked for, two within the bound: the tree says it is not complete
    tree = task_alternatives(problem, cost_bound_ratio=0.2, max_plans=1)
    assert len(tree.plans) == 1 and not tree.complete


def test_contingency_bad_plan(crossroads):
    sc, result = crossroads
    with pytest.raises(InputError, match="plan must be a CorridorPlan or a PlanningResult"):
        contingency_plan(sc, "plan.json")

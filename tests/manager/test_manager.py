"""The plan manager's plan: building it from a corridor plan (figure 5), relations, pruning,
invariants, DOT export."""

from __future__ import annotations

import re

import numpy as np
import pytest

from filterplan.corridors.model import BACKWARD, FORWARD
from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError
from filterplan.manager.build import (
    REACH_GOAL,
    CorridorContext,
    ScheduledSurvey,
    build_plan_graph,
)
from filterplan.manager.export import to_dot
from filterplan.manager.model import PlanGraph, PlanInvariantError
from filterplan.manager.regions import UncertainRegion
from filterplan.maps.grid import CostGrid


def region(name: str, rect: tuple[int, int, int, int], p: float = 0.5) -> UncertainRegion:
    return UncertainRegion(name=name, rect=rect, p_blocked=p)


START, GOAL = (7, 20), (73, 20)


def ladder(top: float = 1.0) -> CostGrid:
    """Figure 4's situation: two rails joined by a rung crossed both ways (a bidirectional
    corridor) - the map of tests/corridors/test_corridors.py::test_bidirectional_rung."""
    cost = np.full((41, 81), np.inf)
    cost[5:10, 5:76] = top  # top rail
    cost[31:36, 5:76] = 1.0  # bottom rail
    cost[5:36, 5:10] = 1.0  # left post
    cost[5:36, 71:76] = 1.0  # right post
    cost[5:36, 38:43] = 1.0  # rung
    return CostGrid(cost)


@pytest.fixture(scope="module")
def rung():
    grid = ladder()
    res = plan_corridors_full(grid, START, GOAL, "60%")
    return grid, res


def on_right_rail(plan, top: bool) -> str:
    """Id of the corridor running along the top (or bottom) rail right of the rung."""
    for c in plan.corridors:
        if any(x == 56 and (y <= 12 if top else y >= 29) for x, y in c.median):
            return c.id
    raise AssertionError("no such corridor")


def expected_choices(seqs: list[list[tuple[str, int]]]) -> dict[frozenset, set]:
    """Independent count: prefixes with the same set of continuations are one state; a state
    with two or more next crossings is a choice."""
    prefixes: dict[tuple, set[tuple]] = {}
    for s in seqs:
        for k in range(len(s)):
            prefixes.setdefault(tuple(s[:k]), set()).add(tuple(s[k:]))
    states: dict[frozenset, set] = {}
    for suffixes in prefixes.values():
        key = frozenset(suffixes)
        nxt = {suf[0] for suf in suffixes}
        if len(nxt) >= 2:
            states[key] = nxt
    return states


def chains(pg: PlanGraph) -> set[tuple[tuple[str, int], ...]]:
    out = set()
    for ch in pg.iter_paths(pg.event_of(REACH_GOAL, "start"), robot="rover"):
        out.add(tuple((pg.node(t)["corridor"], pg.node(t)["direction"]) for t in ch))
    return out


def test_figure5_rebuilt_from_the_ladder(rung):
    grid, res = rung
    plan = res.plan
    ctx = CorridorContext.from_result(res, grid)
    pg = build_plan_graph(ctx)
    seqs = [list(zip(s.corridors, s.directions, strict=True)) for s in plan.sequences()]
    assert len(seqs) == plan.num_sequences == 4
    # one Corr::Exec task per used crossing, the bidirectional rung in both directions
    tasks = pg.tasks(action="Corr::Exec")
    crossings = {(c.corridor, c.direction) for c in plan.crossings}
    assert len(tasks) == len(crossings) == 8
    assert {(pg.node(t)["corridor"], pg.node(t)["direction"]) for t in tasks} == crossings
    bidir = [c for c in plan.corridors if c.bidirectional]
    assert len(bidir) == 2
    for c in bidir:
        assert f"Corr::Exec({c.id})" in pg.g and f"Corr::Exec(-{c.id})" in pg.g
    # choices where an end region has two near-optimal continuations, with their branches
    want = expected_choices(seqs)
    assert len(pg.choices()) == len(want) == 3
    got = sorted(len(pg.options(c)) for c in pg.choices())
    assert got == sorted(len(v) for v in want.values()) == [2, 2, 2]
    start_choice = pg.next_events(pg.event_of(REACH_GOAL, "start"))[0]
    assert pg.is_choice(start_choice) and pg.node(start_choice)["place"] == plan.start_region
    # every chain of the plan graph is a near-optimal sequence and vice versa
    assert chains(pg) == {tuple(s) for s in seqs}
    pg.check()


def test_every_event_task_and_relation_kind(rung):
    grid, res = rung
    pg = build_plan_graph(CorridorContext.from_result(res, grid))
    for t in pg.tasks():
        for role in ("start", "success", "failed"):
            e = pg.event_of(t, role)
            assert pg.node(e)["task"] == t and pg.node(e)["role"] == role
        assert pg.event_of(t, "success") in pg.related(pg.event_of(t, "start"), "precedence")
    # hierarchy: ReachGoal is the parent of every corridor task
    assert set(pg.related(REACH_GOAL, "hierarchy")) == set(pg.tasks(action="Corr::Exec"))
    rels = pg.summary()["relations"]
    assert rels["signal"] > 0 and rels["precedence"] > 0 and rels["hierarchy"] == 8


@pytest.mark.parametrize(
    ("p", "all_kind", "some_kind"), [(0.3, "disables", "hinders"), (0.7, "enables", "facilitates")]
)
def test_survey_influences_the_choices_whose_branches_cross_it(rung, p, all_kind, some_kind):
    grid, res = rung
    plan = res.plan
    top = on_right_rail(plan, top=True)
    gate = region("gate", (55, 5, 58, 10), p)
    ctx = CorridorContext.from_result(res, grid, [gate])
    assert ctx.blocks == {"gate": {top}}
    survey = ScheduledSurvey("gate", "uav", 0.0, 20.0, 15.0, 5.0)
    pg = build_plan_graph(ctx, surveys=[survey], regions=[gate])
    task = "UAV::Survey(gate)"
    assert pg.node(task)["robot"] == "uav"
    edges = {(v, d["relation"], d["option"]) for _, v, d in pg.g.out_edges(task, data=True)}
    influences = {e for e in edges if e[1] != "hierarchy"}
    kinds = {k for _, k, _ in influences}
    assert kinds == {all_kind, some_kind}
    for choice, kind, option in influences:
        branch = [ch for ch in pg.iter_paths(choice) if pg.event_of(ch[0], "start") == option]
        uses = [any(pg.node(t)["corridor"] == top for t in ch) for ch in branch]
        assert kind == (all_kind if all(uses) else some_kind) and any(uses)
    # the start choice is influenced on both outcomes (each has a chain through the gate)
    start_choice = pg.next_events(pg.event_of(REACH_GOAL, "start"))[0]
    assert {k for c, k, _ in influences if c == start_choice} == {some_kind}
    assert len([1 for c, _, _ in influences if c == start_choice]) == 2


def test_resolving_a_choice_prunes_the_branches_not_taken(rung):
    grid, res = rung
    pg = build_plan_graph(CorridorContext.from_result(res, grid))
    pg.emit("mission.start", 0.0)
    pg.emit(pg.event_of(REACH_GOAL, "start"), 0.0)
    start_choice = pg.next_events(pg.event_of(REACH_GOAL, "start"))[0]
    opts = pg.options(start_choice)
    keep = opts[0]
    kept_task = pg.task_of(keep)
    before = chains(pg)
    pg.resolve_choice(start_choice, keep, 0.0, "test")
    pg.check()
    assert start_choice not in pg.g and pg.resolved[-1].chosen == keep
    first = pg.node(kept_task)["corridor"], pg.node(kept_task)["direction"]
    after = chains(pg)
    assert after == {c for c in before if c[0] == first} and len(after) == 2
    assert len(pg.choices()) == 1  # the choice after the other first corridor is gone
    remaining = {
        (pg.node(t)["corridor"], pg.node(t)["direction"]) for t in pg.tasks(action="Corr::Exec")
    }
    assert remaining == {x for c in after for x in c}


def test_invariants_are_checked():
    pg = PlanGraph()
    pg.add_event("mission.start", root=True)
    pg.add_task("A", "Corr::Exec")
    pg.add_task("B", "Corr::Exec")
    pg.relate("mission.start", "A.start", "signal")
    pg.relate("A.success", "B.start", "signal")
    pg.check()
    pg.relate("B.success", "A.start", "signal")
    with pytest.raises(PlanInvariantError, match="cycle"):
        pg.check()
    pg.g.remove_edge("B.success", "A.start", key="signal")
    pg.add_event("lonely")
    with pytest.raises(PlanInvariantError, match="dangling"):
        pg.check()
    pg.g.remove_node("lonely")
    # a resolved choice whose predecessor still leads to two of its outcomes
    pg.add_task("C", "Corr::Exec")
    pg.add_event("ch", choice=True)
    pg.relate("B.success", "ch", "precedence")
    pg.relate("ch", "C.start", "precedence")
    pg.add_task("D", "Corr::Exec")
    pg.relate("ch", "D.start", "precedence")
    pg.resolve_choice("ch", "C.start", 1.0, "test")
    pg.check()
    assert "D" not in pg.g  # the outcome not taken is pruned
    assert pg.unique_id("D") == "D#2"  # and its id is never given again
    pg.add_task("D", "Corr::Exec")  # a buggy repair bringing the dropped outcome back
    pg.relate("B.success", "D.start", "signal")
    with pytest.raises(PlanInvariantError, match="kept 2 outcomes"):
        pg.check()


def test_plan_without_sequences_is_refused(rung):
    grid, res = rung
    empty = res.plan.model_copy(update={"sequence_bound_units": 0})
    with pytest.raises(InputError, match="no near-optimal corridor sequence"):
        build_plan_graph(empty)
    with pytest.raises(InputError, match="unknown region"):
        build_plan_graph(res.plan, surveys=[ScheduledSurvey("nowhere", "uav", 0, 1)])


def test_every_sequence_stays_a_choice_without_listing_them():
    """The automaton keeps all sequences: exactly the plan's, however many (no cap)."""
    from filterplan.corridors.enumeration import Crossing
    from filterplan.manager.automaton import sequence_automaton

    # a chain of 40 diamonds: 2^40 sequences, a few dozen states
    xs = []
    for k in range(40):
        xs += [
            Crossing(f"a{k}", 1, f"p{k}", f"p{k + 1}", 1),
            Crossing(f"b{k}", 1, f"p{k}", f"p{k + 1}", 2),
        ]
    auto = sequence_automaton(xs, "p0", "p40", budget=60)
    # within budget 60 at most 20 of the 40 steps may take the dearer b
    from math import comb

    assert auto.count() == sum(comb(40, j) for j in range(21))
    assert len(auto.transitions) < 40 * 22
    full = sequence_automaton(xs, "p0", "p40", budget=80)
    assert full.count() == 2**40 and len(full.transitions) == 41


def test_plan_graph_chains_are_the_plans_sequences(rung):
    grid, res = rung
    pg = build_plan_graph(res.plan)
    seqs = {tuple(zip(s.corridors, s.directions, strict=True)) for s in res.plan.sequences()}
    assert chains(pg) == seqs and len(seqs) == res.plan.num_sequences


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_dot_export_like_figure_5(rung):
    grid, res = rung
    plan = res.plan
    gate = region("gate", (55, 5, 58, 10), 0.3)
    ctx = CorridorContext.from_result(res, grid, [gate])
    assert ctx.blocks == {"gate": {on_right_rail(plan, top=True)}}
    pg = build_plan_graph(ctx, surveys=[ScheduledSurvey("gate", "uav", 0, 20)], regions=[gate])
    dot = to_dot(pg)
    assert dot.startswith("digraph plan {") and dot.rstrip().endswith("}")
    assert dot.count("⊗") == len(pg.choices()) == 3
    for t in pg.tasks(action="Corr::Exec"):
        assert f'subgraph "cluster_{t}"' in dot
    n_infl = sum(1 for _, _, d in pg.g.edges(data=True) if d["relation"] in ("disables", "hinders"))
    assert len(re.findall(r"style=dashed, color=darkorange", dot)) == n_infl == 4
    assert 'subgraph "cluster_robot_uav"' in dot and 'subgraph "cluster_robot_rover"' in dot
    pydot = pytest.importorskip("pydot")
    (parsed,) = pydot.graph_from_dot_data(dot)
    robots = {sg.get_name().strip('"'): sg for sg in parsed.get_subgraphs()}
    assert set(robots) == {"cluster_robot_rover", "cluster_robot_uav"}
    rover_tasks = robots["cluster_robot_rover"].get_subgraphs()
    assert len(rover_tasks) == 8 and all(len(t.get_nodes()) == 2 for t in rover_tasks)
    flow = sum(1 for _, _, d in pg.g.edges(data=True) if d["relation"] in ("precedence", "signal"))
    # the failed events of tasks that have not failed are not drawn, as in figure 5
    hidden = len(pg.tasks(action="Corr::Exec")) + len(pg.tasks(action="UAV::Survey"))
    assert len(parsed.get_edges()) == flow - hidden + n_infl
    # backward crossings are written like figure 5's Corr::Exec(-a24)
    assert any(f"Corr::Exec(-{c.id})" in dot for c in plan.corridors if BACKWARD in c.directions)
    assert all(d in (FORWARD, BACKWARD) for c in plan.corridors for d in c.directions)


def test_a_region_with_a_free_way_round_still_costs_when_seen_late():
    """On open ground a way round a small region known in advance may cost nothing (equal-cost
    paths), but a rover that sees it only from close by detours: the survey has a value."""
    from filterplan.corridors import plan_corridors
    from filterplan.manager.regions import UncertainRegion
    from filterplan.manager.routing import crossing_hits
    from filterplan.maps import CostGrid

    g = CostGrid(np.ones((30, 70)))
    plan = plan_corridors(g, (2, 5), (66, 25), margin="10%")
    cells = np.asarray(plan.route(plan.best(), g).cells)
    x, y = (int(v) for v in cells[len(cells) // 2])
    reg = UncertainRegion(name="p", rect=(x - 1, y - 1, x + 2, y + 2), p_blocked=0.5)
    (hit,) = crossing_hits(plan, g, [reg])[("c1", 1)]
    assert hit.blocked_cost == pytest.approx(plan.corridor["c1"].cost_of(1))
    assert hit.late_cost > hit.blocked_cost + 0.1

"""Symbolic export of corridor plans, solved by the real planners (no mocks).

Plans come from ``plan_corridors`` on designed staged maps (rooms joined by parallel tunnels), so
the set of near-optimal sequences is known; every planner answer is checked against it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from filterplan import CorridorPlan, CostGrid, plan_corridors
from filterplan.errors import InputError, NoPathError
from filterplan.symbolic.engines import PLANNERS, PlannerError, read_problem, solve, top_k
from filterplan.symbolic.pddl import write_pddl
from filterplan.symbolic.problems import to_problem

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

ROOT = Path(__file__).resolve().parents[2]
ROOM_COST, WALL, ROOM, H = 0.05, 20, 12, 31
TWO = ((3, 8), (23, 28))
THREE = ((2, 7), (13, 18), (24, 29))


def staged(tunnel_costs: list[list[float]], margin, ys=TWO) -> CorridorPlan:
    """Corridor plan across stages of parallel tunnels (s/cell) through thick walls."""
    w = ROOM + len(tunnel_costs) * (WALL + ROOM)
    cost = np.full((H, w), ROOM_COST)
    x = ROOM
    for costs in tunnel_costs:
        cost[:, x : x + WALL] = np.inf
        for (y0, y1), c in zip(ys, costs, strict=False):
            cost[y0:y1, x : x + WALL] = c
        x += WALL + ROOM
    return plan_corridors(CostGrid(cost), (2, H // 2), (w - 3, H // 2), margin)


def seqs(plan: CorridorPlan) -> dict[tuple[str, ...], object]:
    return {tuple(s.corridors): s for s in plan.sequences()}


@pytest.fixture(scope="module")
def small() -> CorridorPlan:
    return staged([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]], "20%")


@pytest.fixture(scope="module")
def medium() -> CorridorPlan:
    # 4 walls of 3 tunnels, margin 10 s: about fifty sequences, and simple paths beyond the bound
    return staged([[1.0, 1.1, 1.2]] * 4, 10.0, THREE)


# -- the encoding ----------------------------------------------------------------------------
def test_classical_encoding_is_the_plans_crossings(small):
    ex = to_problem(small)
    pb = ex.problem

    def holds(name):
        f = pb.fluent(name)
        return {
            tuple(str(a) for a in k.args)
            for k, v in pb.explicit_initial_values.items()
            if k.fluent() == f and v.bool_constant_value()
        }

    # crossings allowed: enter_from(c, a), leave_to(c, b), a != b (b unvisited, a visited)
    enter, leave = holds("enter_from"), holds("leave_to")
    allowed = {(c, a, b) for c, a in enter for c2, b in leave if c2 == c and a != b}
    assert allowed == {(x.corridor, x.src, x.dst) for x in small.crossings}
    cost = pb.fluent("crossing_cost")
    units = {
        (str(k.args[0]), str(k.args[1])): v.constant_value()
        for k, v in pb.explicit_initial_values.items()
        if k.fluent() == cost
    }
    # one cost per used crossing, keyed by the corridor and the end region crossed from
    assert units == {
        (x.corridor, x.src): small.corridor[x.corridor].units_of(x.direction)
        for x in small.crossings
    }
    assert ex.renamed == {} and ex.corridor_of == {c.id: c.id for c in small.corridors}
    assert ex.cost_scale == small.cost_scale
    assert [a.name for a in pb.actions] == ["cross"]


def test_fast_downward_opt_returns_a_best_sequence(small):
    res = solve(to_problem(small), "fast-downward-opt")
    assert res.status == "solved_optimally" and res.valid is True
    s = seqs(small)[tuple(res.corridors)]
    assert s.cost_units == small.best_cost_units == res.cost
    assert res.plan[0].startswith("(cross rover ")


@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_every_planner_gives_a_valid_simple_path(small, planner):
    res = solve(to_problem(small), planner, timeout=60)
    assert res.solved and res.valid is True, res.notes
    crossings = {(x.corridor, x.src, x.dst) for x in small.crossings}
    place = small.start_region
    seen = [place]
    for line in res.plan:
        _, _, c, a, b = line.strip("()").split()
        assert (c, a, b) in crossings and a == place and b not in seen
        place = b
        seen.append(b)
    assert place == small.goal_region
    if planner in ("fast-downward-opt", "symk", "symk-opt"):
        assert res.status == "solved_optimally" and res.cost == small.best_cost_units
    costs_ignored = any("ignores the action costs" in n for n in res.notes)
    assert costs_ignored == (planner in ("tamer", "aries", "pyperplan"))


def test_symk_top_k_is_exactly_the_plans_sequences(medium):
    n = medium.num_sequences
    assert 20 <= n <= 300
    ex = to_problem(medium)
    res = top_k(ex, n + 3, loopless=True)
    known = seqs(medium)
    first = [tuple(p.corridors) for p in res.plans[:n]]
    assert len(set(first)) == n and set(first) == set(known)
    costs = [p.cost for p in res.plans]
    assert costs == sorted(costs)
    assert all(p.cost == known[tuple(p.corridors)].cost_units for p in res.plans[:n])
    # the design leaves simple paths beyond the bound: they come after, and are no sequences
    extra = res.plans[n:]
    assert extra and all(p.cost > medium.sequence_bound_units for p in extra)
    assert all(tuple(p.corridors) not in known for p in extra)
    bounded = top_k(ex, n + 3, cost_bound=medium.sequence_bound_units)
    assert {tuple(p.corridors) for p in bounded.plans} == set(known)


def test_pddl_round_trip_solves_the_same(small, tmp_path):
    dom, prob = write_pddl(to_problem(small), tmp_path)
    assert (dom.name, prob.name) == ("domain.pddl", "problem.pddl")
    text = dom.read_text()
    assert "(increase (total-cost) (crossing_cost ?c ?from))" in text
    assert "(not (visited ?to))" in text
    back = read_problem(tmp_path)
    res = solve(back, "fast-downward-opt")
    assert res.status == "solved_optimally"
    assert res.cost == small.best_cost_units and tuple(res.corridors) in seqs(small)
    # the files are byte-stable: the writer's set-ordered names are sorted
    write_pddl(to_problem(small), tmp_path / "again")
    assert (tmp_path / "again" / "problem.pddl").read_text() == prob.read_text()


def test_hddl_round_trip_and_aries(small, tmp_path):
    from unified_planning.model.htn import HierarchicalProblem

    ex = to_problem(small, "hierarchical")
    assert ex.methods == "sequences"  # few sequences: one method each
    assert len(ex.problem.methods) == small.num_sequences
    dom, prob = write_pddl(ex, tmp_path)
    assert dom.suffix == ".hddl" and "(:method m_seq_0" in dom.read_text()
    back = read_problem(tmp_path)
    assert isinstance(back, HierarchicalProblem)
    assert len(back.methods) == small.num_sequences
    res = solve(back, "aries", timeout=60)
    assert res.solved
    assert tuple(res.corridors) in seqs(small)


def test_recursive_methods_follow_the_corridor_graph():
    plan = staged([[1.0, 1.0], [1.0, 1.0]], "30%")  # every simple path is near-optimal here
    ex = to_problem(plan, "hierarchical", methods="recursive")
    assert {m.name for m in ex.problem.methods} == {"m_done", "m_step"}
    res = solve(ex, "aries", timeout=60)
    assert res.solved and tuple(res.corridors) in seqs(plan)
    assert res.cost == seqs(plan)[tuple(res.corridors)].cost_units


def test_temporal_tamer_plan_validates_with_travel_time(small, tmp_path):
    from unified_planning.plans import TimeTriggeredPlan
    from unified_planning.shortcuts import PlanValidator

    ex = to_problem(small, "temporal")
    res = solve(ex, "tamer")
    assert res.solved and res.valid is True and res.metric == "makespan"
    s = seqs(small)[tuple(res.corridors)]
    # check the plan again, independently, with unified-planning's time-triggered validator
    act = ex.problem.action("cross")
    timed = []
    for line in res.plan:
        t, rest = line.split(": ", 1)
        args, dur = rest.split(" [")
        names = args.strip("()").split()[1:]
        objs = [ex.problem.object(n) for n in names]
        timed.append((Fraction(t), act(*objs), Fraction(dur.rstrip("]"))))
    plan = TimeTriggeredPlan(timed)
    with PlanValidator(problem_kind=ex.problem.kind, plan_kind=plan.kind) as v:
        vr = v.validate(ex.problem, plan)
    assert vr.status.name == "VALID"
    makespan = float(next(iter(vr.metric_evaluations.values())))
    assert makespan == pytest.approx(res.cost, abs=1e-6)
    durations = sum(float(d) for _, _, d in timed)
    # durations are the crossings' costs in seconds, so they add up to the sequence's crossing
    # cost (its cost without the map adds its connections' costs, which PDDL does not see)
    assert durations == pytest.approx(s.crossing_cost, abs=1e-3 * len(timed) + 1e-9)
    # crossings follow each other, only PDDL 2.1's epsilon separation apart (tamer: 0.01 s)
    gaps = [float(b[0] - a[0] - a[2]) for a, b in zip(timed, timed[1:], strict=False)]
    assert all(0 <= g <= 0.0100001 for g in gaps)
    assert makespan == pytest.approx(durations + sum(gaps), abs=1e-9)
    dom, _ = write_pddl(ex, tmp_path)
    assert ":durative-action cross" in dom.read_text()
    assert read_problem(tmp_path).kind.has_continuous_time()


def test_temporal_integer_durations_for_aries(small):
    ex = to_problem(small, "temporal", durations="units")
    with pytest.raises(InputError, match="durations='units'"):
        solve(to_problem(small, "temporal"), "aries")
    res = solve(ex, "aries", timeout=60)
    assert res.solved and res.valid is True
    s = seqs(small)[tuple(res.corridors)]
    assert res.cost >= s.cost_units and res.cost == pytest.approx(s.cost_units, abs=1.0)


# -- bad input -------------------------------------------------------------------------------
def test_plan_without_sequence_is_refused(small):
    empty = small.model_copy(update={"corridors": [], "num_sequences": 0})
    with pytest.raises(InputError, match="no corridor sequence"):
        to_problem(empty)


def test_names_are_mapped_or_refused(small):
    odd = {c.id: f"C {c.id}" for c in small.corridors}  # upper case and a space
    cors = [c.model_copy(update={"id": odd[c.id]}) for c in small.corridors]
    plan = small.model_copy(update={"corridors": cors})
    ex = to_problem(plan)
    assert ex.renamed == {odd[c.id]: f"c_{c.id}" for c in small.corridors}
    res = solve(ex, "fast-downward-opt")
    assert res.cost == small.best_cost_units
    assert tuple(res.corridors) in {tuple(odd[c] for c in s) for s in seqs(small)}
    first = cors[0].id
    clash = cors[1].model_copy(update={"id": first.lower().replace(" ", "_")})
    with pytest.raises(InputError, match="would both be written as PDDL name"):
        to_problem(plan.model_copy(update={"corridors": [cors[0], clash, *cors[2:]]}))
    with pytest.raises(InputError, match="robot name"):
        to_problem(small, robot="my robot")
    with pytest.raises(InputError, match="unknown problem kind"):
        to_problem(small, "contingent")


def test_planner_errors_are_one_clear_line(small, monkeypatch):
    ex = to_problem(small)
    with pytest.raises(InputError, match="unknown planner 'nope'"):
        solve(ex, "nope")
    monkeypatch.setitem(PLANNERS, "symk", ("symk", "up_symk_not_here"))
    with pytest.raises(InputError, match=r"planner 'symk' is not installed: pip install"):
        solve(ex, "symk")
    with pytest.raises(InputError, match="hierarchical"):
        solve(to_problem(small, "hierarchical"), "fast-downward")
    with pytest.raises(InputError, match="timeout must be a positive"):
        solve(ex, "tamer", timeout=-1)
    with pytest.raises(InputError, match="top-k planning needs a classical problem"):
        top_k(to_problem(small, "temporal"), 3)
    with pytest.raises(InputError, match="k must be a positive integer"):
        top_k(ex, 0)


def test_bad_problem_files_are_one_line(tmp_path):
    with pytest.raises(InputError, match="neither domain.pddl"):
        read_problem(tmp_path)
    (tmp_path / "domain.pddl").write_text("(define (domain d) (:action")
    (tmp_path / "problem.pddl").write_text("(define (problem p) (:domain d))")
    with pytest.raises(InputError, match="cannot parse domain.pddl") as err:
        read_problem(tmp_path)
    assert "\n" not in str(err.value)


def test_unsolvable_and_timeout_are_statuses(small):
    # cut every corridor into the goal: the goal is unreachable
    cut = [c for c in small.corridors if small.goal_region not in (c.entry, c.exit)]
    res = solve(to_problem(small.model_copy(update={"corridors": cut})), "fast-downward-opt")
    assert res.status == "unsolvable_proven" and res.plan == []
    with pytest.raises(NoPathError, match="unsolvable"):
        res.check()
    slow = solve(to_problem(small), "fast-downward", timeout=0.01)
    assert slow.status == "timeout"
    with pytest.raises(PlannerError, match="timed out"):
        slow.check()
    # tamer runs in-process: the timeout runs it in a child process that is killed
    child = solve(to_problem(small), "tamer", timeout=1e-6)
    assert child.status == "timeout"


# -- command line and packaging --------------------------------------------------------------
def _cli():
    from filterplan import cli
    from filterplan.symbolic.commands import register

    if not {c.name for c in cli.app.registered_commands} >= {"export", "solve"}:
        register(cli.app)
    return cli.main


def test_cli_export_and_solve(small, tmp_path, capsys):
    main = _cli()
    plan = tmp_path / "plan.json"
    small.save(plan)
    assert main(["export", str(plan), "--format", "hddl", "--out", str(tmp_path / "h")]) == 0
    assert (tmp_path / "h" / "domain.hddl").is_file()
    assert main(["export", str(plan), "--kind", "temporal", "--out", str(tmp_path / "t")]) == 0
    capsys.readouterr()
    assert main(["solve", str(plan), "--planner", "fast-downward-opt", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "solved_optimally" and out["cost"] == small.best_cost_units
    t = tmp_path / "t"
    assert main(["solve", str(t / "domain.pddl"), str(t / "problem.pddl")]) == 0
    assert "makespan" in capsys.readouterr().out
    assert main(["export", str(plan), "--kind", "hierarchical", "--out", str(tmp_path)]) == 2
    assert main(["solve", str(tmp_path / "h"), "--planner", "pyperplan"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "use --format hddl" in err and "hierarchical" in err
    # a consistent plan (plan files are checked on load) whose goal no corridor reaches
    cut = [c for c in small.corridors if small.goal_region not in (c.entry, c.exit)]
    kept = {c.id for c in cut}
    regions = [
        r.model_copy(update={"corridors": [c for c in r.corridors if c in kept]})
        for r in small.end_regions
    ]
    links = [k for k in small.connections if {k.from_corridor, k.to_corridor} <= kept]
    new_index = {c.id: i + 1 for i, c in enumerate(cut)}
    old_ids = [c.id for c in small.corridors]
    labels = list(small.corridor_cells)
    labels[0::2] = [new_index.get(old_ids[v - 1], 0) if v else 0 for v in labels[0::2]]
    unused = len(cut) + 1  # a cut's index len(corridors): no sequence uses that corridor
    cuts = list(small.cuts)
    cuts[0::2] = [
        0 if not v else new_index.get(old_ids[v - 1], unused) if v <= len(old_ids) else unused
        for v in cuts[0::2]
    ]
    update = {
        "corridors": cut,
        "end_regions": regions,
        "connections": links,
        "corridor_cells": labels,
        "cuts": cuts,
    }
    small.model_copy(update=update).save(tmp_path / "cut.json")
    assert main(["solve", str(tmp_path / "cut.json"), "--planner", "fast-downward-opt"]) == 1
    assert main(["solve", str(plan), "--planner", "fast-downward", "--timeout", "0.01"]) == 3
    assert "timed out" in capsys.readouterr().err


def test_import_stays_light():
    code = (
        "import sys, filterplan, filterplan.symbolic, filterplan.symbolic.commands;"
        "assert 'unified_planning' not in sys.modules, 'unified_planning imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_shipped_demo_files_parse_and_solve():
    demo = ROOT / "domains" / "demo"
    for kind in ("classical", "temporal", "hierarchical"):
        problem = read_problem(demo / kind)
        assert problem.action("cross") is not None
    res = solve(read_problem(demo / "classical"), "fast-downward-opt", timeout=120)
    assert res.status == "solved_optimally" and res.valid is True


@pytest.mark.slow
def test_shipped_demo_files_are_a_fresh_export(tmp_path):
    # domains/demo and the numbers docs/symbolic.md gives for it are those of the current
    # planner: regenerate with `make domains` when this fails
    import re

    from filterplan.symbolic.demo import export_demo

    demo = ROOT / "domains" / "demo"
    info = export_demo(tmp_path / "demo")
    fresh = sorted(p.relative_to(tmp_path / "demo") for p in (tmp_path / "demo").rglob("*.*"))
    shipped = sorted(p.relative_to(demo) for p in demo.rglob("*.*"))
    assert shipped == fresh
    stale = [str(p) for p in fresh if (demo / p).read_text() != (tmp_path / "demo" / p).read_text()]
    assert not stale, f"domains/demo is stale (run `make domains`): {stale}"
    doc = (ROOT / "docs" / "symbolic.md").read_text()
    summary = (
        f"{info['corridors']} corridors, {info['end_regions']} end regions, "
        f"{info['num_sequences']} sequences, best {info['best_cost_units']} units = "
        f"{info['best_cost_units'] / info['cost_scale']:.1f} s, "
        f"bound {info['sequence_bound_units']} units"
    )
    assert summary in re.sub(r"\s+", " ", doc), summary
    plan = info["plan"]
    listed = "; the sequences " + ", ".join(
        f"`{' '.join(s.corridors)}` {s.cost_units}" for s in plan.sequences()
    )
    assert listed in re.sub(r"\s+", " ", doc), listed


def test_planner_runs_leave_the_working_directory_alone(small, tmp_path, monkeypatch):
    # Fast Downward translates into output.sas in the working directory (and removes it after):
    # two runs started from one directory at once (two bench workers) overwrote each other's
    # task, so each planner process must start in a directory of its own
    started_in = []

    class Recording(subprocess.Popen):
        def __init__(self, *args, **kwargs):
            if "fast-downward" in " ".join(map(str, args[0] if args else kwargs["args"])):
                started_in.append(Path(kwargs.get("cwd") or Path.cwd()))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(subprocess, "Popen", Recording)
    monkeypatch.chdir(tmp_path)
    res = solve(to_problem(small), "fast-downward-opt")
    assert res.status == "solved_optimally"
    assert started_in and all(d != tmp_path for d in started_in)
    assert Path.cwd() == tmp_path and list(tmp_path.iterdir()) == []

"""filterplan_up: navigation woven into a user's own problem, and the corridor engine against
SymK. Real planners only (Fast Downward, tamer, SymK)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "symbolic"))
import filterplan_up  # noqa: E402
from filterplan_up import add_navigation  # noqa: E402
from test_symbolic import THREE, TWO, staged  # noqa: E402

from filterplan.errors import InputError  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture(scope="module")
def small():
    return staged([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]], "20%", TWO)


@pytest.fixture(scope="module")
def medium():
    return staged([[1.0, 1.1, 1.2]] * 4, 10.0, THREE)


def _quiet():
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None


def _detour_place(plan):
    """A place some sequences visit but not the best one, and the cheapest sequence through it."""
    seqs = list(plan.sequences())
    best = seqs[0]
    for s in seqs[1:]:
        for p in s.places[1:-1]:
            if p not in best.places:
                through = min((q for q in seqs if p in q.places), key=lambda q: q.cost_units)
                return p, through
    raise AssertionError("no detour place in this plan")


def _photo_problem(plan):
    from unified_planning.shortcuts import (
        BoolType,
        Fluent,
        InstantaneousAction,
        Object,
        Problem,
        UserType,
    )

    problem = Problem("photo_mission")
    robot_t = UserType("robot")
    rover = Object("rover", robot_t)
    problem.add_object(rover)
    nav = add_navigation(problem, plan, rover)
    spot, _ = _detour_place(plan)
    photo_at = Fluent("photo_spot", BoolType(), p=nav.place_type)
    taken = Fluent("photo_taken", BoolType())
    problem.add_fluent(photo_at, default_initial_value=False)
    problem.add_fluent(taken, default_initial_value=False)
    problem.set_initial_value(photo_at(nav.place(spot)), True)
    photo = InstantaneousAction("take_photo", r=robot_t, p=nav.place_type)
    photo.add_precondition(nav.at(photo.r, photo.p))
    photo.add_precondition(photo_at(photo.p))
    photo.add_effect(taken, True)
    problem.add_action(photo)
    problem.add_goal(taken)
    return problem, nav, spot


def test_user_action_is_interleaved_with_the_crossings(small):
    from unified_planning.shortcuts import OneshotPlanner, PlanValidator

    _quiet()
    problem, nav, spot = _photo_problem(small)
    with OneshotPlanner(name="fast-downward-opt") as planner:
        res = planner.solve(problem)
    assert res.status.name == "SOLVED_OPTIMALLY"
    actions = res.plan.actions
    names = [a.action.name for a in actions]
    i = names.index("take_photo")
    assert 0 < i < len(names) - 1  # crossings before and after the photo
    assert actions[i].actual_parameters[1].object() == nav.place(spot)
    # the photo spot is off the best sequence: the optimum is the best sequence through it
    _, through = _detour_place(small)
    assert nav.corridors_of(res.plan) == list(through.corridors)
    with PlanValidator(problem_kind=problem.kind) as v:
        vr = v.validate(problem, res.plan)
    assert vr.status.name == "VALID"
    assert float(next(iter(vr.metric_evaluations.values()))) == through.cost_units


def test_temporal_user_action_waits_for_the_robot(small):
    from unified_planning.shortcuts import (
        BoolType,
        DurativeAction,
        EndTiming,
        Fluent,
        Object,
        OneshotPlanner,
        PlanValidator,
        Problem,
        StartTiming,
        UserType,
    )

    _quiet()
    problem = Problem("charging")
    robot_t = UserType("robot")
    rover = Object("rover", robot_t)
    problem.add_object(rover)
    nav = add_navigation(problem, small, rover, temporal=True)
    spot, _ = _detour_place(small)
    charged = Fluent("charged", BoolType())
    problem.add_fluent(charged, default_initial_value=False)
    charge = DurativeAction("charge", r=robot_t)
    charge.set_fixed_duration(5)
    charge.add_condition(StartTiming(), nav.at(charge.r, nav.place(spot)))
    charge.add_condition(StartTiming(), nav.idle(charge.r))
    charge.add_effect(StartTiming(), nav.idle(charge.r), False)
    charge.add_effect(EndTiming(), nav.idle(charge.r), True)
    charge.add_effect(EndTiming(), charged, True)
    problem.add_action(charge)
    problem.add_goal(charged)
    with OneshotPlanner(name="tamer") as planner:
        res = planner.solve(problem)
    assert res.plan is not None
    timed = sorted(res.plan.timed_actions, key=lambda x: x[0])
    names = [a.action.name for _, a, _ in timed]
    i = names.index("charge")
    assert 0 < i < len(names) - 1
    t_charge, _, d_charge = timed[i]
    # no crossing overlaps the charge: the robot is idle at the spot meanwhile
    for t, a, d in timed:
        if a.action.name == "cross":
            assert t + d <= t_charge or t >= t_charge + d_charge
    with PlanValidator(problem_kind=problem.kind, plan_kind=res.plan.kind) as v:
        assert v.validate(problem, res.plan).status.name == "VALID"


def test_clashing_names_are_refused(small):
    from unified_planning.shortcuts import BoolType, Fluent, Object, Problem, UserType

    problem = Problem("p")
    rover = Object("rover", UserType("robot"))
    problem.add_object(rover)
    problem.add_fluent(Fluent("at", BoolType()), default_initial_value=False)
    with pytest.raises(InputError, match=r"already uses the name 'at'.*prefix="):
        add_navigation(problem, small, rover)
    nav = add_navigation(problem, small, rover, prefix="nav_")
    assert nav.at.name == "nav_at" and nav.cross.name == "nav_cross"
    with pytest.raises(InputError, match="already uses"):
        add_navigation(problem, small, rover, prefix="nav_")
    with pytest.raises(InputError, match="not an object of the problem"):
        add_navigation(Problem("q"), small, rover)
    with pytest.raises(InputError, match="prefix must be"):
        add_navigation(problem, small, rover, prefix="Nav ")


# -- the engine ------------------------------------------------------------------------------
def _anytime(problem, k):
    from unified_planning.shortcuts import AnytimePlanner

    with AnytimePlanner(name="filterplan-corridors", params={"number_of_plans": k}) as pl:
        return [r for r in pl.get_solutions(problem)]


def test_engine_is_registered_and_optimal(small):
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    from filterplan.symbolic import to_problem

    _quiet()
    assert filterplan_up.ENGINE_NAME in get_environment().factory.engines
    ex = to_problem(small)
    with OneshotPlanner(name="filterplan-corridors") as pl:
        res = pl.solve(ex.problem)
    assert res.status.name == "SOLVED_OPTIMALLY"
    assert ex.plan_units([str(a) for a in res.plan.actions]) == small.best_cost_units


def test_engine_top_k_matches_symk(medium, tmp_path):
    from filterplan.symbolic import read_problem, to_problem, top_k, write_pddl

    _quiet()
    ex = to_problem(medium)
    n = medium.num_sequences
    k = n + 3
    symk = top_k(ex, k, loopless=True)
    write_pddl(ex, tmp_path)
    for problem in (ex.problem, read_problem(tmp_path)):  # in memory and read from the files
        results = _anytime(problem, k)
        assert all(r.status.name == "INTERMEDIATE" for r in results) and len(results) == k
        lines = [
            [f"({a.action.name} {' '.join(map(str, a.actual_parameters))})" for a in r.plan.actions]
            for r in results
        ]
        costs = [ex.plan_units(p) for p in lines]
        assert costs == sorted(costs) == [p.cost for p in symk.plans]
        ours = {(tuple(ex.corridors(p)), c) for p, c in zip(lines, costs, strict=True)}
        theirs = {(tuple(p.corridors), p.cost) for p in symk.plans}
        # ties at the k-th cost may be broken differently; everything cheaper is the same set
        last = costs[-1]
        assert {x for x in ours if x[1] < last} == {x for x in theirs if x[1] < last}
        # the first n are exactly the plan's sequences
        seqs = {(tuple(s.corridors), s.cost_units) for s in medium.sequences()}
        assert (
            set(list(ours)[:0]) | {x for x in ours if x[1] <= medium.sequence_bound_units} == seqs
        )


def test_engine_bound_and_refusals(small):
    from unified_planning.shortcuts import AnytimePlanner, OneshotPlanner

    from filterplan.symbolic import to_problem

    _quiet()
    ex = to_problem(small)
    bound = small.sequence_bound_units + 1  # exclusive, as SymK's
    with AnytimePlanner(
        name="filterplan-corridors", params={"number_of_plans": 1000, "plan_cost_bound": bound}
    ) as pl:
        got = [r.plan for r in pl.get_solutions(ex.problem)]
    assert len(got) == small.num_sequences
    with pytest.raises(ValueError, match="number_of_plans must be"):
        AnytimePlanner(name="filterplan-corridors", params={"number_of_plans": -1})
    # a problem of another shape: an unsupported-problem status naming what is missing
    photo, _, _ = _photo_problem(small)
    with OneshotPlanner(name="filterplan-corridors") as pl:
        pl.skip_checks = True
        res = pl.solve(photo)
    assert res.status.name == "UNSUPPORTED_PROBLEM"
    assert "exactly one action" in res.log_messages[0].message


def test_readme_example_runs(monkeypatch):
    import re

    root = Path(__file__).resolve().parents[3]
    code = re.findall(
        r"```python\n(.*?)```", (Path(__file__).parents[1] / "README.md").read_text(), re.S
    )
    monkeypatch.chdir(root)
    scope: dict = {}
    exec(compile(code[0], "README.md", "exec"), scope)
    names = [a.action.name for a in scope["result"].plan.actions]
    assert 0 < names.index("take_photo") < len(names) - 1
    assert scope["region"] in {p for s in scope["plan"].sequences() for p in s.places}

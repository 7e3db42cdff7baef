"""Information gathering: tamer decides whether the UAV surveys and which route the rover takes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from filterplan.errors import InputError, NoPathError
from filterplan.missions.scenario import load_scenario, uncertain_corridors
from filterplan.missions.survey import TaskPlan, build_survey_problem, solve_survey

SCENARIOS = Path(__file__).resolve().parents[2] / "domains" / "scenarios"
# tamer separates dependent happenings by 0.01 s
EPS = 0.01


@pytest.fixture(scope="module")
def crossroads():
    sc = load_scenario(SCENARIOS / "crossroads.yaml")
    result = sc.plan()
    unc = uncertain_corridors(sc, result)["north-channel"]
    plan = result.plan
    seqs = list(plan.sequences())
    uncertain = next(s for s in seqs if set(s.corridors) & set(unc))
    known = next(s for s in seqs if not set(s.corridors) & set(unc))
    return sc, result, uncertain, known


def _check_schedule(tp: TaskPlan, problem) -> None:
    """Crossings chain from start to goal without overlap; surveys end before their corridors."""
    crosses = [a for a in tp.actions if a.kind == "cross"]
    place = problem.start_place
    t = 0.0
    for a in crosses:
        assert a.from_place == place
        assert a.start >= t - 1e-9
        spec = problem.crossing(a.corridor, a.from_place, a.to_place)
        assert a.duration == pytest.approx(spec.duration, abs=1e-5)
        for region in spec.regions:
            survey = tp.survey_of(region)
            assert survey.end <= a.start + 1e-9, f"{a.corridor} entered before {region} is known"
        place, t = a.to_place, a.end
    assert place == problem.goal_place
    assert tp.makespan == pytest.approx(max(a.end for a in tp.actions), abs=1e-6)


def test_problem_model(crossroads):
    sc, result, _, _ = crossroads
    problem = build_survey_problem(sc, result)
    pb = problem.problem
    assert pb.kind.has_continuous_time()
    cross, survey = pb.action("cross"), pb.action("survey")
    assert [p.name for p in cross.parameters] == ["r", "c", "from", "to"]
    assert [p.name for p in survey.parameters] == ["uav", "from", "region"]
    plan = result.plan
    assert len(problem.crossings) == len(plan.crossings)
    for cs in problem.crossings:
        assert cs.duration == pytest.approx(plan.corridor[cs.corridor].cost_of(cs.direction))
    assert problem.uncertain == uncertain_corridors(sc, result)
    assert {tuple(cs.regions) for cs in problem.crossings} == {(), ("north-channel",)}
    # survey from the UAV's start: straight flight to the region's centre, then survey_time
    (sv,) = problem.surveys
    grid = sc.load_grid()
    (sx, sy), (cx, cy) = grid.cell_to_world([sc.uavs["uav"].start, (79.5, 13.5)])
    assert sv.from_site == "base" and sv.region == "north-channel"
    assert sv.flight_time == pytest.approx(math.hypot(cx - sx, cy - sy) / 10.0)
    assert sv.duration == pytest.approx(sv.flight_time + 2.0)
    assert problem.p_blocked == {"north-channel": 0.3}
    assert "problem" not in problem.model_dump()


def test_cheap_uav_surveys_and_the_rover_takes_the_short_route(crossroads):
    sc, result, uncertain, known = crossroads
    problem = build_survey_problem(sc, result)
    tp = solve_survey(problem)
    assert tp.corridors == uncertain.corridors
    assert tp.surveys == ["north-channel"]
    assert tp.optimal
    _check_schedule(tp, problem)
    survey = tp.survey_of("north-channel")
    assert survey.robot == "uav" and survey.start == pytest.approx(0.0)
    (sv,) = problem.surveys
    # nothing to do before the uncertain corridor, so the rover waits for the survey
    first = tp.crossing_of(uncertain.corridors[0])
    assert first.start >= survey.end
    assert tp.makespan == pytest.approx(sv.duration + uncertain.cost, abs=10 * EPS)
    assert tp.makespan < known.cost
    assert TaskPlan.model_validate_json(tp.model_dump_json()) == tp


@pytest.mark.parametrize(
    "uav", [{"speed": 0.5}, {"speed": 10.0, "survey_time": 300.0}], ids=["slow", "long-survey"]
)
def test_when_the_survey_cannot_pay_off_the_rover_takes_the_known_route(crossroads, uav):
    sc, result, uncertain, known = crossroads
    problem = build_survey_problem(sc.derive(robots={"uav": uav}), result)
    (sv,) = problem.surveys
    # the rover would wait longer for the survey than the short route saves
    assert sv.duration > known.cost - uncertain.cost
    tp = solve_survey(problem)
    assert tp.corridors == known.corridors
    assert tp.surveys == []
    assert tp.optimal
    _check_schedule(tp, problem)
    assert tp.makespan == pytest.approx(known.cost, abs=len(known.corridors) * 2 * EPS)


def test_without_uav_the_known_route(crossroads):
    sc, result, _, known = crossroads
    rover_only = sc.to_dict()
    rover_only["robots"] = {"rover": rover_only["robots"]["rover"]}
    sc2 = type(sc).from_dict(rover_only, base_dir=sc.base_dir).check()
    problem = build_survey_problem(sc2, result)
    assert problem.uavs == [] and problem.surveys == []
    tp = solve_survey(problem)
    assert tp.corridors == known.corridors and tp.surveys == []


def test_both_channels_uncertain(crossroads):
    sc, result, uncertain, _ = crossroads
    south = {"name": "south-channel", "rect": [70, 80, 90, 92], "p_blocked": 0.3}
    both = sc.derive(uncertain=[*sc.to_dict()["uncertain"], south])
    problem = build_survey_problem(both, result)
    assert all(cs.regions for cs in problem.crossings if cs.corridor in uncertain.corridors)
    tp = solve_survey(problem)
    # one survey is enough: the one of the route taken, the shorter one
    assert tp.corridors == uncertain.corridors
    assert tp.surveys == ["north-channel"]
    _check_schedule(tp, problem)
    # without a UAV no route is known to be free
    alone = both.to_dict()
    alone["robots"] = {"rover": alone["robots"]["rover"]}
    sc2 = type(sc).from_dict(alone, base_dir=sc.base_dir).check()
    with pytest.raises(NoPathError, match="every route crosses an uncertain region"):
        solve_survey(build_survey_problem(sc2, result))


def test_not_optimising_stops_at_the_first_plan(crossroads):
    sc, result, _, _ = crossroads
    tp = solve_survey(build_survey_problem(sc, result), optimise=False)
    assert tp.iterations == 1 and not tp.optimal
    with pytest.raises(InputError, match="max_iterations must be >= 1"):
        solve_survey(build_survey_problem(sc, result), max_iterations=0)
    with pytest.raises(InputError, match="plan_result must be a PlanningResult or a CorridorPlan"):
        build_survey_problem(sc, "plan.json")


def test_outdoor_survey_of_the_patch_on_the_best_route():
    sc = load_scenario(SCENARIOS / "outdoor.yaml")
    result = sc.plan()
    problem = build_survey_problem(sc, result)
    tp = solve_survey(problem)
    best = result.plan.best()
    assert best is not None
    assert tp.corridors == best.corridors
    assert tp.surveys == ["east-patch"]
    assert tp.optimal
    _check_schedule(tp, problem)
    # the survey is over long before the rover gets there: no waiting at all
    assert tp.makespan == pytest.approx(best.cost, abs=len(best.corridors) * 2 * EPS)

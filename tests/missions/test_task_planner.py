"""The task planner decides what to look at: survey values from the plan's open alternatives,
graded goals, the budget as a resource, a real engine (Fast Downward through unified-planning),
the same answer from UP's oversubscription meta-engine, and the choice when the budget allows
fewer surveys than regions."""

from __future__ import annotations

from pathlib import Path

import pytest

from filterplan.manager.simulation import UavSpec
from filterplan.missions.run import Mission, prepare_mission
from filterplan.missions.scenario import load_scenario
from filterplan.missions.surveys import _goals, plan_surveys, survey_problem

CROSSROADS = Path(__file__).resolve().parents[2] / "domains" / "scenarios" / "crossroads.yaml"

pytest.importorskip("up_fast_downward")


def test_crossroads_survey_is_chosen_by_its_value():
    mp = prepare_mission(CROSSROADS)
    tp = mp.task_plan
    assert tp.engine == "fast-downward-opt" and [s.region for s in tp.surveys] == ["north-channel"]
    values = tp.values["north-channel"]
    assert values[0][1] > 1.0  # worth seconds of expected mission time when it comes early
    assert all(b[1] <= a[1] + 1e-9 for a, b in zip(values, values[1:], strict=False))
    assert tp.utility == pytest.approx(values[0][1], rel=0.02)
    s = tp.surveys[0]
    assert s.start == 0.0 and s.end == pytest.approx(s.flight_time + s.survey_time)


def test_a_slow_or_poor_uav_is_not_sent():
    sc = load_scenario(CROSSROADS)
    slow = prepare_mission(sc.derive(robots={"uav": {"speed": 0.2}}))
    assert slow.surveys == []
    poor = prepare_mission(sc.derive(robots={"uav": {"flight_budget": 2.0}}))
    assert poor.surveys == []


def test_when_the_budget_allows_one_survey_the_alternatives_say_which():
    """Two uncertain regions, one on each channel; the UAV can afford only one flight. The
    northern channel is the shorter route and the likelier blocked: knowing it is worth more,
    so that is the one surveyed. With budget for both, both are."""
    sc = load_scenario(CROSSROADS)
    two = [
        {"name": "north-channel", "rect": [70, 8, 90, 20], "p_blocked": 0.5},
        {"name": "south-channel", "rect": [70, 80, 90, 92], "p_blocked": 0.1},
    ]
    both = sc.derive(uncertain=two, robots={"uav": {"speed": 10.0, "survey_time": 2.0}})
    mp = prepare_mission(both)
    vals = {r: v[0][1] for r, v in mp.task_plan.values.items()}
    assert vals["north-channel"] > vals["south-channel"] > 0
    assert {s.region for s in mp.surveys} == {"north-channel", "south-channel"}
    m = Mission.of(both)
    # a budget for one flight from the start to either channel, not for two
    one = {"uav": UavSpec(m.uavs["uav"].start, 10.0, 2.0, flight_budget=10.0)}
    tight = prepare_mission(Mission(m.name, m.grid, m.start, m.goal, m.regions, one, m.margin))
    assert [s.region for s in tight.surveys] == ["north-channel"]


def test_oversubscription_meta_engine_agrees_on_a_small_problem():
    """UP's OversubscriptionPlanner over Fast Downward (one call per goal subset) and the
    compiled problem (soft goals as forgo actions, one optimal plan) pick the same surveys."""
    from filterplan.missions.surveys import _solve

    goals = _goals({"a": [(5.0, 3.0)], "b": [(5.0, 1.0)], "c": [(9.0, 2.0)]}, step=1.0)
    uav = {"u": UavSpec((0, 0), 1.0, 0.0, flight_budget=11.0)}
    sites = {"a": (4.0, 0.0), "b": (0.0, 4.0), "c": (8.0, 0.0)}
    picks = {}
    for soft in ("compiled", "oversubscription"):
        problem, names = survey_problem(
            uav, sites, goals, step=1.0, horizon=12.0, resolution=1.0, soft=soft
        )
        engine = "fast-downward-opt" if soft == "compiled" else "oversubscription"
        picks[soft] = {names[a][1] for a in _solve(problem, engine, 60.0) if a in names}
    # a then c (4 + 4 = 8 s, both in time) is worth 5; b costs the time for c
    assert picks["compiled"] == picks["oversubscription"] == {"a", "c"}


def test_survey_plan_without_uav_or_regions():
    sc = load_scenario(CROSSROADS)
    m = Mission.of(sc.derive(uncertain=[]))
    mp = prepare_mission(m)
    assert mp.surveys == [] and mp.task_plan is None
    tp = plan_surveys(m, mp.ctx)
    assert tp.surveys == [] and "no UAV or no uncertain region" in tp.notes[0]


def test_two_regions_on_one_alternative_are_worth_more_together():
    """Two regions on the northern channel: while either is unknown the channel is too risky,
    so each survey alone is worth nothing; both results together are (the rover takes the
    channel when both are clear). The open alternatives say so, additive utilities could not."""
    from filterplan.missions.surveys import joint_values, survey_values

    sc = load_scenario(CROSSROADS)
    two = [
        {"name": "west", "rect": [45, 8, 60, 20], "p_blocked": 0.2},
        {"name": "east", "rect": [100, 8, 115, 20], "p_blocked": 0.2},
    ]
    mp = prepare_mission(sc.derive(uncertain=two))
    times = {"west": [5.0, 10.0, 20.0], "east": [5.0, 10.0, 20.0]}
    base, alone = survey_values(mp.mission, mp.ctx, times)
    assert all(v == 0.0 for pts in alone.values() for _, v in pts)
    joint = joint_values(mp.mission, mp.ctx, times, alone)
    (t, v), *_ = joint[("east", "west")]
    # drive into the channel; both clear (p 0.64): on, else back after 5 s and the southern
    # route (the decision model's costs are the plan's crossing costs)
    north = mp.ctx.plan.best().crossing_cost
    assert t == 5.0 and v == pytest.approx(base - (0.64 * north + 0.36 * (base + 10.0)), abs=0.1)


def test_a_joint_goal_makes_the_planner_survey_both_regions():
    """Neither survey earns anything alone; together they earn the joint goal, which the
    planner reaches by flying both within its budget (and not when the budget allows one)."""
    from filterplan.missions.surveys import _solve

    joint = {("a", "b"): [(9.0, 3.0)], ("a", "c"): [(9.0, 1.0)]}  # two pairs share a by level
    goals = _goals({"a": [(9.0, 0.0)], "b": [(9.0, 0.0)]}, 1.0, joint)
    assert [(g.regions, g.level) for g in goals] == [(("a", "b"), 9), (("a", "c"), 9)]
    sites = {"a": (4.0, 0.0), "b": (8.0, 0.0), "c": (0.0, 9.0)}
    for budget, want in ((11.0, {"a", "b"}), (6.0, set())):
        uav = {"u": UavSpec((0, 0), 1.0, 0.0, flight_budget=budget)}
        problem, names = survey_problem(uav, sites, goals, step=1.0, horizon=12.0, resolution=1.0)
        picks = {names[a][1] for a in _solve(problem, "fast-downward-opt", 60.0) if a in names}
        assert picks == want, budget


def _puddle_mission(**uav):
    """Crossroads with a small puddle on the northern channel's route, a way round it in the
    channel: its blockage changes no choice, so the decision model values its survey at 0."""
    from filterplan.missions.run import run_mission

    sc = load_scenario(CROSSROADS)
    regions = [
        {"name": "north-channel", "rect": [70, 8, 90, 20], "p_blocked": 0.3},
        {"name": "puddle", "rect": [110, 17, 113, 20], "p_blocked": 0.05},
    ]
    sc = sc.derive(uncertain=regions, robots={"uav": uav} if uav else None)
    mp = prepare_mission(sc)
    runs = {}
    for seed in range(6):  # worlds with the channel clear and blocked
        r = run_mission(sc, "filter", seed, prepared=mp)
        runs.setdefault(r.world["north-channel"], r)
    return mp, runs


def _surveyed(r) -> list[str]:
    return [d["region"] for d in r.decisions if d["kind"] == "survey"]


def test_an_idle_uav_surveys_what_lies_on_the_rovers_route():
    """The engine plans the valued survey only; once it is done and nothing valued is left,
    the UAV does not idle with budget in hand: it surveys the next unknown region on the
    route the rover took after the result (not the one it was on before)."""
    mp, runs = _puddle_mission()
    assert [s.region for s in mp.surveys] == ["north-channel"]
    assert all(v == 0.0 for _, v in mp.task_plan.values["puddle"])
    clear, blocked = runs[False], runs[True]
    assert _surveyed(clear) == ["north-channel", "puddle"]
    # blocked: the rover turns to the southern channel, which the puddle is not on
    assert _surveyed(blocked) == ["north-channel"]
    assert clear.mission_time == pytest.approx(mp.ctx.plan.best(grid=mp.ctx.grid).cost)


def test_the_route_ahead_is_surveyed_within_the_budget():
    """The start-to-channel flight and survey fit the budget, the flight on to the puddle
    does not: the puddle is not surveyed."""
    m = Mission.of(load_scenario(CROSSROADS))
    uav = m.uavs["uav"]
    from filterplan.manager.simulation import flight_time

    to_channel = flight_time(uav.start, (80.0, 14.0), m.grid.resolution, uav.speed)
    budget = to_channel + uav.survey_time + 1.0
    _, runs = _puddle_mission(flight_budget=budget)
    assert _surveyed(runs[False]) == ["north-channel"]


def test_the_route_ahead_is_not_surveyed_when_the_rover_would_see_it_first():
    """A puddle on the northern route, 27.5 s of driving from the start; nothing valued, so the
    idle UAV looks at the route ahead. At 1 m/s its flight and survey end at 25 s, before the
    rover sees the puddle: it goes. At 0.8 m/s they would end at 31 s, after: a result then
    tells the rover nothing, and the UAV keeps its budget."""
    from filterplan.missions.run import run_mission

    sc = load_scenario(CROSSROADS)
    puddle = [{"name": "puddle", "rect": [40, 17, 43, 20], "p_blocked": 0.05}]
    for speed, flown in ((1.0, True), (0.8, False)):
        m = sc.derive(uncertain=puddle, robots={"uav": {"speed": speed}})
        r = run_mission(m, "filter", 0)
        seen = next(d["time"] for d in r.decisions if d["kind"] == "sensed")
        assert _surveyed(r) == (["puddle"] if flown else []), speed
        if flown:
            survey = next(d["time"] for d in r.decisions if d["kind"] == "survey")
            assert survey < seen


def test_a_survey_worth_little_yields_to_the_route_ahead(monkeypatch):
    """When what the engine chose for a UAV is worth less than MIN_FLIGHT_VALUE in all, the
    next unknown region on the rover's route goes first (the decision model may value it at
    nothing, yet its result lets the rover go round early); when it is worth more, the
    engine's choice stands, and with nothing on the route the engine's choice is flown."""
    import filterplan.missions.surveys as surveys
    from filterplan.manager.build import build_plan_graph
    from filterplan.manager.executor import Executor

    mp, _ = _puddle_mission()
    m = mp.mission  # the executor as missions.run builds it, before it starts
    world = m.world(0, 0.0)
    pg = build_plan_graph(mp.ctx, surveys=mp.surveys, regions=mp.regions, rover=m.rover)
    ex = Executor(pg, mp.ctx, world, rover=m.rover, goal=m.goal, uavs=m.uavs, seed=0)
    ahead: list[str] = ["puddle"]
    monkeypatch.setattr(surveys, "route_ahead", lambda ex, uav, todo: list(ahead))
    for value, want in ((0.2, ["puddle"]), (surveys.MIN_FLIGHT_VALUE + 0.5, ["north-channel"])):
        monkeypatch.setattr(surveys, "_valued_surveys", lambda *a, v=value: (["north-channel"], v))
        assert surveys.replan_surveys(ex, "uav") == want, value
    ahead.clear()
    monkeypatch.setattr(surveys, "_valued_surveys", lambda *a: (["north-channel"], 0.2))
    assert surveys.replan_surveys(ex, "uav") == ["north-channel"]

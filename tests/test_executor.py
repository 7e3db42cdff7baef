"""The executor: choices made late, influenced choices, repair by switching and by replanning,
policies, the world model, and invariants under generated plans and worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError, NoPathError
from filterplan.manager.build import (
    REACH_GOAL,
    CorridorContext,
    ScheduledSurvey,
    build_plan_graph,
)
from filterplan.manager.executor import Executor
from filterplan.manager.policies import (
    POLICIES,
    Chain,
    ChoiceView,
    OptionView,
    expected_costs,
    get_policy,
    value_with_information,
)
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.simulation import UavSpec, World, drive
from filterplan.maps.grid import CostGrid
from filterplan.missions.strategies import run_moveto
from filterplan.navigation import shortest_path


def region(name: str, rect: tuple[int, int, int, int], p: float = 0.5) -> UncertainRegion:
    return UncertainRegion(name=name, rect=rect, p_blocked=p)


START, GOAL = (7, 20), (73, 20)
GATE = region("gate", (55, 5, 58, 10), 0.1)  # on the top rail, right of the rung
SOUTH = region("south", (55, 31, 58, 36), 0.1)  # on the bottom rail, right of the rung


def ladder(top: float = 0.8, rungs=(38,), third_rail: bool = False) -> CostGrid:
    """Two rails joined by rungs (figure 4); the top rail is cheaper, so it is the nominal
    route. A third rail far below gives a way round that no near-optimal sequence uses."""
    h = 60 if third_rail else 41
    cost = np.full((h, 81), np.inf)
    low = 55 if third_rail else 36
    cost[5:10, 5:76] = top
    cost[31:36, 5:76] = 1.0
    cost[5:low, 5:10] = 1.0
    cost[5:low, 71:76] = 1.0
    for x in rungs:
        cost[5:36, x : x + 5] = 1.0
    if third_rail:
        cost[50:55, 5:76] = 1.0
    return CostGrid(cost)


def setup(grid, regions, blocked, surveys=(), margin="60%", policy="cheapest", **kw):
    res = plan_corridors_full(grid, START, GOAL, margin)
    ctx = CorridorContext.from_result(res, grid, regions)
    pg = build_plan_graph(ctx, surveys=surveys, regions=regions)
    world = World(grid, list(regions), blocked)
    uavs = kw.pop("uavs", {"uav": UavSpec((40, 20), 2.0, 5.0)})
    ex = Executor(pg, ctx, world, policy=policy, goal=GOAL, margin=margin, uavs=uavs, **kw)
    return ex


@pytest.fixture(scope="module")
def top_plan():
    grid = ladder()
    res = plan_corridors_full(grid, START, GOAL, "60%")
    return grid, res


def labels(out, robot="rover"):
    return [e["label"] for e in out.timeline if e["robot"] == robot]


def kinds(out):
    return [d["kind"] for d in out.decisions]


def test_choices_stay_open_until_reached():
    ex = setup(ladder(), [GATE], {"gate": False})
    pg = ex.pg
    options: dict[str, set[str]] = {c: set(pg.options(c)) for c in pg.choices()}
    assert len(options) == 3
    reached: dict[str, float] = {}
    while ex.step():
        for c in list(options):
            if c in pg.g:
                # an open choice keeps every outcome until the rover gets there
                assert set(pg.options(c)) == options[c]
        for rec in pg.resolved:
            reached.setdefault(rec.choice, rec.time)
    out = ex.result()
    assert out.success and out.choices_made == 2
    # each choice was resolved exactly when the task before it ended, not earlier
    for rec in pg.resolved:
        pred = [p for p in rec.predecessors if p in pg.g][0]
        assert pg.node(pred)["status"] == "emitted"
        assert rec.time == pytest.approx(pg.node(pred)["time"])
    assert reached and min(reached.values()) == 0.0 and max(reached.values()) > 30.0
    # the start choice's other branch was pruned: only tasks on the driven route are left
    driven = {e["task"] for e in out.timeline}
    assert {t for t in pg.tasks(action="Corr::Exec")} == driven


def test_influenced_choice_uses_the_survey_result():
    survey = ScheduledSurvey("gate", "uav", 0.0, 20.0, 15.0, 5.0)
    informed = setup(ladder(), [GATE], {"gate": True}, [survey], policy="informed").run()
    blind = setup(ladder(), [GATE], {"gate": True}, [survey], policy="cheapest").run()
    assert informed.success and blind.success
    assert informed.surveys == 1 and informed.choices_informed == 1
    choice = [d for d in informed.decisions if d["kind"] == "choice" and d["informed"]][0]
    assert "UAV::Survey(gate)" in choice["reason"]
    assert choice["option"].startswith("-")  # down the rung, not into the gate
    assert "disabled" in kinds(informed)
    # the informed rover never drives up to the blocked gate, the blind one does
    assert "sensed" not in kinds(informed) and informed.path_switches == 0
    assert blind.path_switches == 1 and blind.choices_informed == 0
    assert informed.mission_time < blind.mission_time - 10
    assert informed.distance < blind.distance


def test_informed_policy_waits_when_waiting_is_cheaper():
    # the rover reaches the top-right choice at 31 s, the survey ends at 35 s
    gate = region("gate", GATE.rect, 0.5)
    for blocked in (False, True):
        ex = setup(
            ladder(top=0.6),
            [gate],
            {"gate": blocked},
            [ScheduledSurvey("gate", "uav", 0.0, 35.0)],
            policy="informed",
            uavs={"uav": UavSpec(START, 50.7 / 33.0, 2.0)},
        )
        out = ex.run()
        waits = [d for d in out.decisions if d["kind"] == "wait"]
        assert len(waits) == 1 and waits[0]["until"] > waits[0]["time"]
        after = [
            d for d in out.decisions if d["kind"] == "choice" and d["time"] >= waits[0]["time"]
        ]
        assert after[0]["informed"] and after[0]["time"] == pytest.approx(
            waits[0]["until"], abs=0.5
        )
        assert after[0]["option"].startswith("-") == blocked
        assert out.success and out.path_switches == 0


def test_blocked_corridor_switches_alternative_without_replanning():
    out = setup(ladder(), [GATE], {"gate": True}).run()
    assert out.success and out.path_switches == 1 and out.replans == 0
    k = kinds(out)
    assert k.index("sensed") < k.index("switch")
    seq = labels(out)
    # nominal top route, the gate seen, back to the crossroad, round by the rung
    assert seq[0] == "Corr::Exec(c3)" and seq[1] == "Corr::Exec(c7)"
    assert seq[2] == "Rover::Return" and seq[3].startswith("Corr::Exec(-")
    statuses = [e["status"] for e in out.timeline]
    assert statuses[:3] == ["success", "failed", "success"] and set(statuses[3:]) == {"success"}
    assert out.trajectories["rover"][-1][1:] == (float(GOAL[0]), float(GOAL[1]))


def test_replans_corridors_when_no_alternative_is_left():
    grid = ladder(third_rail=True)
    out = setup(grid, [GATE, SOUTH], {"gate": True, "south": True}).run()
    assert out.success
    assert out.path_switches == 1 and out.replans == 1
    assert kinds(out).count("sensed") == 2
    replan = [d for d in out.decisions if d["kind"] == "replan"][0]
    assert "no alternative left" in replan["reason"]
    ys = [y for _, _, y in out.trajectories["rover"]]
    assert max(ys) >= 50  # round by the third rail, outside the first corridor plan
    assert len(out.contexts) == 2 and out.contexts[1].generation == 1


def test_mission_fails_cleanly_when_the_goal_is_cut_off():
    out = setup(ladder(), [GATE, SOUTH], {"gate": True, "south": True}).run()
    assert not out.success and math.isnan(out.mission_time)
    assert out.decisions[-1]["kind"] == "failed"
    assert out.replans == 0  # the replan found no corridor plan at all
    mv = run_moveto(World(ladder(), [GATE, SOUTH], {"gate": True, "south": True}), START, GOAL)
    assert not mv.success and mv.replans == 1 and mv.decisions[-1]["kind"] == "failed"
    walled = np.ones((10, 20))
    walled[:, 10] = np.inf
    with pytest.raises(NoPathError):  # unreachable on the prior map: no mission at all
        run_moveto(World(CostGrid(walled), [], {}), (1, 5), (18, 5))


def test_unknown_policy_lists_the_valid_ones(top_plan):
    with pytest.raises(InputError, match="cheapest, informed, redundant, widest"):
        get_policy("fastest")
    grid, res = top_plan
    ctx = CorridorContext.from_result(res, grid)
    with pytest.raises(InputError, match="unknown policy 'x'"):
        Executor(build_plan_graph(ctx), ctx, World(grid, [], {}), policy="x")


def _view(options):
    return ChoiceView("c", "r1", 0.0, options)


def test_policies_pick_by_their_criterion():
    a = OptionView("a.start", "A", "c1", 1, 10.0, 10.0, width=1.0, sequences=1)
    b = OptionView("b.start", "B", "c2", 1, 12.0, 12.0, width=3.0, sequences=2)
    c = OptionView("c.start", "C", "c3", -1, 11.0, 11.0, width=2.0, sequences=5)
    view = _view([a, b, c])
    assert get_policy("cheapest").choose(view).option == "a.start"
    assert get_policy("widest").choose(view).option == "b.start"
    assert get_policy("redundant").choose(view).option == "c.start"
    assert get_policy("informed").choose(view).option == "a.start"
    a.available = False
    assert get_policy("cheapest").choose(view).option == "c.start"
    assert set(POLICIES) == {"cheapest", "widest", "redundant", "informed"}


def test_expected_cost_model():
    # A: 10 s through a region blocked with p = 0.5, met half way along its first corridor;
    # B: 20 s, always clear
    chains = {
        "A": [Chain(("c1",), (10.0,), (1.0,), (1,))],
        "B": [Chain(("c2",), (20.0,), (1.0,), (1,))],
    }
    cuts = {"R": {"c1"}}
    e = expected_costs(chains, cuts, {}, {"R": 0.5}, {("R", "c1", 1): 0.5})
    # blocked: drive 5 s to it, 5 s back, then B: 30 s
    assert e == {"A": pytest.approx(0.5 * 10 + 0.5 * 30), "B": pytest.approx(20.0)}
    assert expected_costs(chains, cuts, {"R": True}, {"R": 0.5})["A"] == math.inf
    assert expected_costs(chains, cuts, {"R": False}, {"R": 0.5})["A"] == pytest.approx(10.0)
    # knowing first: 10 s when clear, 20 s when blocked
    v = value_with_information(chains, cuts, {}, {"R": 0.5}, "R", {("R", "c1", 1): 0.5})
    assert v == pytest.approx(15.0)


def test_world_sampling_is_reproducible():
    grid = ladder()
    regions = [region(f"r{k}", (10 + 6 * k, 5, 14 + 6 * k, 10), 0.5) for k in range(8)]
    a = World.sample(grid, regions, seed=3, noise=0.1)
    b = World.sample(grid, regions, seed=3, noise=0.1)
    c = World.sample(grid, regions, seed=4, noise=0.1)
    assert a.blocked == b.blocked and np.array_equal(a.factor, b.factor)
    assert a.blocked != c.blocked or not np.array_equal(a.factor, c.factor)
    # the blocked draws come first: noise does not change the world's regions
    assert World.sample(grid, regions, seed=3).blocked == a.blocked
    sure = [region("never", (10, 5, 12, 10), 0.0), region("always", (20, 5, 22, 10), 1.0)]
    assert World.sample(grid, sure, seed=1).blocked == {"never": False, "always": True}
    held = World.sample(grid, [region("home", (5, 18, 10, 22), 1.0)], protect=[START])
    assert held.blocked == {"home": False}
    with pytest.raises(InputError, match="noise"):
        World.sample(grid, regions, noise=-1)


def test_drive_stops_where_the_blockage_is_seen():
    grid = ladder()
    world = World(grid, [GATE], {"gate": True})
    cells = [(x, 7) for x in range(45, 70)]
    dr = drive(world, cells, 0.0, sensing_range=2.0)
    assert dr.obstructed_by == "gate"
    # it stops 2 m short of the rect, which starts at x = 55
    assert tuple(dr.cells[-1]) == (53, 7) and dr.sensed == [(8, "gate", True)]
    assert dr.times[-1] == pytest.approx(8 * 0.8) and dr.distance == pytest.approx(8.0)
    clear = drive(World(grid, [GATE], {"gate": False}), cells, 5.0, sensing_range=2.0)
    assert clear.obstructed_by is None and len(clear.cells) == len(cells)
    assert clear.sensed == [(8, "gate", False)] and clear.distance == pytest.approx(24.0)
    assert clear.times[-1] == pytest.approx(5.0 + 24 * 0.8)
    # a longer sensing range stops it earlier
    far = drive(world, cells, 0.0, sensing_range=5.0)
    assert tuple(far.cells[-1]) == (50, 7)


def test_noise_changes_travel_times_not_the_route():
    grid = ladder()
    quiet = run_moveto(World(grid, [], {}), START, GOAL)
    noisy = run_moveto(World.sample(grid, [], seed=5, noise=0.3), START, GOAL)
    assert quiet.success and noisy.success
    assert quiet.distance == pytest.approx(noisy.distance)
    assert noisy.mission_time != pytest.approx(quiet.mission_time, rel=1e-3)


# -- invariants under generated plans and worlds ------------------------------------------------
RUNG_SITES = (16, 27, 38, 49, 60)
SITES = {"top": (5, 10), "bottom": (31, 36), "third": (50, 55)}


@st.composite
def missions(draw):
    rungs = draw(st.lists(st.sampled_from(RUNG_SITES), min_size=1, max_size=3, unique=True))
    third = draw(st.booleans())
    rails = ["top", "bottom"] + (["third"] if third else [])
    n = draw(st.integers(0, 3))
    regions, blocked = [], {}
    for k in range(n):
        rail = draw(st.sampled_from(rails))
        x = draw(st.integers(12, 66))
        y0, y1 = SITES[rail]
        name = f"u{k}"
        regions.append(region(name, (x, y0, x + 3, y1), draw(st.sampled_from([0.2, 0.6]))))
        blocked[name] = draw(st.booleans())
    policy = draw(st.sampled_from(sorted(POLICIES)))
    survey = draw(st.booleans()) and bool(regions)
    top = draw(st.sampled_from([0.8, 1.0]))
    return sorted(rungs), third, regions, blocked, policy, survey, top


@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(missions())
def test_invariants_hold_under_generated_plans_and_worlds(case):
    rungs, third, regions, blocked, policy, survey, top = case
    grid = ladder(top=top, rungs=rungs, third_rail=third)
    surveys = [ScheduledSurvey(r.name, "uav", 0.0, 10.0 + 5 * k) for k, r in enumerate(regions)]
    ex = setup(grid, regions, blocked, surveys if survey else [], policy=policy)
    steps = 0
    while ex.step():  # the plan's invariants are checked after every step
        steps += 1
        for c in ex.pg.choices():
            assert ex.pg.options(c)
    out = ex.result()
    truth = ex.world.grid.copy(cost=np.where(ex.world.blocked_mask, np.inf, grid.cost))
    try:
        shortest_path(truth, START, GOAL)
        reachable = True
    except NoPathError:
        reachable = False
    assert out.success == reachable
    cells = np.array([(x, y) for _, x, y in out.trajectories["rover"]], dtype=int)
    steps_xy = np.abs(np.diff(cells, axis=0)).max(axis=1)
    assert (steps_xy <= 1).all()  # 8-connected moves only
    assert not ex.world.blocked_mask[cells[:, 1], cells[:, 0]].any()
    assert np.isfinite(grid.cost[cells[:, 1], cells[:, 0]]).all()
    times = [t for t, _, _ in out.trajectories["rover"]]
    assert all(b >= a for a, b in zip(times, times[1:], strict=False))
    if out.success:
        assert tuple(cells[-1]) == GOAL
        assert ex.pg.node(ex.pg.event_of(REACH_GOAL, "success"))["status"] == "emitted"
        assert out.mission_time == pytest.approx(times[-1]) or out.mission_time >= times[-1]
    # every resolved choice kept exactly one branch, which is what the rover drove
    driven = [e["task"] for e in out.timeline if e["robot"] == "rover"]
    for rec in ex.pg.resolved:
        chosen = ex.pg.task_of(rec.chosen) if rec.chosen in ex.pg.g else None
        assert chosen is None or chosen in driven
        assert not any(ex.pg.task_of(o) in driven for o in rec.dropped if o in ex.pg.g)

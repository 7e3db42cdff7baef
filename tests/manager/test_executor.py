"""The executor: routes of the current best choice, information interrupting a crossing, turning
back, partly blocked corridors, replanning, the decision model, the world, and invariants under
generated plans and worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError, NoPathError
from filterplan.manager.build import REACH_GOAL, CorridorContext, ScheduledSurvey, build_plan_graph
from filterplan.manager.decisions import Edge, Graph, Hit, Option, Pending, evaluate
from filterplan.manager.executor import Executor
from filterplan.manager.policies import POLICIES, ChoiceView, OptionView, get_policy
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.simulation import UavSpec, World, drive
from filterplan.maps.grid import CostGrid
from filterplan.missions.strategies import run_moveto, run_moveto_scout, run_oracle
from filterplan.navigation import shortest_path


def region(name: str, rect: tuple[int, int, int, int], p: float = 0.5) -> UncertainRegion:
    return UncertainRegion(name=name, rect=rect, p_blocked=p)


START, GOAL = (7, 20), (73, 20)
GATE = region("gate", (55, 5, 58, 10), 0.1)  # across the top rail, right of the rung
SOUTH = region("south", (55, 31, 58, 36), 0.1)  # across the bottom rail, right of the rung


def ladder(top: float = 0.8, rungs=(38,), third_rail: bool = False, wide: bool = False):
    """Two rails joined by rungs (figure 4); the top rail is cheaper, so it is the nominal
    route. A third rail far below gives a way round that no near-optimal sequence uses."""
    h = 60 if third_rail else 41
    cost = np.full((h, 81), np.inf)
    low = 55 if third_rail else 36
    cost[5 : (14 if wide else 10), 5:76] = top
    cost[31:36, 5:76] = 1.0
    cost[5:low, 5:10] = 1.0
    cost[5:low, 71:76] = 1.0
    for x in rungs:
        cost[5:36, x : x + 5] = 1.0
    if third_rail:
        cost[50:55, 5:76] = 1.0
    return CostGrid(cost)


def setup(grid, regions, blocked, surveys=(), margin="60%", policy="informed", **kw):
    res = plan_corridors_full(grid, START, GOAL, margin)
    ctx = CorridorContext.from_plan(res, grid, regions)
    pg = build_plan_graph(ctx, surveys=surveys, regions=regions)
    world = World(grid, list(regions), blocked, miss_draw=kw.pop("miss_draw", None))
    uavs = kw.pop("uavs", {"uav": UavSpec((40, 20), 2.0, 5.0)})
    return Executor(pg, ctx, world, policy=policy, goal=GOAL, margin=margin, uavs=uavs, **kw)


def labels(out, robot="rover"):
    return [e["label"] for e in out.timeline if e["robot"] == robot]


def kinds(out):
    return [d["kind"] for d in out.decisions]


def test_with_nothing_uncertain_the_rover_drives_the_optimum():
    grid = ladder()
    out = setup(grid, [], {}).run()
    best = shortest_path(grid, START, GOAL)
    assert out.success and out.mission_time == pytest.approx(best.cost, rel=1e-3)
    assert out.turn_backs == 0 and out.path_switches == 0
    # one Corr::Exec task per crossing of the route, all succeeded
    assert all(e["status"] == "success" for e in out.timeline)


def test_choices_stay_open_until_reached():
    ex = setup(ladder(), [GATE], {"gate": False})
    pg = ex.pg
    options = {c: set(pg.options(c)) for c in pg.choices()}
    assert len(options) == 3
    while ex.step():
        for c in list(options):
            if c in pg.g:
                assert set(pg.options(c)) == options[c]
    out = ex.result()
    assert out.success and out.choices_made >= 2
    for rec in pg.resolved:  # resolved when the rover took the outcome
        pred = [p for p in rec.predecessors if p in pg.g][0]
        assert pg.node(pred)["status"] == "emitted"
        assert rec.time == pytest.approx(pg.node(pred)["time"])
    driven = {e["task"] for e in out.timeline}
    assert set(pg.tasks(action="Corr::Exec")) == driven


def test_a_survey_result_interrupts_the_crossing_and_the_rover_turns_back():
    # the rover heads along the top rail, expecting the survey; the UAV reports the gate blocked
    # while the rover is past the rung: it turns back inside the corridor and goes round by the
    # bottom rail, never driving up to the gate
    gate = region("gate", GATE.rect, 0.3)
    survey = ScheduledSurvey("gate", "uav", 0.0, 40.0)
    uavs = {"uav": UavSpec((7, 20), 50.0 / 41.0, 0.0)}  # the result comes after about 41 s
    ex = setup(ladder(), [gate], {"gate": True}, [survey], uavs=uavs)
    out = ex.run()
    k = kinds(out)
    assert out.success and out.surveys == 1
    i = k.index("survey")
    assert k[i + 1] == "interrupt" and "turn back" in k
    at = [d for d in out.decisions if d["kind"] == "interrupt"][0]
    # the rover was inside a corridor, not at an end region, when it decided again
    cell = [c for t, *c in out.trajectories["rover"] if t >= at["time"]][0]
    assert 40 < cell[0] < 55 and cell[1] < 10
    assert "sensed" not in k  # it never came near the gate
    after = [(x, y) for t, x, y in out.trajectories["rover"] if t >= at["time"]]
    assert max(x for x, y in after if y < 10) <= cell[0]  # from there it only went back
    assert any(e["label"].startswith("Return") for e in out.timeline)


def test_a_partly_blocked_corridor_survives():
    # the region covers the lower half of a wide top rail: a way round stays inside the corridor
    grid = ladder(wide=True)
    half = region("half", (50, 9, 56, 14), 0.5)
    res = plan_corridors_full(grid, START, GOAL, "60%")
    ctx = CorridorContext.from_plan(res, grid, [half])
    hits = [h for hs in ctx.hits.values() for h in hs]
    assert hits and all(math.isfinite(h.blocked_cost) for h in hits)
    assert ctx.blocks["half"] == set()
    world = World(grid, [half], {"half": True})
    out = setup(grid, [half], {"half": True}).run()
    assert out.success and out.turn_backs == 0 and out.replans == 0
    # it sees the region 2 m ahead and goes round it inside the corridor: at most 5 % above the
    # optimum of a rover that knew (equal-cost routes may or may not pass the region's cells)
    best = shortest_path(world.truth, START, GOAL).cost
    assert best <= out.mission_time <= 1.05 * best


def test_a_blocked_corridor_is_left_for_another_sequence_without_replanning():
    out = setup(ladder(), [GATE], {"gate": True}, policy="cheapest").run()
    assert out.success and out.replans == 0 and out.turn_backs == 1
    k = kinds(out)
    assert k.index("sensed") < k.index("turn back")
    assert out.trajectories["rover"][-1][1:] == (float(GOAL[0]), float(GOAL[1]))


def test_replans_corridors_when_no_alternative_is_left():
    grid = ladder(third_rail=True)
    out = setup(grid, [GATE, SOUTH], {"gate": True, "south": True}, policy="cheapest").run()
    assert out.success and out.replans == 1
    assert kinds(out).count("sensed") == 2
    ys = [y for _, _, y in out.trajectories["rover"]]
    assert max(ys) >= 50  # round by the third rail, outside the first corridor plan
    assert len(out.contexts) == 2 and out.contexts[1].generation == 1


def test_mission_fails_cleanly_when_the_goal_is_cut_off():
    out = setup(ladder(), [GATE, SOUTH], {"gate": True, "south": True}).run()
    assert not out.success and math.isnan(out.mission_time)
    assert out.decisions[-1]["kind"] == "failed"
    mv = run_moveto(World(ladder(), [GATE, SOUTH], {"gate": True, "south": True}), START, GOAL)
    assert not mv.success and mv.replans == 1 and mv.decisions[-1]["kind"] == "failed"
    walled = np.ones((10, 20))
    walled[:, 10] = np.inf
    with pytest.raises(NoPathError):  # unreachable on the prior map: no mission at all
        run_moveto(World(CostGrid(walled), [], {}), (1, 5), (18, 5))


def test_miss_rate_and_budget_are_honoured():
    gate = region("gate", GATE.rect, 0.3)
    survey = [ScheduledSurvey("gate", "uav", 0.0, 40.0)]
    # the survey misses the blockage: the rover believes it and finds out on the way
    missed = setup(
        ladder(),
        [gate],
        {"gate": True},
        survey,
        miss_draw={"gate": 0.2},
        uavs={"uav": UavSpec((7, 20), 10.0, 0.0, miss_rate=0.5)},
    ).run()
    rep = [d for d in missed.decisions if d["kind"] == "survey"][0]
    assert rep["blocked"] is False and "sensed" in kinds(missed)
    seen = setup(
        ladder(),
        [gate],
        {"gate": True},
        survey,
        miss_draw={"gate": 0.7},
        uavs={"uav": UavSpec((7, 20), 10.0, 0.0, miss_rate=0.5)},
    ).run()
    assert [d for d in seen.decisions if d["kind"] == "survey"][0]["blocked"] is True
    assert seen.mission_time < missed.mission_time
    # too little budget to reach the gate: the survey is skipped, logged
    poor = setup(
        ladder(),
        [gate],
        {"gate": True},
        survey,
        uavs={"uav": UavSpec((7, 20), 1.0, 5.0, flight_budget=10.0)},
    ).run()
    assert poor.surveys == 0 and "skip" in kinds(poor) and poor.success
    w = World(ladder(), [gate], {"gate": True}, miss_draw={"gate": 0.2})
    assert w.survey_report("gate", 0.5) is False and w.survey_report("gate", 0.1) is True
    assert World(ladder(), [gate], {"gate": False}).survey_report("gate", 1.0) is False


def test_unknown_policy_lists_the_valid_ones():
    with pytest.raises(InputError, match="cheapest, informed, redundant, widest"):
        get_policy("fastest")
    grid = ladder()
    ctx = CorridorContext.from_plan(plan_corridors_full(grid, START, GOAL, "60%"), grid)
    with pytest.raises(InputError, match="unknown policy 'x'"):
        Executor(build_plan_graph(ctx), ctx, World(grid, [], {}), policy="x")


def test_policies_pick_by_their_criterion():
    a = OptionView("a", "edge", 10.0, 16.0, width=1.0, sequences=1)
    b = OptionView("b", "edge", 12.0, 14.0, width=3.0, sequences=2)
    c = OptionView("c", "edge", 11.0, 15.0, width=2.0, sequences=5)
    w = OptionView("wait(r)", "wait", 13.0, 13.0, wait_until=4.0)
    view = ChoiceView("r1", 0.0, [a, b, c, w])
    assert get_policy("cheapest").choose(view).option == "a"
    assert get_policy("widest").choose(view).option == "b"
    assert get_policy("redundant").choose(view).option == "c"
    dec = get_policy("informed").choose(view)
    assert dec.option == "wait(r)" and dec.wait_until == 4.0
    assert set(POLICIES) == {"cheapest", "widest", "redundant", "informed"}


def test_decision_model():
    cut = Edge(("a", 1), "s", "g", 10.0, (Hit("r", 0.5, math.inf),))
    sure = Edge(("b", 1), "s", "g", 14.0)
    g = Graph([cut, sure], "g")
    opts = [Option("edge", cut), Option("edge", sure)]
    # a: 10 s, or 5 s there, 5 back and 14 s round
    assert evaluate(g, "s", opts, belief={"r": 0.5}) == pytest.approx([17.0, 14.0])
    assert evaluate(g, "s", opts, belief={"r": 0.0}) == pytest.approx([10.0, 14.0])
    assert evaluate(g, "s", opts, belief={"r": 1.0})[1] == pytest.approx(14.0)
    # a way round inside the corridor: 12 s when blocked
    detour = Edge(("a", 1), "s", "g", 10.0, (Hit("r", 0.5, 12.0),))
    g2 = Graph([detour, sure], "g")
    assert evaluate(g2, "s", [Option("edge", detour)], belief={"r": 0.5}) == pytest.approx([11.0])
    # a survey result at 2 s: waiting for it costs 2 s and then the right way is taken
    pend = [Pending("r", 2.0)]
    wait = Option("wait", until=2.0)
    v = evaluate(g, "s", [*opts, wait], belief={"r": 0.5}, pending=pend)
    assert v[2] == pytest.approx(2.0 + 0.5 * 10 + 0.5 * 14)
    # going while the result comes: told at 2 s, 2 s back
    assert v[0] == pytest.approx(0.5 * 10 + 0.5 * (4.0 + 14.0))
    # a survey that may miss: the reported-clear world is still risky
    miss = evaluate(g, "s", [wait], belief={"r": 0.5}, pending=[Pending("r", 2.0, 0.5)])
    assert miss[0] > v[2]


def test_world_sampling_is_reproducible():
    grid = ladder()
    regions = [region(f"r{k}", (10 + 6 * k, 5, 14 + 6 * k, 10), 0.5) for k in range(8)]
    a = World.sample(grid, regions, seed=3, noise=0.1)
    b = World.sample(grid, regions, seed=3, noise=0.1)
    c = World.sample(grid, regions, seed=4, noise=0.1)
    assert a.blocked == b.blocked and a.miss_draw == b.miss_draw
    assert np.array_equal(a.factor, b.factor)
    assert a.blocked != c.blocked or not np.array_equal(a.factor, c.factor)
    # blocked states and miss draws come first: noise does not change them
    plain = World.sample(grid, regions, seed=3)
    assert plain.blocked == a.blocked and plain.miss_draw == a.miss_draw
    sure = [region("never", (10, 5, 12, 10), 0.0), region("always", (20, 5, 22, 10), 1.0)]
    assert World.sample(grid, sure, seed=1).blocked == {"never": False, "always": True}
    held = World.sample(grid, [region("home", (5, 18, 10, 22), 1.0)], protect=[START])
    assert held.blocked == {"home": False}
    with pytest.raises(InputError, match="noise"):
        World.sample(grid, regions, noise=-1)
    # a blocked region blocks its own cells, nothing else
    w = World(grid, [GATE], {"gate": True})
    changed = np.argwhere(w.truth.cost != grid.cost)
    assert GATE.contains(changed[:, ::-1]).all() and len(changed) > 0


def test_drive_stops_where_a_region_comes_into_sight():
    grid = ladder()
    world = World(grid, [GATE], {"gate": True})
    cells = [(x, 7) for x in range(45, 70)]
    dr = drive(world, cells, 0.0, sensing_range=2.0)
    assert dr.obstructed_by == "gate" and not dr.reached_end
    # it stops 2 m short of the rect, which starts at x = 55
    assert tuple(dr.cells[-1]) == (53, 7) and dr.sensed == [(8, "gate", True)]
    assert dr.times[-1] == pytest.approx(8 * 0.8) and dr.distance == pytest.approx(8.0)
    clear = drive(World(grid, [GATE], {"gate": False}), cells, 5.0, sensing_range=2.0)
    assert clear.obstructed_by is None and tuple(clear.cells[-1]) == (53, 7)
    assert clear.sensed == [(8, "gate", False)]
    on = drive(World(grid, [GATE], {"gate": False}), cells, 5.0, 2.0, {"gate": False})
    assert on.reached_end and on.times[-1] == pytest.approx(5.0 + 24 * 0.8)
    far = drive(world, cells, 0.0, sensing_range=5.0)
    assert tuple(far.cells[-1]) == (50, 7)


def test_baselines_and_the_oracle():
    grid = ladder()
    gate = region("gate", GATE.rect, 0.3)
    world = World(grid, [gate], {"gate": True})
    oracle = run_oracle(world, START, GOAL)
    blind = run_moveto(world, START, GOAL)
    scout = run_moveto_scout(world, START, GOAL, {"uav": UavSpec(START, 10.0, 1.0)})
    assert oracle.mission_time == pytest.approx(shortest_path(world.truth, START, GOAL).cost)
    assert oracle.mission_time <= scout.mission_time <= blind.mission_time
    assert scout.surveys == 1 and blind.surveys == 0 and blind.replans == 1
    quiet = run_moveto(World(grid, [], {}), START, GOAL)
    noisy = run_moveto(World.sample(grid, [], seed=5, noise=0.3), START, GOAL)
    assert quiet.distance == pytest.approx(noisy.distance)
    assert noisy.mission_time != pytest.approx(quiet.mission_time, rel=1e-3)
    poor = run_moveto_scout(world, START, GOAL, {"uav": UavSpec(START, 1.0, 1.0, 5.0)})
    assert poor.surveys == 0 and poor.mission_time == pytest.approx(blind.mission_time)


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
    max_examples=10,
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
    while ex.step():  # the plan's invariants are checked after every step
        for c in ex.pg.choices():
            assert ex.pg.options(c)
    out = ex.result()
    try:
        best = shortest_path(ex.world.truth, START, GOAL).cost
    except NoPathError:
        best = None
    assert out.success == (best is not None)
    cells = np.array([(x, y) for _, x, y in out.trajectories["rover"]], dtype=int)
    assert (np.abs(np.diff(cells, axis=0)).max(axis=1) <= 1).all()  # 8-connected moves
    assert not ex.world.blocked_mask[cells[:, 1], cells[:, 0]].any()
    assert np.isfinite(grid.cost[cells[:, 1], cells[:, 0]]).all()
    times = [t for t, _, _ in out.trajectories["rover"]]
    assert all(b >= a for a, b in zip(times, times[1:], strict=False))
    if out.success:
        assert tuple(cells[-1]) == GOAL and out.mission_time >= best - 1e-6
        assert ex.pg.node(ex.pg.event_of(REACH_GOAL, "success"))["status"] == "emitted"
    driven = [e["task"] for e in out.timeline if e["robot"] == "rover"]
    for rec in ex.pg.resolved:
        assert not any(ex.pg.task_of(o) in driven for o in rec.dropped if o in ex.pg.g)


def test_worlds_where_the_goal_cannot_be_reached_are_left_out_of_the_expectation():
    """Region r, when blocked, cuts every way: no option can finish there, so the options are
    compared on the worlds where the goal can be reached (their plain costs here)."""
    r = Hit("r", 0.5, math.inf)
    g = Graph([Edge(("a", 1), "s", "g", 10.0, (r,)), Edge(("b", 1), "s", "g", 14.0, (r,))], "g")
    opts = [Option("edge", e) for e in g.out["s"]]
    blind = evaluate(g, "s", opts, belief={"r": 0.5})
    assert blind[0] > 10.0 and blind[1] > 14.0  # the penalty of the cut-off world
    q = evaluate(
        g, "s", opts, belief={"r": 0.5}, reachable=lambda node, blocked: "r" not in blocked
    )
    assert q == pytest.approx([10.0, 14.0])
    # a survey of r has no value there any more: it cannot make the mission faster
    with_survey = evaluate(
        g,
        "s",
        opts,
        belief={"r": 0.5},
        pending=[Pending("r", 1.0)],
        reachable=lambda node, blocked: "r" not in blocked,
    )
    assert with_survey == pytest.approx(q)


def test_fallback_reachability_is_four_connected():
    """Without corner cutting, cells that meet only diagonally (both orthogonal neighbours
    blocked) do not connect: reachability is 4-connectivity, per set of blocked regions."""
    from filterplan.manager.regions import UncertainRegion
    from filterplan.manager.repair import Fallback

    grid = np.ones((3, 3))
    grid[0, 1] = grid[1, 0] = np.inf  # cell (0, 0) meets the rest only diagonally
    regions = [
        UncertainRegion(name="u", rect=(1, 2, 2, 3)),  # cell (1, 2)
        UncertainRegion(name="v", rect=(2, 1, 3, 2)),  # cell (2, 1)
    ]
    fb = Fallback(CostGrid(grid), regions, (2, 2))
    assert not fb.reachable((0, 0), [])
    assert fb.reachable((1, 1), []) and fb.reachable((1, 1), ["u"]) and fb.reachable((1, 1), ["v"])
    assert not fb.reachable((1, 1), ["u", "v"])  # the goal is left with a diagonal neighbour


def test_an_update_that_renumbers_corridors_keeps_the_rovers_own_labels():
    # the blockage cuts the bottom rail's first corridor (c1): the update drops it and numbers
    # the rest afresh, so the top rail the rover came by (c2) becomes c1 and "c2" names the
    # rung from r1, a way on; the rover must still know which corridor it came by
    sw = region("sw", (12, 31, 15, 36), 0.1)
    ex = setup(ladder(rungs=(20, 38)), [sw], {"sw": True}, policy="cheapest")
    while ex.step() and (ex.place is None or ex.arrived_by is None):
        pass
    came = ex.arrived_by
    median = ex.ctx.plan.corridor[came].median
    ex._update_plan(frozenset({"sw"}))
    assert ex.ctx.plan.corridor[came].median != median  # the old name is another corridor now
    assert ex.ctx.plan.corridor[ex.arrived_by].median == median
    assert ex.run().success


def test_route_hits_measure_regions_on_the_best_route_by_the_route_itself():
    # a crossing is measured between its end regions' representative cells, a route cuts the
    # corners of their zones: what a region costs is measured on the route that meets it
    from filterplan.manager.routing import route_hits

    grid = ladder()
    plan = plan_corridors_full(grid, START, GOAL, "60%").plan
    best = plan.best()
    route = plan.route(best, grid)
    corner = region("corner", (8, 8, 11, 11))  # where the route turns onto the top rail
    cut = region("cut", (66, 5, 69, 10))  # across the top rail
    off = region("off", (55, 31, 58, 36))  # on the bottom rail, off the route
    hits = dict((h.region, (key, h)) for key, h in route_hits(plan, grid, [corner, cut, off]))
    assert set(hits) == {"corner"}  # whether a region cuts a crossing is the tube's to say
    key, h = hits["corner"]
    cost = plan.corridor[key[0]].cost_of(key[1])
    without = CostGrid(np.where(corner.mask(grid.shape), np.inf, grid.cost))
    assert h.blocked_cost - cost == pytest.approx(plan.route(best, without).cost - route.cost)
    assert h.late_cost >= h.blocked_cost > cost and 0.0 <= h.share <= 1.0
    from filterplan.manager.routing import crossing_hits

    cuts = [h for hs in crossing_hits(plan, grid, [cut]).values() for h in hs]
    assert cuts and all(math.isinf(h.blocked_cost) for h in cuts)

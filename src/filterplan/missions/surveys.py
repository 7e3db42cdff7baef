"""The task planner decides what the UAVs look at: value of information compiled for a planner.

No installable engine plans over probabilistic observations, so the decision is compiled:

1. **Value of each survey.** For every uncertain region and for a few arrival times t, the
   decision model (:mod:`filterplan.manager.decisions`, rollouts over the corridor plan's open
   alternatives, p_blocked, what each alternative costs, the UAV's miss rate) gives the expected
   mission time without the survey and with its result known at t. Their difference is the
   survey's value if it arrives by t; it falls with t (a late result is worth less).
2. **Goals with utilities.** Each region gets soft goals ``known(r, k)`` — "its result arrives by
   the k-th time" — whose utilities add up to the value at that time (graded, so arriving
   earlier is worth more).
3. **The budget as a resource.** UAV time is cut in levels of ``step`` seconds; a survey from
   one site to another moves the UAV's clock by the flight and survey time (rounded up) and can
   only end within its flight budget (and before the rover's nominal mission ends).
4. **A real engine.** Soft goals are compiled away (Keyder & Geffner 2009): after an ``end``
   action each unmet goal can be *forgone* at a cost equal to its utility, so a cost-optimal
   plan maximises the utility collected. unified-planning's ``fast-downward-opt`` (A* with an
   admissible heuristic) solves the classical problem with action costs; which regions are
   surveyed, by which UAV and in which order is its answer. UP's oversubscription meta-engine
   over Fast Downward solves the same goals without the compilation (one call per goal subset:
   small problems only; ``engine="oversubscription"``).

Utilities of different regions add up, with one correction: two surveys can be worth more
together than the sum of their values alone (two regions on one alternative, too risky while
either is unknown), and each such pair gets a joint goal worth the difference
(:func:`joint_values`; triples and more are not valued). Everything else is the planner's.

>>> from filterplan.missions import load_scenario  # doctest: +SKIP
>>> from filterplan.missions.run import prepare_mission  # doctest: +SKIP
>>> mp = prepare_mission("domains/scenarios/crossroads.yaml")  # doctest: +SKIP
>>> [s.region for s in mp.surveys], mp.task_plan.engine  # doctest: +SKIP
(['north-channel'], 'fast-downward-opt')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from filterplan.errors import InputError
from filterplan.manager.build import CorridorContext, ScheduledSurvey
from filterplan.manager.decisions import Graph, Option, Pending, evaluate
from filterplan.manager.simulation import UavSpec, flight_time

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.manager.executor import Executor
    from filterplan.missions.run import Mission

__all__ = [
    "SurveyPlan",
    "survey_values",
    "joint_values",
    "survey_problem",
    "plan_surveys",
    "replan_surveys",
    "route_ahead",
    "ENGINES",
    "LEVELS",
    "VALUE_POINTS",
    "UTILITY_SCALE",
    "MIN_FLIGHT_VALUE",
]

#: survey planners: the compiled problem for Fast Downward (optimal), or UP's meta-engine
ENGINES = ("fast-downward-opt", "oversubscription")
#: UAV clock levels over the horizon (the rover's nominal mission time or the budget)
LEVELS = 40
#: arrival times at which a survey's value is measured (its soft goals)
VALUE_POINTS = 4
#: plan cost units per second of expected mission time (integer costs for Fast Downward)
UTILITY_SCALE = 100
#: values below this (seconds) are not worth a goal
MIN_VALUE = 0.05
#: a UAV's next surveys chosen by their value are flown when worth at least this (seconds of
#: expected mission time in all); below, the next region on the rover's route goes first
MIN_FLIGHT_VALUE = 1.0
#: regions (the most uncertain) whose pairs are valued together
JOINT_REGIONS = 6
_SEED = 20240


@dataclass
class SurveyPlan:
    """What the task planner decided: the surveys, the values they were chosen by, and how."""

    surveys: list[ScheduledSurvey]
    #: region -> [(arrival time s, value s)], the soft goals' basis
    values: dict[str, list[tuple[float, float]]]
    engine: str
    #: seconds of expected mission time the chosen surveys are worth (the planner's utility)
    utility: float
    step: float
    notes: list[str] = field(default_factory=list)
    problem: Any = None


def _best(
    graph: Graph, start: str, belief: dict, pending: list[Pending], fallback, reachable=None
) -> float:
    opts = [Option("edge", e) for e in graph.out.get(start, [])]
    opts += [Option("wait", until=p.ready_at) for p in pending]
    if not opts:
        return math.inf
    vals = evaluate(
        graph,
        start,
        opts,
        belief=belief,
        pending=pending,
        fallback=fallback,
        rng=np.random.default_rng(_SEED),  # the same worlds for every call
        reachable=reachable,
    )
    return min(vals)


def _value_model(sc: Mission, ctx: CorridorContext):
    """The decision graph and the expected mission time given pending survey results."""
    from filterplan.manager.repair import Fallback
    from filterplan.manager.routing import anchors

    graph = ctx.decision_graph()
    plan = ctx.plan
    fb = Fallback(ctx.grid, list(sc.regions), sc.goal)
    cells = anchors(plan, ctx.grid, sc.regions)

    def fallback(node: str, blocked: frozenset) -> float:
        return fb.cost(cells[node], blocked)

    def reachable(node: str, blocked: frozenset) -> bool:
        return fb.reachable(cells[node], blocked)

    belief = {r.name: r.p_blocked for r in sc.regions}

    def best(pending: list[Pending]) -> float:
        return _best(graph, plan.start_region, belief, pending, fallback, reachable)

    return graph, best


def survey_values(
    sc: Mission,
    ctx: CorridorContext,
    times: dict[str, Sequence[float]] | Sequence[float],
    miss_rate: float = 0.0,
    *,
    model: Any = None,
) -> tuple[float, dict[str, list[tuple[float, float]]]]:
    """Expected mission time without surveys, and per region the value (seconds saved) of its
    result arriving at each of ``times`` (the same for every region, or per region).
    ``model``: a ``_value_model`` of the mission to reuse."""
    graph, best = model or _value_model(sc, ctx)
    base = best([])
    out: dict[str, list[tuple[float, float]]] = {}
    for r in sc.regions:
        ts = times.get(r.name, ()) if isinstance(times, dict) else times
        if not 0.0 < r.p_blocked < 1.0 or r.name not in graph.regions:
            out[r.name] = [(float(t), 0.0) for t in ts]
            continue
        vals = []
        for t in ts:
            q = best([Pending(r.name, float(t), miss_rate)])
            vals.append((float(t), max(0.0, base - q)))
        out[r.name] = vals
    return base, out


def joint_values(
    sc: Mission,
    ctx: CorridorContext,
    times: dict[str, Sequence[float]],
    values: dict[str, list[tuple[float, float]]],
    miss_rate: float = 0.0,
    *,
    max_regions: int = JOINT_REGIONS,
    model: Any = None,
) -> dict[tuple[str, str], list[tuple[float, float]]]:
    """What two surveys are worth together beyond the sum of their values alone, per pair of
    regions and arrival time (both results in by then).

    Two regions on one alternative are worth nothing alone when it is too risky while the
    other is unknown, and a lot together: the open alternatives say so, additive utilities do
    not. Pairs among the ``max_regions`` most uncertain regions (p(1 - p)) that the plan's
    crossings meet; a pair's later arrival times only when the first shows a gain.
    """
    graph, best = model or _value_model(sc, ctx)
    base = best([])
    belief = {r.name: r.p_blocked for r in sc.regions}
    cands = [r for r in times if r in graph.regions and 0.0 < belief.get(r, 0.0) < 1.0]
    cands = sorted(cands, key=lambda r: (-belief[r] * (1 - belief[r]), r))[:max_regions]
    out: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for i, r1 in enumerate(sorted(cands)):
        for r2 in sorted(cands)[i + 1 :]:
            pts = []
            for k, (t1, t2) in enumerate(zip(times[r1], times[r2], strict=False)):
                t = max(float(t1), float(t2))
                both = base - best([Pending(r1, t, miss_rate), Pending(r2, t, miss_rate)])
                alone = values[r1][k][1] + values[r2][k][1]
                pts.append((t, max(0.0, both - alone)))
                if pts[-1][1] < MIN_VALUE:
                    break  # values fall with time: no gain now, none later
            if any(v >= MIN_VALUE for _, v in pts):
                out[(r1, r2)] = pts
    return out


@dataclass
class _Goal:
    regions: tuple[str, ...]  # one region, or two whose results are worth more together
    level: int  # the results must arrive by this level
    utility: int  # plan cost units

    @property
    def name(self) -> str:
        return "_".join(self.regions)


def _goals(
    values: dict[str, list[tuple[float, float]]],
    step: float,
    joint: dict[tuple[str, str], list[tuple[float, float]]] | None = None,
) -> list[_Goal]:
    """Graded soft goals: arriving by the k-th time earns the value at that time in all."""
    merged: dict[tuple[tuple[str, ...], int], int] = {}
    series = [((r,), pts) for r, pts in values.items()] + list((joint or {}).items())
    for regions, pts in series:
        running, mono = math.inf, []
        for t, v in pts:  # values can only fall with time
            running = min(running, v)
            mono.append((t, running))
        for k, (t, v) in enumerate(mono):
            nxt = mono[k + 1][1] if k + 1 < len(mono) else 0.0
            u = int(round((v - nxt) * UTILITY_SCALE))
            if v >= MIN_VALUE and u > 0:
                key = (tuple(regions), int(math.ceil(t / step - 1e-9)))  # one level apart merge
                merged[key] = merged.get(key, 0) + u
    return [_Goal(r, k, u) for (r, k), u in merged.items()]


def survey_problem(
    uavs: dict[str, UavSpec],
    sites: dict[str, tuple[float, float]],
    goals: list[_Goal],
    *,
    step: float,
    horizon: float,
    resolution: float,
    soft: str = "compiled",
) -> tuple[Any, dict[str, tuple]]:
    """The classical problem (unified-planning): UAV clocks as levels, surveys as actions that
    move a UAV and its clock, goals ``known(r, k)`` (and ``known(r1_r2, k)`` for two results
    worth more together, reached by a ``join`` once both are in by level k). ``soft``:
    ``compiled`` (forgo actions with the utilities as costs, one plan of minimum cost) or
    ``oversubscription`` (an ``Oversubscription`` quality metric for UP's meta-engine).
    Returns the problem and, per survey action name, (uav, region, start level, end level)."""
    from unified_planning.shortcuts import (
        BoolType,
        Fluent,
        InstantaneousAction,
        Not,
        Oversubscription,
        Problem,
    )

    levels = int(math.floor(horizon / step + 1e-9))
    pb = Problem("surveys")
    names: dict[str, tuple] = {}
    at = {
        (u, s): pb.add_fluent(Fluent(_id("at", u, s), BoolType()), default_initial_value=False)
        for u in uavs
        for s in [f"base_{u}", *sites]
    }
    clock = {
        (u, k): pb.add_fluent(Fluent(_id("clock", u, k), BoolType()), default_initial_value=False)
        for u in uavs
        for k in range(levels + 1)
    }
    surveyed = {
        r: pb.add_fluent(Fluent(_id("surveyed", r), BoolType()), default_initial_value=False)
        for r in sites
    }
    known = {
        (g.regions, g.level): pb.add_fluent(
            Fluent(_id("known", g.name, g.level), BoolType()), default_initial_value=False
        )
        for g in goals
    }
    needed = dict.fromkeys((r, g.level) for g in goals if len(g.regions) > 1 for r in g.regions)
    by = {  # a region's result in by a level a joint goal needs (pairs may share one)
        (r, k): pb.add_fluent(Fluent(_id("by", r, k), BoolType()), default_initial_value=False)
        for r, k in needed
    }
    ended = pb.add_fluent(Fluent("ended", BoolType()), default_initial_value=False)
    costs: dict[Any, int] = {}
    for u, spec in uavs.items():
        pb.set_initial_value(at[(u, f"base_{u}")], True)
        pb.set_initial_value(clock[(u, 0)], True)
        cap = (
            levels
            if not math.isfinite(spec.flight_budget)
            else min(levels, int(math.floor(spec.flight_budget / step + 1e-9)))
        )
        origins = {f"base_{u}": (float(spec.start[0]), float(spec.start[1])), **sites}
        for a, pa in origins.items():
            for b, pb_pos in sites.items():
                if a == b:
                    continue
                dur = flight_time(pa, pb_pos, resolution, spec.speed) + spec.survey_time
                n = max(1, int(math.ceil(dur / step - 1e-9)))
                for k in range(0, cap - n + 1):
                    act = InstantaneousAction(_id("survey", u, a, b, k))
                    act.add_precondition(at[(u, a)])
                    act.add_precondition(clock[(u, k)])
                    act.add_precondition(Not(surveyed[b]))
                    act.add_precondition(Not(ended))
                    act.add_effect(at[(u, a)], False)
                    act.add_effect(at[(u, b)], True)
                    act.add_effect(clock[(u, k)], False)
                    act.add_effect(clock[(u, k + n)], True)
                    act.add_effect(surveyed[b], True)
                    for g in goals:
                        if g.regions == (b,) and k + n <= g.level:
                            act.add_effect(known[(g.regions, g.level)], True)
                    for r, level in by:
                        if r == b and k + n <= level:
                            act.add_effect(by[(r, level)], True)
                    pb.add_action(act)
                    costs[act] = n  # a little time: among equal utilities, the earliest
                    names[act.name] = (u, b, k, k + n)
    for g in goals:
        if len(g.regions) > 1:
            join = InstantaneousAction(_id("join", g.name, g.level))
            for r in g.regions:
                join.add_precondition(by[(r, g.level)])
            join.add_precondition(Not(ended))
            join.add_effect(known[(g.regions, g.level)], True)
            pb.add_action(join)
            costs[join] = 0
    if soft == "compiled":
        end = InstantaneousAction("end")
        end.add_effect(ended, True)
        pb.add_action(end)
        costs[end] = 0
        for g in goals:
            forgo = InstantaneousAction(_id("forgo", g.name, g.level))
            forgo.add_precondition(ended)
            forgo.add_effect(known[(g.regions, g.level)], True)
            pb.add_action(forgo)
            # utilities dwarf the clock costs: the planner trades time only between equals
            costs[forgo] = g.utility * (levels + 1) * max(1, len(uavs))
            pb.add_goal(known[(g.regions, g.level)])
        from unified_planning.model.metrics import MinimizeActionCosts

        pb.add_quality_metric(MinimizeActionCosts(costs))
    else:
        pb.add_quality_metric(
            Oversubscription({known[(g.regions, g.level)]: g.utility for g in goals})
        )
    return pb, names


def _id(*parts: Any) -> str:
    return "_".join(str(p).replace("-", "_") for p in parts)


def plan_surveys(
    sc: Mission,
    ctx: CorridorContext,
    *,
    engine: str = "fast-downward-opt",
    levels: int = LEVELS,
    timeout: float = 600.0,
) -> SurveyPlan:
    """Which regions the UAVs survey, in which order: see the module's docstring.

    ``timeout`` (seconds per planner call) is a safeguard, not a search budget: an optimal
    planner that runs out of time would plan no surveys, so a mission's outcome would depend
    on how busy the machine is (the hardest mission of the default family takes 19 s on an
    idle machine and ran past the former 60 s on a loaded one).
    """
    if engine not in ENGINES:
        raise InputError(f"unknown survey planner {engine!r}; valid: {', '.join(ENGINES)}")
    uavs = sc.uavs
    regions = [r for r in sc.regions if 0.0 < r.p_blocked < 1.0]
    if not uavs or not regions:
        return SurveyPlan([], {}, engine, 0.0, 0.0, ["no UAV or no uncertain region"])
    nominal = float(ctx.plan.best_cost)
    horizon = min(nominal, max(u.flight_budget for u in uavs.values()))
    step = horizon / levels
    miss = float(np.mean([u.miss_rate for u in uavs.values()]))
    times: dict[str, Sequence[float]] = {}
    for r in regions:
        # the earliest a result can come, then later and later (a value falls with time)
        t0 = min(
            flight_time(u.start, r.centre, ctx.grid.resolution, u.speed) + u.survey_time
            for u in uavs.values()
        )
        if t0 >= horizon:
            continue
        later = [t0 + (horizon - t0) / 2**k for k in range(VALUE_POINTS - 1, 0, -1)]
        times[r.name] = [t0, *later]
    model = _value_model(sc, ctx)  # one fallback and one graph for every value below
    base, values = survey_values(sc, ctx, times, miss, model=model)
    joint = joint_values(sc, ctx, times, values, miss, model=model)
    goals = _goals(values, step, joint)
    notes = [f"survey values at {VALUE_POINTS} arrival times; expected {base:.1f} s without"]
    if joint:
        notes.append(
            "worth more together: "
            + ", ".join(f"{a}+{b} {max(v for _, v in pts):.1f} s" for (a, b), pts in joint.items())
        )
    if not goals:
        notes.append("no survey is worth anything here: none planned")
        return SurveyPlan([], values, engine, 0.0, step, notes)
    sites = {r.name: r.centre for r in regions if any(r.name in g.regions for g in goals)}
    problem, names = survey_problem(
        uavs,
        sites,
        goals,
        step=step,
        horizon=horizon,
        resolution=ctx.grid.resolution,
        soft="compiled" if engine == "fast-downward-opt" else "oversubscription",
    )
    try:
        actions = _solve(problem, engine, timeout)
    except InputError as first:
        try:  # once more: a planner process can fail on a busy machine
            actions = _solve(problem, engine, timeout)
        except InputError:
            notes.append(f"{engine} failed twice ({first}): no surveys planned")
            return SurveyPlan([], values, engine, 0.0, step, notes, problem)
    chosen = [names[a] for a in actions if a in names]
    surveys, utility = _schedule(chosen, uavs, sites, ctx.grid.resolution, goals, step)
    notes.append(f"{engine}: {len(surveys)} of {len(sites)} valued surveys, worth {utility:.1f} s")
    return SurveyPlan(surveys, values, engine, utility, step, notes, problem)


def _solve(problem: Any, engine: str, timeout: float) -> list[str]:
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    env = get_environment()
    env.credits_stream = None
    name = (
        "fast-downward-opt" if engine == "fast-downward-opt" else "oversubscription[fast-downward]"
    )
    from filterplan.symbolic.workdir import private_workdir

    try:
        with private_workdir(), OneshotPlanner(name=name) as planner:
            res = planner.solve(problem, timeout=timeout)
    except Exception as exc:  # the engine is missing or refuses the problem
        raise InputError(f"survey planner {name} cannot run here: {exc}") from None
    ok = (S.SOLVED_OPTIMALLY, S.SOLVED_SATISFICING)
    if res.status not in ok or res.plan is None:
        raise InputError(f"survey planner {name} found no plan ({res.status.name})")
    return [ai.action.name for ai in res.plan.actions]


def _schedule(chosen, uavs, sites, resolution, goals, step) -> tuple[list[ScheduledSurvey], float]:
    """The planner's surveys with real times (each as soon as the previous one of its UAV ends)
    and the utility they collect."""
    out = []
    pos = {u: (float(s.start[0]), float(s.start[1])) for u, s in uavs.items()}
    free = dict.fromkeys(uavs, 0.0)
    done: dict[str, int] = {}
    for u, region, _, k_end in chosen:
        spec = uavs[u]
        fly = flight_time(pos[u], sites[region], resolution, spec.speed)
        start = free[u]
        end = start + fly + spec.survey_time
        out.append(ScheduledSurvey(region, u, start, end, fly, spec.survey_time))
        free[u], pos[u] = end, sites[region]
        done[region] = k_end
    got = sum(g.utility for g in goals if all(r in done and done[r] <= g.level for r in g.regions))
    return out, got / UTILITY_SCALE


def replan_surveys(ex: Executor, uav: str, *, levels: int = LEVELS, timeout: float = 600.0) -> list:
    """The regions ``uav`` surveys next, in order: the same compilation as
    :func:`plan_surveys`, made again from the mission as it stands (the rover where it is, what
    is known, the UAV where it is with what is left of its budget, the other UAVs' surveys
    under way). The plan manager calls it whenever the UAV finishes a survey, and for an idle
    UAV when the rover takes a new route. ``timeout`` is a safeguard as in
    :func:`plan_surveys`: a replan cut short by a busy machine would end the UAV's surveys, and
    the mission's outcome would depend on the load.

    When the engine's answer is no survey at all (the decision model values none of the
    regions left, or the engine fails), the UAV's budget is not left idle: it surveys the next
    unknown region on the rover's route ahead that it can afford (:func:`route_ahead`). The
    same when what the engine chose is worth less than ``MIN_FLIGHT_VALUE`` seconds in all and
    a region lies ahead: the decision model values a region on the route at nothing when its
    blockage costs a detour it measures as the same whenever it is found (family world 214:
    p5, 138 s of flight away, valued 0.16 s, was flown instead of p0 on the route, whose early
    report let MoveTo-scout go round 29 s faster).
    """
    st, know = ex.fleet.states[uav], ex.knowledge
    busy = ex.fleet.busy_regions()
    todo = [
        r
        for r in ex.world.regions
        # a result in or on its way: the executor would skip it
        if 0.0 < know.belief.get(r.name, 0.0) < 1.0
        and not know.known(r.name)
        and r.name not in busy
    ]
    if not todo or st.budget <= 0:
        return []
    chosen, value = _valued_surveys(ex, uav, todo, levels, timeout)
    if value < MIN_FLIGHT_VALUE:
        return route_ahead(ex, uav, todo) or chosen
    return chosen


def _valued_surveys(
    ex: Executor, uav: str, todo: list, levels: int, timeout: float
) -> tuple[list[str], float]:
    """The engine's surveys for ``uav`` in order, and what they are worth (seconds: the
    largest value of each region's result, summed)."""
    from dataclasses import replace

    st, spec = ex.fleet.states[uav], ex.uavs[uav]
    nominal = ex.situation.survey_values(uav, {})[0]
    if not math.isfinite(nominal):
        return [], 0.0
    horizon = min(max(nominal, 1.0), st.budget)
    res = ex.world.grid.resolution
    times: dict[str, list[float]] = {}
    for r in todo:
        t0 = flight_time(st.pos, r.centre, res, spec.speed) + spec.survey_time
        if t0 >= horizon:
            continue
        later = [t0 + (horizon - t0) / 2**k for k in range(VALUE_POINTS - 1, 0, -1)]
        times[r.name] = [ex.t + t for t in (t0, *later)]
    if not times:
        return [], 0.0
    _, values = ex.situation.survey_values(uav, times)
    rel = {r: [(t - ex.t, v) for t, v in pts] for r, pts in values.items()}
    step = horizon / levels
    goals = _goals(rel, step)
    if not goals:
        return [], 0.0
    here = replace(spec, start=st.pos, flight_budget=st.budget)
    sites = {r.name: r.centre for r in todo if any(r.name in g.regions for g in goals)}
    problem, names = survey_problem(
        {uav: here}, sites, goals, step=step, horizon=horizon, resolution=res
    )
    try:
        actions = _solve(problem, "fast-downward-opt", timeout)
    except InputError:
        return [], 0.0
    chosen = [names[a][1] for a in actions if a in names]
    return chosen, sum(max(v for _, v in values[r]) for r in dict.fromkeys(chosen))


def route_ahead(ex: Executor, uav: str, todo: list) -> list[str]:
    """The first of ``todo`` (uncertain regions without a result) that the rover's current
    route enters, among those ``uav`` can still fly to and survey within its budget before the
    rover would see them itself; [] if none.

    The decision model sees a region through the crossings it lies on, and values little a
    blockage whose way round stays inside the corridor; yet a result that comes before the
    rover sees the region lets it take the way round early. A UAV whose engine plans nothing
    more spends what is left on that, as MoveTo-scout's UAVs do.

    >>> route_ahead(ex, "uav1", [])  # doctest: +SKIP
    []
    """
    from filterplan.manager.simulation import sight_indices
    from filterplan.navigation.paths import step_costs

    leg = ex.leg
    if leg is None or not len(leg.cells):
        return []
    st, spec = ex.fleet.states[uav], ex.uavs[uav]
    grid = ex.world.grid
    cells = np.asarray(leg.cells, dtype=np.int64).reshape(-1, 2)
    # when the rover sees each region, by the map's costs from the route's first cell (it is
    # past that already: a result judged late is late)
    eta = np.concatenate([[0.0], np.cumsum(step_costs(grid, cells))])
    sight = sight_indices(ex.world, cells, ex.sensing_range)
    hits = []
    for r in todo:
        inside = np.flatnonzero(r.contains(cells))
        if inside.size:
            hits.append((int(inside[0]), r.name, r.centre))
    for _, name, centre in sorted(hits):
        need = flight_time(st.pos, centre, grid.resolution, spec.speed) + spec.survey_time
        seen = eta[sight.get(name, 0)]
        if need <= st.budget + 1e-9 and need < seen:  # a result after sight tells nothing
            return [name]
    return []

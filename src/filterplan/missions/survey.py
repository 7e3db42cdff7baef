"""Information gathering: a temporal task problem where a UAV may survey uncertain regions.

The rover crosses corridors as in the corridor plan; a corridor whose cells meet an uncertain
region may be crossed only once that region is ``known_free``. A UAV's ``survey`` makes it so.
This is the *optimistic determinisation*: a survey is assumed to find the region free; the plan
manager handles the other outcome (see :mod:`filterplan.missions.contingency`). The task
planner (tamer) decides whether to survey, which region and when, or to take a known route.
tamer has no quality metrics, so :func:`solve_survey` minimises the makespan itself: it solves,
then asks again for a plan finishing strictly earlier, until there is none.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError, NoPathError

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.model import CorridorPlan
    from filterplan.corridors.plan import PlanningResult
    from filterplan.missions.scenario import Scenario

__all__ = [
    "CrossingSpec",
    "SurveySpec",
    "SurveyProblem",
    "TaskAction",
    "TaskPlan",
    "build_survey_problem",
    "solve_survey",
]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class CrossingSpec(_Model):
    """One ``cross`` the rover may do: a corridor in one direction, between two end regions."""

    corridor: str
    direction: int = Field(description="+1 entry -> exit, -1 exit -> entry")
    from_place: str
    to_place: str
    duration: float = Field(description="seconds: the corridor's cost")
    regions: list[str] = Field(description="uncertain regions that must be known free first")


class SurveySpec(_Model):
    """One ``survey`` a UAV may do: fly straight from a site to a region and look at it."""

    uav: str
    from_site: str = Field(description="'base' (the UAV's start) or a region name")
    region: str
    flight_time: float = Field(description="seconds: straight-line distance / speed")
    survey_time: float = Field(description="seconds over the region")
    duration: float = Field(description="flight_time + survey_time")


class SurveyProblem(BaseModel):
    """The temporal task problem and what it was built from.

    ``problem`` is the unified-planning ``Problem`` (not serialised); ``names`` maps its object
    names back to robot, corridor, end-region and region names.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    scenario: str
    rover: str
    uavs: list[str]
    start_place: str
    goal_place: str
    crossings: list[CrossingSpec]
    surveys: list[SurveySpec]
    uncertain: dict[str, list[str]] = Field(description="region -> corridors its cells meet")
    p_blocked: dict[str, float]
    names: dict[str, str] = Field(description="UP object name -> scenario / plan name")
    problem: Any = Field(default=None, exclude=True, repr=False)

    def crossing(self, corridor: str, from_place: str, to_place: str) -> CrossingSpec:
        """The crossing of ``corridor`` from one place to the other."""
        for c in self.crossings:
            if (c.corridor, c.from_place, c.to_place) == (corridor, from_place, to_place):
                return c
        raise KeyError((corridor, from_place, to_place))


class TaskAction(_Model):
    """One scheduled action of a task plan."""

    kind: Literal["cross", "survey"]
    robot: str
    start: float = Field(description="seconds from the mission start")
    duration: float = Field(description="seconds")
    corridor: str | None = Field(default=None, description="cross: the corridor")
    direction: int | None = Field(default=None, description="cross: +1 / -1")
    from_place: str | None = Field(default=None, description="cross: end region left")
    to_place: str | None = Field(default=None, description="cross: end region reached")
    region: str | None = Field(default=None, description="survey: the region surveyed")
    from_site: str | None = Field(default=None, description="survey: 'base' or a region")

    @property
    def end(self) -> float:
        return self.start + self.duration


class TaskPlan(_Model):
    """A scheduled plan: the rover's corridor sequence and the surveys that enable it."""

    planner: str
    actions: list[TaskAction] = Field(description="by start time")
    makespan: float = Field(description="seconds: the end of the last action")
    corridors: list[str] = Field(description="the rover's corridor sequence")
    directions: list[int]
    surveys: list[str] = Field(description="regions surveyed, in order of survey start")
    optimal: bool = Field(description="no plan with a shorter makespan exists (search exhausted)")
    iterations: int = Field(description="planner calls made to minimise the makespan")

    def crossing_of(self, corridor: str) -> TaskAction:
        """The rover's crossing of ``corridor``."""
        for a in self.actions:
            if a.kind == "cross" and a.corridor == corridor:
                return a
        raise KeyError(corridor)

    def survey_of(self, region: str) -> TaskAction:
        """The (first) survey of ``region``."""
        for a in self.actions:
            if a.kind == "survey" and a.region == region:
                return a
        raise KeyError(region)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name)


def _q(x: float) -> Fraction:
    # exact rationals for the planner; microsecond resolution is far below any plan difference
    return Fraction(round(x * 1_000_000), 1_000_000)


def build_survey_problem(
    scenario: Scenario, plan_result: PlanningResult | CorridorPlan
) -> SurveyProblem:
    """The temporal problem of ``scenario`` on its corridor plan: cross, survey, makespan."""
    from filterplan.corridors.model import CorridorPlan
    from filterplan.corridors.plan import PlanningResult
    from filterplan.missions.scenario import uncertain_corridors

    if isinstance(plan_result, PlanningResult):
        plan = plan_result.plan
    elif isinstance(plan_result, CorridorPlan):
        plan = plan_result
    else:
        kind = type(plan_result).__name__
        raise InputError(f"plan_result must be a PlanningResult or a CorridorPlan, got {kind}")
    if not plan.corridors:
        raise InputError("the corridor plan has no corridors (start and goal coincide)")
    uncertain = uncertain_corridors(scenario, plan_result)
    needs: dict[str, list[str]] = {}
    for region, cids in uncertain.items():
        for cid in cids:
            needs.setdefault(cid, []).append(region)
    crossings = []
    for c in plan.corridors:
        for d in c.directions:
            src, dst = c.ends(d)
            crossings.append(
                CrossingSpec(
                    corridor=c.id,
                    direction=d,
                    from_place=src,
                    to_place=dst,
                    duration=c.cost_of(d),
                    regions=needs.get(c.id, []),
                )
            )
    relevant = [r.name for r in scenario.uncertain if uncertain[r.name]]
    surveys = []
    for uav_name, uav in scenario.uavs.items():
        assert uav.speed is not None  # validated for uavs
        sites = [("base", scenario.start_world(uav_name))]
        sites += [(r, scenario.region_world_centre(r)) for r in relevant]
        for site, (sx, sy) in sites:
            for region in relevant:
                if region == site:
                    continue
                cx, cy = scenario.region_world_centre(region)
                flight = math.hypot(cx - sx, cy - sy) / uav.speed
                surveys.append(
                    SurveySpec(
                        uav=uav_name,
                        from_site=site,
                        region=region,
                        flight_time=flight,
                        survey_time=uav.survey_time,
                        duration=flight + uav.survey_time,
                    )
                )
    spec = dict(
        scenario=scenario.name,
        rover=scenario.rover_name,
        uavs=list(scenario.uavs) if relevant else [],
        start_place=plan.start_region,
        goal_place=plan.goal_region,
        crossings=crossings,
        surveys=surveys,
        uncertain=uncertain,
        p_blocked={r.name: r.p_blocked for r in scenario.uncertain},
    )
    problem, names = _up_problem(spec, plan, relevant)
    return SurveyProblem(**spec, names=names, problem=problem)


def _up_problem(spec: dict[str, Any], plan: CorridorPlan, relevant: list[str]) -> tuple[Any, dict]:
    import unified_planning.shortcuts as up

    names: dict[str, str] = {}

    def obj(kind: str, name: str, typ: Any) -> Any:
        o = up.Object(f"{kind}_{_safe(name)}", typ)
        names[o.name] = name
        return o

    Rover, Uav = up.UserType("Rover"), up.UserType("Uav")
    Place, Corridor, Site = up.UserType("Place"), up.UserType("Corridor"), up.UserType("Site")
    pb = up.Problem(f"survey_{_safe(spec['scenario'])}")
    at = up.Fluent("at", up.BoolType(), r=Rover, p=Place)
    visited = up.Fluent("visited", up.BoolType(), p=Place)
    # two binary relations rather than link(c, a, b): tamer's converter walks every grounding
    enter = up.Fluent("enters_from", up.BoolType(), c=Corridor, p=Place)
    leave = up.Fluent("leaves_to", up.BoolType(), c=Corridor, p=Place)
    # crossing times depend on the direction: keyed by the place crossed from
    cross_time = up.Fluent("cross_time", up.RealType(0), c=Corridor, p=Place)
    needs = up.Fluent("needs", up.BoolType(), c=Corridor, s=Site)
    known_free = up.Fluent("known_free", up.BoolType(), s=Site)
    # True until a timed effect closes it at a deadline; every action must end before that
    window = up.Fluent("window_open", up.BoolType())
    fluents = [(at, False), (visited, False), (enter, False), (leave, False), (cross_time, 0)]
    fluents.append((window, True))
    if relevant:
        # tamer cannot take fluents of a type without objects
        fluents += [(needs, False), (known_free, False)]
    for f, default in fluents:
        pb.add_fluent(f, default_initial_value=default)

    rover = obj("r", spec["rover"], Rover)
    pb.add_object(rover)
    places = {r.id: obj("p", r.id, Place) for r in plan.end_regions}
    corridors = {c.id: obj("c", c.id, Corridor) for c in plan.corridors}
    pb.add_objects([*places.values(), *corridors.values()])
    sites = {r: obj("s", r, Site) for r in relevant}
    for uav in spec["uavs"]:
        sites[f"base:{uav}"] = obj("base", uav, Site)
        names[sites[f"base:{uav}"].name] = "base"
    pb.add_objects(list(sites.values()))

    for cs in spec["crossings"]:
        pb.set_initial_value(
            cross_time(corridors[cs.corridor], places[cs.from_place]), _q(cs.duration)
        )
        pb.set_initial_value(enter(corridors[cs.corridor], places[cs.from_place]), True)
        pb.set_initial_value(leave(corridors[cs.corridor], places[cs.to_place]), True)
        for region in cs.regions:
            pb.set_initial_value(needs(corridors[cs.corridor], sites[region]), True)
    pb.set_initial_value(at(rover, places[spec["start_place"]]), True)
    pb.set_initial_value(visited(places[spec["start_place"]]), True)

    # ?r ?c ?from ?to as in filterplan.symbolic ("from" is only a keyword in Python)
    cross = up.DurativeAction("cross", **{"r": Rover, "c": Corridor, "from": Place, "to": Place})
    r, c, a, b = cross.parameters
    cross.set_fixed_duration(cross_time(c, a))
    cross.add_condition(up.StartTiming(), at(r, a))
    cross.add_condition(up.StartTiming(), enter(c, a))
    cross.add_condition(up.StartTiming(), leave(c, b))
    # a bidirectional corridor enters from and leaves to both ends: not to where it started
    cross.add_condition(up.StartTiming(), up.Not(up.Equals(a, b)))
    cross.add_condition(up.StartTiming(), up.Not(visited(b)))
    if sites:
        # a conjunction over the (few) sites instead of a quantifier, which tamer lacks
        clear = [up.Or(up.Not(needs(c, s)), known_free(s)) for s in sites.values()]
        cross.add_condition(up.StartTiming(), up.And(*clear))
    cross.add_condition(up.EndTiming(), window)
    cross.add_effect(up.StartTiming(), at(r, a), False)
    cross.add_effect(up.EndTiming(), at(r, b), True)
    cross.add_effect(up.EndTiming(), visited(b), True)
    pb.add_action(cross)

    if spec["uavs"]:
        uav_at = up.Fluent("uav_at", up.BoolType(), u=Uav, s=Site)
        is_region = up.Fluent("is_region", up.BoolType(), s=Site)
        survey_time = up.Fluent("survey_duration", up.RealType(0), u=Uav, f=Site, t=Site)
        pb.add_fluent(uav_at, default_initial_value=False)
        pb.add_fluent(is_region, default_initial_value=False)
        pb.add_fluent(survey_time, default_initial_value=0)
        uavs = {u: obj("u", u, Uav) for u in spec["uavs"]}
        pb.add_objects(list(uavs.values()))
        for region in relevant:
            pb.set_initial_value(is_region(sites[region]), True)
        for u in spec["uavs"]:
            pb.set_initial_value(uav_at(uavs[u], sites[f"base:{u}"]), True)
        for sv in spec["surveys"]:
            src = sites[f"base:{sv.uav}"] if sv.from_site == "base" else sites[sv.from_site]
            pb.set_initial_value(survey_time(uavs[sv.uav], src, sites[sv.region]), _q(sv.duration))
        survey = up.DurativeAction("survey", **{"uav": Uav, "from": Site, "region": Site})
        u, f, t = survey.parameters
        survey.set_fixed_duration(survey_time(u, f, t))
        survey.add_condition(up.StartTiming(), uav_at(u, f))
        survey.add_condition(up.StartTiming(), is_region(t))
        survey.add_condition(up.StartTiming(), up.Not(known_free(t)))
        survey.add_condition(up.EndTiming(), window)
        survey.add_effect(up.StartTiming(), uav_at(u, f), False)
        survey.add_effect(up.EndTiming(), uav_at(u, t), True)
        survey.add_effect(up.EndTiming(), known_free(t), True)
        pb.add_action(survey)

    pb.add_goal(at(rover, places[spec["goal_place"]]))
    return pb, names


def solve_survey(
    problem: SurveyProblem,
    *,
    planner: str = "tamer",
    optimise: bool = True,
    max_iterations: int = 50,
) -> TaskPlan:
    """Solve with a temporal planner, then tighten a deadline until no earlier plan exists.

    NoPathError when no plan reaches the goal (every route needs a survey no UAV can make).
    """
    from unified_planning.engines import PlanGenerationResultStatus as Status
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    if max_iterations < 1:
        raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
    pb = problem.problem
    if pb is None:
        raise InputError("the survey problem has no unified-planning problem attached")
    get_environment().credits_stream = None
    pb.environment.credits_stream = None
    from_start, to_goal = _route_bounds(problem)
    solved = (Status.SOLVED_SATISFICING, Status.SOLVED_OPTIMALLY)
    best = None
    optimal = False
    iterations = 0
    # Seed the deadline with a plan we can schedule by hand (the best known route, or the best
    # route with the first UAV surveying its regions): the planner then starts on a small
    # problem instead of wandering through every route first.
    upper = _upper_bound(problem)
    deadline: Fraction | None = None if upper is None else _q(upper)
    seeded = deadline is not None
    from filterplan.symbolic.workdir import private_workdir

    with private_workdir(), OneshotPlanner(name=planner, problem_kind=pb.kind) as engine:
        while iterations < max_iterations:
            iterations += 1
            current = (
                pb if deadline is None else _with_deadline(problem, deadline, from_start, to_goal)
            )
            res = engine.solve(current)
            if res.status not in solved or res.plan is None:
                if best is None and seeded:
                    seeded, deadline = False, None  # pragma: no cover - the seed is feasible
                    continue
                optimal = best is not None and res.status in (
                    Status.UNSOLVABLE_PROVEN,
                    Status.UNSOLVABLE_INCOMPLETELY,
                )
                break
            best = res.plan
            if not optimise:
                break
            makespan = _makespan(best)
            # strictly earlier: a margin far below any difference between two routes
            deadline = makespan - max(Fraction(1, 1000), makespan / 100_000)
            if deadline <= 0:
                optimal = True
                break
    if best is None:
        raise NoPathError(
            f"no task plan takes {problem.rover} to the goal: every route crosses an uncertain "
            "region that no UAV can survey"
        )
    return _task_plan(problem, best, planner, optimal, iterations)


def _with_deadline(
    problem: SurveyProblem,
    deadline: Fraction,
    from_start: dict[str, float],
    to_goal: dict[str, float],
) -> Any:
    """A copy of the problem whose actions must all end before ``deadline``."""
    from unified_planning.shortcuts import GlobalStartTiming

    pb = problem.problem
    current = pb.clone()
    current.add_timed_effect(GlobalStartTiming(deadline), pb.fluent("window_open"), False)
    enter, leave = pb.fluent("enters_from"), pb.fluent("leaves_to")
    # Drop crossings that no route meeting the deadline uses (waiting only adds time): sound,
    # and it is what lets the planner exhaust the search quickly at the end.
    for cs in problem.crossings:
        lower = from_start[cs.from_place] + cs.duration + to_goal[cs.to_place]
        if lower > float(deadline) + 1e-9:
            # false for a -> b only: the reverse needs enters_from b and leaves_to a
            c = current.object(f"c_{_safe(cs.corridor)}")
            current.set_initial_value(enter(c, current.object(f"p_{_safe(cs.from_place)}")), False)
            current.set_initial_value(leave(c, current.object(f"p_{_safe(cs.to_place)}")), False)
    return current


def _cheapest_route(problem: SurveyProblem, known_only: bool) -> list[CrossingSpec] | None:
    """The cheapest crossings from start to goal (only certain corridors with ``known_only``)."""
    import networkx as nx

    g = nx.DiGraph()
    for cs in problem.crossings:
        if known_only and cs.regions:
            continue
        old = g.get_edge_data(cs.from_place, cs.to_place)
        if old is None or cs.duration < old["weight"]:
            g.add_edge(cs.from_place, cs.to_place, weight=cs.duration, spec=cs)
    try:
        places = nx.dijkstra_path(g, problem.start_place, problem.goal_place)
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return None
    return [g.edges[a, b]["spec"] for a, b in zip(places, places[1:], strict=False)]


def _upper_bound(problem: SurveyProblem) -> float | None:
    """Makespan of a plan scheduled by hand, with room for the planner's separations; or None.

    Candidates: the cheapest known route; the cheapest route with each UAV in turn surveying
    its regions in the order the rover meets them, the rover waiting at entries as needed.
    """
    duration = {(s.uav, s.from_site, s.region): s.duration for s in problem.surveys}
    best = math.inf
    for known_only in (True, False):
        route = _cheapest_route(problem, known_only)
        if route is None:
            continue
        needed = list(dict.fromkeys(r for cs in route for r in cs.regions))
        for uav in problem.uavs if needed else [""]:  # one pass when no UAV flies
            done: dict[str, float] = {}
            t, site = 0.0, "base"
            for region in needed:
                t += duration[(uav, site, region)]
                done[region], site = t, region
            t = 0.0
            for cs in route:
                t = max([t, *[done[r] for r in cs.regions]]) + cs.duration
            # tamer separates dependent happenings by 0.01 s: allow for every one of them
            best = min(best, t + 0.02 * (len(route) + len(needed) + 1) + 1e-3)
    return None if math.isinf(best) else best


def _route_bounds(problem: SurveyProblem) -> tuple[dict[str, float], dict[str, float]]:
    """Least driving time from the start to every place and from every place to the goal."""
    import networkx as nx

    g = nx.DiGraph()
    for cs in problem.crossings:
        w = g.get_edge_data(cs.from_place, cs.to_place, {}).get("weight", math.inf)
        g.add_edge(cs.from_place, cs.to_place, weight=min(w, cs.duration))
    inf = dict.fromkeys(g.nodes, math.inf)
    from_start = {**inf, **nx.single_source_dijkstra_path_length(g, problem.start_place)}
    to_goal = {**inf, **nx.single_source_dijkstra_path_length(g.reverse(), problem.goal_place)}
    return from_start, to_goal


def _makespan(plan: Any) -> Fraction:
    return max((s + d for s, _, d in plan.timed_actions), default=Fraction(0))


def _task_plan(
    problem: SurveyProblem, plan: Any, planner: str, optimal: bool, iterations: int
) -> TaskPlan:
    names = problem.names
    actions = []
    for start, ai, dur in sorted(plan.timed_actions, key=lambda t: (t[0], t[1].action.name)):
        args = [names[str(p)] for p in ai.actual_parameters]
        if ai.action.name == "cross":
            robot, corridor, src, dst = args
            cs = problem.crossing(corridor, src, dst)
            actions.append(
                TaskAction(
                    kind="cross",
                    robot=robot,
                    start=float(start),
                    duration=float(dur),
                    corridor=corridor,
                    direction=cs.direction,
                    from_place=src,
                    to_place=dst,
                )
            )
        else:
            uav, src, region = args
            actions.append(
                TaskAction(
                    kind="survey",
                    robot=uav,
                    start=float(start),
                    duration=float(dur),
                    region=region,
                    from_site=src,
                )
            )
    crosses = [a for a in actions if a.kind == "cross"]
    return TaskPlan(
        planner=planner,
        actions=actions,
        makespan=float(_makespan(plan)),
        corridors=[a.corridor for a in crosses if a.corridor is not None],
        directions=[a.direction for a in crosses if a.direction is not None],
        surveys=[a.region for a in actions if a.kind == "survey" and a.region is not None],
        optimal=optimal,
        iterations=iterations,
    )

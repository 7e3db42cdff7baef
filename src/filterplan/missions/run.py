"""Whole missions: a scenario and a seed in, what happened out, for every strategy.

- ``filter``: corridor plan -> task plan of UAV surveys (which regions, in which order, within
  the budget) -> plan manager -> simulated execution; the rover keeps its choices open and
  drives the route of its current best one (:mod:`filterplan.manager.executor`).
- ``moveto``, ``moveto-scout``, ``oracle``: the baselines of :mod:`filterplan.missions.strategies`.

The seed draws the world (:meth:`filterplan.manager.simulation.World.sample`: blocked regions,
survey misses, travel-time noise), so the same seed gives every strategy the same world.

>>> from filterplan.resources import domain_path
>>> r = run_mission(domain_path("scenarios", "crossroads.yaml"), "moveto", seed=0)
>>> r.world, round(r.mission_time, 1)
({'north-channel': False}, 98.4)
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError, NoPathError
from filterplan.manager.build import CorridorContext, ScheduledSurvey, build_plan_graph
from filterplan.manager.regions import UncertainRegion

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.manager.executor import Execution
    from filterplan.manager.policies import Policy
    from filterplan.manager.simulation import World
    from filterplan.missions.scenario import Scenario

__all__ = [
    "Mission",
    "MissionResult",
    "MissionPlan",
    "prepare_mission",
    "run_mission",
    "sample_world",
    "STRATEGIES",
    "TASK_PLANNERS",
    "SUMMARY_FIELDS",
]

STRATEGIES = ("filter", "moveto", "moveto-scout", "oracle")
#: survey planners: ``voi`` (value of information compiled for Fast Downward, the default),
#: ``greedy`` (every region that cuts a corridor, nearest first), ``none``
TASK_PLANNERS = ("auto", "voi", "greedy", "none")
_CACHE: OrderedDict[tuple, MissionPlan] = OrderedDict()
_CACHE_SIZE = 8
#: the fields of ``filterplan mission --json``
SUMMARY_FIELDS = (
    "scenario",
    "strategy",
    "seed",
    "world",
    "success",
    "mission_time",
    "distance",
    "replans",
    "choices_made",
    "choices_informed",
    "path_switches",
    "turn_backs",
    "surveys",
    "scheduled_surveys",
    "decisions",
)


class MissionResult(BaseModel):
    """The outcome of one simulated mission, as :func:`run_mission` returns it.

    A pydantic model: ``model_dump(mode="json")`` gives every field, :meth:`summary` the
    report of ``filterplan mission --json``. Times are seconds from the start of the mission,
    cells (x, y).

    Attributes
    ----------
    scenario, strategy, policy, seed, noise
        What was run: the scenario's name, the strategy, the choice policy (filter only,
        else None), the seed and the travel-time noise of the world.
    world : dict of str to bool
        The world the seed drew: uncertain region -> blocked.
    success : bool
        Whether the rover reached the goal.
    mission_time : float or None
        Seconds until it did (None when it did not).
    distance, replans, choices_made, choices_informed, path_switches, turn_backs, surveys
        What the rover and the UAVs did: metres driven, plans made anew, choices and those a
        survey result informed, changes of sequence, crossings abandoned, surveys completed.
    task_planner, scheduled_surveys
        The survey planner used (filter) and the surveys it scheduled.
    decisions : list of dict
        The log: time, kind and reason of each decision, planning notes first.
    trajectories, times, timeline
        Per robot its cells and the time of each; the tasks executed.

    Examples
    --------
    >>> from filterplan import run_mission
    >>> from filterplan.resources import domain_path
    >>> r = run_mission(domain_path("scenarios", "crossroads.yaml"), "oracle", seed=2)
    >>> r.success, r.strategy, r.world, round(r.mission_time, 1)
    (True, 'oracle', {'north-channel': True}, 113.4)
    >>> r.trajectories["rover"][0], r.times["rover"][0]
    ((8.0, 50.0), 0.0)
    >>> [d["kind"] for d in r.decisions]
    ['start', 'goal']
    """

    model_config = ConfigDict(extra="forbid")

    scenario: str
    strategy: Literal["filter", "moveto", "moveto-scout", "oracle"]
    policy: str | None = Field(description="choice policy (filter only)")
    seed: int
    noise: float
    success: bool
    mission_time: float | None = Field(description="seconds until the rover reached the goal")
    distance: float = Field(description="metres the rover drove")
    replans: int = Field(description="path plans (moveto) or corridor plans (filter) made anew")
    choices_made: int
    choices_informed: int = Field(description="choices that used a survey result")
    path_switches: int = Field(description="changes of the sequence (filter) under way")
    turn_backs: int = Field(description="crossings abandoned inside the corridor (filter)")
    surveys: int = Field(description="surveys the UAVs completed")
    world: dict[str, bool] = Field(description="the sampled world: region -> blocked")
    task_planner: str | None = None
    scheduled_surveys: list[dict[str, Any]] = Field(default_factory=list)
    decisions: list[dict[str, Any]]
    trajectories: dict[str, list[tuple[float, float]]] = Field(description="robot -> cells (x, y)")
    times: dict[str, list[float]] = Field(description="robot -> time of each trajectory point")
    timeline: list[dict[str, Any]] = Field(description="executed tasks: robot, label, start, end")

    def summary(self) -> dict[str, Any]:
        """The report of ``filterplan mission --json``."""
        data = self.model_dump(mode="json")
        return {k: data[k] for k in SUMMARY_FIELDS}


@dataclass
class Mission:
    """What a mission is, however it was made (a scenario file, or sampled by a family): the
    map (uncertain cells in its unknown mask), the rover's start and goal, the uncertain
    regions, the UAVs, the corridor margin and the rover's sensing range."""

    name: str
    grid: Any
    start: tuple[int, int]
    goal: tuple[int, int]
    regions: list[UncertainRegion]
    uavs: dict[str, Any]
    margin: str | float = "10%"
    sensing_range: float = 2.0
    rover: str = "rover"

    @classmethod
    def of(cls, scenario: Any) -> Mission:
        """From a Mission, a Scenario or a scenario file."""
        if isinstance(scenario, Mission):
            return scenario
        sc = _scenario(scenario)
        return cls(
            sc.name,
            sc.load_grid(),
            sc.rover.start,
            sc.goal.at,
            list(sc.uncertain),
            sc.uav_specs(),
            sc.margin,
            float(sc.rover.sensing_range),
            sc.rover_name,
        )

    def plan(self) -> Any:
        """The rover's corridor plan (``plan_corridors_full``)."""
        from filterplan.corridors.plan import plan_corridors_full

        return plan_corridors_full(self.grid, self.start, self.goal, self.margin)

    def world(self, seed: int, noise: float = 0.0) -> World:
        """The world of ``seed`` (the rover's start and goal never blocked)."""
        from filterplan.manager.simulation import World

        return World.sample(
            self.grid, self.regions, seed, noise=noise, protect=[self.start, self.goal]
        )


@dataclass
class MissionPlan:
    """What a mission's runs share whatever the seed: grid, corridor plan, surveys."""

    mission: Mission
    grid: Any
    result: Any
    ctx: CorridorContext
    regions: list[UncertainRegion]
    task_planner: str
    surveys: list[ScheduledSurvey] = field(default_factory=list)
    task_plan: Any = None
    notes: list[str] = field(default_factory=list)
    scenario: Any = None  # the Scenario it came from, if any


def _scenario(scenario: Any) -> Scenario:
    from filterplan.missions.scenario import Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | os.PathLike):
        return load_scenario(scenario)
    raise InputError(f"scenario must be a Scenario or a YAML path, got {type(scenario).__name__}")


def greedy_surveys(mission: Mission, ctx: CorridorContext) -> list[ScheduledSurvey]:
    """Survey every region that cuts a corridor of the plan, as early as possible: each region
    (nearest to the rover first) goes to the UAV that can finish it first, within budgets."""
    from filterplan.manager.simulation import flight_time

    uavs = mission.uavs
    res = float(ctx.grid.resolution)
    pos = {n: (float(u.start[0]), float(u.start[1])) for n, u in uavs.items()}
    free = dict.fromkeys(uavs, 0.0)
    budget = {n: u.flight_budget for n, u in uavs.items()}
    rx, ry = mission.start
    todo = [r for r in mission.regions if ctx.blocks.get(r.name)]
    todo.sort(key=lambda r: (math.hypot(r.centre[0] - rx, r.centre[1] - ry), r.name))
    out = []
    for r in todo:
        best = None
        for n, u in uavs.items():
            dt = flight_time(pos[n], r.centre, res, u.speed) + u.survey_time
            if dt > budget[n]:
                continue
            if best is None or free[n] + dt < best[0]:
                best = (free[n] + dt, n, dt - u.survey_time, u.survey_time)
        if best is None:
            continue
        end, n, flight, st = best
        out.append(ScheduledSurvey(r.name, n, free[n], end, flight, st))
        free[n], pos[n], budget[n] = end, r.centre, budget[n] - flight - st
    return out


def prepare_mission(scenario: Any, *, task_planner: str = "auto", plan: Any = None) -> MissionPlan:
    """Plan the rover's corridors and the UAV surveys of a mission (a Mission, a Scenario or a
    scenario file; NoPathError if the goal is unreachable). ``task_planner``: see
    :data:`TASK_PLANNERS` (``auto`` = ``voi``); ``plan``: a ``PlanningResult`` made already."""
    if task_planner not in TASK_PLANNERS:
        raise InputError(
            f"unknown task planner {task_planner!r}; valid: {', '.join(TASK_PLANNERS)}"
        )
    sc = None if isinstance(scenario, Mission) else _scenario(scenario)
    m = Mission.of(scenario if sc is None else sc)
    result = m.plan() if plan is None else plan
    ctx = CorridorContext.from_plan(result.plan, m.grid, m.regions, sensing_range=m.sensing_range)
    chosen = "voi" if task_planner == "auto" else task_planner
    mp = MissionPlan(m, m.grid, result, ctx, m.regions, chosen, scenario=sc)
    if not m.uavs or not m.regions or chosen == "none":
        return mp
    if chosen == "greedy":
        mp.surveys = greedy_surveys(m, ctx)
    else:
        from filterplan.missions.surveys import plan_surveys

        tp = plan_surveys(m, ctx)
        mp.task_plan = tp
        mp.surveys = list(tp.surveys)
        mp.notes.extend(tp.notes)
    return mp


def _prepared(m: Mission, key: Any, task_planner: str) -> MissionPlan:
    key = (key, task_planner)
    prepared = _CACHE.get(key)
    if prepared is None:
        prepared = prepare_mission(m, task_planner=task_planner)
        _CACHE[key] = prepared
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return prepared


def _survey_replanner(prepared: MissionPlan) -> Any:
    """The task planner asked again as the mission goes (the value-of-information planner)."""
    if prepared.task_planner != "voi" or not prepared.mission.uavs:
        return None
    from filterplan.missions.surveys import replan_surveys

    return replan_surveys


def sample_world(sc: Any, seed: int, noise: float = 0.0) -> World:
    """The world of ``seed`` for a scenario or mission (start and goal never blocked)."""
    return Mission.of(sc).world(seed, noise)


def run_mission(
    scenario: Any,
    strategy: str = "filter",
    seed: int = 0,
    policy: str = "informed",
    *,
    noise: float = 0.0,
    task_planner: str = "auto",
    prepared: MissionPlan | None = None,
    world: World | None = None,
    check: bool = True,
) -> MissionResult:
    """Simulate one mission; the seed draws the world, the same for every strategy.

    Parameters
    ----------
    scenario : Scenario, Mission, str or os.PathLike
        The mission: a :class:`~filterplan.missions.scenario.Scenario`, a :class:`Mission`
        or a scenario file (read with :func:`~filterplan.missions.scenario.load_scenario`).
    strategy : str
        One of :data:`STRATEGIES`: ``"filter"`` (corridor plan, UAV surveys, plan manager) or
        a baseline, ``"moveto"``, ``"moveto-scout"``, ``"oracle"``
        (:mod:`filterplan.missions.strategies`).
    seed : int
        Draws the world (blocked regions, survey misses, travel-time noise); >= 0.
    policy : str
        The plan manager's choice policy (filter only): a name of
        :data:`filterplan.manager.policies.POLICIES`.
    noise : float
        Spread (sigma) of the world's mean-one lognormal travel-time factors; 0 for none.
    task_planner : str
        The survey planner of the filter strategy, one of :data:`TASK_PLANNERS`.
    prepared : MissionPlan, optional
        Plans made already (:func:`prepare_mission`). Without it the scenario's plans
        (filter) are made once and kept for later seeds.
    world : World, optional
        Overrides the seed's world (the bench passes the one it drew).
    check : bool
        Check the plan graph's invariants after every event (filter).

    Returns
    -------
    MissionResult
        What happened: the world drawn, success, mission time, the log and trajectories.

    Raises
    ------
    InputError
        An unknown strategy, policy or task planner, a bad seed, or a scenario that does not
        load (one line).
    NoPathError
        When the goal cannot be reached on the scenario's map (but for the oracle, whose
        result then has ``success=False``).

    Examples
    --------
    Seed 2 blocks the northern channel of the crossroads: MoveTo drives into it and back,
    the filter's UAV reports it blocked on the way (the greedy survey planner needs no
    planning engine), the oracle knew:

    >>> from filterplan import run_mission
    >>> from filterplan.resources import domain_path
    >>> crossroads = domain_path("scenarios", "crossroads.yaml")
    >>> r = run_mission(crossroads, "moveto", seed=2)
    >>> r.world, r.replans, round(r.mission_time, 1)
    ({'north-channel': True}, 1, 195.4)
    >>> r = run_mission(crossroads, "filter", seed=2, task_planner="greedy")
    >>> r.surveys, round(r.mission_time, 1)
    (1, 123.4)
    >>> round(run_mission(crossroads, "oracle", seed=2).mission_time, 1)
    113.4
    """
    from filterplan.manager.policies import get_policy

    if strategy not in STRATEGIES:
        raise InputError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    pol = get_policy(policy) if strategy == "filter" else None
    m, prepared = _mission_and_plans(scenario, strategy, prepared, task_planner)
    if world is None:
        world = m.world(seed, noise)
    if strategy == "filter":
        assert prepared is not None and pol is not None
        ex = _run_filter(prepared, world, pol, seed=seed, check=check)
    else:
        ex = _run_baseline(m, strategy, world)
    return _result(m, strategy, pol, seed, world, ex, prepared if strategy == "filter" else None)


def _mission_and_plans(
    scenario: Any, strategy: str, prepared: MissionPlan | None, task_planner: str
) -> tuple[Mission, MissionPlan | None]:
    """The mission to run and, for the filter strategy, its plans (made once per scenario)."""
    if prepared is not None:
        return prepared.mission, prepared
    if isinstance(scenario, Mission):
        m = scenario
        if strategy == "filter":
            prepared = prepare_mission(m, task_planner=task_planner)
        return m, prepared
    sc = _scenario(scenario)
    m = Mission.of(sc)
    if strategy == "filter":
        prepared = _prepared(m, (str(sc.base_dir), sc.model_dump_json()), task_planner)
    return m, prepared


def _run_baseline(m: Mission, strategy: str, world: World) -> Execution:
    """One of the baselines of :mod:`filterplan.missions.strategies` on ``world``."""
    from filterplan.manager.executor import Execution
    from filterplan.missions import strategies

    rover, start, goal, sensing = m.rover, m.start, m.goal, m.sensing_range
    if strategy == "moveto":
        return strategies.run_moveto(world, start, goal, sensing_range=sensing, rover=rover)
    if strategy == "moveto-scout":
        return strategies.run_moveto_scout(
            world, start, goal, m.uavs, sensing_range=sensing, rover=rover
        )
    try:
        return strategies.run_oracle(world, start, goal, rover=rover)
    except NoPathError:  # the goal is cut off in this world: the oracle fails too
        ex = Execution(success=False, mission_time=math.nan, distance=0.0)
        ex.trajectories = {rover: [(0.0, float(start[0]), float(start[1]))]}
        return ex


def _run_filter(
    prepared: MissionPlan, world: World, pol: Policy, *, seed: int, check: bool
) -> Execution:
    """The plan manager executing the mission's plan graph on ``world``."""
    from filterplan.manager.executor import Executor

    m = prepared.mission
    pg = build_plan_graph(
        prepared.ctx, surveys=prepared.surveys, regions=prepared.regions, rover=m.rover
    )
    executor = Executor(
        pg,
        prepared.ctx,
        world,
        policy=pol,
        rover=m.rover,
        goal=m.goal,
        margin=m.margin,
        sensing_range=m.sensing_range,
        uavs=m.uavs,
        check=check,
        seed=seed,
        survey_planner=_survey_replanner(prepared),
    )
    ex = executor.run()
    # the planning notes open the log, in the order they were written
    ex.decisions[:0] = [{"time": 0.0, "kind": "note", "reason": n} for n in prepared.notes]
    return ex


def _result(
    m: Mission,
    strategy: str,
    pol: Policy | None,
    seed: int,
    world: World,
    ex: Execution,
    prepared: MissionPlan | None,
) -> MissionResult:
    """What happened, as a :class:`MissionResult`."""
    scheduled = [
        {"region": s.region, "uav": s.uav, "start": s.start, "end": s.end}
        for s in (prepared.surveys if prepared is not None else [])
    ]
    return MissionResult(
        scenario=m.name,
        strategy=strategy,
        policy=None if pol is None else pol.name,
        seed=seed,
        noise=float(world.noise),
        success=ex.success,
        mission_time=ex.mission_time if ex.success and math.isfinite(ex.mission_time) else None,
        distance=ex.distance,
        replans=ex.replans,
        choices_made=ex.choices_made,
        choices_informed=ex.choices_informed,
        path_switches=ex.path_switches,
        turn_backs=ex.turn_backs,
        surveys=ex.surveys,
        world=dict(world.blocked),
        task_planner=None if prepared is None else prepared.task_planner,
        scheduled_surveys=scheduled,
        decisions=ex.decisions,
        trajectories={r: [(p[1], p[2]) for p in tr] for r, tr in ex.trajectories.items()},
        times={r: [p[0] for p in tr] for r, tr in ex.trajectories.items()},
        timeline=ex.timeline,
    )

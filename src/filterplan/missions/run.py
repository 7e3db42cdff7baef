"""Whole missions on a scenario: the filter strategy against the MoveTo(goal) baseline.

``filter``: corridor plan -> task plan with UAV surveys (tamer through
:mod:`filterplan.missions.survey`) -> plan manager -> simulated execution, choices made late.
``moveto``: the baseline the paper criticises: one optimal path (uncertain cells at their map
cost), no surveys, driven until a blockage is sensed, then a new optimal path from scratch.

The seed draws the world (which uncertain regions are blocked, then the travel-time noise), so
the same seed gives both strategies the same world.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError, NoPathError
from filterplan.manager.build import (
    DEFAULT_MAX_SEQUENCES,
    CorridorContext,
    ScheduledSurvey,
    build_plan_graph,
)
from filterplan.manager.regions import UncertainRegion

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.missions.scenario import Scenario

__all__ = [
    "MissionResult",
    "MissionPlan",
    "prepare_mission",
    "run_mission",
    "greedy_surveys",
    "STRATEGIES",
    "TASK_PLANNERS",
    "SUMMARY_FIELDS",
    "AUTO_TAMER_MAX_CROSSINGS",
]

STRATEGIES = ("filter", "moveto")
TASK_PLANNERS = ("auto", "tamer", "greedy", "none")
#: ``auto`` asks tamer when the corridor plan has at most this many crossings (measured here:
#: 3 s for the 38 crossings of outdoor, 55 s for the 84 of DFKI), else uses ``greedy``
AUTO_TAMER_MAX_CROSSINGS = 40
_CACHE: OrderedDict[tuple, MissionPlan] = OrderedDict()
_CACHE_SIZE = 8
#: the fields of ``filterplan mission --json``
SUMMARY_FIELDS = (
    "strategy",
    "seed",
    "success",
    "mission_time",
    "distance",
    "replans",
    "choices_made",
    "choices_informed",
    "path_switches",
    "surveys",
    "decisions",
)


class MissionResult(BaseModel):
    """The outcome of one simulated mission."""

    model_config = ConfigDict(extra="forbid")

    scenario: str
    strategy: Literal["filter", "moveto"]
    policy: str | None = Field(description="choice policy (filter only)")
    seed: int
    noise: float
    success: bool
    mission_time: float | None = Field(description="seconds until the rover reached the goal")
    distance: float = Field(description="metres the rover drove")
    replans: int = Field(description="path plans (moveto) or corridor plans (filter) made anew")
    choices_made: int
    choices_informed: int = Field(description="choices that used a finished survey's result")
    path_switches: int = Field(description="switches to another corridor sequence, no replan")
    surveys: int = Field(description="surveys the UAVs completed")
    blocked: dict[str, bool] = Field(description="the world: which uncertain regions are blocked")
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
class MissionPlan:
    """What a scenario's missions share whatever the seed: grid, corridor plan, surveys."""

    scenario: Any
    grid: Any
    result: Any
    ctx: CorridorContext
    regions: list[UncertainRegion]
    task_planner: str
    surveys: list[ScheduledSurvey] = field(default_factory=list)
    task_plan: Any = None
    notes: list[str] = field(default_factory=list)


def _scenario(scenario: Any) -> Scenario:
    from filterplan.missions.scenario import Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | os.PathLike):
        return load_scenario(scenario)
    raise InputError(f"scenario must be a Scenario or a YAML path, got {type(scenario).__name__}")


def greedy_surveys(scenario: Scenario, ctx: CorridorContext) -> list[ScheduledSurvey]:
    """Survey every region that cuts a corridor of the plan, as early as possible: each region
    (nearest to the rover first) goes to the UAV that can finish it first, straight flights."""
    uavs = scenario.uavs
    if not uavs:
        return []
    res = float(ctx.grid.resolution)
    pos = {n: (float(u.start[0]), float(u.start[1])) for n, u in uavs.items()}
    free = dict.fromkeys(uavs, 0.0)
    rx, ry = scenario.rover.start
    todo = [r for r in scenario.uncertain if ctx.blocks.get(r.name)]
    todo.sort(key=lambda r: (math.hypot(r.centre[0] - rx, r.centre[1] - ry), r.name))
    out = []
    for r in todo:
        best = None
        for n, u in uavs.items():
            (px, py), (cx, cy) = pos[n], r.centre
            assert u.speed is not None  # validated for uavs
            flight = math.hypot(cx - px, cy - py) * res / u.speed
            end = free[n] + flight + u.survey_time
            if best is None or end < best[0]:
                best = (end, n, flight, u.survey_time)
        end, n, flight, st = best  # type: ignore[misc]
        out.append(ScheduledSurvey(r.name, n, free[n], end, flight, st))
        free[n], pos[n] = end, r.centre
    return out


def prepare_mission(
    scenario: Any,
    *,
    task_planner: str = "auto",
    max_sequences: int = DEFAULT_MAX_SEQUENCES,
) -> MissionPlan:
    """Plan corridors and the UAV surveys of a scenario (NoPathError if the goal is
    unreachable). ``task_planner``: ``tamer`` (the temporal task plan of
    :mod:`filterplan.missions.survey`), ``greedy`` (every cutting region, as early as
    possible), ``none``, or ``auto`` (tamer up to AUTO_TAMER_MAX_CROSSINGS crossings)."""
    if task_planner not in TASK_PLANNERS:
        raise InputError(
            f"unknown task planner {task_planner!r}; valid: {', '.join(TASK_PLANNERS)}"
        )
    sc = _scenario(scenario)
    grid = sc.load_grid()
    result = sc.plan()
    regions = [UncertainRegion.of(r) for r in sc.uncertain]
    ctx = CorridorContext.from_result(result, grid, regions, max_sequences=max_sequences)
    notes = []
    if task_planner == "auto":
        n = len(result.plan.crossings)
        task_planner = "tamer" if n <= AUTO_TAMER_MAX_CROSSINGS else "greedy"
        notes.append(f"task planner auto: {task_planner} ({n} crossings)")
    mp = MissionPlan(sc, grid, result, ctx, regions, task_planner, notes=notes)
    if task_planner == "greedy":
        mp.surveys = greedy_surveys(sc, ctx)
    elif task_planner == "tamer" and sc.uavs and any(ctx.blocks.values()):
        from filterplan.missions.survey import build_survey_problem, solve_survey

        try:
            tp = solve_survey(build_survey_problem(sc, result))
        except NoPathError as exc:
            mp.notes.append(f"no task plan ({exc}): no surveys")
        else:
            mp.task_plan = tp
            for a in tp.actions:
                if a.kind != "survey" or a.region is None:
                    continue
                st = float(sc.robots[a.robot].survey_time)
                mp.surveys.append(
                    ScheduledSurvey(
                        a.region, a.robot, a.start, a.end, max(0.0, a.duration - st), st
                    )
                )
    return mp


def run_mission(
    scenario: Any,
    strategy: str = "filter",
    seed: int = 0,
    policy: str = "informed",
    *,
    noise: float = 0.0,
    task_planner: str = "auto",
    prepared: MissionPlan | None = None,
    check: bool = True,
) -> MissionResult:
    """Simulate one mission; the seed draws the world, the same for both strategies.

    Without ``prepared`` the scenario's plans are made once and kept for later seeds.
    """
    from filterplan.manager.executor import Executor
    from filterplan.manager.policies import get_policy
    from filterplan.manager.simulation import UavSpec, World
    from filterplan.missions.strategies import run_moveto

    if strategy not in STRATEGIES:
        raise InputError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    pol = get_policy(policy) if strategy == "filter" else None
    if prepared is None:
        if strategy == "moveto":
            sc = _scenario(scenario)
            grid = sc.load_grid()
            regions = [UncertainRegion.of(r) for r in sc.uncertain]
        else:
            sc = _scenario(scenario)
            key = (str(sc.base_dir), sc.model_dump_json(), task_planner)
            prepared = _CACHE.get(key)
            if prepared is None:
                prepared = prepare_mission(sc, task_planner=task_planner)
                _CACHE[key] = prepared
                while len(_CACHE) > _CACHE_SIZE:
                    _CACHE.popitem(last=False)
            _CACHE.move_to_end(key)
    if prepared is not None:
        sc, grid, regions = prepared.scenario, prepared.grid, prepared.regions
    rover = sc.rover_name
    start, goal = tuple(sc.rover.start), tuple(sc.goal.at)
    world = World.sample(grid, regions, seed, noise=noise, protect=[start, goal])
    sensing = float(sc.rover.sensing_range)
    if strategy == "moveto":
        ex = run_moveto(world, start, goal, sensing_range=sensing, rover=rover)
        task_planner_used = None
        scheduled: list[dict[str, Any]] = []
    else:
        assert prepared is not None and pol is not None
        pg = build_plan_graph(prepared.ctx, surveys=prepared.surveys, regions=regions, rover=rover)
        uavs = {
            n: UavSpec(tuple(u.start), float(u.speed), float(u.survey_time))
            for n, u in sc.uavs.items()
        }
        executor = Executor(
            pg,
            prepared.ctx,
            world,
            policy=pol,
            rover=rover,
            goal=goal,
            margin=sc.margin,
            sensing_range=sensing,
            uavs=uavs,
            check=check,
        )
        ex = executor.run()
        for note in prepared.notes:
            ex.decisions.insert(0, {"time": 0.0, "kind": "note", "reason": note})
        task_planner_used = prepared.task_planner
        scheduled = [
            {"region": s.region, "uav": s.uav, "start": s.start, "end": s.end}
            for s in prepared.surveys
        ]
    return MissionResult(
        scenario=sc.name,
        strategy=strategy,  # type: ignore[arg-type]
        policy=None if pol is None else pol.name,
        seed=seed,
        noise=float(noise),
        success=ex.success,
        mission_time=ex.mission_time if ex.success and math.isfinite(ex.mission_time) else None,
        distance=ex.distance,
        replans=ex.replans,
        choices_made=ex.choices_made,
        choices_informed=ex.choices_informed,
        path_switches=ex.path_switches,
        surveys=ex.surveys,
        blocked=dict(world.blocked),
        task_planner=task_planner_used,
        scheduled_surveys=scheduled,
        decisions=ex.decisions,
        trajectories={r: [(p[1], p[2]) for p in tr] for r, tr in ex.trajectories.items()},
        times={r: [p[0] for p in tr] for r, tr in ex.trajectories.items()},
        timeline=ex.timeline,
    )

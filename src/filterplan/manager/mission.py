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
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError, NoPathError
from filterplan.manager.build import (
    DEFAULT_MAX_SEQUENCES,
    CorridorContext,
    RegionSpec,
    ScheduledSurvey,
    build_plan_graph,
)

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.missions.scenario import Scenario

__all__ = [
    "MissionResult",
    "MissionPlan",
    "prepare_mission",
    "run_mission",
    "plot_mission",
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
    regions: list[RegionSpec]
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
    regions = [RegionSpec.of(r) for r in sc.uncertain]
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
    from filterplan.manager.executor import Executor, UavSpec, World, run_moveto
    from filterplan.manager.policies import get_policy

    if strategy not in STRATEGIES:
        raise InputError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    pol = get_policy(policy) if strategy == "filter" else None
    if prepared is None:
        if strategy == "moveto":
            sc = _scenario(scenario)
            grid = sc.load_grid()
            regions = [RegionSpec.of(r) for r in sc.uncertain]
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


# -- figures ------------------------------------------------------------------------------------
_STATUS_COLOUR = {"success": "tab:green", "failed": "tab:red", "running": "tab:blue"}


def plot_mission(
    results: MissionResult | list[MissionResult],
    out: str | os.PathLike[str],
    *,
    prepared: MissionPlan | None = None,
    scenario: Any = None,
) -> None:
    """Map with the corridors, blocked / clear regions and the robots' trajectories, above a
    Gantt timeline of the tasks, choices, waits and sensing events (one per result), to PNG."""
    from filterplan.plotting import _plt, draw_map, draw_plan

    items = results if isinstance(results, list) else [results]
    if not items:
        raise InputError("nothing to plot: no mission result")
    plt = _plt()
    if prepared is None:
        sc = _scenario(scenario) if scenario is not None else None
        if sc is None:
            raise InputError("plot_mission needs the scenario or the prepared mission")
        grid = sc.load_grid()
        plan_result = None
    else:
        sc, grid, plan_result = prepared.scenario, prepared.grid, prepared.result
    aspect = grid.height / max(grid.width, 1)
    map_h = max(3.0, min(9.0, 11 * aspect))
    gantt_h = 1.2 + 0.9 * sum(len(r.times) for r in items)
    fig, axes = plt.subplots(
        1 + len(items),
        1,
        figsize=(11, map_h + gantt_h),
        gridspec_kw={"height_ratios": [map_h] + [gantt_h / len(items)] * len(items)},
    )
    ax = axes[0]
    if plan_result is not None:
        draw_plan(ax, grid, plan_result, label=True)
    else:
        draw_map(ax, grid)
    import matplotlib.patches as mpatches

    world = items[0].blocked
    for r in sc.uncertain:
        x0, y0, x1, y1 = r.rect
        blocked = world.get(r.name, False)
        ax.add_patch(
            mpatches.Rectangle(
                (x0 - 0.5, y0 - 0.5),
                x1 - x0,
                y1 - y0,
                fill=blocked,
                alpha=0.45 if blocked else 1.0,
                facecolor="red",
                edgecolor="red" if blocked else "green",
                lw=1.5,
                ls="-" if blocked else "--",
            )
        )
        ax.annotate(
            f"{r.name} ({'blocked' if blocked else 'clear'}, p={r.p_blocked:g})",
            (x0, y0 - 1),
            fontsize=7,
            color="darkred" if blocked else "darkgreen",
        )
    styles = ["-", "--", ":", "-."]
    for n, res in enumerate(items):
        tag = res.strategy + (f"/{res.policy}" if res.policy else "")
        for robot, cells in res.trajectories.items():
            if len(cells) < 2:
                continue
            xs, ys = zip(*cells, strict=True)
            kind = sc.robots[robot].kind if robot in sc.robots else "rover"
            colour = ("tab:red", "tab:purple", "tab:orange", "tab:brown")[n % 4]
            ax.plot(
                xs,
                ys,
                styles[n % 4] if kind == "rover" else ":",
                color=colour if kind == "rover" else "tab:blue",
                lw=2.2 if kind == "rover" else 1.2,
                label=f"{robot} ({tag})",
                marker=None if kind == "rover" else "^",
                ms=4,
            )
        for d in res.decisions:
            if d["kind"] in ("sensed", "switch", "replan") and "cell" in d:
                ax.plot(*d["cell"], "x", color="k", ms=7)
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(
        f"{sc.name}: seed {items[0].seed}, "
        + "; ".join(
            f"{r.strategy}{'/' + r.policy if r.policy else ''} "
            + (f"{r.mission_time:.1f} s" if r.mission_time is not None else "failed")
            for r in items
        )
    )
    for ax2, res in zip(axes[1:], items, strict=True):
        _gantt(ax2, res)
    fig.tight_layout()
    fig.savefig(Path(out), dpi=100)
    plt.close(fig)


def _gantt(ax: Any, res: MissionResult) -> None:
    robots = list(res.times)
    row = {r: n for n, r in enumerate(robots)}
    for e in res.timeline:
        y = row.get(e["robot"], 0)
        colour = _STATUS_COLOUR.get(e["status"], "0.6")
        if "Return" in e["task"]:
            colour = "tab:orange"
        if "Survey" in e["task"]:
            colour = "tab:cyan" if e["status"] == "success" else colour
        ax.barh(y, e["end"] - e["start"], left=e["start"], height=0.5, color=colour, ec="k", lw=0.5)
        label = str(e["label"]).replace("Corr::Exec", "").replace("UAV::", "")
        ax.text(
            (e["start"] + e["end"]) / 2,
            y,
            label,
            ha="center",
            va="center",
            fontsize=6,
            clip_on=True,
        )
    rover_row = row.get(next(iter(res.times)), 0)
    for d in res.decisions:
        t = d["time"]
        if d["kind"] == "choice":
            ax.plot(t, rover_row + 0.38, "v", color="k", ms=6)
            ax.text(t, rover_row + 0.45, d.get("option", ""), fontsize=6, ha="center", va="bottom")
        elif d["kind"] == "wait":
            ax.barh(
                rover_row,
                d["until"] - t,
                left=t,
                height=0.5,
                color="none",
                ec="0.3",
                hatch="///",
                lw=0.5,
            )
        elif d["kind"] in ("sensed", "switch", "replan", "detour"):
            ax.axvline(t, color="tab:red" if d["kind"] != "sensed" else "0.5", lw=0.7, ls="--")
    ax.set_yticks(range(len(robots)), robots)
    ax.set_ylim(-0.6, len(robots) - 0.1)
    ax.set_xlabel("time (s)")
    tag = res.strategy + (f"/{res.policy}" if res.policy else "")
    ax.set_title(
        f"{tag}: {res.choices_made} choices ({res.choices_informed} informed), "
        f"{res.path_switches} switches, {res.replans} replans, {res.surveys} surveys",
        fontsize=9,
    )

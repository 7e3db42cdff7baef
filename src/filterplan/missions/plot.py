"""Figures of missions: the map with corridors, regions and trajectories over a Gantt timeline."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from filterplan.errors import InputError
from filterplan.missions.run import Mission, MissionPlan, MissionResult

__all__ = ["plot_mission"]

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
        if scenario is None:
            raise InputError("plot_mission needs the scenario or the prepared mission")
        m = Mission.of(scenario)
        grid, plan_result = m.grid, None
    else:
        m, grid, plan_result = prepared.mission, prepared.grid, prepared.result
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

    world = items[0].world
    for r in m.regions:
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
            kind = "uav" if robot in m.uavs else "rover"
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
        f"{m.name}: seed {items[0].seed}, "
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

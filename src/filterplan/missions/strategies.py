"""Mission strategies other than the plan manager's: the MoveTo(goal) baseline.

``run_moveto`` follows one optimal path (uncertain cells at their map cost), replanned from
scratch when a blockage is sensed: the integration the paper criticises.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from filterplan.errors import NoPathError
from filterplan.manager.executor import Execution
from filterplan.manager.simulation import World, drive

__all__ = ["run_moveto"]

Cell = tuple[int, int]


def run_moveto(
    world: World, start: Cell, goal: Cell, *, sensing_range: float = 2.0, rover: str = "rover"
) -> Execution:
    """One optimal path (uncertain cells at their map cost), driven until a blockage is sensed,
    then a new optimal path from scratch with every blocked cell seen so far as an obstacle.

    NoPathError when the goal cannot be reached even on the prior map.
    """
    from filterplan.navigation import shortest_path

    out = Execution(success=False, mission_time=math.nan, distance=0.0)
    out.trajectories = {rover: [(0.0, float(start[0]), float(start[1]))]}
    t, cell = 0.0, (int(start[0]), int(start[1]))
    known: dict[str, bool] = {}

    def log(kind: str, reason: str, **extra: Any) -> None:
        out.decisions.append({"time": round(t, 3), "kind": kind, "reason": reason, **extra})

    log("start", "MoveTo(goal): one optimal path, replanned when a blockage is sensed")
    first = True
    while True:
        blocked = world.mask([n for n, b in known.items() if b])
        grid = world.grid.copy(cost=np.where(blocked, np.inf, world.grid.cost))
        try:
            path = shortest_path(grid, cell, goal)
        except NoPathError as exc:
            if first:  # unreachable on the prior map: no mission to run
                raise
            log("failed", f"no path from {list(cell)}: {exc}", cell=list(cell))
            return out
        if not first:
            out.replans += 1
        log(
            "plan" if first else "replan",
            f"optimal path from {list(cell)}: {path.cost:.1f} s, {len(path.cells)} cells",
            cost=path.cost,
        )
        first = False
        dr = drive(world, path.cells, t, sensing_range, known)
        traj = out.trajectories[rover]
        for (x, y), tt in zip(dr.cells[1:].tolist(), dr.times[1:].tolist(), strict=True):
            traj.append((float(tt), float(x), float(y)))
        out.distance += dr.distance
        start_t, t = t, dr.end_time
        out.timeline.append(
            {
                "robot": rover,
                "task": f"MoveTo#{len(out.timeline) + 1}",
                "label": "MoveTo(goal)",
                "start": start_t,
                "end": t,
                "status": "failed" if dr.obstructed_by else "success",
            }
        )
        cell = (int(dr.cells[-1, 0]), int(dr.cells[-1, 1]))
        for i, name, b in dr.sensed:
            known[name] = b
            out.decisions.append(
                {
                    "time": round(float(dr.times[i]), 3),
                    "kind": "sensed",
                    "reason": f"region {name} {'blocked' if b else 'clear'}, "
                    f"seen from {dr.cells[i].tolist()}",
                    "region": name,
                    "blocked": b,
                    "cell": dr.cells[i].tolist(),
                }
            )
        if dr.obstructed_by is None:
            out.success = True
            out.mission_time = t
            log("goal", f"goal {list(goal)} reached", cell=list(cell))
            return out

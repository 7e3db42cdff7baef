"""The baselines the plan manager is measured against, on the same simulated world.

- ``moveto``: MoveTo(goal), the integration the paper criticises: one optimal path on the map
  (uncertain cells at their map cost), driven until a blockage comes into sight, then a new
  optimal path from scratch with every blocked region seen so far as an obstacle. No UAV.
- ``moveto-scout``: the same rover, and its UAVs survey the uncertain regions **on the rover's
  current path, in the order the path meets them**, within their flight budgets; the rover
  replans on every survey result (a region reported blocked becomes an obstacle).
- ``oracle``: knows the true world (blockages and travel-time noise) and drives its optimum:
  the lower bound every strategy's regret is measured from.

>>> import numpy as np
>>> from filterplan.maps.grid import CostGrid
>>> from filterplan.manager.simulation import World
>>> w = World(CostGrid(np.ones((5, 12))), [], {})
>>> round(run_oracle(w, (0, 2), (11, 2)).mission_time, 1)
11.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, TypedDict

import numpy as np

from filterplan.errors import NoPathError
from filterplan.manager.executor import Execution
from filterplan.manager.repair import known_grid
from filterplan.manager.simulation import Drive, UavSpec, World, drive, flight_time

__all__ = ["run_moveto", "run_moveto_scout", "run_oracle"]

Cell = tuple[int, int]


class _UavState(TypedDict):
    """A scouting UAV: where it is, the flight budget it has left, its survey under way."""

    pos: tuple[float, float]
    budget: float
    busy: tuple[float, str] | None  # (when the survey ends, its region)


class _Rover:
    """A MoveTo rover: an optimal path on the map as it knows it, replanned on news."""

    def __init__(self, world: World, start: Cell, goal: Cell, sensing: float, rover: str):
        self.world, self.goal, self.sensing, self.rover = world, tuple(goal), sensing, rover
        self.cell = (int(start[0]), int(start[1]))
        self.t = 0.0
        self.sensed: dict[str, bool] = {}
        self.blocked: set[str] = set()  # seen blocked or reported blocked
        self.out = Execution(success=False, mission_time=math.nan, distance=0.0)
        self.out.trajectories = {rover: [(0.0, float(start[0]), float(start[1]))]}
        self.path: np.ndarray | None = None
        self.plans = 0

    def log(self, kind: str, reason: str, at: float | None = None, **extra: Any) -> None:
        t = self.t if at is None else at
        self.out.decisions.append({"time": round(t, 3), "kind": kind, "reason": reason, **extra})

    def plan(self, why: str) -> bool:
        """A new optimal path from where the rover is; False when there is none."""
        from filterplan.navigation import shortest_path

        grid = known_grid(self.world.grid, self.world.regions, self.blocked)
        try:
            path = shortest_path(grid, self.cell, self.goal)
        except NoPathError as exc:
            if self.plans == 0:  # unreachable on the prior map: no mission to run
                raise
            self.log("failed", f"no path from {list(self.cell)}: {exc}", cell=list(self.cell))
            return False
        if self.plans:
            self.out.replans += 1
        self.plans += 1
        self.path = np.asarray(path.cells, dtype=np.int64).reshape(-1, 2)
        self.log(
            "plan" if self.plans == 1 else "replan",
            f"{why}: optimal path from {list(self.cell)}: {path.cost:.1f} s, "
            f"{len(path.cells)} cells",
            cost=path.cost,
        )
        return True

    def record(self, dr: Drive) -> None:
        traj = self.out.trajectories[self.rover]
        for (x, y), tt in zip(dr.cells[1:].tolist(), dr.times[1:].tolist(), strict=True):
            traj.append((float(tt), float(x), float(y)))
        self.out.distance += dr.distance
        self.t = dr.end_time
        self.cell = (int(dr.cells[-1, 0]), int(dr.cells[-1, 1]))
        assert self.path is not None
        self.path = self.path[len(dr.cells) - 1 :]
        for i, name, b in dr.sensed:
            self.sensed[name] = b
            if b:
                self.blocked.add(name)
            self.log(
                "sensed",
                f"region {name} {'blocked' if b else 'clear'}, seen from {dr.cells[i].tolist()}",
                at=float(dr.times[i]),
                region=name,
                blocked=b,
                cell=dr.cells[i].tolist(),
            )

    def finish(self) -> Execution:
        self.out.success = True
        self.out.mission_time = self.t
        self.out.timeline.append(
            {
                "robot": self.rover,
                "task": "MoveTo",
                "label": "MoveTo(goal)",
                "start": 0.0,
                "end": self.t,
                "status": "success",
            }
        )
        self.log("goal", f"goal {list(self.goal)} reached", cell=list(self.cell))
        return self.out


def run_moveto(
    world: World,
    start: Cell,
    goal: Cell,
    *,
    sensing_range: float = 2.0,
    rover: str = "rover",
) -> Execution:
    """MoveTo(goal): optimal path, replanned when a blockage comes into sight.

    NoPathError when the goal cannot be reached even on the prior map.
    """
    return run_moveto_scout(world, start, goal, {}, sensing_range=sensing_range, rover=rover)


def _on_path(world: World, path: np.ndarray, skip: set[str]) -> list[str]:
    """The regions the path enters, in the order it meets them, except those in ``skip``."""
    hits = []
    for r in world.regions:
        if r.name in skip:
            continue
        inside = np.flatnonzero(r.contains(path))
        if inside.size:
            hits.append((int(inside[0]), r.name))
    return [n for _, n in sorted(hits)]


def run_moveto_scout(
    world: World,
    start: Cell,
    goal: Cell,
    uavs: Mapping[str, UavSpec],
    *,
    sensing_range: float = 2.0,
    rover: str = "rover",
) -> Execution:
    """MoveTo(goal) with scouting UAVs (see the module's docstring); with no UAV, moveto."""
    r = _Rover(world, start, goal, sensing_range, rover)
    r.log(
        "start",
        "MoveTo(goal): one optimal path, replanned on news"
        + (", UAVs scout the path" if uavs else ""),
    )
    if not r.plan("start"):  # pragma: no cover - plan() raises on the prior map
        return r.out
    uav: dict[str, _UavState] = {
        n: {
            "pos": (float(u.start[0]), float(u.start[1])),
            "budget": float(u.flight_budget),
            "busy": None,
        }
        for n, u in uavs.items()
    }
    for n, u in uavs.items():
        r.out.trajectories[n] = [(0.0, float(u.start[0]), float(u.start[1]))]
    surveyed: set[str] = set()
    for _ in range(10_000):
        _dispatch(r, uav, uavs, surveyed)
        due = min((s["busy"] for s in uav.values() if s["busy"]), default=None)
        assert r.path is not None
        dr = drive(world, r.path, r.t, sensing_range, r.sensed)
        if due is not None and due[0] < dr.end_time:  # a report comes first: stop there
            i = int(np.searchsorted(dr.times, due[0] - 1e-9, side="left"))
            dr = Drive(
                dr.cells[: i + 1],
                dr.times[: i + 1],
                float(world.step_lengths(dr.cells[: i + 1]).sum()),
                [],
                None,
            )
        r.record(dr)
        if dr.reached_end:
            return r.finish()
        seen = any(b for _, _, b in dr.sensed) or dr.obstructed_by is not None
        reported = _reports(r, uav, uavs, surveyed)  # every report due, whatever was seen
        if (seen or reported) and not r.plan("news"):
            return r.out
    raise NoPathError("moveto did not reach the goal in 10000 drives")  # pragma: no cover


def _dispatch(
    r: _Rover, uav: dict[str, _UavState], specs: Mapping[str, UavSpec], surveyed: set[str]
) -> None:
    """Each idle UAV takes the next region on the rover's path it can afford, in path order."""
    assert r.path is not None
    res = r.world.grid.resolution
    taken = surveyed | set(r.sensed) | {s["busy"][1] for s in uav.values() if s["busy"]}
    for n, st in uav.items():
        if st["busy"] is not None:
            continue
        spec = specs[n]
        for name in _on_path(r.world, r.path, taken):
            c = r.world.region(name).centre
            dt = flight_time(st["pos"], c, res, spec.speed) + spec.survey_time
            if dt <= st["budget"] + 1e-9:
                st["budget"] -= dt
                st["busy"] = (r.t + dt, name)
                st["pos"] = c
                r.out.trajectories[n] += [(r.t + dt - spec.survey_time, *c), (r.t + dt, *c)]
                taken.add(name)
                r.out.timeline.append(
                    {
                        "robot": n,
                        "task": f"Survey({name})",
                        "label": f"Survey({name})",
                        "start": r.t,
                        "end": r.t + dt,
                        "status": "success",
                    }
                )
                break


def _reports(
    r: _Rover, uav: dict[str, _UavState], specs: Mapping[str, UavSpec], surveyed: set[str]
) -> bool:
    """The surveys that end by now report (a region reported blocked becomes an obstacle);
    True when any did (the rover replans on every result)."""
    news = False
    for n, st in uav.items():
        if st["busy"] is not None and st["busy"][0] <= r.t + 1e-9:
            name = st["busy"][1]
            st["busy"] = None
            surveyed.add(name)
            rep = r.world.survey_report(name, specs[n].miss_rate)
            r.out.surveys += 1
            r.log(
                "survey",
                f"{n} surveyed {name}: reported {'blocked' if rep else 'clear'}",
                region=name,
                blocked=rep,
            )
            if rep:
                r.blocked.add(name)
            news = True
    return news


def run_oracle(world: World, start: Cell, goal: Cell, *, rover: str = "rover") -> Execution:
    """The optimum of the true world (blockages and noise known), driven without surprise.

    NoPathError when the goal is unreachable in this world.
    """
    from filterplan.navigation import shortest_path

    path = shortest_path(world.truth, tuple(start), tuple(goal))
    cells = np.asarray(path.cells, dtype=np.int64).reshape(-1, 2)
    times = np.concatenate([[0.0], np.cumsum(world.step_times(cells))])
    out = Execution(success=True, mission_time=float(times[-1]), distance=0.0)
    out.distance = float(world.step_lengths(cells).sum())
    out.trajectories = {
        rover: [
            (float(t), float(x), float(y))
            for (x, y), t in zip(cells.tolist(), times.tolist(), strict=True)
        ]
    }
    out.decisions = [
        {"time": 0.0, "kind": "start", "reason": "oracle: the optimum of the true world"},
        {
            "time": round(float(times[-1]), 3),
            "kind": "goal",
            "reason": f"goal {list(goal)} reached",
        },
    ]
    out.timeline = [
        {
            "robot": rover,
            "task": "Oracle",
            "label": "optimum",
            "start": 0.0,
            "end": float(times[-1]),
            "status": "success",
        }
    ]
    return out

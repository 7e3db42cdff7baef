"""The simulated world a filterplan behavior tree is ticked against.

The world of a seed is drawn as the mission simulator draws it: each uncertain region of the
scenario, in file order, is blocked when ``numpy.random.default_rng(seed).random()`` falls under
its ``p_blocked``; a region holding the rover's start or goal stays clear. A region blocks the
corridors it cuts (``filterplan.missions.scenario.uncertain_corridors``).

The rover drives the plan's routes: crossing a corridor follows :meth:`CorridorPlan.route`
through that corridor and the cheapest completion after it, from the rover's cell until it
enters the next end region's zone (to the goal cell on a last crossing), and takes the route's
travel time. A blocked corridor is seen when the route comes within the rover's sensing range
of a blocked region that cuts it: the rover drives back to where it started and the crossing
fails. A UAV survey takes the straight flight from the UAV's position plus its survey time and
tells the rover whether the region is blocked; crossings of corridors known to be blocked fail
at once, without driving, and a rover on its way into a corridor that a survey finds blocked
turns back there.

>>> world = World.of(scenario, plan, seed=2)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from filterplan.errors import InputError, NoPathError

__all__ = ["World", "Drive", "sample_blocked"]

Cell = tuple[int, int]


def sample_blocked(scenario: Any, seed: int) -> dict[str, bool]:
    """Region name -> blocked, drawn from ``seed`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    protect = [scenario.rover.start, scenario.goal.at]
    out = {}
    for r in scenario.uncertain:
        draw = bool(rng.random() < r.p_blocked)
        x0, y0, x1, y1 = r.rect
        held = any(x0 <= x < x1 and y0 <= y < y1 for x, y in protect)
        out[r.name] = draw and not held
    return out


@dataclass
class Drive:
    """A drive under way: how long it takes and what is true when it ends."""

    seconds: float
    success: bool
    place: str
    cell: Cell
    path: list[Cell]
    #: seconds driving away from the start (all of them unless the drive turns back)
    out_seconds: float = math.inf
    #: blocked regions the rover sees on the way (and knows of once it is back)
    seen: tuple[str, ...] = ()

    def turned_back(self, after: float, start_place: str, start_cell: Cell) -> Drive:
        """The same drive turned back ``after`` seconds out (told of a blockage on the way)."""
        return Drive(2.0 * after, False, start_place, start_cell, self.path, after, self.seen)


@dataclass
class World:
    """Truth, knowledge and where everybody is; ``log`` records what happened, in order."""

    scenario: Any
    plan: Any
    grid: Any
    blocked: dict[str, bool]
    cuts: dict[str, list[str]]
    place: str = ""
    cell: Cell = (0, 0)
    clock: float = 0.0
    known: dict[str, bool] = field(default_factory=dict)
    uav_pos: dict[str, tuple[float, float]] = field(default_factory=dict)
    crossed: dict[tuple[str, int], list[Cell]] = field(default_factory=dict)
    log: list[tuple[float, str, str]] = field(default_factory=list)

    @classmethod
    def of(
        cls, scenario: Any, plan: Any, seed: int = 0, *, blocked: dict[str, bool] | None = None
    ) -> World:
        """The world of ``seed`` (or the given ``blocked`` states) for a scenario and its plan."""
        from filterplan.missions.scenario import uncertain_corridors

        truth = sample_blocked(scenario, seed) if blocked is None else dict(blocked)
        names = {r.name for r in scenario.uncertain}
        if set(truth) != names:
            raise InputError(
                f"blocked states given for {sorted(truth)}, the scenario's regions are "
                f"{sorted(names)}"
            )
        w = cls(scenario, plan, scenario.load_grid(), truth, uncertain_corridors(scenario, plan))
        w.place, w.cell = plan.start_region, tuple(plan.start)
        w.uav_pos = {u: scenario.start_world(u) for u in scenario.uavs}
        return w

    # -- what is true and what is known ---------------------------------------------------
    def blocking(self, corridor: str, *, known: bool) -> list[str]:
        """Regions that block ``corridor``: in truth, or as far as the rover knows."""
        states = self.known if known else self.blocked
        return [r for r, cs in self.cuts.items() if corridor in cs and states.get(r, False)]

    def note(self, kind: str, what: str) -> None:
        self.log.append((self.clock, kind, what))

    # -- drives ---------------------------------------------------------------------------
    def start_crossing(self, corridor: str, direction: int) -> Drive | None:
        """The drive over ``corridor`` from the rover's place; None: it fails at once."""
        c = self.plan.corridor[corridor]
        src, dst = c.ends(direction)
        tag = ("-" if direction < 0 else "") + corridor
        if self.place != src:
            self.note("misplaced", tag)
            return None
        if self.blocking(corridor, known=True):
            self.note("skipped", tag)  # a survey (or an earlier try) found it blocked
            return None
        try:
            path = self._route(corridor, direction, dst)
        except NoPathError:
            self.note("no route", tag)
            return None
        blockers = self.blocking(corridor, known=False)
        if blockers:
            k = self._sighting(path, blockers)
            out = self._cost(path[: k + 1])
            return Drive(2.0 * out, False, src, self.cell, path[: k + 1], out, tuple(blockers))
        cost = self._cost(path)
        return Drive(cost, True, dst, path[-1], path, cost)

    def start_return(self, corridor: str, direction: int) -> Drive | None:
        """The drive back over a corridor crossed in ``direction``; None if not there."""
        c = self.plan.corridor[corridor]
        src, dst = c.ends(direction)
        path = self.crossed.get((corridor, direction))
        if self.place != dst or path is None:
            self.note("misplaced", "back " + corridor)
            return None
        back = path[::-1]
        return Drive(self._cost(back), True, src, back[-1], back)

    def finish(self, drive: Drive, tag: str, corridor: str, direction: int) -> None:
        """Apply a finished drive: the rover is where it ended."""
        self.place, self.cell = drive.place, drive.cell
        self.known.update(dict.fromkeys(drive.seen, True))
        if drive.success and tag == "crossed":
            self.crossed[(corridor, direction)] = drive.path
        label = ("-" if direction < 0 else "") + corridor
        self.note(tag if drive.success else "blocked", label)

    def survey_seconds(self, uav: str, region: str) -> float:
        """Flight from the UAV's position to the region's centre plus its survey time."""
        robot = self.scenario.robots[uav]
        x, y = self.uav_pos[uav]
        cx, cy = self.scenario.region_world_centre(region)
        return math.hypot(cx - x, cy - y) / robot.speed + robot.survey_time

    def surveyed(self, uav: str, region: str) -> None:
        self.uav_pos[uav] = self.scenario.region_world_centre(region)
        self.known[region] = self.blocked[region]
        self.note("surveyed", f"{region} {'blocked' if self.blocked[region] else 'clear'}")

    # -- geometry -------------------------------------------------------------------------
    def _route(self, corridor: str, direction: int, dst: str) -> list[Cell]:
        pairs = [(corridor, direction), *self._completion(dst)]
        route = self.plan.route(pairs, self.grid, start=self.cell)
        cells = [tuple(c) for c in route.cells]
        if dst == self.plan.goal_region:
            return cells
        zone = {tuple(c) for c in self.plan.zones[dst].tolist()}
        for k in range(1, len(cells)):
            if cells[k] in zone:
                return cells[: k + 1]
        return cells

    def _completion(self, place: str) -> list[tuple[str, int]]:
        """The cheapest crossings from ``place`` to the goal (the route needs the whole way)."""
        from filterplan.corridors.enumeration import min_cost_to

        cs = self.plan.crossings
        h = min_cost_to(cs, self.plan.goal_region)
        out, seen = [], {place}
        while place != self.plan.goal_region:
            options = [c for c in cs if c.src == place and c.dst in h and c.dst not in seen]
            if not options:
                break
            c = min(options, key=lambda c: (c.cost + h[c.dst], c.corridor))
            out.append((c.corridor, c.direction))
            place = c.dst
            seen.add(place)
        return out

    def _sighting(self, path: list[Cell], regions: list[str]) -> int:
        """Index of the first cell of ``path`` within sensing range of one of ``regions``."""
        reach = self.scenario.rover.sensing_range / self.grid.resolution
        for k, (x, y) in enumerate(path):
            for name in regions:
                x0, y0, x1, y1 = self.scenario.region[name].rect
                dx = max(x0 - x, 0, x - (x1 - 1))
                dy = max(y0 - y, 0, y - (y1 - 1))
                if math.hypot(dx, dy) <= reach:
                    return k
        return len(path) - 1

    def _cost(self, cells: list[Cell]) -> float:
        from filterplan.navigation.paths import path_cost

        return path_cost(self.grid, np.asarray(cells, dtype=np.int64).reshape(-1, 2))

"""The parts of a corridor plan: end regions, corridors, connections, sequences, map info.

They are pydantic models without behaviour beyond small accessors, and the compact raster
codes a plan file uses (region runs, corridor-cell labels). :mod:`filterplan.corridors.model`
assembles them into :class:`~filterplan.corridors.model.CorridorPlan` and re-exports them; the
stages that build or rewrite a plan (``simplify``, ``routes``, ``update``) import them from
here, so that the plan's methods can call those stages without an import cycle.

Examples
--------
>>> import numpy as np
>>> from filterplan.corridors.parts import rle_decode, rle_encode
>>> mask = np.array([[False, True], [True, True]])
>>> rle_encode(mask)
[1, 3]
>>> bool((rle_decode([1, 3], (2, 2)) == mask).all())
True
"""

from __future__ import annotations

import inspect
import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError

__all__ = [
    "BACKWARD",
    "FORWARD",
    "Cell",
    "Connection",
    "Corridor",
    "EndRegion",
    "MapInfo",
    "Point",
    "RouteChoiceInfo",
    "Sequence",
    "choose_cost_scale",
    "labels_decode",
    "labels_encode",
    "rle_decode",
    "rle_encode",
    "sequence_estimate",
]

FORWARD = 1  #: entry -> exit: down the cost-to-goal
BACKWARD = -1  #: exit -> entry

Cell = tuple[int, int]
Point = tuple[float, float]


def choose_cost_scale(margin_s: float, max_units: int = 2000) -> int | float:
    """Plan units per second: the largest power of ten (<= 1000) keeping the margin <= max_units.

    Counting is a dynamic programme over the margin in units, so this caps its size while
    resolving costs far below the margin (the margin is at least max_units / 10 units).
    """
    if margin_s <= 0 or not math.isfinite(margin_s):
        return 1000
    k = math.floor(math.log10(max_units / margin_s))
    k = max(-6, min(3, k))
    return 10**k if k >= 0 else 10.0**k


def rle_encode(mask: np.ndarray) -> list[int]:
    """Run lengths of a boolean mask in row-major order, starting with a run of False."""
    flat = np.ascontiguousarray(mask, dtype=bool).ravel()
    change = np.flatnonzero(flat[1:] != flat[:-1]) + 1  # no arithmetic copy of the raster
    bounds = np.concatenate([[0], change, [flat.size]])
    runs: list[int] = np.diff(bounds).tolist()  # Python ints already
    return [0, *runs] if flat.size and flat[0] else runs


def rle_decode(runs: list[int], shape: tuple[int, int]) -> np.ndarray:
    """Inverse of :func:`rle_encode`."""
    values = np.arange(len(runs)) % 2 == 1
    flat = np.repeat(values, runs)
    if flat.size != shape[0] * shape[1]:
        raise InputError(f"region encoding has {flat.size} cells, expected {shape[0] * shape[1]}")
    return flat.reshape(shape)


def labels_encode(labels: np.ndarray) -> list[int]:
    """Run-length code of an int label raster (-1 = none), row-major: [value + 1, run, ...].

    >>> labels_encode(np.array([[-1, -1, 0], [0, 1, 1]]))
    [0, 2, 1, 2, 2, 2]
    """
    flat = np.ascontiguousarray(labels).ravel()
    if flat.size == 0:
        return []
    # comparing neighbours, not subtracting them: no int64 copy of a whole map (5x faster)
    starts = np.concatenate([[0], np.flatnonzero(flat[1:] != flat[:-1]) + 1])
    runs = np.diff(np.append(starts, flat.size))
    return np.stack([flat[starts].astype(np.int64) + 1, runs], axis=1).ravel().tolist()


def labels_decode(code: list[int], shape: tuple[int, int]) -> np.ndarray:
    """Inverse of :func:`labels_encode` (int32, -1 = none)."""
    arr = np.asarray(code, dtype=np.int64).reshape(-1, 2)
    if arr.size and ((arr[:, 1] < 0).any() or (arr[:, 0] < 0).any()):
        raise InputError("corridor cell encoding has negative values")
    if int(arr[:, 1].sum()) != shape[0] * shape[1]:
        raise InputError(
            f"corridor cell encoding has {int(arr[:, 1].sum())} cells, "
            f"expected {shape[0] * shape[1]}"
        )
    return (np.repeat(arr[:, 0], arr[:, 1]) - 1).astype(np.int32).reshape(shape)


def _short_description(schema: dict[str, Any], cls: type) -> None:
    # the plan file schema (docs/plan-schema.json) describes each part by the first paragraph
    # of its docstring: the examples below it are for people reading the code
    if cls.__doc__:
        schema["description"] = inspect.cleandoc(cls.__doc__).split("\n\n")[0]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", json_schema_extra=_short_description)


class EndRegion(_Model):
    """Where corridors meet (a crossroad), a corridor split point, the start or the goal.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> sorted(r.kind for r in plan.end_regions)[-2:]
    ['goal', 'start']
    """

    id: str
    kind: Literal["start", "goal", "crossroad", "split", "dead_end"]
    cell: Cell = Field(description="representative cell (x, y)")
    world: Point = Field(description="world position of the representative cell, metres")
    cells: list[Cell] = Field(description="the skeleton cells of the region")
    portal: Cell = Field(
        description="where the best paths cross the region: crossing costs run portal to portal"
    )
    cost_to_goal: float = Field(description="seconds, at the representative cell")
    corridors: list[str] = Field(description="ids of the corridors ending here")


class Corridor(_Model):
    """A virtual tunnel crossed from one end region to the other as one atomic action.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> c = plan.corridors[0]
    >>> c.entry in plan.end_region and c.cost > 0 and c.min_width > 0
    True
    """

    id: str = Field(description="short PDDL-safe name, e.g. c12")
    entry: str = Field(description="end region at the end with the higher cost to goal")
    exit: str = Field(description="end region at the other end")
    median: list[Cell] = Field(description="median line, cells (x, y), entry to exit")
    median_world: list[Point] = Field(description="median line, world metres")
    left: list[Point] = Field(description="left boundary (entry->exit direction), metres")
    right: list[Point] = Field(description="right boundary (entry->exit direction), metres")
    width: list[float] = Field(description="full width at each median point, metres")
    length: float = Field(description="median length, metres")
    cost: float = Field(
        description="crossing cost entry -> exit, seconds: the drop of the cost to goal between "
        "the end regions' portals plus the crossing's regret (docs/corridors.md)"
    )
    backward_cost: float = Field(description="crossing cost exit -> entry, seconds")
    regret: float = Field(
        description="seconds that the best path crossing entry -> exit loses against the best "
        "path through the entry region (0 on the optimal route)"
    )
    backward_regret: float = Field(description="the same for exit -> entry, seconds")
    median_cost: float = Field(description="travel time along the median line, seconds")
    cost_units: int = Field(description="cost entry -> exit in plan units (cost_scale per s)")
    backward_cost_units: int = Field(description="cost exit -> entry in plan units")
    cost_to_goal_entry: float
    cost_to_goal_exit: float
    directions: list[int] = Field(description="directions used by near-optimal sequences")
    min_width: float = Field(description="metres, full width")
    mean_width: float = Field(description="metres, full width")
    unknown_fraction: float = Field(description="share of the corridor's cells that are unknown")
    terrain: dict[str, float] = Field(
        default_factory=dict, description="terrain class name -> share of the corridor's cells"
    )
    redundancy: int = Field(description="number of near-optimal sequences crossing it")
    critical: bool = Field(description="crossed by every near-optimal sequence")

    @property
    def bidirectional(self) -> bool:
        return len(self.directions) == 2

    def cost_of(self, direction: int) -> float:
        """Crossing cost in ``direction`` (FORWARD = entry -> exit), seconds."""
        return self.cost if direction == FORWARD else self.backward_cost

    def units_of(self, direction: int) -> int:
        """Crossing cost in ``direction``, plan units."""
        return self.cost_units if direction == FORWARD else self.backward_cost_units

    def ends(self, direction: int) -> tuple[str, str]:
        """(from, to) end regions when crossed in ``direction``."""
        return (self.entry, self.exit) if direction == FORWARD else (self.exit, self.entry)


class Connection(_Model):
    """Two corridor crossings chained in an end region by some near-optimal sequence.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> all(k.region in plan.end_region for k in plan.connections)
    True
    """

    region: str
    from_corridor: str
    from_direction: int
    to_corridor: str
    to_direction: int
    usage: int
    turn_angle: float = Field(description="degrees between arriving and leaving directions")
    cost: float = Field(
        0.0,
        description="seconds a sequence costs more (less: negative) for chaining these two "
        "crossings than their crossing costs say (0: not measured; "
        "filterplan.corridors.connections)",
    )

    @classmethod
    def chaining(
        cls, c1: Corridor, dir1: int, c2: Corridor, dir2: int, usage: int, turn_angle: float
    ) -> Connection:
        """The connection from crossing ``c1`` in ``dir1`` to crossing ``c2`` in ``dir2``, in
        the end region where the first crossing ends.

        >>> import numpy as np
        >>> from filterplan.corridors import plan_corridors
        >>> from filterplan.maps import CostGrid
        >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf
        >>> c = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%").corridors[0]
        >>> Connection.chaining(c, 1, c, -1, usage=1, turn_angle=180.0).region == c.exit
        True
        """
        return cls(
            region=c1.ends(dir1)[1],
            from_corridor=c1.id,
            from_direction=dir1,
            to_corridor=c2.id,
            to_direction=dir2,
            usage=int(usage),
            turn_angle=turn_angle,
        )


class Sequence(_Model):
    """One near-optimal corridor sequence.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> best = plan.best()
    >>> best.places[0], best.places[-1], len(best.corridors) == len(best.directions)
    ('rstart', 'rgoal', True)
    """

    corridors: list[str]
    directions: list[int]
    places: list[str] = Field(description="end regions visited, start to goal")
    cost: float = Field(
        description="seconds: its route's cost when enumerated with the map "
        "(CorridorPlan.sequences(grid=...)), else crossing_cost plus its connections' costs"
    )
    crossing_cost: float = Field(
        description="seconds, the sum of its crossing costs (cost_units / cost_scale): what "
        "counting, enumeration and a symbolic planner add up"
    )
    cost_units: int
    travel_cost: float = Field(description="seconds, the sum of the corridors' median costs")


class MapInfo(_Model):
    name: str
    width: int
    height: int
    resolution: float
    origin: Point
    yaw: float = Field(0.0, description="radians, the map's rotation about its origin")
    crs: str | None = Field(None, description="coordinate reference system, e.g. EPSG:32632")


class RouteChoiceInfo(_Model):
    """Which holes of the region became route choices (corridors/significance.py)."""

    holes: int = Field(description="holes of the navigation region, noise included")
    kept: int = Field(description="holes that are route choices; the others lie in a corridor")
    mean_width: float = Field(description="the region's mean width (area / optimal length), m")
    threshold: float = Field(description="way-round length a hole needs to be a choice, m")


def sequence_estimate(plan: Any, pairs: list[tuple[str, int]], crossing: float) -> float:
    """A sequence's cost from the plan alone: its crossing costs (``crossing``, seconds) plus
    the costs of its connections (:mod:`filterplan.corridors.connections`; here, in the light
    parts, so that reading a plan file's sequences imports no planning stage).

    >>> import numpy as np
    >>> from filterplan import CostGrid, plan_corridors
    >>> cost = np.ones((60, 220)); cost[18:42, 50:70] = np.inf; cost[10:36, 140:160] = np.inf
    >>> plan = plan_corridors(CostGrid(cost), (3, 30), (216, 30), "30%")
    >>> round(sequence_estimate(plan, [("c2", 1), ("c3", 1)], 230.4), 1)  # two obstacles in a row
    240.3
    """
    if len(pairs) < 2:
        return crossing
    cost = plan.connection_cost
    extra = sum(cost.get((*a, *b), 0.0) for a, b in zip(pairs, pairs[1:], strict=False))
    return crossing + extra

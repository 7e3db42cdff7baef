"""The corridor plan: corridors, end regions, the topological plan and its sequences.

All costs are travel time in seconds; widths are *full* widths in metres; cells are (x, y).
Sequence costs are counted in integer *plan units* (``cost_scale`` units per second, recorded in
the plan) so that counting is exact and a symbolic planner sees exactly the same costs.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from functools import cached_property
from typing import Any, Literal

import networkx as nx
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from filterplan.corridors.enumeration import Crossing, count_sequences, iter_sequences
from filterplan.errors import InputError

__all__ = [
    "EndRegion",
    "Corridor",
    "Connection",
    "Sequence",
    "MapInfo",
    "CorridorPlan",
    "choose_cost_scale",
    "FORWARD",
    "BACKWARD",
    "rle_encode",
    "rle_decode",
    "labels_encode",
    "labels_decode",
    "RouteChoiceInfo",
    "FORMAT_VERSION",
]

#: plan file format: 3 since corridors hold their cells and route-level choices (this release)
FORMAT_VERSION = 3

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
    flat = np.asarray(mask, dtype=bool).ravel()
    change = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    runs = np.diff(bounds).tolist()
    if flat.size and flat[0]:
        runs = [0, *runs]
    return [int(r) for r in runs]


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
    flat = np.asarray(labels, dtype=np.int64).ravel() + 1
    if flat.size == 0:
        return []
    change = np.flatnonzero(np.diff(flat)) + 1
    starts = np.concatenate([[0], change])
    runs = np.diff(np.concatenate([starts, [flat.size]]))
    return np.stack([flat[starts], runs], axis=1).ravel().tolist()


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


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class EndRegion(_Model):
    """Where corridors meet (a crossroad), a corridor split point, the start or the goal."""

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
    """A virtual tunnel crossed from one end region to the other as one atomic action."""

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
    """Two corridor crossings chained in an end region by some near-optimal sequence."""

    region: str
    from_corridor: str
    from_direction: int
    to_corridor: str
    to_direction: int
    usage: int
    turn_angle: float = Field(description="degrees between arriving and leaving directions")


class Sequence(_Model):
    """One near-optimal corridor sequence."""

    corridors: list[str]
    directions: list[int]
    places: list[str] = Field(description="end regions visited, start to goal")
    cost: float = Field(description="seconds, the sum of crossing costs in plan units")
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


class CorridorPlan(_Model):
    """The set of near-optimal corridor sequences from start to goal, as a topological plan."""

    format_version: Literal[3] = Field(
        3,
        description="3: corridors hold their cells, route-level choices (plans of versions 1 "
        "and 2 must be planned again)",
    )
    map: MapInfo
    start: Cell
    goal: Cell
    start_region: str
    goal_region: str
    margin: str
    margin_s: float = Field(description="the margin in seconds")
    optimal_cost: float = Field(description="grid optimum, seconds")
    bound: float = Field(description="optimal_cost + margin: the navigation region's bound")
    cost_scale: float = Field(description="plan units per second")
    best_cost_units: int = Field(description="cheapest corridor sequence, plan units")
    sequence_bound_units: int = Field(
        description="optimum + margin in plan units (best + margin if the best sequence costs "
        "more than that): the sequences' admission bound"
    )
    num_sequences: int
    corridors: list[Corridor]
    end_regions: list[EndRegion]
    connections: list[Connection]
    region_rle: list[int] = Field(description="navigation region mask, run lengths")
    corridor_cells: list[int] = Field(
        description="which corridor each cell belongs to (index into corridors, row-major, "
        "run-length coded as [index + 1, run, ...], 0 = none)"
    )
    cuts: list[int] = Field(
        description="cross-cuts, coded like corridor_cells: a band across the middle of each "
        "corridor (index len(corridors): a corridor no sequence uses); a route of a sequence "
        "never crosses the cut of a corridor it does not use"
    )
    route_choices: RouteChoiceInfo
    options: dict[str, Any] = Field(default_factory=dict)

    # -- derived views --------------------------------------------------------------------
    _CACHED = ("corridor", "end_region", "crossings", "graph", "zones")

    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False):
        """A copy (pydantic's), without the cached views of the original."""
        new = super().model_copy(update=update, deep=deep)
        for name in self._CACHED:
            new.__dict__.pop(name, None)
        return new

    @cached_property
    def corridor(self) -> dict[str, Corridor]:
        """Corridors by id."""
        return {c.id: c for c in self.corridors}

    @cached_property
    def end_region(self) -> dict[str, EndRegion]:
        return {r.id: r for r in self.end_regions}

    @property
    def best_cost(self) -> float:
        """Cost of the cheapest corridor sequence, seconds (plan units / cost_scale)."""
        return self.best_cost_units / self.cost_scale

    @property
    def sequence_bound(self) -> float:
        return self.sequence_bound_units / self.cost_scale

    @cached_property
    def crossings(self) -> list[Crossing]:
        """Every used crossing, in a fixed order (corridor order, forward first)."""
        out = []
        for c in self.corridors:
            for d in sorted(c.directions, reverse=True):
                src, dst = c.ends(d)
                out.append(Crossing(c.id, d, src, dst, c.units_of(d)))
        return out

    def corridor_partition(self) -> np.ndarray:
        """(H, W) int32: index into ``corridors`` of the corridor each cell belongs to, -1 none.

        Cells of a corridor are the cells whose nearest skeleton cell (through the region) is
        on its median; holes that are not route choices lie inside the corridor around them.
        """
        return labels_decode(self.corridor_cells, (self.map.height, self.map.width))

    def region_mask(self) -> np.ndarray:
        """The navigation region as a boolean (H, W) array."""
        return rle_decode(self.region_rle, (self.map.height, self.map.width))

    @cached_property
    def zones(self) -> dict[str, np.ndarray]:
        """Each end region's zone, cells (k, 2) (x, y): where routes change corridor there.

        The union of the maximal discs centred on the region's cells, as the planner measured
        crossing costs with (docs/corridors.md), rebuilt from the plan alone.
        """
        from filterplan.corridors.costs import ZONE_MARGIN
        from filterplan.corridors.geometry import junction_zone
        from filterplan.corridors.skeleton import BorderDistance

        mask = self.corridor_partition() >= 0
        border = BorderDistance(mask)
        out = {}
        for r in self.end_regions:
            cells = np.asarray(r.cells, dtype=np.int64).reshape(-1, 2)
            y0, x0, m = junction_zone(cells, border(cells) + ZONE_MARGIN, mask)
            ys, xs = np.nonzero(m)
            out[r.id] = np.concatenate([np.stack([xs + x0, ys + y0], axis=1), cells])
        return out

    @cached_property
    def graph(self) -> nx.DiGraph:
        """The topological plan: nodes are corridor ends (plus ``start`` and ``goal``).

        Intra-corridor edges (kind ``intra``) cross a corridor in a used direction, weight = its
        cost; inter-corridor edges (kind ``inter``) join two corridor ends in an end region that
        some near-optimal sequence chains, weight 0. Paths alternate the two kinds.
        """
        g = nx.DiGraph(start_region=self.start_region, goal_region=self.goal_region)
        g.add_node("start", region=self.start_region, kind="start")
        g.add_node("goal", region=self.goal_region, kind="goal")
        for c in self.corridors:
            g.add_node(f"{c.id}.entry", corridor=c.id, end="entry", region=c.entry, kind="end")
            g.add_node(f"{c.id}.exit", corridor=c.id, end="exit", region=c.exit, kind="end")
            for d in c.directions:
                a, b = _end_nodes(c.id, d)
                g.add_edge(
                    a,
                    b,
                    kind="intra",
                    corridor=c.id,
                    direction=d,
                    weight=c.cost_of(d),
                    cost_units=c.units_of(d),
                )
        for k in self.connections:
            g.add_edge(
                _end_nodes(k.from_corridor, k.from_direction)[1],
                _end_nodes(k.to_corridor, k.to_direction)[0],
                kind="inter",
                region=k.region,
                weight=0.0,
                usage=k.usage,
            )
        firsts, lasts = self._first_last()
        for cid, d in sorted(firsts):
            g.add_edge(
                "start", _end_nodes(cid, d)[0], kind="inter", region=self.start_region, weight=0.0
            )
        for cid, d in sorted(lasts):
            g.add_edge(
                _end_nodes(cid, d)[1], "goal", kind="inter", region=self.goal_region, weight=0.0
            )
        return g

    def _first_last(self) -> tuple[set[tuple[str, int]], set[tuple[str, int]]]:
        firsts, lasts = set(), set()
        for c in self.corridors:
            for d in c.directions:
                src, dst = c.ends(d)
                if src == self.start_region:
                    firsts.add((c.id, d))
                if dst == self.goal_region:
                    lasts.add((c.id, d))
        return firsts, lasts

    # -- sequences --------------------------------------------------------------------------
    def sequences(self, limit: int | None = None) -> Iterator[Sequence]:
        """Near-optimal sequences, lazily, in non-decreasing cost (``limit`` caps how many)."""
        if limit is not None and limit < 0:
            raise InputError(f"limit must be >= 0, got {limit}")
        cs = self.crossings
        it = iter_sequences(cs, self.start_region, self.goal_region, self.sequence_bound_units)
        for n, (idx, units) in enumerate(it):
            if limit is not None and n >= limit:
                return
            seq = [cs[i] for i in idx]
            yield Sequence(
                corridors=[c.corridor for c in seq],
                directions=[c.direction for c in seq],
                places=[self.start_region, *[c.dst for c in seq]],
                cost=units / self.cost_scale,
                cost_units=units,
                travel_cost=float(sum(self.corridor[c.corridor].median_cost for c in seq)),
            )

    def route(
        self,
        sequence: Sequence | list[tuple[str, int]],
        grid: Any,
        *,
        start: Any = None,
    ) -> Any:
        """The best grid path that stays in a sequence's corridors (a ``GridPath``).

        ``sequence`` is a :class:`Sequence` or ``(corridor_id, direction)`` pairs (the rest of
        one, say); ``start`` a cell (default: the plan's start). The path is 8-connected, cuts
        no corner and uses only passable cells of the corridors and of their end regions'
        zones, from ``start`` to the plan's goal; NoPathError if they hold none.

        >>> plan.route(plan.best(), grid).cost  # doctest: +SKIP
        122.57
        """
        from filterplan.corridors.routes import sequence_route

        return sequence_route(self, sequence, grid, start=start)

    def update(self, blocked: Any, grid: Any) -> CorridorPlan:
        """The plan re-costed for ``blocked`` cells (bool (H, W)), its region and bound kept.

        Corridors the blockage touches are re-costed, kept while a way round remains inside
        them, dropped when cut (:mod:`filterplan.corridors.update`); ``grid`` is the map
        without the blockage. NoPathError if no sequence stays within the bound.

        >>> plan.update(blocked, grid).num_sequences  # doctest: +SKIP
        3
        """
        from filterplan.corridors.update import update_plan

        return update_plan(self, blocked, grid)

    def k_best(self, k: int) -> list[Sequence]:
        """The k cheapest near-optimal sequences (fewer if the plan has fewer)."""
        return list(self.sequences(limit=k))

    def best(self) -> Sequence | None:
        """The cheapest sequence, or None for a plan without any."""
        return next(self.sequences(limit=1), None)

    def recount(self) -> int:
        """Count the sequences again from the corridors (a consistency check)."""
        return count_sequences(
            self.crossings, self.start_region, self.goal_region, self.sequence_bound_units
        ).total

    # -- files ------------------------------------------------------------------------------
    def to_json(self, *, indent: int | None = None) -> str:
        """The plan as JSON; the same plan always gives the same bytes."""
        data = self.model_dump(mode="json")
        return json.dumps(data, indent=indent, sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str | bytes, *, source: str = "corridor plan") -> CorridorPlan:
        """Read a plan written by :meth:`to_json`; InputError naming the problem otherwise."""
        from pydantic import ValidationError

        from filterplan.planfile import check_plan

        if not isinstance(text, str | bytes | bytearray):
            raise InputError(f"a corridor plan is JSON text, got {type(text).__name__}")
        try:
            version = json.loads(text).get("format_version")
        except (ValueError, AttributeError, RecursionError):
            version = None
        if version is not None and version != FORMAT_VERSION:
            raise InputError(
                f"corridor plan format_version {version} is not supported (this filterplan "
                f"reads version {FORMAT_VERSION}, with corridor cells and route-level "
                "choices); plan it again"
            )
        try:
            plan = cls.model_validate_json(text)
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = ".".join(str(p) for p in err["loc"])
            raise InputError(f"invalid corridor plan: {loc}: {err['msg']}") from None
        return check_plan(plan, source=source)  # the parts fit together (indices, cells)

    @classmethod
    def load(cls, path: Any) -> CorridorPlan:
        """Read a plan JSON file: size, nesting and consistency checked (one-line errors).

        >>> CorridorPlan.load("plan.json").num_sequences  # doctest: +SKIP
        4
        """
        from filterplan.planfile import read_plan

        return read_plan(path)

    def save(self, path: Any) -> None:
        """Write the plan JSON atomically: a reader sees the old file or the new, never a part."""
        from filterplan.files import atomic_write

        atomic_write(path, self.to_json(indent=1) + "\n")

    def to_geojson(self, grid: Any = None, *, frame: str = "map") -> dict[str, Any]:
        """The plan as RFC 7946 GeoJSON: valid corridor polygons, medians and end regions.

        WGS84 coordinates when the map has a CRS, else local metres with a ``frame``
        property; ``grid`` (optional) cuts its obstacle cells out of the corridors as holes.
        See :mod:`filterplan.corridors.geojson`.
        """
        from filterplan.corridors.geojson import plan_to_geojson

        return plan_to_geojson(self, grid=grid, frame=frame)

    def summary(self) -> dict[str, Any]:
        """The short report of ``filterplan plan --json`` (without timing)."""
        best = self.best()
        return {
            "optimal_cost": self.optimal_cost,
            "bound": self.bound,
            "corridors": len(self.corridors),
            "end_regions": len(self.end_regions),
            "sequences": self.num_sequences,
            "best": [] if best is None else best.corridors,
            "best_cost": None if best is None else best.cost,
        }


def _end_nodes(cid: str, direction: int) -> tuple[str, str]:
    if direction == FORWARD:
        return f"{cid}.entry", f"{cid}.exit"
    return f"{cid}.exit", f"{cid}.entry"

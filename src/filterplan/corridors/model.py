"""The corridor plan: corridors, end regions, the topological plan and its sequences.

All costs are travel time in seconds; widths are *full* widths in metres; cells are (x, y).
Sequence costs are counted in integer *plan units* (``cost_scale`` units per second, recorded in
the plan) so that counting is exact and a symbolic planner sees exactly the same costs.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping
from functools import cached_property
from typing import TYPE_CHECKING, Any, Literal

import networkx as nx
import numpy as np
from pydantic import Field

if TYPE_CHECKING:
    from filterplan.corridors.homotopy import Rays

from filterplan.corridors.enumeration import Crossing, count_sequences, iter_sequences

# the parts of a plan live in parts.py so that routes, update and simplify can use them
# without importing the plan (whose methods call them): no import cycle
from filterplan.corridors.parts import (
    BACKWARD,
    FORWARD,
    Cell,
    Connection,
    Corridor,
    EndRegion,
    MapInfo,
    RouteChoiceInfo,
    Sequence,
    _Model,
    choose_cost_scale,
    labels_decode,
    labels_encode,
    rle_decode,
    rle_encode,
    sequence_estimate,
)
from filterplan.errors import InputError
from filterplan.limits import DEFAULT_MAX_CELLS
from filterplan.planfile import check_plan, read_plan_bytes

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
    "read_plan",
]

#: plan file format: 3 since corridors hold their cells and route-level choices (this release)
FORMAT_VERSION = 3


class CorridorPlan(_Model):
    """The set of near-optimal corridor sequences from start to goal, as a topological plan.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> plan.num_sequences, [s.corridors for s in plan.sequences()] == [
    ...     s.corridors for s in plan.k_best(2)]
    (2, True)
    >>> plan.best().cost <= plan.optimal_cost * 1.3
    True
    >>> type(plan).from_json(plan.to_json()) == plan   # files round-trip exactly
    True
    """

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
    cut_stubs: list[int] = Field(
        default_factory=list,
        description="the cuts' lines through other corridors' cells, coded like cuts (empty: "
        "none); a route passes one only when it uses the corridor of the cut or of the cell",
    )
    route_choices: RouteChoiceInfo
    options: dict[str, Any] = Field(default_factory=dict)

    # -- derived views --------------------------------------------------------------------
    _CACHED = (
        "corridor", "end_region", "crossings", "graph", "zones", "rays", "connection_cost"
    )  # fmt: skip

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False):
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

    @cached_property
    def connection_cost(self) -> dict[tuple[str, int, str, int], float]:
        """Each connection's cost (seconds, :mod:`filterplan.corridors.connections`) by
        (from corridor, from direction, to corridor, to direction); only those not 0."""
        return {
            (k.from_corridor, k.from_direction, k.to_corridor, k.to_direction): k.cost
            for k in self.connections
            if k.cost
        }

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
    def rays(self) -> Rays:
        """The rays of the plan's route choices (:mod:`filterplan.corridors.homotopy`): what
        tells which way round them a path goes, rebuilt from the plan alone."""
        from filterplan.corridors.homotopy import ray_maps

        return ray_maps(self)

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
    def sequences(self, limit: int | None = None, *, grid: Any = None) -> Iterator[Sequence]:
        """Near-optimal sequences, lazily, in order of their crossing costs (``limit`` caps how
        many).

        With ``grid`` (the map the plan was made on) each sequence's ``cost`` is its route's
        (:meth:`route`): what the robot drives. The order stays that of the crossing costs,
        which count exactly and which a symbolic planner adds up; the first sequence's route is
        the grid optimum. Without it, ``cost`` is the sum of its crossing costs and of its
        connections' costs (:mod:`filterplan.corridors.connections`): the estimate of its
        route's cost that the plan file alone gives.

        >>> [round(s.cost, 1) for s in plan.sequences(limit=2, grid=grid)]  # doctest: +SKIP
        [122.6, 131.0]
        """
        if limit is not None and limit < 0:
            raise InputError(f"limit must be >= 0, got {limit}")
        cs = self.crossings
        it = iter_sequences(cs, self.start_region, self.goal_region, self.sequence_bound_units)
        for n, (idx, units) in enumerate(it):
            if limit is not None and n >= limit:
                return
            seq = [cs[i] for i in idx]
            pairs = [(c.corridor, c.direction) for c in seq]
            crossing = units / self.cost_scale
            yield Sequence(
                corridors=[c.corridor for c in seq],
                directions=[c.direction for c in seq],
                places=[self.start_region, *[c.dst for c in seq]],
                cost=(
                    sequence_estimate(self, pairs, crossing)
                    if grid is None
                    else self.route(pairs, grid).cost
                ),
                crossing_cost=crossing,
                cost_units=units,
                travel_cost=float(sum(self.corridor[c.corridor].median_cost for c in seq)),
            )

    def route(
        self,
        sequence: Sequence | list[tuple[str, int]],
        grid: Any,
        *,
        start: Any = None,
        by: Literal["best", "cuts", "homotopy"] = "best",
    ) -> Any:
        """The best grid path that stays in a sequence's corridors (a ``GridPath``).

        ``sequence`` is a :class:`Sequence` or ``(corridor_id, direction)`` pairs (the rest of
        one, say); ``start`` a cell (default: the plan's start). The path is 8-connected, cuts
        no corner and uses only passable cells of the corridors and of their end regions'
        zones, from ``start`` to the plan's goal; NoPathError if they hold none. ``by``: what
        "stays in" means — ``"cuts"`` (never across the cross-cut of a corridor the sequence
        does not use), ``"homotopy"`` (round the route choices as the sequence's chain of
        medians goes, anywhere in the region) or ``"best"`` (the default: the cheaper of the
        two, since each misreads the optimum in places where the other does not;
        docs/corridors.md).

        >>> plan.route(plan.best(), grid).cost  # doctest: +SKIP
        122.57
        """
        from filterplan.corridors.routes import sequence_route

        return sequence_route(self, sequence, grid, start=start, by=by)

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

    def k_best(self, k: int, *, grid: Any = None) -> list[Sequence]:
        """The first k near-optimal sequences (fewer if the plan has fewer); ``grid`` as in
        :meth:`sequences`."""
        return list(self.sequences(limit=k, grid=grid))

    def best(self, *, grid: Any = None) -> Sequence | None:
        """The cheapest sequence (its route is the grid optimum), or None for a plan without
        any; ``grid`` as in :meth:`sequences`."""
        return next(self.sequences(limit=1, grid=grid), None)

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
    def load(cls, path: str | os.PathLike[str]) -> CorridorPlan:
        """Read a plan JSON file: size, nesting and consistency checked (one-line errors).

        >>> CorridorPlan.load("plan.json").num_sequences  # doctest: +SKIP
        4
        """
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


def read_plan(path: str | os.PathLike[str], *, max_cells: int = DEFAULT_MAX_CELLS) -> CorridorPlan:
    """Read and check a corridor plan JSON file; InputError (one line) if it is not usable.

    Size, memory and nesting are capped before parsing (:mod:`filterplan.planfile`), the
    parsed plan checked for consistency (every error names the file and the field).

    4

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 20), "30%")
    >>> import tempfile, pathlib
    >>> from filterplan.corridors import read_plan
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plan.save(pathlib.Path(d) / "plan.json")
    ...     read_plan(pathlib.Path(d) / "plan.json") == plan
    True
    """
    from pathlib import Path

    p = Path(path)
    data = read_plan_bytes(p)
    try:
        plan = CorridorPlan.from_json(data, source=p.name)  # consistency checked there
    except InputError as e:
        msg = str(e)
        raise InputError(msg if msg.startswith(f"{p.name}:") else f"{p.name}: {msg}") from None
    except (RecursionError, MemoryError, TypeError, ValueError) as e:
        raise InputError(f"{p.name}: cannot read corridor plan ({type(e).__name__})") from None
    if max_cells != DEFAULT_MAX_CELLS:
        check_plan(plan, source=p.name, max_cells=max_cells)
    return plan

"""`plan_corridors`: from a cost grid to a route-level corridor plan, stage by stage.

region (two bounded navigation functions) -> route choices (holes that are not choices filled)
-> skeleton -> corridors (medians repaired, split where the cost to goal is not monotonic, very
short ones contracted) -> junction zones and directional crossing costs -> exact count of the
near-optimal sequences -> pruning and merges -> the plan model (docs/corridors.md).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from filterplan.corridors.assemble import assemble, trivial_plan
from filterplan.corridors.connections import Kept, connection_costs
from filterplan.corridors.costs import crossing_costs, crossing_regrets, path_trees
from filterplan.corridors.cuts import bridges, cut_maps
from filterplan.corridors.enumeration import paused_gc
from filterplan.corridors.geometry import repair_median
from filterplan.corridors.model import CorridorPlan, choose_cost_scale
from filterplan.corridors.optimum import optimum_first
from filterplan.corridors.partition import nearest_skeleton, voronoi_partition
from filterplan.corridors.region import NavigationRegion, plan_region
from filterplan.corridors.significance import DEFAULT_SIGNIFICANCE, path_length, route_choices
from filterplan.corridors.simplify import contract_short, count, merge_to_fixed_point, prune
from filterplan.corridors.skeleton import (
    SkeletonDistance,
    attach_to_skeleton,
    medial_skeleton,
    skeleton_graph,
)
from filterplan.corridors.topology import (
    Topology,
    corridor_topology,
    joined,
    monotonic_tolerance,
    numbered,
)
from filterplan.errors import InputError
from filterplan.limits import check_plan_range
from filterplan.maps.grid import CostGrid

__all__ = ["PlanOptions", "PlanningResult", "plan_corridors", "plan_corridors_full", "warm_up"]

Cell = tuple[int, int]


class PlanOptions(BaseModel):
    """The planner's options (defaults hold on every kind of map: no tuning per map).

    >>> PlanOptions().significance
    0.3333333333333333
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    significance: float = Field(
        DEFAULT_SIGNIFICANCE,
        ge=0,
        allow_inf_nan=False,
        description="a hole is a route choice when a way round it is at least this share of "
        "the region's mean width (0: every hole, the fine plan)",
    )
    min_hole_area: int = Field(13, ge=0, description="holes smaller than this (cells) are noise")
    monotonic_tolerance: float | None = Field(
        None, ge=0, allow_inf_nan=False, description="seconds; default 1.5 cells of travel"
    )
    simplify: bool = Field(True, description="contract very short corridors, merge to a fixpoint")
    cost_scale: float | None = Field(
        None, gt=0, allow_inf_nan=False, description="plan units per second (default: chosen)"
    )


@dataclass
class PlanningResult:
    """A plan with the intermediate arrays, for figures and analyses.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors_full
    >>> from filterplan.maps import CostGrid
    >>> cost = np.ones((40, 60))
    >>> cost[12:28, 25:35] = np.inf                  # a block: one way north, one south
    >>> grid = CostGrid(cost)
    >>> res = plan_corridors_full(grid, (2, 20), (57, 20), "30%")
    >>> res.plan.num_sequences, res.corridor_of_cell.shape, bool(res.region.mask[20, 2])
    (2, (40, 60), True)
    """

    plan: CorridorPlan
    region: NavigationRegion
    skeleton: np.ndarray
    corridor_of_cell: np.ndarray  # int (H, W): index into plan.corridors, -1 outside


def plan_corridors(
    grid: CostGrid,
    start: Cell,
    goal: Cell,
    margin: str | float = "10%",
    *,
    significance: float = DEFAULT_SIGNIFICANCE,
    min_hole_area: int = 13,
    monotonic_tolerance: float | None = None,
    simplify: bool = True,
    cost_scale: float | None = None,
) -> CorridorPlan:
    """The corridor plan of every near-optimal path from ``start`` to ``goal`` (cells (x, y)).

    ``margin``: seconds (``25.0``), a share of the optimum (``"10%"``) or ``"2sigma"``. The
    options are those of :class:`PlanOptions`.

    >>> grid = CostGrid(np.ones((30, 60)))
    >>> plan_corridors(grid, (2, 15), (57, 15)).num_sequences
    1
    """
    return plan_corridors_full(
        grid,
        start,
        goal,
        margin,
        significance=significance,
        min_hole_area=min_hole_area,
        monotonic_tolerance=monotonic_tolerance,
        simplify=simplify,
        cost_scale=cost_scale,
    ).plan


def plan_corridors_full(
    grid: CostGrid,
    start: Cell,
    goal: Cell,
    margin: str | float = "10%",
    *,
    significance: float = DEFAULT_SIGNIFICANCE,
    min_hole_area: int = 13,
    monotonic_tolerance: float | None = None,
    simplify: bool = True,
    cost_scale: float | None = None,
) -> PlanningResult:
    """:func:`plan_corridors`, also returning the region, skeleton and cell partition.

    >>> res = plan_corridors_full(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> int(res.corridor_of_cell.max())
    0
    """
    from pydantic import ValidationError

    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    options = {
        "significance": significance,
        "min_hole_area": min_hole_area,
        "monotonic_tolerance": monotonic_tolerance,
        "simplify": simplify,
        "cost_scale": cost_scale,
    }
    try:
        opts = PlanOptions.model_validate(options)  # checked: one-line errors naming the option
    except ValidationError as exc:
        err = exc.errors()[0]
        name = ".".join(str(p) for p in err["loc"]) or "options"
        raise InputError(f"option {name}: {err['msg']}") from None
    with paused_gc():
        s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
        return _plan(grid, s, g, margin, opts)


def _plan(grid: CostGrid, start: Cell, goal: Cell, margin, opts: PlanOptions) -> PlanningResult:
    """The pipeline, stage by stage (each stage's module says how it works)."""
    from filterplan.navigation import extract_path

    reg = plan_region(grid, start, goal, margin)
    check_plan_range(reg.optimal, reg.margin_s)  # what integer plan units can represent
    scale = opts.cost_scale if opts.cost_scale is not None else choose_cost_scale(reg.margin_s)
    options = opts.model_dump()
    if start == goal:
        plan = trivial_plan(grid, reg, start, scale, options)
        empty = np.full(grid.shape, -1, dtype=np.int32)
        return PlanningResult(plan, reg, np.zeros(grid.shape, bool), empty)
    h = reg.to_goal
    path = np.asarray(extract_path(grid, h, start).cells, dtype=np.int64)[::-1]
    usable = reg.mask & grid.passable & np.isfinite(h) & np.isfinite(reg.from_start)
    # what the crossing costs need of the region alone, and the partition of the region among
    # skeleton cells, are computed (compiled, without the GIL) while the corridors are built
    pool = ThreadPoolExecutor(max_workers=1)
    bound = reg.optimal + reg.margin_s
    trees_job = pool.submit(path_trees, grid, reg.from_start, h, bound)

    choices = route_choices(
        reg.mask, path_length(path), significance=opts.significance,
        min_hole_area=opts.min_hole_area,
    )  # fmt: skip
    skel, border = medial_skeleton(choices.mask)
    skel = attach_to_skeleton(skel, grid, usable, [start, goal], path)
    near_job = pool.submit(nearest_skeleton, skel, choices.mask)
    pool.shutdown(wait=False)
    dist = SkeletonDistance(border, skel)
    sg = skeleton_graph(skel, dist, [start, goal])

    tol = monotonic_tolerance(grid, usable, opts.monotonic_tolerance)
    topo = joined(corridor_topology(sg, grid, usable, h, start, goal, tol), grid, path)
    if opts.simplify:
        topo = contract_short(topo, dist)
    topo = numbered(topo)
    near = near_job.result()
    medians = [c.cells for c in topo.corridors]
    part = voronoi_partition(near, medians, choices.mask, skel)
    ends = [(c.a, c.b) for c in topo.corridors]
    cuts = cut_maps(medians, skel, border, part, bridges(ends), _anchors(topo, start, goal))
    kept = Kept({}, part, cuts.own)  # what the connection costs can reuse
    regrets = crossing_regrets(
        grid, usable, part, cuts.own, topo, reg.from_start, h, reg.optimal, reg.margin_s,
        trees_job.result(), kept.throughs,
    )  # fmt: skip
    portals = np.array([r.rep for r in topo.regions], dtype=np.int64).reshape(-1, 2)
    margin_units = int(math.floor(reg.margin_s * scale + 1e-9))
    costs, pot = crossing_costs(topo, regrets, portals, h, scale, margin_units)

    counted = count(topo, costs, margin_units, int(pot[topo.start]))
    counted = merge_to_fixed_point(counted, h, grid, usable) if opts.simplify else prune(counted)
    plan, partition = assemble(
        grid, reg, start, goal, counted, portals, skel, near, dist, choices, cuts, scale, options
    )
    mended = optimum_first(plan, grid, _start_to_goal(path, start), h)
    if mended is not plan:
        plan, partition = mended, mended.corridor_partition()
    plan = connection_costs(plan, grid, usable, reg.from_start, h, trees_job.result(), kept)
    return PlanningResult(plan=plan, region=reg, skeleton=skel, corridor_of_cell=partition)


def _start_to_goal(path: np.ndarray, start: Cell) -> np.ndarray:
    """The optimal path's cells from the start on."""
    return path if tuple(path[0]) == tuple(start) else path[::-1]


def _anchors(topo: Topology, start: Cell, goal: Cell) -> dict[int, list[tuple[Cell, bool]]]:
    """Per corridor at the start's or the goal's region: that cell, and whether it is at the
    corridor's first end (a); its cross-cut must leave the cell on that end's side."""
    cells = {topo.start: start, topo.goal: goal}
    out: dict[int, list[tuple[Cell, bool]]] = {}
    for k, c in enumerate(topo.corridors):
        for r, at_a in ((c.a, True), (c.b, False)):
            if r in cells:
                out.setdefault(k, []).append((cells[r], at_a))
    return out


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel a plan uses, on a small map.

    The first plan in a fresh installation otherwise spends some 20 s compiling; ``make``
    runs this once at installation so that users never wait for it.

    >>> warm_up()
    """
    from filterplan.navigation import warm_up as warm_navigation

    warm_navigation()
    cost = np.ones((40, 60))
    cost[8:16, 20:40] = np.inf
    cost[24:32, 10:25] = np.inf
    cost[24:32, 35:50] = np.inf
    plan = plan_corridors(CostGrid(cost), (2, 20), (57, 20), "30%", significance=0)
    best = plan.best()
    assert best is not None
    plan.route(best, CostGrid(cost))
    plan.route(best, CostGrid(cost), by="homotopy")
    assert plan.zones  # junction discs, for executors
    # a median repair's detour round a rock (the plan above needs none)
    median = np.array([[x, 12] for x in range(15, 45)], dtype=np.int64)
    assert repair_median(CostGrid(cost), np.isfinite(cost), median) is not None

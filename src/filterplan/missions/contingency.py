"""Contingency plans by determinisation (paper, section 4.1): postulate a failure, plan around it.

The nominal branch is a corridor sequence (the plan's best, or a task plan's). For every
uncertain region it crosses, the region is *assumed blocked*: the rover finds out when it
reaches the entry of the first corridor of the nominal branch that meets the region, and from
there takes the cheapest continuation of the corridor plan that avoids every corridor meeting
that region; when the plan has none, corridors are planned again on the grid with the region's
cells made obstacles. One failure per branch: an alternative's own uncertain regions are taken
as free (the plan manager re-applies this when the situation changes).
"""

from __future__ import annotations

import heapq
import json
import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from filterplan.corridors.model import CorridorPlan, Sequence
from filterplan.errors import InputError, NoPathError

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.corridors.plan import PlanningResult
    from filterplan.missions.scenario import Scenario
    from filterplan.missions.survey import TaskPlan

__all__ = ["Branch", "ContingencyPlan", "contingency_plan"]

Cell = tuple[int, int]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Branch(_Model):
    """One way to the goal: the nominal one, or the one taken when a region turns out blocked.

    For an alternative, the rover drives ``prefix`` (nominal corridors), detects the blockage at
    ``detected_at`` (entry of ``detected_corridor``) and continues with ``corridors`` (ids of the
    corridor plan, ``source == "plan"``) or with the best sequence of ``replan``, a new corridor
    plan from ``detected_at`` on the grid with the region blocked (``source == "replan"``; its
    corridor ids are that plan's). ``source == "none"``: the goal cannot be reached any more.
    """

    kind: Literal["nominal", "alternative"]
    source: Literal["nominal", "plan", "replan", "none"]
    region: str | None = Field(default=None, description="the region assumed blocked")
    p_blocked: float | None = None
    probability: float = Field(description="of this branch being the one driven")
    detected_at: str | None = Field(default=None, description="end region of detection")
    detected_corridor: str | None = None
    detected_cell: Cell | None = None
    blocked_corridors: list[str] = Field(default_factory=list)
    prefix: list[str] = Field(default_factory=list, description="nominal corridors driven first")
    prefix_directions: list[int] = Field(default_factory=list)
    prefix_cost: float = Field(default=0.0, description="seconds")
    corridors: list[str] = Field(description="corridors after the detection point (all, nominal)")
    directions: list[int]
    alternative_cost: float | None = Field(description="seconds from the detection point")
    cost: float | None = Field(description="seconds: prefix_cost + alternative_cost")
    path: list[Cell] | None = Field(default=None, description="replan: optimal grid path")
    path_cost: float | None = Field(default=None, description="replan: its cost, seconds")
    replan: CorridorPlan | None = None


class ContingencyPlan(_Model):
    """The nominal branch and one alternative per uncertain region it crosses."""

    scenario: str
    nominal: Branch
    alternatives: list[Branch] = Field(description="in order of detection along the nominal")
    expected_cost: float | None = Field(
        description="seconds, under p_blocked; None if some failure leaves no way to the goal"
    )

    def alternative(self, region: str) -> Branch:
        """The branch taken when ``region`` is blocked."""
        for b in self.alternatives:
            if b.region == region:
                return b
        raise KeyError(region)

    def to_json(self, *, indent: int | None = None) -> str:
        """The contingency plan as JSON (deterministic)."""
        return json.dumps(self.model_dump(mode="json"), indent=indent, sort_keys=True)


def _best_continuation(
    plan: CorridorPlan, source: str, blocked: set[str]
) -> tuple[list[str], list[int], float] | None:
    """Cheapest crossings of the plan from ``source`` to the goal avoiding ``blocked``."""
    out: dict[str, list[tuple[str, int, str, float]]] = {}
    for c in plan.corridors:
        if c.id in blocked:
            continue
        for d in c.directions:
            src, dst = c.ends(d)
            out.setdefault(src, []).append((c.id, d, dst, c.cost_of(d)))
    dist = {source: 0.0}
    back: dict[str, tuple[str, str, int]] = {}
    heap = [(0.0, source)]
    while heap:
        d0, p = heapq.heappop(heap)
        if d0 > dist.get(p, math.inf):
            continue
        if p == plan.goal_region:
            break
        for cid, d, q, w in out.get(p, []):
            nd = d0 + w
            if nd < dist.get(q, math.inf) - 1e-12:
                dist[q] = nd
                back[q] = (p, cid, d)
                heapq.heappush(heap, (nd, q))
    if plan.goal_region not in dist:
        return None
    cids, dirs = [], []
    p = plan.goal_region
    while p != source:
        prev, cid, d = back[p]
        cids.append(cid)
        dirs.append(d)
        p = prev
    return cids[::-1], dirs[::-1], dist[plan.goal_region]


def _nominal(plan: CorridorPlan, nominal: Any) -> tuple[list[str], list[int]]:
    from filterplan.missions.survey import TaskPlan

    if nominal is None:
        best = plan.best()
        if best is None:
            raise NoPathError("the corridor plan has no sequence to the goal")
        return list(best.corridors), list(best.directions)
    if isinstance(nominal, Sequence | TaskPlan):
        cids, dirs = list(nominal.corridors), list(nominal.directions)
    else:
        raise InputError(f"nominal must be a Sequence or a TaskPlan, got {type(nominal).__name__}")
    place = plan.start_region
    for cid, d in zip(cids, dirs, strict=True):
        c = plan.corridor.get(cid)
        if c is None or d not in c.directions or c.ends(d)[0] != place:
            raise InputError(f"nominal: crossing {cid} ({d:+d}) does not continue from {place}")
        place = c.ends(d)[1]
    if place != plan.goal_region:
        raise InputError(f"nominal: the sequence ends at {place}, not at the goal")
    return cids, dirs


def _replan(
    scenario: Scenario, plan: CorridorPlan, region_mask: np.ndarray, cell: Cell
) -> tuple[CorridorPlan, Sequence, list[Cell], float] | None:
    from filterplan.corridors.plan import plan_corridors
    from filterplan.navigation import shortest_path

    grid = scenario.load_grid()
    # the rover stands at the detection cell and sees as far as its sensing range, so the
    # cells it already sees are not part of the blocked area
    h, w = grid.shape
    ys, xs = np.mgrid[0:h, 0:w]
    near = (xs - cell[0]) ** 2 + (ys - cell[1]) ** 2 <= (
        scenario.rover.sensing_range / grid.resolution
    ) ** 2
    cost = grid.cost.copy()
    cost[region_mask & ~near] = np.inf
    blocked = grid.copy(cost=cost)
    try:
        new = plan_corridors(blocked, cell, plan.goal, scenario.margin)
        path = shortest_path(blocked, cell, plan.goal)
    except NoPathError:
        return None
    best = new.best()
    if best is None:  # pragma: no cover - a reachable goal always has a sequence
        return None
    return new, best, [(int(x), int(y)) for x, y in path.cells], float(path.cost)


def contingency_plan(
    scenario: Scenario,
    plan: CorridorPlan | PlanningResult,
    *,
    nominal: Sequence | TaskPlan | None = None,
) -> ContingencyPlan:
    """Nominal branch plus, per uncertain region on it, the branch taken if it is blocked.

    ``plan`` is the scenario's corridor plan (a PlanningResult gives the exact cell partition);
    ``nominal`` defaults to the plan's best sequence.
    """
    from filterplan.corridors.plan import PlanningResult
    from filterplan.missions.scenario import uncertain_corridors

    cplan = plan.plan if isinstance(plan, PlanningResult) else plan
    if not isinstance(cplan, CorridorPlan):
        raise InputError(
            f"plan must be a CorridorPlan or a PlanningResult, got {type(plan).__name__}"
        )
    cids, dirs = _nominal(cplan, nominal)
    corridor_cost = [cplan.corridor[c].cost_of(d) for c, d in zip(cids, dirs, strict=True)]
    nominal_cost = float(sum(corridor_cost))
    uncertain = uncertain_corridors(scenario, plan)

    # regions in the order the rover meets them along the nominal branch
    first: list[tuple[int, str]] = []
    for region in scenario.uncertain:
        hits = [k for k, c in enumerate(cids) if c in uncertain[region.name]]
        if hits:
            first.append((hits[0], region.name))
    first.sort()

    alternatives: list[Branch] = []
    p_free = 1.0
    expected = 0.0
    for k, name in first:
        region = scenario.region[name]
        prob = p_free * region.p_blocked
        p_free *= 1.0 - region.p_blocked
        crossing = cplan.corridor[cids[k]]
        place = crossing.ends(dirs[k])[0]
        cell = cplan.end_region[place].cell
        prefix_cost = float(sum(corridor_cost[:k]))
        blocked = set(uncertain[name])
        common: dict[str, Any] = dict(
            kind="alternative",
            region=name,
            p_blocked=region.p_blocked,
            probability=prob,
            detected_at=place,
            detected_corridor=cids[k],
            detected_cell=cell,
            blocked_corridors=sorted(blocked, key=lambda s: (len(s), s)),
            prefix=cids[:k],
            prefix_directions=dirs[:k],
            prefix_cost=prefix_cost,
        )
        found = _best_continuation(cplan, place, blocked)
        if found is not None:
            alt, alt_dirs, alt_cost = found
            branch = Branch(
                **common,
                source="plan",
                corridors=alt,
                directions=alt_dirs,
                alternative_cost=alt_cost,
                cost=prefix_cost + alt_cost,
            )
        else:
            re = _replan(scenario, cplan, region.mask((cplan.map.height, cplan.map.width)), cell)
            if re is None:
                branch = Branch(
                    **common,
                    source="none",
                    corridors=[],
                    directions=[],
                    alternative_cost=None,
                    cost=None,
                )
            else:
                new, best, path, path_cost = re
                branch = Branch(
                    **common,
                    source="replan",
                    corridors=list(best.corridors),
                    directions=list(best.directions),
                    alternative_cost=best.cost,
                    cost=prefix_cost + best.cost,
                    path=path,
                    path_cost=path_cost,
                    replan=new,
                )
        alternatives.append(branch)
        if branch.cost is None:
            if prob > 0:
                expected = math.inf
        else:
            expected += prob * branch.cost
    nominal_branch = Branch(
        kind="nominal",
        source="nominal",
        probability=p_free,
        corridors=cids,
        directions=dirs,
        alternative_cost=nominal_cost,
        cost=nominal_cost,
    )
    expected += p_free * nominal_cost
    return ContingencyPlan(
        scenario=scenario.name,
        nominal=nominal_branch,
        alternatives=alternatives,
        expected_cost=expected if math.isfinite(expected) else None,
    )

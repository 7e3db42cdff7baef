"""A plan counted again with new crossing costs, its topology kept.

The update operator (:mod:`filterplan.corridors.update`) re-costs a plan for a blockage and the
optimum's mending (:mod:`filterplan.corridors.optimum`) re-costs it where a cut misread the
optimum; both then count the sequences again within a bound, drop what no sequence uses and
number the corridors afresh, here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from filterplan.corridors.simplify import Counted, directions, prune
from filterplan.corridors.topology import CorridorDraft, RegionDraft, Topology
from filterplan.errors import NoPathError

if TYPE_CHECKING:
    from filterplan.corridors.model import Corridor, CorridorPlan

__all__ = ["plan_topology", "recounted"]


def plan_topology(plan: CorridorPlan) -> tuple[Topology, dict[str, int]]:
    """The plan's end regions and corridors as drafts (region index by id)."""
    ids = {r.id: n for n, r in enumerate(plan.end_regions)}
    regions = [
        RegionDraft(
            np.asarray(r.cells, dtype=np.int64).reshape(-1, 2), r.kind, (r.cell[0], r.cell[1])
        )
        for r in plan.end_regions
    ]
    corrs = [
        CorridorDraft(
            ids[c.entry],
            ids[c.exit],
            np.asarray(c.median, dtype=np.int64).reshape(-1, 2),
            c.median_cost,
            c.length,
            (k,),
        )
        for k, c in enumerate(plan.corridors)
    ]
    return Topology(regions, corrs, ids[plan.start_region], ids[plan.goal_region]), ids


def recounted(
    plan, topo, costs, h, optimal, bound_units: int | None = None, released: Iterable[int] = ()
) -> CorridorPlan:
    """The plan with new crossing costs: counted within ``bound_units`` (default the plan's
    own bound), what no sequence uses dropped, corridors renamed c1..cN in their order.

    A dropped corridor's cut still blocks every route (a sequence must not pass through a
    corridor it does not use). The cuts of ``released`` corridors (indices) are lifted: a
    blockage cuts them (no route passes through them anyway: routes may use what is left of
    their cells) or they are on no cycle any more (kept, with no cut to cross)."""
    from filterplan.corridors.enumeration import count_sequences, min_cost_to
    from filterplan.corridors.simplify import _crossings

    bound = plan.sequence_bound_units if bound_units is None else int(bound_units)
    cs = _crossings(costs, topo.corridors)
    s, t = f"R{topo.start}", f"R{topo.goal}"
    best = min_cost_to(cs, t).get(s)
    if best is None or best > bound:
        raise NoPathError("after the blockage no corridor sequence stays within the plan's bound")
    counts = count_sequences(cs, s, t, bound)
    # a least-cost sequence within the bound exists (best above), so the count found one
    assert counts.best_cost is not None
    counted = prune(Counted(topo, costs, counts, int(counts.best_cost), bound))
    kept = [c.pieces[0] for c in counted.topo.corridors]
    out = _rewritten(plan, counted, kept, h, optimal, sorted(set(released)))
    return (
        out
        if bound == plan.sequence_bound_units
        else out.model_copy(update={"sequence_bound_units": bound})
    )


def _rewritten(
    plan, counted: Counted, kept: list[int], h, optimal, lifted: list[int]
) -> CorridorPlan:
    from filterplan.corridors.parts import Connection, labels_decode, labels_encode

    scale = plan.cost_scale
    total = counted.counts.total
    assert counted.counts.best_cost is not None  # recounted's count found a sequence
    old = plan.corridors

    def hv(cell) -> float:
        v = float(h[cell[1], cell[0]])
        return v if math.isfinite(v) else float(plan.bound)

    corridors: list[Corridor] = []
    for n, k in enumerate(kept):
        c, w = old[k], counted.costs[n]
        use = counted.counts.crossing_usage[2 * n] + counted.counts.crossing_usage[2 * n + 1]
        corridors.append(
            c.model_copy(
                update={
                    "id": f"c{n + 1}",
                    "cost": w.units / scale,
                    "backward_cost": w.units_back / scale,
                    "regret": float(w.regret),
                    "backward_regret": float(w.regret_back),
                    "cost_units": int(w.units),
                    "backward_cost_units": int(w.units_back),
                    "cost_to_goal_entry": hv(c.median[0]),
                    "cost_to_goal_exit": hv(c.median[-1]),
                    "directions": sorted(directions(counted.counts, n), reverse=True),
                    "redundancy": int(use),
                    "critical": bool(total and use == total),
                }
            )
        )
    rename = {old[k].id: corridors[n].id for n, k in enumerate(kept)}
    conns = []
    for (i1, i2), u in sorted(counted.counts.connection_usage.items()):
        (k1, d1), (k2, d2) = divmod(i1, 2), divmod(i2, 2)
        c1, c2 = corridors[k1], corridors[k2]
        dir1, dir2 = (1 if d1 == 0 else -1), (1 if d2 == 0 else -1)
        turn = next(
            (
                x.turn_angle
                for x in plan.connections
                if rename.get(x.from_corridor) == c1.id and rename.get(x.to_corridor) == c2.id
            ),
            0.0,
        )
        conns.append(Connection.chaining(c1, dir1, c2, dir2, usage=u, turn_angle=turn))
    used = {r for c in corridors for r in (c.entry, c.exit)} | {plan.start_region, plan.goal_region}
    regions = [
        r.model_copy(
            update={
                "corridors": sorted(
                    (c.id for c in corridors if r.id in (c.entry, c.exit)), key=lambda x: int(x[1:])
                ),
                "cost_to_goal": hv(r.cell),
            }
        )
        for r in plan.end_regions
        if r.id in used
    ]
    shape = (plan.map.height, plan.map.width)
    lut = np.full(len(old) + 2, len(corridors), dtype=np.int32)  # dropped: its cut blocks
    lut[-1] = -1
    lut[kept] = np.arange(len(kept), dtype=np.int32)
    lut[lifted] = -1  # a cut that separates nothing any more
    part_lut = np.full(len(old) + 1, -1, dtype=np.int32)
    part_lut[kept] = np.arange(len(kept), dtype=np.int32)
    return plan.model_copy(
        update={
            "optimal_cost": optimal,
            "margin_s": max(plan.bound - optimal, 0.0),
            "best_cost_units": int(counted.counts.best_cost),
            "num_sequences": int(total),
            "corridors": corridors,
            "end_regions": regions,
            "connections": sorted(conns, key=lambda k: (k.region, k.from_corridor, k.to_corridor)),
            "corridor_cells": labels_encode(part_lut[plan.corridor_partition()]),
            "cuts": labels_encode(lut[labels_decode(plan.cuts, shape)]),
            "cut_stubs": labels_encode(lut[labels_decode(plan.cut_stubs, shape)])
            if plan.cut_stubs
            else [],
        }
    )

"""Simplification of the corridor topology, and the count that decides what stays.

- *Contraction*: a corridor no longer than the junction disc of either end is part of one
  crossroads the skeleton drew as two nodes; its ends become one end region.
- *Counting* (:mod:`filterplan.corridors.enumeration`) gives, for every crossing, how many
  near-optimal sequences use it; everything no sequence uses is *pruned*.
- *Merging*, to a fixed point: an end region joining exactly two corridors is merged away (costs
  add per direction, so routes and costs are unchanged) unless it is an extremum of the cost to
  goal. Counts carry over, so nothing is counted twice.

Every function returns new drafts; none changes its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from filterplan.corridors.costs import ZONE_MARGIN, CrossingCost
from filterplan.corridors.enumeration import Crossing, SequenceCounts, count_sequences, min_cost_to
from filterplan.corridors.geometry import repair_median
from filterplan.corridors.parts import BACKWARD, FORWARD
from filterplan.corridors.skeleton import SkeletonDistance
from filterplan.corridors.topology import CorridorDraft, RegionDraft, Topology
from filterplan.errors import FilterplanError
from filterplan.maps.grid import CostGrid

__all__ = ["Counted", "contract_short", "count", "prune", "merge_to_fixed_point", "directions"]


@dataclass(frozen=True)
class Counted:
    """A topology with its crossing costs and the count of its near-optimal sequences."""

    topo: Topology
    costs: list[CrossingCost]
    counts: SequenceCounts
    best_units: int
    bound_units: int


def directions(counts: SequenceCounts, k: int) -> list[int]:
    """The directions of corridor k (a -> b = FORWARD) that some sequence uses."""
    use = counts.crossing_usage
    return [d for j, d in ((2 * k, FORWARD), (2 * k + 1, BACKWARD)) if use[j]]


def contract_short(topo: Topology, dist: SkeletonDistance) -> Topology:
    """Contract corridors no longer than the junction disc of either end is wide.

    Such a corridor is part of one crossroads (two close junctions, a stub between a junction
    and a split point): a route through it is the same passage as a route that ignores it, and
    counting it would make zig-zags through it separate sequences. Shortest first; a merged
    region never grows wider than its widest disc, so chains of junctions do not fuse; start
    and goal are never joined; corridors that would start and end in one region are dropped.
    """
    regions, corrs, si, gi = topo.regions, topo.corridors, topo.start, topo.goal
    parent = list(range(len(regions)))

    def root(r: int) -> int:
        while parent[r] != r:
            parent[r] = parent[parent[r]]
            r = parent[r]
        return r

    radius = [float(np.max(dist(reg.cells.reshape(-1, 2)), initial=0.0)) for reg in regions]
    cells_of = {r: reg.cells.reshape(-1, 2) for r, reg in enumerate(regions)}
    rad_of = dict(enumerate(radius))
    gone: set[int] = set()
    changed: set[int] = set()
    for k in sorted(range(len(corrs)), key=lambda k: (len(corrs[k].cells), k)):
        c = corrs[k]
        if len(c.cells) - 1 > radius[c.a] + radius[c.b] + 2.0 * ZONE_MARGIN:
            continue
        ra, rb = root(c.a), root(c.b)
        if ra == rb or {ra, rb} == {root(si), root(gi)}:
            continue
        merged = np.concatenate([cells_of[ra], cells_of[rb], c.cells])
        r = max(rad_of[ra], rad_of[rb])
        if np.ptp(merged, axis=0).max() > 2.0 * r + 4.0:
            continue
        if rb in (si, gi):  # the start and goal regions stay the roots of their groups
            ra, rb = rb, ra
        parent[rb] = ra
        cells_of[ra], rad_of[ra] = merged, r
        gone.add(k)
        changed.add(ra)
    if not gone:
        return topo
    new_regions = list(regions)
    for r0 in sorted(changed):
        if root(r0) != r0:
            continue
        cells = np.unique(cells_of[r0], axis=0)
        reg = regions[r0]
        if reg.kind in ("start", "goal"):
            new_regions[r0] = RegionDraft(cells, reg.kind, reg.rep)
        else:
            rep = tuple(cells[int(np.argmax(dist(cells)))].tolist())
            new_regions[r0] = RegionDraft(cells, "crossroad", rep)
    out = []
    for k, c in enumerate(corrs):
        a, b = root(c.a), root(c.b)
        if k not in gone and a != b:
            out.append(CorridorDraft(a, b, c.cells, c.median_cost, c.length, c.pieces))
    return Topology(new_regions, out, si, gi)


def _crossings(costs: list[CrossingCost], corrs: list[CorridorDraft]) -> list[Crossing]:
    out = []
    for k, (c, w) in enumerate(zip(corrs, costs, strict=True)):
        out.append(Crossing(str(k), FORWARD, f"R{c.a}", f"R{c.b}", w.units))
        out.append(Crossing(str(k), BACKWARD, f"R{c.b}", f"R{c.a}", w.units_back))
    return out


def count(
    topo: Topology,
    costs: list[CrossingCost],
    margin_units: int,
    optimum_units: int,
) -> Counted:
    """Count the sequences within optimum + margin (plan units).

    Sequence costs are >= the optimum by construction (telescoping potentials + regrets >= 0).
    Should the cheapest sequence still cost more than optimum + margin (a corridor graph that
    cannot represent the best grid paths), the bound becomes best + margin, so that the plan is
    never empty; ``best_cost_units`` shows when that happened.
    """
    cs = _crossings(costs, topo.corridors)
    s, g = f"R{topo.start}", f"R{topo.goal}"
    h = min_cost_to(cs, g)
    if s not in h:
        raise FilterplanError("internal error: the corridor graph does not join start and goal")
    best = h[s]
    bound = (optimum_units if best <= optimum_units + margin_units else best) + margin_units
    counts = count_sequences(cs, s, g, bound)
    if counts.best_cost is None:  # pragma: no cover
        raise FilterplanError("internal error: no corridor sequence within the bound")
    return Counted(topo, costs, counts, counts.best_cost, bound)


def prune(c: Counted) -> Counted:
    """Drop corridors no sequence uses; counts are re-indexed for the corridors kept."""
    use = c.counts.crossing_usage
    keep = [k for k in range(len(c.topo.corridors)) if use[2 * k] or use[2 * k + 1]]
    if len(keep) == len(c.topo.corridors):
        return c
    new = {k: n for n, k in enumerate(keep)}

    def idx(i: int) -> int:
        k, d = divmod(i, 2)
        return 2 * new[k] + d

    usage = [0] * (2 * len(keep))
    for i, u in enumerate(use):
        if u:
            usage[idx(i)] = u
    conn = {(idx(a), idx(b)): u for (a, b), u in c.counts.connection_usage.items()}
    topo = Topology(c.topo.regions, [c.topo.corridors[k] for k in keep], c.topo.start, c.topo.goal)
    counts = SequenceCounts(c.counts.total, c.counts.best_cost, usage, conn)
    return Counted(topo, [c.costs[k] for k in keep], counts, c.best_units, c.bound_units)


def _bridge(cells: np.ndarray, a: tuple, b: tuple) -> np.ndarray | None:
    """Shortest 8-connected chain of an end region's cells from cell a to cell b."""
    a = (int(a[0]), int(a[1]))
    b = (int(b[0]), int(b[1]))
    if a == b:
        return np.asarray([a], dtype=np.int64)
    inside = {(int(x), int(y)) for x, y in cells.tolist()} | {a, b}
    prev: dict[tuple[int, int], tuple[int, int] | None] = {a: None}
    queue = [a]
    for cur in queue:
        if cur == b:
            break
        x, y = cur
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nxt = (x + dx, y + dy)
                if nxt in inside and nxt not in prev:
                    prev[nxt] = cur
                    queue.append(nxt)
    if b not in prev:
        return None
    chain = [b]
    step = prev[b]
    while step is not None:
        chain.append(step)
        step = prev[step]
    return np.asarray(chain[::-1], dtype=np.int64)


def _joined(
    c1: CorridorDraft, c2: CorridorDraft, r: int, region: RegionDraft, grid: CostGrid, usable
) -> CorridorDraft | None:
    """c1 and c2 (meeting in r) as one corridor from c1's far end to c2's far end."""
    p1 = c1.cells if c1.b == r else c1.cells[::-1]
    p2 = c2.cells if c2.a == r else c2.cells[::-1]
    far1 = c1.a if c1.b == r else c1.b
    far2 = c2.b if c2.a == r else c2.a
    # both pieces end on a cell of end region r, not always the same one
    bridge = _bridge(region.cells, tuple(p1[-1]), tuple(p2[0]))
    if bridge is None:  # an end moved off the region's cells: join the gap by a detour
        cells = repair_median(grid, usable, np.concatenate([p1, p2]))
        if cells is None:
            return None
    else:
        cells = np.concatenate([p1[:-1], bridge, p2[1:]])
    cost, length = c1.median_cost + c2.median_cost, c1.length + c2.length
    return CorridorDraft(far1, far2, cells, cost, length, c1.pieces + c2.pieces)


def _summed(w1: CrossingCost, f1: bool, w2: CrossingCost, f2: bool) -> CrossingCost:
    """Costs of two crossings in a row (f: crossed a -> b on the way far1 -> far2)."""

    def way(w: CrossingCost, fwd: bool) -> tuple[int, float, int, float]:
        if fwd:
            return w.units, w.regret, w.units_back, w.regret_back
        return w.units_back, w.regret_back, w.units, w.regret

    u1, r1, b1, rb1 = way(w1, f1)
    u2, r2, b2, rb2 = way(w2, f2)
    return CrossingCost(u1 + u2, b1 + b2, r1 + r2, rb1 + rb2)


def _merge_pass(c: Counted, h: np.ndarray, grid: CostGrid, usable: np.ndarray) -> Counted | None:
    """Merge end regions joining exactly two corridors, where the result stays monotonic.

    Every sequence reaching a merged region through one of its two corridors leaves through
    the other (it cannot go back), so the merged corridor's usage is either part's, the
    connections inside the merged regions vanish and the others are renamed.
    """
    corrs, regions = c.topo.corridors, c.topo.regions
    ends: dict[int, list[int]] = {}
    for k, cd in enumerate(corrs):
        ends.setdefault(cd.a, []).append(k)
        ends.setdefault(cd.b, []).append(k)

    def hv(r: int) -> float:
        x, y = regions[r].rep
        return float(h[y, x])

    taken: set[int] = set()
    merged: list[tuple[CorridorDraft, CrossingCost]] = []
    joins: list[tuple[int, int, int, int]] = []
    for r in sorted(ends):
        ks = ends[r]
        if r in (c.topo.start, c.topo.goal) or len(ks) != 2 or ks[0] == ks[1] or taken & set(ks):
            continue
        c1, c2 = corrs[ks[0]], corrs[ks[1]]
        far1 = c1.a if c1.b == r else c1.b
        far2 = c2.a if c2.b == r else c2.b
        if far1 in (far2, r) or far2 == r:
            continue
        if not (hv(far1) - hv(r)) * (hv(r) - hv(far2)) > 0:
            continue  # r is an extremum of the cost to goal: merging would undo the split
        joined = _joined(c1, c2, r, regions[r], grid, usable)
        if joined is None:
            continue
        f1, f2 = c1.b == r, c2.a == r
        taken.update(ks)
        merged.append((joined, _summed(c.costs[ks[0]], f1, c.costs[ks[1]], f2)))
        toward1, away1 = 2 * ks[0] + (0 if f1 else 1), 2 * ks[0] + (1 if f1 else 0)
        away2, toward2 = 2 * ks[1] + (0 if f2 else 1), 2 * ks[1] + (1 if f2 else 0)
        joins.append((toward1, away2, toward2, away1))
    if not merged:
        return None
    kept = [k for k in range(len(corrs)) if k not in taken]
    remap: dict[int, int] = {}
    for n, k in enumerate(kept):
        remap[2 * k], remap[2 * k + 1] = 2 * n, 2 * n + 1
    for n, (t1, a2, t2, a1) in enumerate(joins, start=len(kept)):
        remap[t1] = remap[a2] = 2 * n  # far1 -> r -> far2 is the merged corridor forward
        remap[t2] = remap[a1] = 2 * n + 1
    old = c.counts.crossing_usage
    for t1, a2, t2, a1 in joins:
        if old[t1] != old[a2] or old[t2] != old[a1]:  # pragma: no cover - see docstring
            raise FilterplanError("internal error: a merge would change the count")
    usage = [0] * (2 * (len(kept) + len(merged)))
    for i, u in enumerate(old):
        if u and i in remap:
            usage[remap[i]] = u
    inside = {(t1, a2) for t1, a2, _, _ in joins} | {(t2, a1) for _, _, t2, a1 in joins}
    conn: dict[tuple[int, int], int] = {}
    for (i1, i2), u in c.counts.connection_usage.items():
        if (i1, i2) not in inside:
            key = (remap[i1], remap[i2])
            conn[key] = conn.get(key, 0) + u
    new = [corrs[k] for k in kept] + [m for m, _ in merged]
    topo = Topology(regions, new, c.topo.start, c.topo.goal)
    costs = [c.costs[k] for k in kept] + [w for _, w in merged]
    counts = SequenceCounts(c.counts.total, c.counts.best_cost, usage, conn)
    return Counted(topo, costs, counts, c.best_units, c.bound_units)


def merge_to_fixed_point(c: Counted, h: np.ndarray, grid: CostGrid, usable: np.ndarray) -> Counted:
    """Prune and merge until nothing changes (the count is carried, never redone)."""
    c = prune(c)
    while True:
        step = _merge_pass(c, h, grid, usable)
        if step is None:
            return c
        c = prune(step)

"""Directional crossing costs: junction zones, portals, regrets and integer potentials.

Each end region has a *zone*, its junction disc (the union of the maximal discs centred on its
skeleton cells, + ``ZONE_MARGIN`` cells): where corridors meet the discs touch the border
between every pair of them, so a route that changes corridor there passes through the zone even
when it cuts the corner. Crossing corridor c from end region A to B has a *regret*: the best path
that reaches A's zone however it likes (cost from the start g), stays in c's cells until it
enters B's zone, then goes on to the goal (cost to goal h), against the best path through A's
zone. A crossing costs ``max(0, P(A) - P(B) + regret)`` with P the cost to goal at each region's
portal: the potentials telescope, so a sequence costs the optimum plus its regrets, and the
optimal route has regret 0 (docs/corridors.md).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from filterplan.corridors._kernels import crossing_window
from filterplan.corridors.geometry import junction_zone
from filterplan.corridors.partition import voronoi_partition
from filterplan.corridors.skeleton import SkeletonDistance
from filterplan.corridors.topology import CorridorDraft, Topology
from filterplan.maps.grid import CostGrid

__all__ = [
    "ZONE_MARGIN",
    "Zone",
    "CrossingCost",
    "junction_zones",
    "crossing_regrets",
    "crossing_costs",
]

#: cells added to the radius of an end region's maximal discs to make its zone
ZONE_MARGIN = 2.0


@dataclass(frozen=True)
class Zone:
    """An end region's junction disc: where routes switch from one corridor to the next."""

    y0: int
    x0: int
    mask: np.ndarray  # bool, the disc's bounding box from (x0, y0)

    def window(self, a: np.ndarray) -> np.ndarray:
        """The part of a map-sized array under the disc's bounding box."""
        return a[self.y0 : self.y0 + self.mask.shape[0], self.x0 : self.x0 + self.mask.shape[1]]


@dataclass(frozen=True)
class CrossingCost:
    """A corridor's costs both ways: plan units and regrets (seconds), a -> b and b -> a."""

    units: int
    units_back: int
    regret: float
    regret_back: float


def junction_zones(
    topo: Topology,
    dist: SkeletonDistance,
    usable: np.ndarray,
    total: np.ndarray,
) -> tuple[np.ndarray, list[Zone | None]]:
    """Each end region's zone and portal (the zone's drivable cell of least T = g + h).

    Regions on no corridor get no zone. Start and goal are their own portals.

    >>> portals, zones = junction_zones(topo, dist, usable, total)  # doctest: +SKIP
    """
    used = {r for c in topo.corridors for r in (c.a, c.b)} | {topo.start, topo.goal}
    portals = np.array([reg.rep for reg in topo.regions], dtype=np.int64).reshape(-1, 2)
    zones: list[Zone | None] = []
    for r, reg in enumerate(topo.regions):
        if r not in used:
            zones.append(None)
            continue
        cells = reg.cells.reshape(-1, 2)
        y0, x0, mask = junction_zone(cells, dist(cells) + ZONE_MARGIN, usable)
        zones.append(Zone(y0, x0, mask))
        if r in (topo.start, topo.goal) or not mask.any():
            continue
        t = np.where(mask, total[y0 : y0 + mask.shape[0], x0 : x0 + mask.shape[1]], np.inf)
        k = int(np.argmin(t))
        portals[r] = (x0 + k % t.shape[1], y0 + k // t.shape[1])
    return portals, zones


def _spurs(corrs: list[CorridorDraft], protected: tuple[int, ...]) -> dict[int, list[int]]:
    """Dead-end corridors hanging off each end region (their cells belong to the crossing)."""
    degree: dict[int, int] = {}
    for c in corrs:
        degree[c.a] = degree.get(c.a, 0) + 1
        degree[c.b] = degree.get(c.b, 0) + 1
    spurs_at: dict[int, list[int]] = {}
    for k, c in enumerate(corrs):
        for end, other in ((c.a, c.b), (c.b, c.a)):
            if degree[end] == 1 and end not in protected:
                spurs_at.setdefault(other, []).append(k)
    return spurs_at


def _window(c: CorridorDraft, boxes: list, shape: tuple[int, int]) -> tuple[slice, slice]:
    """The bounding box (+3 cells) of a crossing's median and its allowed cells' boxes."""
    ys = [int(c.cells[:, 1].min()), int(c.cells[:, 1].max()) + 1]
    xs = [int(c.cells[:, 0].min()), int(c.cells[:, 0].max()) + 1]
    for box in boxes:
        if box is not None:
            ys += [box[0].start, box[0].stop]
            xs += [box[1].start, box[1].stop]
    hh, ww = shape
    return (
        slice(max(0, min(ys) - 3), min(hh, max(ys) + 3)),
        slice(max(0, min(xs) - 3), min(ww, max(xs) + 3)),
    )


def crossing_regrets(
    grid: CostGrid,
    usable: np.ndarray,
    mask: np.ndarray,
    near: np.ndarray,
    topo: Topology,
    zones: list[Zone | None],
    g: np.ndarray,
    h: np.ndarray,
    margin_s: float,
) -> list[tuple[float | None, float | None]]:
    """The regret of crossing each corridor a -> b and b -> a (None: not measurable).

    The path stays in the corridor's cells (its own, its dead-end spurs', those of its two end
    regions, plus 2 cells); the discs only say where it may start and end. A regret above the
    margin puts the crossing on no sequence; it is then only known to exceed the margin and is
    recorded as margin + 1 s. The search is an A* (h is consistent on any restriction of the
    grid) that never expands beyond the reference + margin.
    """
    from filterplan.navigation import _kernels, half_steps

    corrs, regions = topo.corridors, topo.regions
    half_orth, half_diag = half_steps(grid.resolution)
    part = voronoi_partition(near, [c.cells for c in corrs], mask)
    boxes = ndimage.find_objects(part + 1)
    hh, ww = grid.shape
    lab = np.zeros(hh * ww, dtype=np.int32)
    for r, reg in enumerate(regions):
        lab[reg.cells[:, 1] * ww + reg.cells[:, 0]] = r + 1
    lab = lab[near].reshape(hh, ww)  # end region owning each cell's nearest skeleton cell
    lab[~mask] = 0
    region_boxes = ndimage.find_objects(lab)
    t_all = g + h
    best_through = {
        r: float(np.min(z.window(t_all)[z.mask], initial=np.inf))
        for r, z in enumerate(zones)
        if z is not None
    }
    spurs_at = _spurs(corrs, (topo.start, topo.goal))
    too_much = margin_s + 1.0

    def measure(k: int) -> tuple[float | None, float | None]:
        c = corrs[k]
        labels = sorted({k, *spurs_at.get(c.a, ()), *spurs_at.get(c.b, ())})
        own = [boxes[j] if j < len(boxes) else None for j in labels]
        ends = [region_boxes[r] if r < len(region_boxes) else None for r in (c.a, c.b)]
        win = _window(c, own + ends, (hh, ww))
        y0, x0 = win[0].start, win[1].start
        za, zb = zones[c.a], zones[c.b]
        sub_cost, pot, seeds_a, init_a, into_b, seeds_b, init_b, into_a = crossing_window(
            part[win], lab[win], usable[win], grid.cost[win], g[win], h[win],
            np.asarray(labels, dtype=np.int32), c.a + 1, c.b + 1,
            za.mask, za.y0 - y0, za.x0 - x0, zb.mask, zb.y0 - y0, zb.x0 - x0,
            c.cells[:, 1] - y0, c.cells[:, 0] - x0,
        )  # fmt: skip
        out: list[float | None] = []
        ways = ((seeds_a, init_a, into_b, c.a), (seeds_b, init_b, into_a, c.b))
        for seeds, init, target, r in ways:
            ref = best_through[r]
            if not seeds.size or not math.isfinite(ref):
                out.append(None)
                continue
            through = _kernels.astar_to_targets(
                sub_cost, win[1].stop - x0, seeds, init, half_orth, half_diag, pot, target,
                ref + margin_s, np.full(sub_cost.shape[0], np.inf),
            )  # fmt: skip
            out.append(max(0.0, through - ref) if math.isfinite(through) else too_much)
        return out[0], out[1]

    # the kernels release the GIL: two corridors at a time on two cores
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(measure, range(len(corrs))))


def crossing_costs(
    topo: Topology,
    regrets: list[tuple[float | None, float | None]],
    portals: np.ndarray,
    h: np.ndarray,
    scale: float,
) -> tuple[list[CrossingCost], np.ndarray]:
    """Integer costs of every crossing and the regions' potentials (plan units).

    A crossing A -> B costs ``max(0, P(A) - P(B) + round(regret * scale))`` with
    ``P = round(h(portal) * scale)`` (0 at the goal): the telescoping is exact in units too.
    Where a regret could not be measured, the median's travel time stands in for the cost.
    """
    p0 = np.rint(h[portals[:, 1], portals[:, 0]] * scale)
    pot = np.where(np.isfinite(p0), p0, 0).astype(np.int64)
    pot[topo.goal] = 0
    out = []
    for c, (fwd, back) in zip(topo.corridors, regrets, strict=True):
        drop = float(pot[c.a] - pot[c.b]) / scale
        fwd = max(0.0, c.median_cost - drop) if fwd is None else fwd
        back = max(0.0, c.median_cost + drop) if back is None else back
        out.append(
            CrossingCost(
                units=max(0, int(pot[c.a] - pot[c.b]) + int(round(fwd * scale))),
                units_back=max(0, int(pot[c.b] - pot[c.a]) + int(round(back * scale))),
                regret=fwd,
                regret_back=back,
            )
        )
    return out, pot

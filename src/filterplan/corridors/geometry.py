"""Corridor geometry along a median: repair, monotonic split, width, boundaries, cost."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import ndimage

from filterplan.maps.grid import CostGrid

__all__ = [
    "valid_steps",
    "repair_median",
    "turning_points",
    "width_profile",
    "boundaries",
    "median_cost",
    "paint_discs",
    "junction_zone",
]


def valid_steps(grid_ok: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """For each step of a cell chain: both cells usable, 8-neighbours, no corner cutting."""
    a, b = cells[:-1], cells[1:]
    d = b - a
    ok = (np.abs(d).max(axis=1) == 1) & grid_ok[a[:, 1], a[:, 0]] & grid_ok[b[:, 1], b[:, 0]]
    diag = (d[:, 0] != 0) & (d[:, 1] != 0)
    corner1 = grid_ok[a[:, 1], b[:, 0]]
    corner2 = grid_ok[b[:, 1], a[:, 0]]
    return ok & (~diag | (corner1 & corner2))


def _local_path(
    grid: CostGrid, usable: np.ndarray, p: np.ndarray, q: np.ndarray, pad: int
) -> np.ndarray | None:
    """The cheapest path from p to q over usable cells of a window ``pad`` cells round them
    (p and q are usable cells of this grid; a compiled kernel does the whole search)."""
    from filterplan.corridors._kernels import local_path
    from filterplan.navigation.dijkstra import half_steps

    half_orth, half_diag = half_steps(grid.resolution)
    cells = local_path(
        grid.cost, usable, int(p[0]), int(p[1]), int(q[0]), int(q[1]), int(pad),
        half_orth, half_diag,
    )  # fmt: skip
    return cells if cells.shape[0] else None


def repair_median(grid: CostGrid, usable: np.ndarray, cells: np.ndarray) -> np.ndarray | None:
    """Replace runs of unusable median cells or invalid steps by a shortest detour in the region.

    Skeletons run through filled holes (which may hold obstacles) and may cut corners; a
    median must be drivable for its cost to mean anything. None if no detour exists.
    """
    good = usable[cells[:, 1], cells[:, 0]]
    steps = valid_steps(usable, cells)
    if good.all() and steps.all():
        return cells
    # an end on an undrivable cell (an end region over a filled hole) moves to the nearest
    # drivable cell; the stretch in between is then repaired like any other
    if not good[0] or not good[-1]:
        first = cells[0] if good[0] else _nearest_usable(usable, cells[0])
        last = cells[-1] if good[-1] else _nearest_usable(usable, cells[-1])
        if first is None or last is None:
            return None
        cells = np.concatenate([first[None, :], cells, last[None, :]])
        good = usable[cells[:, 1], cells[:, 0]]
        good[0] = good[-1] = True
        steps = valid_steps(usable, cells)
    out = [cells[:1]]
    i = 0
    n = len(cells)
    while i < n - 1:
        if steps[i]:
            out.append(cells[i + 1 : i + 2])
            i += 1
            continue
        j = i + 1
        while not good[j]:  # terminates: the last cell is good
            j += 1
        detour = None
        for pad in (8, 32, max(usable.shape)):
            detour = _local_path(grid, usable, cells[i], cells[j], pad)
            if detour is not None:
                break
        if detour is None:
            return None
        out.append(detour[1:])
        i = j
    return np.concatenate(out)


def _nearest_usable(usable: np.ndarray, cell: np.ndarray, max_r: int = 32) -> np.ndarray | None:
    """The usable cell nearest to ``cell`` (Euclidean), searched in growing windows."""
    h, w = usable.shape
    x, y = int(cell[0]), int(cell[1])
    r = 2
    while r <= max_r:
        y0, y1, x0, x1 = max(0, y - r), min(h, y + r + 1), max(0, x - r), min(w, x + r + 1)
        ys, xs = np.nonzero(usable[y0:y1, x0:x1])
        if len(xs):
            d = (xs + x0 - x) ** 2 + (ys + y0 - y) ** 2
            k = int(np.argmin(d))
            return np.array([xs[k] + x0, ys[k] + y0], dtype=np.int64)
        r *= 2
    return None


def turning_points(values: np.ndarray, tol: float) -> list[int]:
    """Indices of the local extrema of a profile whose prominence exceeds ``tol`` (hysteresis)."""
    n = len(values)
    out: list[int] = []
    if n < 3:
        return out
    trend = 0
    i_min = i_max = 0
    ext = 0
    for i in range(1, n):
        v = values[i]
        if trend == 0:
            if v < values[i_min]:
                i_min = i
            if v > values[i_max]:
                i_max = i
            if v - values[i_min] > tol:
                if i_min > 0 and values[0] - values[i_min] > tol:
                    out.append(i_min)
                trend, ext = 1, i
            elif values[i_max] - v > tol:
                if i_max > 0 and values[i_max] - values[0] > tol:
                    out.append(i_max)
                trend, ext = -1, i
        elif trend == 1:
            if v >= values[ext]:
                ext = i
            elif values[ext] - v > tol:
                out.append(ext)
                trend, ext = -1, i
        else:
            if v <= values[ext]:
                ext = i
            elif v - values[ext] > tol:
                out.append(ext)
                trend, ext = 1, i
    return [k for k in out if 0 < k < n - 1]


def width_profile(distance, cells: np.ndarray, resolution: float) -> np.ndarray:
    """Full width in metres at each median cell, from the distance to the region's border.

    A cell at distance d (cells, centre to the nearest outside cell's centre) lies in a band
    2 d - 1 cells wide.
    """
    d = distance(cells) if callable(distance) else distance[cells[:, 1], cells[:, 0]]
    return np.maximum(2.0 * d - 1.0, 1.0) * resolution


def boundaries(
    world: np.ndarray, width: np.ndarray, smooth: float = 2.0
) -> tuple[np.ndarray, np.ndarray]:
    """Left and right boundary curves (world metres) relative to the median's direction."""
    if len(world) < 2:
        return world.copy(), world.copy()
    sm = (
        ndimage.gaussian_filter1d(world, smooth, axis=0, mode="nearest")
        if len(world) > 3
        else world
    )
    t = np.gradient(sm, axis=0)
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    norm[norm == 0] = 1.0
    t = t / norm
    normal = np.stack([-t[:, 1], t[:, 0]], axis=1)  # +90 degrees in a y-up frame: the left
    half = (width / 2.0)[:, None]
    return world + normal * half, world - normal * half


def median_cost(grid: CostGrid, cells: np.ndarray) -> tuple[float, float]:
    """(travel time in seconds, length in metres) along a valid cell chain."""
    if len(cells) < 2:
        return 0.0, 0.0
    a, b = cells[:-1], cells[1:]
    diag = np.abs(b - a).sum(axis=1) == 2
    step = np.where(diag, math.sqrt(2.0), 1.0) * grid.resolution
    c = grid.cost
    cost = step * (c[a[:, 1], a[:, 0]] + c[b[:, 1], b[:, 0]]) / 2.0
    return float(cost.sum()), float(step.sum())


@njit(cache=True, nogil=True)
def paint_discs(mask, x0, y0, centres, radii):  # pragma: no cover - compiled
    """Set ``mask`` (a window whose top-left cell is (x0, y0)) inside every disc: centres (n, 2)
    cells (x, y), radii in cells.

    Each disc adds one span per row to a per-row difference array, and one pass sums them: the
    work is the discs' heights plus the window, not their areas (a junction's discs overlap
    almost entirely, and at 4096² they are hundreds of cells wide).
    """
    h, w = mask.shape
    diff = np.zeros((h, w + 1), dtype=np.int32)
    px, py, pr = -(10**9), -(10**9), -1.0
    for k in range(centres.shape[0]):
        cx, cy, r = centres[k, 0] - x0, centres[k, 1] - y0, radii[k]
        # inside the disc painted just before (neighbouring cells of a chain): nothing new
        if math.sqrt((cx - px) ** 2 + (cy - py) ** 2) + r <= pr:
            continue
        px, py, pr = cx, cy, r
        r2 = r * r
        ri = int(r)
        for y in range(max(0, cy - ri), min(h, cy + ri + 1)):
            dy = y - cy
            half = int(math.sqrt(max(0.0, r2 - dy * dy)))
            lo, hi = max(0, cx - half), min(w, cx + half + 1)
            if lo < hi:
                diff[y, lo] += 1
                diff[y, hi] -= 1
    for y in range(h):
        run = 0
        for x in range(w):
            run += diff[y, x]
            if run > 0:
                mask[y, x] = True


def junction_zone(
    cells: np.ndarray, radii: np.ndarray, allowed: np.ndarray
) -> tuple[int, int, np.ndarray]:
    """An end region's zone: the union of the discs of radius ``radii`` (cells) centred on its
    ``cells`` (n, 2) (x, y), within ``allowed``; returns (y0, x0, mask of the bounding box)."""
    hh, ww = allowed.shape
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    rad = np.minimum(np.asarray(radii, dtype=np.float64), max(hh, ww))
    top = int(math.ceil(rad.max())) if rad.size else 0
    x0 = max(0, int(cells[:, 0].min()) - top)
    y0 = max(0, int(cells[:, 1].min()) - top)
    x1 = min(ww, int(cells[:, 0].max()) + top + 1)
    y1 = min(hh, int(cells[:, 1].max()) + top + 1)
    mask = np.zeros((y1 - y0, x1 - x0), dtype=np.bool_)
    paint_discs(mask, x0, y0, cells, rad)
    mask &= allowed[y0:y1, x0:x1]
    return y0, x0, mask

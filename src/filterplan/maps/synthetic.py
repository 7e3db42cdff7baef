"""Synthetic terrains for benchmarks and property tests (seeded, any size).

- :func:`blob_terrain`: smooth costs 1-3 s/m with obstacle blobs covering a share of the map;
  features scale with the map (n / 256 cells), so a 4096² map is the same terrain as a 1024²
  one at four times the resolution.
- :func:`forest_terrain`: open ground with single-cell trees (clutter a local planner drives
  round) and a few large lakes.
- :func:`corner_cells`: start and goal near two opposite corners, on the largest free component.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["blob_terrain", "forest_terrain", "corner_cells"]


def blob_terrain(n: int, seed: int = 0, coverage: float = 0.12) -> np.ndarray:
    """An n x n cost array: smooth costs 1-3 s/m, ``coverage`` of the cells in obstacle blobs.

    >>> c = blob_terrain(128, seed=1, coverage=0.1)
    >>> round(float(np.isinf(c).mean()), 2)
    0.1
    """
    rng = np.random.default_rng(seed)
    sigma = n / 256
    base = ndimage.gaussian_filter(rng.random((n, n)), sigma * 4)
    base = (base - base.min()) / (np.ptp(base) or 1.0)
    cost = 1.0 + 2.0 * base
    blobs = ndimage.gaussian_filter(rng.random((n, n)), sigma * 3)
    if coverage > 0:
        cost[blobs > np.quantile(blobs, 1.0 - coverage)] = np.inf
    return cost


def forest_terrain(n: int, seed: int = 0, trees: float = 0.1, lakes: int = 4) -> np.ndarray:
    """An n x n cost array: ground 1-2 s/m, ``trees`` of the cells single-cell trees (obstacles),
    ``lakes`` lakes of radius n/20 to n/8.

    >>> c = forest_terrain(128, seed=2)
    >>> bool(np.isinf(c).any()), float(c[np.isfinite(c)].min()) >= 1.0
    (True, True)
    """
    rng = np.random.default_rng(seed)
    base = ndimage.gaussian_filter(rng.random((n, n)), n / 64)
    base = (base - base.min()) / (np.ptp(base) or 1.0)
    cost = 1.0 + base
    cost[rng.random((n, n)) < trees] = np.inf
    yy, xx = np.mgrid[0:n, 0:n]
    for _ in range(lakes):
        cx, cy = rng.uniform(0.2 * n, 0.8 * n, size=2)
        r = rng.uniform(n / 20, n / 8)
        cost[(xx - cx) ** 2 + ((yy - cy) * rng.uniform(0.6, 1.4)) ** 2 < r * r] = np.inf
    return cost


def corner_cells(cost: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """Cells of the largest passable component nearest the top-left and bottom-right corners.

    >>> corner_cells(np.ones((10, 10)))
    ((0, 0), (9, 9))
    """
    lab, _ = ndimage.label(np.isfinite(cost))
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    ys, xs = np.nonzero(lab == big)
    h, w = cost.shape
    a = np.argmin(xs + ys)
    b = np.argmin((w - xs) + (h - ys))
    return (int(xs[a]), int(ys[a])), (int(xs[b]), int(ys[b]))

"""Thinning speed: scikit-image's ``skeletonize`` against filterplan's ``zhang_thinning``.

    .venv/bin/python benchmarks/bench_skeleton.py            # 1024² and 4096² region masks
    .venv/bin/python benchmarks/bench_skeleton.py --quick    # 1024² only, fewer repeats

The masks are what ``medial_skeleton`` thins inside ``plan_corridors`` at default options:
the near-optimal region (10 % margin) with the holes that are not route choices filled
(``significance.route_choices``), on blob terrain with 12 % obstacles
(``maps.synthetic.blob_terrain``, start and goal by ``corner_cells``). Both methods get the
same mask and must return the same skeleton; times are medians of the repeats, warm (one
untimed call of each first, which also loads the numba kernel from its cache).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np


def region_mask(n: int) -> np.ndarray:
    """The route-choice mask ``plan_corridors`` thins on an n x n blob map (10 % margin)."""
    from filterplan import CostGrid
    from filterplan.corridors.region import plan_region
    from filterplan.corridors.significance import path_length, route_choices
    from filterplan.maps.synthetic import blob_terrain, corner_cells
    from filterplan.navigation import extract_path

    cost = blob_terrain(n, seed=0, coverage=0.12)
    start, goal = corner_cells(cost)
    grid = CostGrid(cost)
    reg = plan_region(grid, start, goal, "10%")  # the region plan_corridors thins
    path = np.asarray(extract_path(grid, reg.to_goal, start).cells)
    return route_choices(reg.mask, path_length(path)).mask


def timed(fn, mask: np.ndarray, repeats: int) -> tuple[list[float], np.ndarray]:
    out = fn(mask)  # warm
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn(mask)
        times.append(time.perf_counter() - t)
    return times, out


def main() -> None:
    from skimage.morphology import skeletonize

    from filterplan.corridors._thinning import zhang_thinning

    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    sizes = [(1024, 3)] if args.quick else [(1024, 5), (4096, 3)]
    rows = []
    for n, repeats in sizes:
        t = time.perf_counter()
        mask = region_mask(n)
        build = time.perf_counter() - t
        sk_times, sk = timed(skeletonize, mask, repeats)
        zt_times, zt = timed(zhang_thinning, mask, repeats)
        same = bool((sk == zt).all())
        rows.append((n, mask, sk_times, zt_times, same))
        print(
            f"{n}²: region {mask.mean():.1%} of the map (built in {build:.1f} s), "
            f"skeleton {int(zt.sum())} cells; skimage {[round(x, 3) for x in sk_times]} s, "
            f"zhang_thinning {[round(x, 4) for x in zt_times]} s",
            file=sys.stderr,
        )
    print("| map | region cells | skimage (s) | zhang_thinning (s) | skimage / ours | same |")
    print("|---|---:|---:|---:|---:|:---:|")
    for n, mask, sk_times, zt_times, same in rows:
        a, b = statistics.median(sk_times), statistics.median(zt_times)
        print(
            f"| {n}² | {int(mask.sum())} | {a:.3f} (n={len(sk_times)}) | "
            f"{b:.4f} (n={len(zt_times)}) | {a / b:.1f} | {'yes' if same else 'NO'} |"
        )


if __name__ == "__main__":
    main()

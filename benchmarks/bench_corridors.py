"""Corridor planning speed, side by side with one optimal path by scikit-image.

    .venv/bin/python benchmarks/bench_corridors.py            # full run (1024², 4096², counting)
    .venv/bin/python benchmarks/bench_corridors.py --quick    # 1024² only, fewer repeats

Each measurement runs in a fresh subprocess so that its peak RSS is its own; times are medians
of the repeats (warm: numba kernels loaded from cache before timing). A last "paired" run per
size alternates the two in one process, so that both meet the same load; its median per-pair
ratio is the ratio to quote on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np

#: holes of the region under 400 cells (20 x 20) at 1024² are filled: at 1 m/cell they are
#: local-planner matters, and leaving them makes the near-optimal region too cluttered to
#: count exactly. ``random_terrain`` draws features n / 256 cells wide, so the 4096² map is the
#: same kind of terrain at 4x the resolution: the threshold scales with the cell area.
MIN_HOLE = 400


def min_hole(n: int) -> int:
    """The hole-filling threshold for an n x n benchmark map (400 cells at 1024²)."""
    return int(MIN_HOLE * (n / 1024) ** 2)


def random_terrain(n: int, seed: int = 0) -> np.ndarray:
    """Costs 1-3 s/m in smooth patches, 12 % of the cells in large obstacle blobs."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    sigma = n / 256
    base = ndimage.gaussian_filter(rng.random((n, n)), sigma * 4)
    base = (base - base.min()) / (np.ptp(base) or 1.0)
    cost = 1.0 + 2.0 * base
    blobs = ndimage.gaussian_filter(rng.random((n, n)), sigma * 3)
    cost[blobs > np.quantile(blobs, 0.88)] = np.inf
    return cost


def corners(cost: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """Cells of the largest passable component nearest the top-left and bottom-right corners."""
    from scipy import ndimage

    lab, _ = ndimage.label(np.isfinite(cost))
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    ys, xs = np.nonzero(lab == big)
    n = cost.shape[0]
    a = np.argmin(xs + ys)
    b = np.argmin((n - xs) + (n - ys))
    return (int(xs[a]), int(ys[a])), (int(xs[b]), int(ys[b]))


def _child(kind: str, n: int, repeats: int) -> dict:
    import resource

    from filterplan import CostGrid
    from filterplan.corridors.plan import plan_corridors
    from filterplan.navigation import warm_up

    cost = random_terrain(n)
    start, goal = corners(cost)
    times = []
    extra: dict = {}
    if kind == "filterplan":
        warm_up()
        grid = CostGrid(cost)
        plan_corridors(CostGrid(np.ones((64, 64))), (1, 1), (60, 60))  # first-call imports
        for _ in range(repeats):
            t = time.perf_counter()
            plan = plan_corridors(grid, start, goal, "10%", min_hole_area=min_hole(n))
            times.append(time.perf_counter() - t)
        extra = {"corridors": len(plan.corridors), "sequences": plan.num_sequences}
    elif kind == "paired":
        # one after the other, in turn, in one process: both meet the same machine load, and
        # the median of the per-pair ratios is the fairest ratio a shared machine gives
        from skimage.graph import route_through_array

        warm_up()
        grid = CostGrid(cost)
        plan_corridors(grid, start, goal, "10%", min_hole_area=min_hole(n))
        ratios = []
        for _ in range(repeats):
            t = time.perf_counter()
            route_through_array(cost, start[::-1], goal[::-1], fully_connected=True, geometric=True)
            t_path = time.perf_counter() - t
            t = time.perf_counter()
            plan_corridors(grid, start, goal, "10%", min_hole_area=min_hole(n))
            t_plan = time.perf_counter() - t
            times.append((t_path, t_plan))
            ratios.append(t_plan / t_path)
        extra = {"ratio_median": statistics.median(ratios), "ratios": ratios}
        times = [p for p, _ in times]
    elif kind == "route_through_array":
        from skimage.graph import route_through_array

        for _ in range(repeats):
            t = time.perf_counter()
            _, c = route_through_array(
                cost, start[::-1], goal[::-1], fully_connected=True, geometric=True
            )
            times.append(time.perf_counter() - t)
        extra = {"cost": c}
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "kind": kind,
        "n": n,
        "median_s": statistics.median(times),
        "times": times,
        "peak_rss_mb": rss,
        **extra,
    }


def _count_bench() -> dict:
    """Counting (not listing) 2**20 .. 2**60 sequences on a 20..60-stage crossing graph."""
    from filterplan.corridors.enumeration import Crossing, count_sequences

    rows = []
    for stages in (20, 40, 60):
        cs = []
        for s in range(stages):
            for k, w in enumerate((100, 101, 102)):
                cs.append(Crossing(f"c{s}_{k}", 1, f"p{s}", f"p{s + 1}", w))
                cs.append(Crossing(f"c{s}_{k}", -1, f"p{s + 1}", f"p{s}", w))
        best = 100 * stages
        times = []
        for _ in range(5):
            t = time.perf_counter()
            total = count_sequences(cs, "p0", f"p{stages}", best + 2 * stages).total
            times.append(time.perf_counter() - t)
        rows.append({"stages": stages, "sequences": total, "median_s": statistics.median(times)})
    return {"kind": "count", "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", nargs=3)
    args = ap.parse_args()
    if args.child:
        kind, n, rep = args.child
        out = _count_bench() if kind == "count" else _child(kind, int(n), int(rep))
        print(json.dumps(out))
        return
    sizes = [(1024, 5)] if args.quick else [(1024, 5), (4096, 3)]
    results = []
    for n, rep in sizes:
        for kind in ("route_through_array", "filterplan"):
            r = subprocess.run(
                [sys.executable, __file__, "--child", kind, str(n), str(rep)],
                capture_output=True,
                text=True,
                check=True,
            )
            results.append(json.loads(r.stdout.strip().splitlines()[-1]))
            print(json.dumps(results[-1]), file=sys.stderr)
    paired = {}
    for n, rep in sizes:
        r = subprocess.run(
            [sys.executable, __file__, "--child", "paired", str(n), str(max(rep, 5))],
            capture_output=True,
            text=True,
            check=True,
        )
        paired[n] = json.loads(r.stdout.strip().splitlines()[-1])
        print(json.dumps(paired[n]), file=sys.stderr)
    r = subprocess.run(
        [sys.executable, __file__, "--child", "count", "0", "0"],
        capture_output=True,
        text=True,
        check=True,
    )
    count = json.loads(r.stdout.strip().splitlines()[-1])
    print("| map | method | median time (s) | ratio to one path | peak RSS (MB) | result |")
    print("|---|---|---|---|---|---|")
    for n, _ in sizes:
        rows = [x for x in results if x["n"] == n]
        ref = next(x for x in rows if x["kind"] == "route_through_array")["median_s"]
        for x in rows:
            res = (
                f"{x['corridors']} corridors, {x['sequences']} sequences"
                if x["kind"] == "filterplan"
                else f"one path, cost {x['cost']:.1f}"
            )
            print(
                f"| {n}² | {x['kind']} | {x['median_s']:.3f} | {x['median_s'] / ref:.2f} | "
                f"{x['peak_rss_mb']:.0f} | {res} |"
            )
    print()
    print("| map | paired runs | median ratio plan / path | ratios |")
    print("|---|---|---|---|")
    for n, x in paired.items():
        rs = ", ".join(f"{v:.2f}" for v in x["ratios"])
        print(f"| {n}² | {len(x['ratios'])} | {x['ratio_median']:.2f} | {rs} |")
    print()
    print("| stages | sequences counted | median time (s) |")
    print("|---|---|---|")
    for row in count["rows"]:
        print(f"| {row['stages']} | {row['sequences']} | {row['median_s']:.4f} |")


if __name__ == "__main__":
    main()

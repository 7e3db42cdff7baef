"""Navigation-function benchmark: filterplan vs scipy.sparse.csgraph.dijkstra vs skimage MCP.

Every (method, map) pair runs in its own subprocess so that its peak memory (VmHWM) is its
own. Times are medians over repeats and include each method's set-up: the CSR build for scipy,
the MCP_Geometric construction for skimage. filterplan is timed warm (kernels compiled), and
its first call in a fresh process is reported separately ("cold": numba cache load, or the
compile itself when there is no cache).

    .venv/bin/python benchmarks/bench_navigation.py            # 1024², 4096², DFKI
    .venv/bin/python benchmarks/bench_navigation.py --quick    # 256², 1024², DFKI, fewer repeats
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from filterplan.resources import data_dir

ROOT = Path(__file__).resolve().parents[1]
# $FILTERPLAN_DATA, else ../shared/data (filterplan.resources, as the demo and tests do)
DATA = (data_dir() or ROOT.parent / "shared" / "data") / "dfki_test_track"
METHODS = ("filterplan", "scipy", "skimage")

__all__ = ["random_field", "dfki_map", "scipy_graph", "main"]


def random_field(n: int, seed: int = 0) -> tuple[np.ndarray, float, tuple[int, int]]:
    """n x n costs uniform in [1, 3], ~20% obstacles, fixed seed; source at the centre."""
    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, 3.0, (n, n))
    cost[rng.random((n, n)) < 0.2] = np.inf
    cost[n // 2, n // 2] = 1.0
    return cost, 1.0, (n // 2, n // 2)


def dfki_map() -> tuple[np.ndarray, float, tuple[int, int]]:
    """The DFKI test track at 0.1 m/cell; source = the passable cell nearest the centre."""
    tif = DATA / "terrain.tif"
    table = DATA / "terrain_classes.txt"
    try:
        from filterplan.maps.io import load_map
    except ImportError:
        load_map = None
    if load_map is not None:
        cost = load_map(tif, classes=table, resolution=0.1).cost
    else:  # the class-raster loader is not there: map greyscale -> 1 / max_speed by hand
        import tifffile

        raster = tifffile.imread(tif)
        lut = np.full(65536, np.nan)
        for line in table.read_text().splitlines():
            parts = line.split("#")[0].split()
            if len(parts) >= 4:
                speed = float(parts[2])
                lut[int(parts[0])] = 1.0 / speed if speed > 0 else np.inf
        cost = lut[raster]
    h, w = cost.shape
    ys, xs = np.nonzero(np.isfinite(cost))
    k = int(np.argmin((ys - h / 2) ** 2 + (xs - w / 2) ** 2))
    return cost, 0.1, (int(xs[k]), int(ys[k]))


def scipy_graph(cost: np.ndarray, resolution: float):
    """The 8-connected grid as a directed CSR graph with the same step costs and corner rule."""
    from scipy.sparse import csr_matrix

    h, w = cost.shape
    free = np.isfinite(cost)
    idx = np.arange(h * w, dtype=np.int32).reshape(h, w)
    # Eight neighbour slots per cell (-1 = no edge); dropping the empty slots of this row-major
    # table gives the CSR arrays directly, without sorting.
    cols = np.full((h, w, 8), -1, dtype=np.int32)
    vals = np.zeros((h, w, 8))
    k = 0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx == dy == 0:
                continue
            # Cells a = [ya, xa] and their neighbours b = a + (dx, dy), as slices.
            ya = slice(max(0, -dy), h - max(0, dy))
            xa = slice(max(0, -dx), w - max(0, dx))
            yb = slice(max(0, dy), h - max(0, -dy))
            xb = slice(max(0, dx), w - max(0, -dx))
            ok = free[ya, xa] & free[yb, xb]
            if dx and dy:  # both orthogonal neighbours [ya, xb] and [yb, xa] must be free
                ok &= free[ya, xb] & free[yb, xa]
            half = resolution * (math.sqrt(2.0) if dx and dy else 1.0) / 2.0
            cols[ya, xa, k] = np.where(ok, idx[yb, xb], -1)
            vals[ya, xa, k] = (cost[ya, xa] + cost[yb, xb]) * half
            k += 1
    valid = cols >= 0
    indptr = np.zeros(h * w + 1, dtype=np.int64)
    np.cumsum(valid.sum(axis=2).ravel(), out=indptr[1:])
    return csr_matrix((vals[valid], cols[valid], indptr), shape=(h * w, h * w))


def _run_method(method: str, cost: np.ndarray, res: float, src: tuple[int, int]) -> np.ndarray:
    h, w = cost.shape
    if method == "filterplan":
        from filterplan.maps.grid import CostGrid
        from filterplan.navigation import navigation_function

        return navigation_function(CostGrid(cost, resolution=res), src)
    if method == "scipy":
        from scipy.sparse.csgraph import dijkstra

        graph = scipy_graph(cost, res)
        return dijkstra(graph, directed=True, indices=src[1] * w + src[0]).reshape(h, w)
    if method == "skimage":
        from skimage.graph import MCP_Geometric

        mcp = MCP_Geometric(cost, fully_connected=True, sampling=(res, res))
        dist, _ = mcp.find_costs([(src[1], src[0])])
        return dist
    raise ValueError(method)


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    raise RuntimeError(f"{field} not in /proc/self/status")


def _rss_now() -> int:
    return _status_kb("VmRSS")


def _rss_peak() -> int:
    # VmHWM belongs to this process image; ru_maxrss would carry the parent's peak over exec.
    return _status_kb("VmHWM")


def child(method: str, npz: str, repeats: int, out: str) -> None:
    """Run one method on one saved map and print a JSON line with times and memory."""
    # Import everything first so that the memory baseline includes the libraries.
    if method == "filterplan":
        import filterplan.navigation  # noqa: F401
    elif method == "scipy":
        import scipy.sparse.csgraph  # noqa: F401
    else:
        import skimage.graph  # noqa: F401
    data = np.load(npz)
    cost, res = data["cost"], float(data["res"])
    src = (int(data["src"][0]), int(data["src"][1]))
    times = []
    cold = None
    if method == "filterplan":
        t = time.perf_counter()
        _run_method(method, cost, res, src)
        cold = time.perf_counter() - t
    # For filterplan after the first call, so that the compiled kernels count as library.
    base = _rss_now()
    for _ in range(repeats):
        t = time.perf_counter()
        dist = _run_method(method, cost, res, src)
        times.append(time.perf_counter() - t)
        if len(times) < repeats:
            del dist
    peak = _rss_peak()
    np.save(out, dist)
    print(json.dumps({"times": times, "cold": cold, "peak": peak, "base": base}))


def _spawn(method: str, npz: Path, repeats: int, out: Path) -> dict:
    cmd = [sys.executable, __file__, "--child", method, str(npz), str(repeats), str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(f"{method} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="256² and 1024² and DFKI, fewer repeats")
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        method, npz, repeats, out = args.child
        child(method, npz, int(repeats), out)
        return

    if args.quick:
        cases = [("random 256²", lambda: random_field(256), 3)]
        cases += [("random 1024²", lambda: random_field(1024), 3)]
    else:
        cases = [("random 1024²", lambda: random_field(1024), 5)]
        cases += [("random 4096²", lambda: random_field(4096), 3)]
    if (DATA / "terrain.tif").is_file():
        cases.append(("DFKI 1000x341 @0.1 m", dfki_map, 3 if args.quick else 7))
    else:
        print(f"(DFKI map not found under {DATA}; skipped)", file=sys.stderr)

    # Make sure the numba cache exists, so "cold" below is a cache load, not a compile.
    subprocess.run(
        [sys.executable, "-c", "import filterplan.navigation as n; n.warm_up()"],
        check=True,
        cwd=ROOT,
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, make, repeats in cases:
            cost, res, src = make()
            npz = Path(tmp) / "map.npz"
            np.savez(npz, cost=cost, res=res, src=np.array(src))
            results = {}
            for method in METHODS:
                out = Path(tmp) / f"{method}.npy"
                r = _spawn(method, npz, repeats, out)
                r["dist"] = np.load(out)
                results[method] = r
                print(
                    f"{label:22s} {method:10s} median {np.median(r['times']):8.3f} s",
                    file=sys.stderr,
                )
            ours = results["filterplan"]["dist"]
            t_ours = float(np.median(results["filterplan"]["times"]))
            for method in METHODS:
                r = results[method]
                d = r["dist"]
                both = np.isfinite(d) & np.isfinite(ours)
                same_reach = bool(np.array_equal(np.isfinite(d), np.isfinite(ours)))
                diff = float(np.max(np.abs(d[both] - ours[both]) / np.maximum(ours[both], 1e-300)))
                med = float(np.median(r["times"]))
                rows.append(
                    {
                        "map": label,
                        "cells": cost.size,
                        "method": method,
                        "median": med,
                        "ratio": med / t_ours,
                        "cold": r["cold"],
                        "peak_mb": r["peak"] / 2**20,
                        "extra_mb": (r["peak"] - r["base"]) / 2**20,
                        "repeats": len(r["times"]),
                        "max_rel_diff": diff,
                        "same_reach": same_reach,
                    }
                )
    print(
        f"\n{time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}\n"
    )
    print(
        "| map | method | median time (s) | × filterplan | peak RSS (MB) | Δ RSS (MB) "
        "| max rel. diff vs filterplan | same reachable set |"
    )
    print("|---|---|---:|---:|---:|---:|---:|:---:|")
    for r in rows:
        print(
            f"| {r['map']} | {r['method']} | {r['median']:.3f} (n={r['repeats']}) "
            f"| {r['ratio']:.1f} | {r['peak_mb']:.0f} | {r['extra_mb']:.0f} "
            f"| {r['max_rel_diff']:.1e} | {'yes' if r['same_reach'] else 'no'} |"
        )
    print("\nfilterplan first call in a fresh process (numba cache load + run):")
    for r in rows:
        if r["method"] == "filterplan":
            print(f"- {r['map']}: {r['cold']:.3f} s (warm median {r['median']:.3f} s)")


if __name__ == "__main__":
    main()

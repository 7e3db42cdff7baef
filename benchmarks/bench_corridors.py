"""Corridor plans at default options, side by side with one path and two navigation sweeps.

    .venv/bin/python benchmarks/bench_corridors.py            # every map, margins 5/10/20 %
    .venv/bin/python benchmarks/bench_corridors.py --quick    # 1024² and the real maps, 10 %
    .venv/bin/python benchmarks/bench_corridors.py --json results.json   # raw numbers too
    .venv/bin/python benchmarks/bench_corridors.py --only 4096   # the maps whose label has it

Maps: blob clutter (``maps.synthetic.blob_terrain``: smooth cost 1-3 s/m, blobs covering 2, 5
and 10 % of 1024², 10 % of 4096²), forest with lakes (``forest_terrain``: single-cell trees on
10 % of the cells, four lakes) at 1024² and 4096², start and goal by ``corner_cells``; the DFKI
track and two AcrosstheCape queries (the first query of each of the two highest buckets of
its .scen file; costs as the file's: 1 per cell, octile). ``plan_corridors`` runs at its
default options: nothing is tuned per map.

Each map runs in a fresh subprocess. In it, after one untimed warm-up of each method, rounds
alternate (in a rotating order, so that each method meets the same machine load) the plan at
every margin, one ``skimage.graph.route_through_array`` path (8-connected, geometric) and two
full navigation sweeps (``navigation_function`` from the start and from the goal); the table
gives median times and the medians of the per-round ratios. Then the routes of the 12 cheapest
sequences (``plan.route``) are compared with 12 rounds of the penalty method
(``bench.baselines.penalty_paths``) by ``bench.metrics.route_distinctness``. At 4096² another
fresh subprocess plans once and reports its peak RSS.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
DFKI = SHARED / "dfki_test_track"
CAPE = SHARED / "movingai" / "AcrosstheCape.map"
K_ROUTES = 12  # the routes of the 12 cheapest sequences, against 12 penalty rounds


# -- maps ------------------------------------------------------------------------------------
def map_specs(quick: bool) -> list[dict]:
    """The benchmark's maps: kind, size and the planner margins to time on each."""
    full = ["5%", "10%", "20%"]
    m = ["10%"] if quick else full
    specs = [
        {"kind": "blob", "n": 1024, "coverage": 0.02, "margins": m},
        {"kind": "blob", "n": 1024, "coverage": 0.05, "margins": m},
        {"kind": "blob", "n": 1024, "coverage": 0.10, "margins": m},
        {"kind": "forest", "n": 1024, "margins": m},
        {"kind": "dfki", "margins": m},
        {"kind": "cape", "rank": 0, "margins": m},
        {"kind": "cape", "rank": 1, "margins": m},
    ]
    if not quick:
        specs += [
            {"kind": "blob", "n": 4096, "coverage": 0.10, "margins": ["10%"]},
            {"kind": "forest", "n": 4096, "margins": ["10%"]},
        ]
    for s in specs:
        s["rounds"] = 5 if quick or s.get("n") == 4096 else 7
    return specs


def label(spec: dict) -> str:
    """A table label for a map spec."""
    if spec["kind"] == "blob":
        return f"blob {spec['coverage']:.0%} {spec['n']}²"
    if spec["kind"] == "forest":
        return f"forest {spec['n']}²"
    if spec["kind"] == "dfki":
        return "DFKI track 1000x341"
    return f"AcrosstheCape q{spec['rank'] + 1} 768²"


def cape_queries() -> list:
    """The first query of each of the two highest buckets of AcrosstheCape.map.scen."""
    from filterplan.maps.movingai import read_scenarios

    scen = [s for s in read_scenarios(str(CAPE) + ".scen") if not s.no_path]
    top = sorted({s.bucket for s in scen})[-2:][::-1]
    return [next(s for s in scen if s.bucket == b) for b in top]


def build(spec: dict):
    """(grid, cost array, start, goal, description) for a map spec."""
    from filterplan import CostGrid, load_map
    from filterplan.maps.synthetic import blob_terrain, corner_cells, forest_terrain

    kind = spec["kind"]
    if kind in ("blob", "forest"):
        n = spec["n"]
        if kind == "blob":
            cost = blob_terrain(n, seed=0, coverage=spec["coverage"])
        else:
            cost = forest_terrain(n, seed=0, trees=0.1, lakes=4)
        s, g = corner_cells(cost)
        return CostGrid(cost), cost, s, g, f"seed 0, start {s}, goal {g}"
    if kind == "dfki":
        grid = load_map(DFKI / "terrain.tif", classes=DFKI / "terrain_classes.txt", resolution=0.1)
        s, g = (865, 285), (76, 71)
        return grid, grid.cost, s, g, "resolution 0.1 m, start (865, 285), goal (76, 71)"
    q = cape_queries()[spec["rank"]]
    grid = load_map(CAPE)
    desc = f"bucket {q.bucket}, start {q.start}, goal {q.goal}, optimum {q.optimal_length}"
    return grid, grid.cost, q.start, q.goal, desc


# -- one map, in a fresh process -------------------------------------------------------------
def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def _methods(grid, cost, start, goal, margins):
    from skimage.graph import route_through_array

    from filterplan import navigation_function, plan_corridors

    def sweeps():
        return navigation_function(grid, start), navigation_function(grid, goal)

    def path():
        return route_through_array(
            cost, start[::-1], goal[::-1], fully_connected=True, geometric=True
        )

    out = {"path": path, "sweeps": sweeps}
    for m in margins:
        out[f"plan {m}"] = lambda m=m: plan_corridors(grid, start, goal, m)
    return out


def _time_rounds(methods: dict, rounds: int) -> tuple[dict, dict]:
    """Times of every method per round, the order rotating; the last result of each."""
    names = list(methods)
    times: dict[str, list[float]] = {k: [] for k in names}
    last = {}
    for r in range(rounds):
        order = names[r % len(names) :] + names[: r % len(names)]
        for k in order:
            t, last[k] = _timed(methods[k])
            times[k].append(t)
    return times, last


def _plan_row(plan, times, grid, optimum: float) -> dict:
    """Counts, route costs and the distinctness of one plan's routes (penalty done apart)."""
    from filterplan.errors import FilterplanError

    t_path, t_sweeps = times["path"], times["sweeps"]
    row = {
        "corridors": len(plan.corridors),
        "sequences": plan.num_sequences,
        "best_sequence_cost": plan.best_cost,
        "optimum": optimum,
    }
    t_seq, seqs = _timed(lambda: list(plan.sequences(limit=K_ROUTES)))
    routes, errors = [], []
    t_routes = time.perf_counter()
    for q in seqs:
        try:
            routes.append((q, plan.route(q, grid)))
        except FilterplanError as exc:  # a sequence without a route is a planner defect
            errors.append(f"{q.corridors}: {exc}")
    row["route_s"] = (time.perf_counter() - t_routes) / max(1, len(seqs))
    row["enumerate_s"] = t_seq
    row["route_errors"] = errors
    row["sequence_costs"] = [q.cost for q, _ in routes]
    row["route_costs"] = [r.cost for _, r in routes]
    if routes:
        gap = [abs(q.cost - r.cost) / r.cost for q, r in routes if r.cost > 0]
        row["max_cost_gap"] = max(gap, default=0.0)
        row["best_route_over_optimum"] = routes[0][1].cost / optimum - 1
        row["cheapest_route_over_optimum"] = min(r.cost for _, r in routes) / optimum - 1
    row["routes"] = [r for _, r in routes]
    row["unique_routes"] = len({tuple(r.cells) for _, r in routes})
    row["ratio_path"] = statistics.median(p / q for p, q in zip(times["plan"], t_path, strict=True))
    row["ratio_sweeps"] = statistics.median(
        p / q for p, q in zip(times["plan"], t_sweeps, strict=True)
    )
    row["plan_s"] = statistics.median(times["plan"])
    row["plan_times"] = times["plan"]
    return row


def _distinct(grid, paths, tolerance: float) -> dict:
    from filterplan.bench.metrics import route_distinctness

    if not paths:
        return {"count": 0, "greedy": 0}
    d = route_distinctness(grid, paths, tolerance=tolerance)
    return {"count": d.count, "greedy": d.greedy, "members": d.members}


def run_map(spec: dict) -> dict:
    """Everything measured on one map (see the module docstring)."""
    import filterplan.corridors.plan as P
    from filterplan.bench.baselines import penalty_paths
    from filterplan.bench.metrics import route_scale
    from filterplan.errors import FilterplanError
    from filterplan.navigation import shortest_path

    load0 = os.getloadavg()[0]
    grid, cost, start, goal, desc = build(spec)
    P.warm_up()
    methods = _methods(grid, cost, start, goal, spec["margins"])
    out: dict = {"spec": spec, "label": label(spec), "map": desc, "rounds": spec["rounds"]}
    refusals = {}
    for k in list(methods):  # untimed first run: imports, kernels, caches
        try:
            methods[k]()
        except FilterplanError as exc:
            refusals[k] = f"{type(exc).__name__}: {exc}"
            del methods[k]
    times, last = _time_rounds(methods, spec["rounds"])
    out["path_s"] = statistics.median(times["path"])
    out["sweeps_s"] = statistics.median(times["sweeps"])
    out["path_times"], out["sweeps_times"] = times["path"], times["sweeps"]
    optimum = shortest_path(grid, start, goal)
    scale = route_scale(optimum)
    out["optimum"], out["tolerance"] = optimum.cost, scale
    t_pen, pen = _timed(lambda: penalty_paths(grid, start, goal, iterations=K_ROUTES).paths)
    out["penalty"] = {
        "s": t_pen,
        "paths": len(pen),
        "exact": _distinct(grid, pen, 0),
        "tolerant": _distinct(grid, pen, scale),
    }
    out["plans"] = {}
    for m in spec["margins"]:
        if f"plan {m}" in refusals:
            out["plans"][m] = {"error": refusals[f"plan {m}"]}
            continue
        t = {"plan": times[f"plan {m}"], "path": times["path"], "sweeps": times["sweeps"]}
        row = _plan_row(last[f"plan {m}"], t, grid, optimum.cost)
        paths = row.pop("routes")
        row["exact"] = _distinct(grid, paths, 0)
        row["tolerant"] = _distinct(grid, paths, scale)
        out["plans"][m] = row
    out["load"] = [load0, os.getloadavg()[0]]
    return out


def run_rss(spec: dict) -> dict:
    """One plan at the first margin in a fresh process: time and the process's peak RSS."""
    import resource

    import filterplan.corridors.plan as P

    grid, _, start, goal, _ = build(spec)
    P.warm_up()
    t, plan = _timed(lambda: P.plan_corridors(grid, start, goal, spec["margins"][0]))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"label": label(spec), "plan_s": t, "peak_rss_mb": rss, "sequences": plan.num_sequences}


def run_count() -> dict:
    """Counting (not listing) 3**20 .. 3**60 sequences on a 20..60-stage crossing graph."""
    from filterplan.corridors.enumeration import Crossing, count_sequences

    rows = []
    for stages in (20, 40, 60):
        cs = []
        for s in range(stages):
            for k, w in enumerate((100, 101, 102)):
                cs.append(Crossing(f"c{s}_{k}", 1, f"p{s}", f"p{s + 1}", w))
                cs.append(Crossing(f"c{s}_{k}", -1, f"p{s + 1}", f"p{s}", w))
        target = f"p{stages}"
        bound = 100 * stages + 2 * stages  # admits every combination
        times = []
        for _ in range(5):
            t = time.perf_counter()
            total = count_sequences(cs, "p0", target, bound).total
            times.append(time.perf_counter() - t)
        rows.append({"stages": stages, "sequences": total, "median_s": statistics.median(times)})
    return {"rows": rows}


# -- the parent: run the children, print the tables ------------------------------------------
def _child(task: str, spec: dict | None, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--child", task, json.dumps(spec)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"failed": f"no answer within {timeout:.0f} s"}
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"failed": f"exit {r.returncode}: {tail}"}
    return json.loads(r.stdout.strip().splitlines()[-1])


def _fmt(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}f}" if isinstance(x, float) and math.isfinite(x) else str(x)


def print_tables(maps: list[dict], rss: list[dict], count: dict | None) -> None:
    """The results as markdown tables (stdout)."""
    print(
        "| map | margin | plan (s) | one path (s) | two sweeps (s) | plan / path | "
        "plan / sweeps | corridors | sequences | distinct routes: filterplan / penalty "
        "(cells in common) | (within r cells) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|:---:|:---:|")
    for x in maps:
        if "failed" in x:
            print(f"| {x['label']} | | failed: {x['failed']} | | | | | | | | |")
            continue
        pen = x["penalty"]
        for m, p in x["plans"].items():
            head = f"| {x['label']} | {m} |"
            if "error" in p:
                print(f"{head} **{p['error']}** | {x['path_s']:.3f} | {x['sweeps_s']:.3f} | "
                      "| | | | | |")  # fmt: skip
                continue
            print(
                f"{head} {p['plan_s']:.3f} | {x['path_s']:.3f} | {x['sweeps_s']:.3f} | "
                f"{p['ratio_path']:.2f} | {p['ratio_sweeps']:.2f} | {p['corridors']} | "
                f"{p['sequences']} | {p['exact']['count']} / {pen['exact']['count']} | "
                f"{p['tolerant']['count']} / {pen['tolerant']['count']} (r={x['tolerance']}) |"
            )
    print()
    print("| 4096² map | plan in a fresh process (s) | peak RSS (MB) |")
    print("|---|---:|---:|")
    for r in rss:
        if "failed" in r:
            print(f"| {r['label']} | failed: {r['failed']} | |")
        else:
            print(f"| {r['label']} | {r['plan_s']:.2f} | {r['peak_rss_mb']:.0f} |")
    print()
    _print_routes(maps)
    print()
    for line in targets(maps, rss):
        print(line)
    if count:
        print()
        print("| stages | sequences counted | median time (s) |")
        print("|---|---|---|")
        for row in count["rows"]:
            print(f"| {row['stages']} | {row['sequences']} | {row['median_s']:.4f} |")


def _print_routes(maps: list[dict]) -> None:
    print(
        "| map | margin | optimum (s) | best sequence: cost / its route (s) | best route "
        "over optimum | max \\|cost - route cost\\| / route cost (12 cheapest) | "
        "different cell chains among them | plan.route per sequence (s) | sequences without "
        "a route | penalty: paths, time (s) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for x in maps:
        if "failed" in x:
            continue
        pen = x["penalty"]
        for m, p in x["plans"].items():
            if "error" in p or not p["route_costs"]:
                continue
            print(
                f"| {x['label']} | {m} | {x['optimum']:.1f} | {p['sequence_costs'][0]:.1f} / "
                f"{p['route_costs'][0]:.1f} | {p['best_route_over_optimum']:+.3%} | "
                f"{p['max_cost_gap']:.2%} | {p['unique_routes']} of {len(p['route_costs'])} | "
                f"{p['route_s']:.3f} | {len(p['route_errors'])} | "
                f"{pen['paths']}, {pen['s']:.1f} |"
            )


def targets(maps: list[dict], rss: list[dict]) -> list[str]:
    """Issue 10's speed targets, each said to be met or not, with the numbers."""

    def verdict(ok: bool) -> str:
        return "met" if ok else "**NOT met**"

    out = []
    for x in maps:
        p = x.get("plans", {}).get("10%", {})
        if x.get("spec", {}).get("n") != 1024 or "ratio_path" not in p:
            continue
        out.append(
            f"- {x['label']}, 10 %: plan <= 1.5x one path {verdict(p['ratio_path'] <= 1.5)} "
            f"({p['ratio_path']:.2f}x); <= 3x two sweeps {verdict(p['ratio_sweeps'] <= 3)} "
            f"({p['ratio_sweeps']:.2f}x)"
        )
    for r in rss:
        if "failed" in r:
            out.append(f"- {r['label']}: **failed** ({r['failed']})")
            continue
        x = next((m for m in maps if m["label"] == r["label"]), {})
        timed = x.get("plans", {}).get("10%", {}).get("plan_s", math.nan)
        ok = r["plan_s"] <= 15 and timed <= 15
        out.append(
            f"- {r['label']}: plan <= 15 s {verdict(ok)} ({r['plan_s']:.1f} s in a fresh "
            f"process, median {timed:.1f} s in the paired runs); <= 4 GB "
            f"{verdict(r['peak_rss_mb'] <= 4096)} ({r['peak_rss_mb']:.0f} MB peak RSS)"
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1024² and the real maps, margin 10 %%")
    ap.add_argument("--json", type=Path, help="also write the raw results to this file")
    ap.add_argument(
        "--only", metavar="TEXT", help="only the maps whose label holds TEXT (e.g. 4096)"
    )
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        task, spec = args.child[0], json.loads(args.child[1])
        out = {"map": run_map, "rss": run_rss}.get(task, lambda _: run_count())(spec)
        print(json.dumps(out))
        return
    specs = map_specs(args.quick)
    if args.only:
        specs = [s for s in specs if args.only in label(s)]
        if not specs:
            ap.error(f"--only {args.only!r}: no map's label holds it")
    if not SHARED.is_dir():
        print(f"note: {SHARED} not found, the real maps are skipped", file=sys.stderr)
        specs = [s for s in specs if s["kind"] in ("blob", "forest")]
    maps, rss = [], []
    for s in specs:
        maps.append(_child("map", s, 7200) | {"label": label(s)})
        print(json.dumps(maps[-1]), file=sys.stderr, flush=True)
        if s.get("n") == 4096:
            rss.append(_child("rss", s, 3600) | {"label": label(s)})
            print(json.dumps(rss[-1]), file=sys.stderr, flush=True)
    count = _child("count", None, 600)
    if args.json:
        args.json.write_text(json.dumps({"maps": maps, "rss": rss, "count": count}, indent=1))
    print_tables(maps, rss, None if "failed" in count else count)


if __name__ == "__main__":
    main()

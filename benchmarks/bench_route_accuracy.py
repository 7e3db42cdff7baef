"""How well a plan's costs stand for routes: 20 cheapest sequences per plan, default options.

For the maps of docs/benchmarks.md (DFKI track, the outdoor demo, two AcrosstheCape queries,
rmtst01's longest query, blob clutter, the forest) at margins 5, 10 and 20 %: the first route
against the grid optimum, |cost - route cost| / route cost with ``cost`` what the plan says
without the map (crossing plus connection costs; median, worst, share over 0.5 %; the same
share and worst with crossing costs alone), and how many sequences share their route with
another. One JSON line per plan, then a
Markdown table (docs/corridors.md, "Accuracy").

    .venv/bin/python benchmarks/bench_route_accuracy.py --json accuracy.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
MARGINS = ("5%", "10%", "20%")
LIMIT = 20


def cases() -> list[tuple[str, object]]:
    """(name, (grid, start, goal)) for every map, built lazily by ``grid_of``."""
    out: list[tuple[str, object]] = [("DFKI track", {"kind": "dfki"}), ("outdoor", "outdoor")]
    out += [(f"AcrosstheCape q{r + 1}", {"kind": "cape", "rank": r}) for r in (0, 1)]
    out.append(("rmtst01", "rmtst01"))
    for n, cov in ((512, 0.05), (512, 0.10), (1024, 0.02), (1024, 0.10), (1024, 0.20)):
        out.append((f"blob {n}² {cov:.0%}", {"kind": "blob", "n": n, "coverage": cov}))
    out.append(("forest 1024²", {"kind": "forest", "n": 1024}))
    return out


def grid_of(spec: object):
    """(grid, start, goal) of a case."""
    if isinstance(spec, dict):
        from bench_corridors import build

        grid, _, s, g, _ = build(spec)
        return grid, s, g
    if spec == "outdoor":
        from filterplan.missions.run import Mission
        from filterplan.missions.scenario import load_scenario

        m = Mission.of(load_scenario(HERE.parent / "domains" / "scenarios" / "outdoor.yaml"))
        return m.grid, m.start, m.goal
    from filterplan.bench.experiments import load_grid, long_queries

    s, g = long_queries(str(spec), 1)[0]
    return load_grid(str(spec)), s, g


def measure(name: str, grid, start, goal, margin: str) -> dict:
    """One plan's row."""
    from filterplan import plan_corridors
    from filterplan.navigation import shortest_path

    optimum = shortest_path(grid, start, goal).cost
    plan = plan_corridors(grid, start, goal, margin)
    seqs = list(plan.sequences(limit=LIMIT))
    routes = [plan.route(q, grid) for q in seqs]
    err = np.array([abs(q.cost - r.cost) / r.cost for q, r in zip(seqs, routes, strict=True)])
    alone = np.array(
        [abs(q.crossing_cost - r.cost) / r.cost for q, r in zip(seqs, routes, strict=True)]
    )
    return {
        "map": name,
        "margin": margin,
        "first": (routes[0].cost - optimum) / optimum,
        "median": float(np.median(err)),
        "worst": float(err.max()),
        "over": float((err > 0.005).mean()),
        "worst_crossing": float(alone.max()),
        "over_crossing": float((alone > 0.005).mean()),
        "n": len(seqs),
        "shared": len(routes) - len({tuple(r.cells) for r in routes}),
    }


def table(rows: list[dict]) -> str:
    """The Markdown table of docs/corridors.md."""
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r["map"]].append(r)
    lines = [
        "| map | first route vs optimum | median error | worst error | over 0.5 % "
        "| crossing costs alone: worst, over 0.5 % | sharing a route |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, rs in by.items():

        def span(key: str, scale: float = 100.0, fmt: str = ".2f", rs=rs) -> str:
            v = [r[key] * scale for r in rs]
            return f"{min(v):{fmt}}–{max(v):{fmt}} %"

        shared = f"{sum(r['shared'] for r in rs)} of {sum(r['n'] for r in rs)}"
        lines.append(
            f"| {name} | {span('first')} | {span('median')} | {span('worst', fmt='.1f')} "
            f"| {span('over', fmt='.0f')} "
            f"| {span('worst_crossing', fmt='.1f')}, {span('over_crossing', fmt='.0f')} "
            f"| {shared} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON lines")
    args = ap.parse_args(argv)
    rows = []
    for name, spec in cases():
        grid, s, g = grid_of(spec)
        for m in MARGINS:
            rows.append(measure(name, grid, s, g, m))
            print(json.dumps(rows[-1]), flush=True)
    if args.json:
        Path(args.json).write_text("".join(json.dumps(r) + "\n" for r in rows))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

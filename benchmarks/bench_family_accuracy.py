"""Crossing costs against routes on the worlds of a mission family (maps and queries nobody
placed by hand), default options.

For every world of the family (``missions.family.sample_world_of``; the map without its
uncertain patches): the first sequence's route (``CorridorPlan.route``'s default, the cheaper
of the two rules), tube route and route by homotopy class against the grid optimum, the first
sequence's crossing cost against the optimum, and |cost - route cost| / route cost over the 10
cheapest sequences, with ``cost`` what the plan says without the map (crossing costs plus
connection costs, :mod:`filterplan.corridors.connections`; ``over_crossing``: the share over
0.5 % with crossing costs alone; ``over_tube``: with tube routes). Default routes. One JSON
line per world, then a summary (docs/corridors.md, "Accuracy").

    .venv/bin/python benchmarks/bench_family_accuracy.py --json family-accuracy.jsonl
    .venv/bin/python benchmarks/bench_family_accuracy.py --worlds 0:40   # a slice
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

LIMIT = 10
TOLERANCE = 1e-3  # a first route or crossing cost this far above the optimum counts


def measure(spec, index: int) -> dict:
    """One world's row (``error`` instead when the world cannot be sampled here)."""
    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.errors import FilterplanError
    from filterplan.missions.family import sample_world_of
    from filterplan.navigation import shortest_path

    try:
        m = sample_world_of(spec, index).mission
    except FilterplanError as e:
        return {"world": index, "error": str(e)}
    grid = m.grid.copy(unknown=np.zeros(m.grid.shape, dtype=bool))
    plan = plan_corridors_full(grid, m.start, m.goal, m.margin).plan
    optimum = shortest_path(grid, m.start, m.goal).cost
    seqs = plan.k_best(LIMIT)
    routes = [plan.route(q, grid).cost for q in seqs]
    tubes = [plan.route(q, grid, by="cuts").cost for q in seqs]
    err = [abs(q.cost - r) / r for q, r in zip(seqs, routes, strict=True)]
    err_crossing = [abs(q.crossing_cost - r) / r for q, r in zip(seqs, routes, strict=True)]
    err_tube = [abs(q.cost - r) / r for q, r in zip(seqs, tubes, strict=True)]
    return {
        "world": index,
        "map": m.name.rsplit("-w", 1)[0],
        "first": routes[0] / optimum - 1,
        "first_tube": tubes[0] / optimum - 1,
        "first_homotopy": plan.route(seqs[0], grid, by="homotopy").cost / optimum - 1,
        "first_crossing": seqs[0].crossing_cost / optimum - 1,
        "median": float(np.median(err)),
        "worst": float(max(err)),
        "over": float(np.mean(np.asarray(err) > 0.005)),
        "over_crossing": float(np.mean(np.asarray(err_crossing) > 0.005)),
        "worst_crossing": float(max(err_crossing)),
        "over_tube": float(np.mean(np.asarray(err_tube) > 0.005)),
        "n": len(seqs),
    }


def summary(rows: list[dict]) -> str:
    """The lines docs/corridors.md quotes."""
    ok = [r for r in rows if "first" in r]

    def above(key: str) -> list[int]:
        return [r["world"] for r in ok if r[key] > TOLERANCE]

    worst = np.array([r["worst"] for r in ok])
    over = np.array([r["over"] for r in ok])
    return "\n".join(
        [
            f"worlds planned: {len(ok)} (of {len(rows)})",
            f"first route > 0.1 % above the optimum: {above('first')}",
            f"first tube route > 0.1 % above: {above('first_tube')}",
            f"first route by homotopy > 0.1 % above: {above('first_homotopy')}",
            f"first crossing cost > 0.1 % above: {len(above('first_crossing'))} worlds",
            f"sequences over 0.5 % off their route: {100 * over.mean():.1f} % "
            f"(worlds with one: {int((worst > 0.005).sum())}); worst {100 * worst.max():.1f} %, "
            f"median of the worlds' medians {100 * np.median([r['median'] for r in ok]):.3f} %",
            f"with crossing costs alone: {100 * np.mean([r['over_crossing'] for r in ok]):.1f} % "
            f"over 0.5 %, worst {100 * max(r['worst_crossing'] for r in ok):.1f} %",
            f"with tube routes: {100 * np.mean([r['over_tube'] for r in ok]):.1f} % over 0.5 %",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    from filterplan.missions.family import DEFAULT_FAMILY, load_family

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default=str(DEFAULT_FAMILY), help="family spec (YAML)")
    ap.add_argument("--worlds", default="0:320", help="world indices FIRST:LAST (LAST excluded)")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON lines")
    args = ap.parse_args(argv)
    first, last = (int(v) for v in args.worlds.split(":"))
    spec = load_family(args.family)
    rows = []
    for i in range(first, last):
        rows.append(measure(spec, i))
        print(json.dumps(rows[-1]), flush=True)
    if args.json:
        Path(args.json).write_text("".join(json.dumps(r) + "\n" for r in rows))
    print(summary(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``make demo``: the main job on the embedded default map, end to end.

Run as ``python -m filterplan.demo --out DIR``. Writes figures and files into DIR and prints a
short summary of every stage.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

__all__ = ["main"]

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def _step(title: str) -> None:
    print(f"\n== {title}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the demo; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m filterplan.demo", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("demo-output"))
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)

    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.maps.generate import (
        DEFAULT_GOAL,
        DEFAULT_START,
        default_map_path,
        load_default_map,
    )
    from filterplan.navigation import extract_path, navigation_function, warm_up
    from filterplan.plotting import plot_navigation, plot_plan

    t0 = time.perf_counter()
    warm_up()
    print(f"navigation kernels ready in {time.perf_counter() - t0:.2f} s (numba cache)")

    _step("Map")
    grid = load_default_map()
    s = grid.summary()
    print(
        f"{default_map_path()}: {s['width']} x {s['height']} cells at {s['resolution']} m/cell, "
        f"passable {s['passable_fraction']:.1%}"
    )
    for c in s.get("classes", []):
        print(f"  {c['name']:<12} {c['max_speed']:>5} m/s  {c['cells']:>6} cells")

    _step("Navigation function and one optimal path")
    t = time.perf_counter()
    nav = navigation_function(grid, DEFAULT_START)
    path = extract_path(grid, nav, DEFAULT_GOAL)
    dt = time.perf_counter() - t
    plot_navigation(grid, nav, path, out / "navigation.png")
    print(
        f"start {DEFAULT_START} -> goal {DEFAULT_GOAL}: optimal {path.cost:.1f} s over "
        f"{len(path.cells)} cells ({dt * 1000:.0f} ms); figure {out / 'navigation.png'}"
    )

    _step("Corridor plan (margin 10%)")
    t = time.perf_counter()
    res = plan_corridors_full(grid, DEFAULT_START, DEFAULT_GOAL, "10%")
    dt = time.perf_counter() - t
    plan = res.plan
    plan.save(out / "plan.json")
    (out / "plan.geojson").write_text(json.dumps(plan.to_geojson()) + "\n")
    plot_plan(grid, res, out / "plan.png")
    best = plan.best()
    print(
        f"{len(plan.corridors)} corridors, {len(plan.end_regions)} end regions, "
        f"{plan.num_sequences} near-optimal sequences in {dt:.2f} s"
    )
    print(f"best sequence ({best.cost:.1f} s): {' '.join(best.corridors)}")
    for q in plan.k_best(5)[1:]:
        print(f"  alternative ({q.cost:.1f} s): {' '.join(q.corridors)}")
    print(f"files: {out / 'plan.json'}, {out / 'plan.geojson'}, figure {out / 'plan.png'}")

    if (SHARED / "dfki_test_track" / "terrain.tif").exists():
        _step("DFKI test track (the paper's figure 3), margin 10%")
        from filterplan.maps.io import load_map

        d = SHARED / "dfki_test_track"
        dgrid = load_map(d / "terrain.tif", classes=d / "terrain_classes.txt", resolution=0.1)
        t = time.perf_counter()
        dres = plan_corridors_full(dgrid, (865, 285), (76, 71), "10%")
        dt = time.perf_counter() - t
        dres.plan.save(out / "dfki_plan.json")
        plot_plan(dgrid, dres, out / "dfki_plan.png")
        print(
            f"optimal {dres.plan.optimal_cost:.1f} s; {len(dres.plan.corridors)} corridors, "
            f"{dres.plan.num_sequences} sequences in {dt:.2f} s; figure {out / 'dfki_plan.png'}"
        )
    else:
        print(f"\n(skipping the DFKI test track: {SHARED} not found)")
    print(f"\ndemo finished in {time.perf_counter() - t0:.1f} s; outputs in {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

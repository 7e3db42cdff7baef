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


def _step(title: str) -> None:
    print(f"\n== {title}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the demo; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m filterplan.demo", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("demo-output"))
    args = ap.parse_args(argv)
    out: Path = args.out
    from filterplan.errors import InputError
    from filterplan.resources import DATA_ENV, data_path, domain_path

    try:  # a wrong FILTERPLAN_DATA is refused before any work, in one line
        dfki = data_path("dfki_test_track", "terrain.tif")
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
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
    first = plan.k_best(5, grid=grid)  # with the map: each sequence's cost is its route's
    best = first[0]
    print(
        f"{len(plan.corridors)} corridors, {len(plan.end_regions)} end regions, "
        f"{plan.num_sequences} near-optimal sequences in {dt:.2f} s"
    )
    print(f"best sequence (route {best.cost:.1f} s): {' '.join(best.corridors)}")
    for q in first[1:]:
        print(f"  alternative (route {q.cost:.1f} s): {' '.join(q.corridors)}")
    print(f"files: {out / 'plan.json'}, {out / 'plan.geojson'}, figure {out / 'plan.png'}")

    _step("Symbolic export: one atomic action per corridor crossing")
    from filterplan.symbolic import solve, to_problem, write_pddl

    exported = to_problem(plan, kind="classical")
    dom, prob = write_pddl(exported, out / "pddl")
    lines = dom.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if ":action" in line)
    print(f"{dom} ({len(lines)} lines), {prob}; the crossing action:")
    for line in lines[start : start + 7]:
        print("   " + line)
    t = time.perf_counter()
    result = solve(exported, "fast-downward-opt")
    if result.cost is None:
        print(f"error: fast-downward-opt found no plan ({result.status})", file=sys.stderr)
        return 1
    print(
        f"fast-downward-opt: {result.status}, cost {result.cost:g} plan units "
        f"({result.cost / plan.cost_scale:.1f} s) in {time.perf_counter() - t:.1f} s: "
        f"{' '.join(result.corridors or [])}"
    )

    _step("Mission scenario: a UAV can survey the unknown patch before the rover gets there")
    from filterplan.missions.plot import plot_mission
    from filterplan.missions.run import run_mission
    from filterplan.missions.scenario import load_scenario
    from filterplan.missions.survey import build_survey_problem, solve_survey

    scen_path = domain_path("scenarios", "outdoor.yaml")
    scenario = load_scenario(scen_path)
    sres = scenario.plan()
    t = time.perf_counter()
    task_plan = solve_survey(build_survey_problem(scenario, sres))
    print(
        f"{scen_path.name}: tamer task plan, makespan {task_plan.makespan:.1f} s "
        f"({time.perf_counter() - t:.1f} s):"
    )
    for a in task_plan.actions:
        what = (
            f"survey {a.region}"
            if a.kind == "survey"
            else f"cross {a.corridor} {a.from_place} -> {a.to_place}"
        )
        print(f"  t={a.start:7.1f} s  {a.robot:<6} {what:<28} ({a.duration:.1f} s)")

    scen_dir = scen_path.parent
    for name, seed in (("outdoor", 2), ("crossroads", 2)):
        scen = scenario if name == "outdoor" else load_scenario(scen_dir / f"{name}.yaml")
        _step(
            f"Missions side by side on {name}.yaml (seed {seed}): filter (choices left open) "
            "vs moveto (one path)"
        )
        rows = []
        for strategy in ("filter", "moveto"):
            r = run_mission(scen, strategy=strategy, seed=seed)
            rows.append(r)
            plot_mission(r, out / f"mission_{name}_{strategy}.png", scenario=scen)
        print(f"world: {rows[0].world}")
        print(f"{'':<22}{'filter':>10}{'moveto':>10}")
        for field in (
            "success",
            "mission_time",
            "distance",
            "replans",
            "path_switches",
            "choices_made",
            "choices_informed",
            "surveys",
        ):
            vals = [getattr(r, field) for r in rows]
            cells = [f"{v:>10.1f}" if isinstance(v, float) else f"{v!s:>10}" for v in vals]
            print(f"{field:<22}{''.join(cells)}")
        print(
            f"figures: {out / f'mission_{name}_filter.png'}, {out / f'mission_{name}_moveto.png'}"
        )

    if dfki is not None:
        _step("DFKI test track (the paper's figure 3), margin 10%")
        from filterplan.maps.io import load_map

        d = dfki.parent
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
        print(
            f"\n(skipping the DFKI test track: no dfki_test_track in the data folder; "
            f"set {DATA_ENV} to a folder that has it)"
        )
    print(f"\ndemo finished in {time.perf_counter() - t0:.1f} s; outputs in {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

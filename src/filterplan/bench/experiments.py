"""The experiments: which maps and queries, the work of one task, and the post-processing.

An experiment is a :class:`Plan` of picklable tasks (module-level functions and plain
arguments) that :mod:`filterplan.bench.runner` runs on Dask, and a ``finish`` step that turns
the task results into a tidy table, a summary and figures. Every random draw comes from a
generator seeded by the task's own key, so results do not depend on which worker ran what.

* ``alternatives``: every method of :mod:`filterplan.bench.baselines` on every query, scored by
  :mod:`filterplan.bench.metrics` (deterministic; ``seeds`` is ignored).
* ``stability``: per-cell cost noise (uniform +-p %, p = 1..5) or a jittered start; the single
  optimal path against the corridor plan.
* ``missions``: ``filter`` against ``moveto`` over seeds on every shipped scenario (needs
  ``filterplan.missions.run.run_mission``).
"""

from __future__ import annotations

import math
import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from filterplan.errors import FilterplanError, InputError
from filterplan.maps.grid import CostGrid
from filterplan.resources import data_dir, domain_path

__all__ = [
    "EXPERIMENTS",
    "Experiment",
    "Plan",
    "Task",
    "crossroads_grid",
    "crossroads_query",
    "data_dir",
    "get_experiment",
    "load_grid",
    "long_queries",
    "scenario_dir",
]

#: Margin of the corridor plan (and of the homotopy baseline's bound) in every experiment.
MARGIN = "10%"
#: Paths per method in the alternatives experiment (the optimum included).
K = 10
#: Sequences realised by the ``corridors-all`` method (all of them on most queries).
ALL_SEQUENCES = 40
#: Route classes are matched against at most this many of a plan's cheapest sequences.
MAX_SEQUENCES = 20000


def scenario_dir() -> Path:
    """Mission scenarios: ``$FILTERPLAN_SCENARIOS``, else the packaged ``domains/scenarios``."""
    env = os.environ.get("FILTERPLAN_SCENARIOS")
    return Path(env) if env else domain_path("scenarios")


# -- maps and queries ------------------------------------------------------------------------
def crossroads_grid(n: int = 400, *, radius: float = 0.2, resolution: float = 0.5) -> CostGrid:
    """An n x n map of uniform terrain (1 s/m) with one disc obstacle in the middle.

    With :func:`crossroads_query` start and goal lie on the disc's axis of symmetry, so the
    routes north and south of it cost exactly the same: the case where an optimal planner is
    most unstable.
    """
    if n < 20:
        raise InputError(f"crossroads map needs n >= 20 cells, got {n}")
    c = np.ones((n, n))
    yy, xx = np.ogrid[:n, :n]
    # Centred on the start-goal row (n // 2) and midway between their columns, so that the
    # mirror image of a path about that row is a path of exactly the same cost.
    cx, cy = (n - 1) / 2.0, n // 2
    c[(xx - cx) ** 2 + (yy - cy) ** 2 <= (radius * n) ** 2] = np.inf
    return CostGrid(c, resolution=resolution, name=f"crossroads-{n}")


def crossroads_query(n: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Start and goal of the crossroads map: on the middle row, 10 % in from each side."""
    m = round(0.1 * n)
    row = n // 2
    return (m, row), (n - 1 - m, row)


@lru_cache(maxsize=8)
def load_grid(name: str) -> CostGrid:
    """A benchmark map by name: ``crossroads-N``, ``dfki`` or a MovingAI map's stem."""
    if name.startswith("crossroads-"):
        return crossroads_grid(int(name.split("-", 1)[1]))
    d = data_dir()
    if d is None:
        raise InputError(f"map {name!r} needs the shared data folder (set FILTERPLAN_DATA)")
    from filterplan.maps import load_map, read_movingai_map

    if name == "dfki":
        t = d / "dfki_test_track"
        return load_map(t / "terrain.tif", classes=t / "terrain_classes.txt", resolution=0.1)
    path = d / "movingai" / f"{name}.map"
    if not path.is_file():
        raise InputError(f"unknown benchmark map {name!r}")
    return read_movingai_map(path)


def long_queries(name: str, count: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``count`` MovingAI problems with long optimal lengths and well-separated ends.

    Problems are taken longest first; one is skipped when its start and goal both lie within
    10 % of the map's size of an already chosen problem's (in either orientation).
    """
    from filterplan.maps import read_scenarios

    d = data_dir()
    if d is None:
        raise InputError("MovingAI queries need the shared data folder (set FILTERPLAN_DATA)")
    scen = [s for s in read_scenarios(d / "movingai" / f"{name}.map.scen") if not s.no_path]
    scen.sort(key=lambda s: (-s.optimal_length, s.start, s.goal))
    sep = 0.1 * max(scen[0].width, scen[0].height) if scen else 0.0
    out: list[tuple[tuple[int, int], tuple[int, int]]] = []

    def close(a, b):
        return math.dist(a, b) < sep

    for s in scen:
        if any(
            (close(s.start, a) and close(s.goal, b)) or (close(s.start, b) and close(s.goal, a))
            for a, b in out
        ):
            continue
        out.append((s.start, s.goal))
        if len(out) == count:
            break
    return out


def _queries(maps: list[tuple]) -> list[dict[str, Any]]:
    """(map name, number of queries[, margin]) -> query dicts; maps without data are skipped.

    A margin other than :data:`MARGIN` is part of the query's name (``q0@20%``).
    """
    out = []
    for name, count, *rest in maps:
        margin = rest[0] if rest else MARGIN
        if name.startswith("crossroads-"):
            s, g = crossroads_query(int(name.split("-", 1)[1]))
            pairs = [(s, g)]
        elif data_dir() is None:
            continue
        elif name == "dfki":
            pairs = [((865, 285), (76, 71))]
        else:
            pairs = long_queries(name, count)
        for k, (s, g) in enumerate(pairs[:count]):
            q = f"q{k}" if margin == MARGIN else f"q{k}@{margin}"
            out.append(
                {"map": name, "query": q, "start": tuple(s), "goal": tuple(g), "margin": margin}
            )
    return out


def _seed(*parts: Any) -> np.random.Generator:
    """A generator seeded by a task's key (strings hashed with CRC-32, stable across runs)."""
    ints = [p if isinstance(p, int) else zlib.crc32(str(p).encode()) for p in parts]
    return np.random.default_rng(np.random.SeedSequence(ints))


# -- plans -----------------------------------------------------------------------------------
@dataclass
class Task:
    """One unit of work: ``fn(base_result, **kwargs)`` if ``base`` else ``fn(**kwargs)``."""

    key: str
    fn: Callable[..., dict[str, Any]]
    kwargs: dict[str, Any]
    base: str | None = None


@dataclass
class Plan:
    """Shared preparatory tasks (``bases``, by key) and the tasks that use them."""

    bases: dict[str, Task] = field(default_factory=dict)
    tasks: list[Task] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)


class Experiment:
    """Base class: ``plan`` lists the tasks, ``finish`` writes the outputs."""

    name = ""
    description = ""
    default_seeds = (1, 1)  # (quick, full)
    uses_seeds = True
    #: False if tasks must not share a process (the runner then always uses processes)
    thread_safe = True

    def plan(self, *, quick: bool, seeds: int) -> Plan:  # pragma: no cover - abstract
        """The tasks of one run."""
        raise NotImplementedError

    def finish(
        self, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], out_dir: Path
    ) -> Any:
        """Turn task results (in task order) into a DataFrame; write extra tables and figures."""
        import pandas as pd

        return pd.DataFrame([r["row"] for r in results])

    #: columns of the per-group summary, and of the overall one (across maps or scenarios)
    group_by: tuple[str, ...] = ()
    overall_by: tuple[str, ...] = ()
    #: column -> ("higher" | "lower" is better, label)
    metrics: dict[str, tuple[str, str]] = {}
    #: metrics that are 0/1 outcomes (Wilson intervals)
    rates: frozenset[str] = frozenset()


# -- alternatives ----------------------------------------------------------------------------
_METHODS: dict[str, tuple[str, dict[str, Any]]] = {
    "optimal": ("optimal", {}),
    "ksp": ("ksp", {"k": K}),
    "penalty": ("penalty", {"iterations": K, "factor": 1.4}),
    "penalty-wide": ("penalty", {"iterations": K, "factor": 1.4, "radius": "route"}),
    "homotopy": ("homotopy", {"k": K, "margin": "query"}),
    "corridors": ("corridors", {"k": K, "margin": "query"}),
    # the plan is a set, not a top-k list: its sequences beyond the 10 cheapest, up to a cap
    "corridors-all": ("corridors", {"k": ALL_SEQUENCES, "margin": "query"}),
}


def alternatives_task(
    map: str, query: str, start, goal, method: str, margin: str = MARGIN
) -> dict[str, Any]:
    """Run one method on one query and score its paths."""
    import time

    from filterplan.bench.baselines import run_method
    from filterplan.bench.metrics import AlternativeEvaluator, alternative_graph_measures

    grid = load_grid(map)
    impl, options = _METHODS[method]
    ev = AlternativeEvaluator(grid, start, goal)
    special = {"route": ev.radius, "query": margin}
    options = {k: special.get(v, v) if isinstance(v, str) else v for k, v in options.items()}
    row: dict[str, Any] = {"map": map, "query": query, "margin": margin, "method": method}
    t0 = time.perf_counter()
    try:
        alts = run_method(impl, grid, start, goal, **options)
    except FilterplanError as exc:
        row.update(status="refused", detail=str(exc), n_paths=0)
        return {"row": row, "timing": {"method_s": time.perf_counter() - t0}, "paths": []}
    t1 = time.perf_counter()
    checks = [ev.check(p) for p in alts.paths]
    alt = [c for c in checks if c.admissible]
    from filterplan.bench.baselines import homotopy_classes

    sigs = homotopy_classes(grid, start, goal, alts.paths, margin=margin)
    bounded = {sig for sig, c in zip(sigs, checks, strict=True) if c.stretch_ok}
    fine = alternative_graph_measures(grid, alts.paths, ev.optimum.cost)
    coarse = alternative_graph_measures(grid, alts.paths, ev.optimum.cost, block=ev.radius)
    row.update(
        status="ok",
        detail="",
        n_paths=len(alts.paths),
        admissible=len(alt),
        distinct=ev.distinct(alts.paths),
        classes=len(bounded),
        best_alt_stretch=min((c.stretch for c in alt), default=math.nan),
        max_stretch=max((c.stretch for c in checks), default=math.nan),
        route_scale_cells=ev.radius,
        total_distance=fine["total_distance"],
        average_distance=fine["average_distance"],
        decision_edges=fine["decision_edges"],
        total_distance_coarse=coarse["total_distance"],
        average_distance_coarse=coarse["average_distance"],
        decision_edges_coarse=coarse["decision_edges"],
        sequences=alts.info.get("sequences", math.nan),
        unrealised=alts.info.get("unrealised", math.nan),
        holes=alts.info.get("holes", math.nan),
    )
    paths = [
        {
            "map": map,
            "query": query,
            "method": method,
            "rank": k,
            **c.model_dump(),
            "admissible": c.admissible,
        }
        for k, c in enumerate(checks)
    ]
    timing = {"method_s": t1 - t0, "metrics_s": time.perf_counter() - t1}
    cells = [np.asarray(p.cells, dtype=np.int32) for p in alts.paths]
    return {"row": row, "timing": timing, "paths": paths, "cells": cells}


class Alternatives(Experiment):
    name = "alternatives"
    description = "how many genuinely different near-optimal routes each planner offers"
    uses_seeds = False
    group_by = ("map", "margin", "method")
    overall_by = ("method",)
    metrics = {
        "n_paths": ("higher", "paths returned"),
        "admissible": ("higher", "admissible alternatives"),
        "distinct": ("higher", "distinct admissible routes"),
        "classes": ("higher", "homotopy classes covered (stretch-bounded paths)"),
        "total_distance_coarse": ("higher", "totalDistance (route scale)"),
        "average_distance_coarse": ("lower", "averageDistance (route scale)"),
        "decision_edges_coarse": ("lower", "decisionEdges (route scale)"),
        "total_distance": ("higher", "totalDistance (grid edges)"),
        "decision_edges": ("lower", "decisionEdges (grid edges)"),
    }

    def plan(self, *, quick: bool, seeds: int) -> Plan:
        """Maps x queries x methods."""
        maps: list[tuple[str, int] | tuple[str, int, str]]
        if quick:
            maps = [("crossroads-32", 1), ("rmtst01", 1)]
        else:
            maps = [
                ("crossroads-60", 1),
                ("crossroads-400", 1),
                ("crossroads-400", 1, "20%"),
                ("dfki", 1),
                ("rmtst01", 3),
                ("AcrosstheCape", 3),
            ]
        p = Plan(settings={"margin": MARGIN, "k": K, "methods": list(_METHODS)})
        for q in _queries(maps):
            for m in _METHODS:
                key = f"alt-{q['map']}-{q['query']}-{m}"
                p.tasks.append(Task(key, alternatives_task, {**q, "method": m}))
        return p

    def finish(
        self, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], out_dir: Path
    ) -> Any:
        """results.csv (one row per map, query, method), paths.csv and figures."""
        import pandas as pd

        df = pd.DataFrame([r["row"] for r in results])
        paths = pd.DataFrame([p for r in results for p in r["paths"]])
        paths.to_csv(out_dir / "paths.csv", index=False, float_format="%.10g")
        alternatives_figures(df, plan, results, out_dir / "figures")
        return df


# -- stability -------------------------------------------------------------------------------
def _sequence_cells(plan: Any, seq: Any) -> np.ndarray:
    from filterplan.corridors.model import FORWARD

    parts = []
    for cid, d in zip(seq.corridors, seq.directions, strict=True):
        m = np.asarray(plan.corridor[cid].median, dtype=np.int64)
        parts.append(m if d == FORWARD else m[::-1])
    return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)


def stability_base(map: str, query: str, start, goal, margin: str = MARGIN) -> dict[str, Any]:
    """The unperturbed optimum and corridor plan of a query."""
    from filterplan.bench.metrics import RouteMatcher, corridor_labels
    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.navigation import shortest_path

    grid = load_grid(map)
    res = plan_corridors_full(grid, start, goal, margin)
    labels, filled = corridor_labels(res)
    ids = [c.id for c in res.plan.corridors]
    seqs = [tuple(s.corridors) for s in res.plan.sequences(limit=MAX_SEQUENCES)]
    matcher = RouteMatcher(labels, ids, seqs)
    opt = shortest_path(grid, start, goal)
    from filterplan.bench.baselines import homotopy_holes

    return {
        "holes": homotopy_holes(grid, start, goal, margin=margin),
        "mask": res.region.mask,
        "matcher": matcher,
        "ids": ids,
        "labels_filled": filled,
        "sequences": len(seqs),
        "opt_class": matcher.match(opt.cells)[0],
        "optimal_cost": opt.cost,
        "resolution": grid.resolution,
    }


def stability_task(
    base: dict[str, Any],
    map: str,
    query: str,
    start,
    goal,
    kind: str,
    level: int,
    seed: int,
    margin: str = MARGIN,
) -> dict[str, Any]:
    """One perturbed instance: its optimum and its corridor plan against the unperturbed ones."""
    import time

    from filterplan.bench.baselines import path_signatures, sequence_path
    from filterplan.bench.metrics import inside_share, jaccard, route_class
    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.navigation import shortest_path

    grid = load_grid(map)
    rng = _seed(seed, kind, level, map, query.split("@")[0])
    s = tuple(start)
    skip = 0
    if kind == "noise":
        finite = np.isfinite(grid.cost)
        factor = 1.0 + rng.uniform(-level / 100.0, level / 100.0, size=grid.shape)
        cost = np.where(finite, grid.cost * factor, np.inf)
        pgrid = CostGrid(cost, resolution=grid.resolution)
    elif kind == "jitter":
        pgrid = grid
        skip = level
        for _ in range(1000):
            dx, dy = rng.integers(-level, level + 1, size=2)
            x, y = s[0] + int(dx), s[1] + int(dy)
            inside = 0 <= x < grid.width and 0 <= y < grid.height
            if inside and np.isfinite(grid.cost[y, x]) and (x, y) != tuple(goal):
                s = (x, y)
                break
    else:
        raise InputError(f"unknown perturbation {kind!r}")
    matcher = base["matcher"]

    def label(cls: tuple[str, ...], cells: Any) -> str:
        # A path following no sequence is named by its raw corridor chain (prefix "~"), so
        # that two such paths still count as switching when they differ.
        if cls:
            return ">".join(cls)
        return "~" + ">".join(route_class(cells, matcher.labels, base["ids"]))

    row: dict[str, Any] = {
        "map": map,
        "query": query,
        "kind": kind,
        "level": level,
        "seed": seed,
        "start": f"{s[0]},{s[1]}",
        "base_sequences": base["sequences"],
        "labels_filled": base["labels_filled"],
    }
    t0 = time.perf_counter()
    opt = shortest_path(pgrid, s, goal)
    t1 = time.perf_counter()
    cls, follow = matcher.match(opt.cells, skip_near=s, skip=skip)
    share = inside_share(opt.cells, base["mask"], skip_near=s, skip=skip)
    try:
        res = plan_corridors_full(pgrid, s, goal, margin)
    except FilterplanError as exc:
        res = None
        row["plan_error"] = str(exc)
    t2 = time.perf_counter()
    row.update(
        opt_cost=opt.cost,
        opt_class=label(cls, opt.cells),
        # ("map" is this function's argument: no builtin map here)
        opt_homotopy=",".join(str(v) for v in path_signatures(grid.shape, base["holes"], [opt])[0]),
        opt_follow=follow,
        opt_in_plan=bool(cls),
        opt_inside=share,
        contained=share >= 1.0,
    )
    if res is not None:
        best = res.plan.best()
        cells: np.ndarray | list[tuple[int, int]]
        try:
            cells = sequence_path(pgrid, res, best).cells
        except FilterplanError:
            cells = _sequence_cells(res.plan, best)
        bcls, bfollow = matcher.match(cells, skip_near=s, skip=skip)
        row.update(
            plan_error="",
            plan_jaccard=jaccard(base["mask"], res.region.mask),
            plan_sequences=res.plan.num_sequences,
            plan_best_class=label(bcls, cells),
            plan_best_follow=bfollow,
            persistent=bool(bcls),
        )
    return {
        "row": row,
        "timing": {"optimum_s": t1 - t0, "plan_s": t2 - t1},
        "cells": np.asarray(opt.cells, dtype=np.int32),
    }


class Stability(Experiment):
    name = "stability"
    description = "the single optimal path against the corridor plan under small perturbations"
    default_seeds = (4, 16)
    group_by = ("map", "query", "kind", "level")
    overall_by = ("kind", "level")
    rates = frozenset(
        {"opt_switch", "opt_hswitch", "plan_best_switch", "contained", "persistent", "opt_in_plan"}
    )
    metrics = {
        "opt_switch": ("lower", "optimum: route class switch rate"),
        "opt_hswitch": ("lower", "optimum: homotopy class switch rate"),
        "opt_hausdorff_m": ("lower", "optimum: Hausdorff to previous (m)"),
        "plan_best_switch": ("lower", "plan: best sequence switch rate"),
        "contained": ("higher", "plan: perturbed optima inside region"),
        "opt_inside": ("higher", "plan: share of optimum cells inside region"),
        "plan_jaccard": ("higher", "plan: region Jaccard"),
        "persistent": ("higher", "plan: best sequence in unperturbed set"),
        "opt_in_plan": ("higher", "optimum's route class in the plan's set"),
    }

    def plan(self, *, quick: bool, seeds: int) -> Plan:
        """Maps x queries x perturbations x seeds, one base per map and query."""
        if quick:
            maps = [("crossroads-60", 1, "20%"), ("rmtst01", 1)]
            levels = [("noise", 2), ("jitter", 3)]
        else:
            maps = [
                ("crossroads-400", 1),
                ("crossroads-400", 1, "20%"),
                ("dfki", 1),
                ("rmtst01", 2),
                ("AcrosstheCape", 1),
            ]
            levels = [("noise", p) for p in (1, 2, 3, 4, 5)] + [("jitter", 3)]
        p = Plan(settings={"margin": MARGIN, "levels": levels, "seeds": seeds})
        for q in _queries(maps):
            bkey = f"stab-base-{q['map']}-{q['query']}"
            p.bases[bkey] = Task(bkey, stability_base, q)
            for kind, level in levels:
                for seed in range(seeds):
                    key = f"stab-{q['map']}-{q['query']}-{kind}{level}-s{seed}"
                    kw = {**q, "kind": kind, "level": level, "seed": seed}
                    p.tasks.append(Task(key, stability_task, kw, base=bkey))
        return p

    def finish(
        self, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], out_dir: Path
    ) -> Any:
        """Adds the successive-pair measures (seed s against seed s - 1 of the same setting)."""
        import pandas as pd

        from filterplan.bench.metrics import hausdorff

        rows = []
        prev: dict[tuple, dict[str, Any]] = {}
        for r in results:
            row = dict(r["row"])
            key = (row["map"], row["query"], row["kind"], row["level"])
            last = prev.get(key)
            res = load_grid(row["map"]).resolution
            if last is None:
                row.update(
                    opt_switch=math.nan,
                    opt_hswitch=math.nan,
                    opt_hausdorff_m=math.nan,
                    plan_best_switch=math.nan,
                )
            else:
                row["opt_switch"] = float(row["opt_class"] != last["row"]["opt_class"])
                row["opt_hswitch"] = float(row["opt_homotopy"] != last["row"]["opt_homotopy"])
                row["opt_hausdorff_m"] = hausdorff(r["cells"], last["cells"]) * res
                a, b = row.get("plan_best_class"), last["row"].get("plan_best_class")
                row["plan_best_switch"] = math.nan if a is None or b is None else float(a != b)
            prev[key] = {"row": row, "cells": r["cells"]}
            rows.append(row)
        df = pd.DataFrame(rows)
        stability_figures(df, plan, results, bases, out_dir / "figures")
        return df


# -- missions --------------------------------------------------------------------------------
STRATEGIES = ("filter", "moveto", "moveto-scout", "oracle")


def mission_task(scenario: str, strategy: str, seed: int) -> dict[str, Any]:
    """One mission run of a scenario file with a strategy and a seed."""
    import time

    from filterplan.missions.run import run_mission
    from filterplan.missions.scenario import load_scenario

    sc = load_scenario(scenario)
    t0 = time.perf_counter()
    r = run_mission(sc, strategy=strategy, seed=seed)
    blocked = sorted(k for k, v in r.world.items() if v)
    row = {
        "scenario": Path(scenario).stem,
        "strategy": strategy,
        "seed": seed,
        "blocked": "+".join(blocked) if blocked else "none",
        "success": bool(r.success),
        # a failed mission has no time: NaN, left out of the time statistics (see success)
        "mission_time": math.nan if r.mission_time is None else float(r.mission_time),
        "distance": float(r.distance),
        "replans": int(r.replans),
        "path_switches": int(r.path_switches),
        "surveys": int(r.surveys),
        "choices_informed": int(r.choices_informed),
    }
    return {"row": row, "timing": {"mission_s": time.perf_counter() - t0}}


class Missions(Experiment):
    name = "missions"
    description = "the plan manager keeping corridor choices open (filter) against moveto"
    default_seeds = (3, 50)
    # unified-planning's global environment is not safe to share between worker threads
    thread_safe = False
    group_by = ("scenario", "strategy")
    overall_by = ("strategy",)
    rates = frozenset({"success"})
    metrics = {
        "mission_time": ("lower", "mission time (s)"),
        "success": ("higher", "success rate"),
        "time_vs_moveto": ("lower", "mission time minus moveto's, same seed (s)"),
        "distance": ("lower", "distance driven (m)"),
        "replans": ("lower", "replans"),
        "path_switches": ("lower", "path switches"),
    }

    def plan(self, *, quick: bool, seeds: int) -> Plan:
        """Scenarios x strategies x seeds."""
        try:
            import filterplan.missions.run as _mission  # noqa: F401
        except ImportError:
            raise InputError(
                "the missions experiment needs filterplan.missions.run.run_mission, "
                "which is not available in this checkout"
            ) from None
        files = sorted(scenario_dir().glob("*.yaml"))
        if not files:
            raise InputError(f"no scenario files (*.yaml) in {scenario_dir()}")
        p = Plan(settings={"strategies": list(STRATEGIES), "seeds": seeds})
        for f in files:
            for strategy in STRATEGIES:
                for seed in range(seeds):
                    key = f"mission-{f.stem}-{strategy}-s{seed}"
                    kw = {"scenario": str(f), "strategy": strategy, "seed": seed}
                    p.tasks.append(Task(key, mission_task, kw))
        return p

    def finish(
        self, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], out_dir: Path
    ) -> Any:
        """One row per run; figures of mission time and success by strategy.

        ``time_vs_moveto``: the run's mission time minus that of moveto on the same scenario and
        seed (the seed draws the world, so the pair faces the same blocked regions).
        """
        import pandas as pd

        df = pd.DataFrame([r["row"] for r in results])
        ref = df[df["strategy"] == "moveto"].set_index(["scenario", "seed"])["mission_time"]
        keys = list(zip(df["scenario"], df["seed"], strict=True))
        df["time_vs_moveto"] = [
            t - ref.get(k, math.nan) for t, k in zip(df["mission_time"], keys, strict=True)
        ]
        mission_figures(df, out_dir / "figures")
        return df


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (Alternatives(), Stability(), Missions())}


def get_experiment(name: str) -> Experiment:
    """An experiment by name; InputError naming the choices otherwise."""
    exp = EXPERIMENTS.get(name)
    if exp is None:
        raise InputError(f"unknown experiment {name!r}; choose from {', '.join(EXPERIMENTS)}")
    return exp


# -- figures ---------------------------------------------------------------------------------
_COLORS = {
    "optimal": "#e377c2",
    "ksp": "#9467bd",
    "penalty": "#ff7f0e",
    "penalty-wide": "#d62728",
    "homotopy": "#1f77b4",
    "corridors": "#2ca02c",
    "corridors-all": "#17becf",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    # Small PNGs: these go into docs/figures.
    fig.savefig(path, dpi=80, bbox_inches="tight")
    _pyplot().close(fig)


def _show_map(ax: Any, grid: CostGrid) -> None:
    c = np.where(np.isfinite(grid.cost), grid.cost, np.nan)
    # light terrain (darker = slower), black obstacles: paths stay readable on top
    ax.imshow(c, cmap="Greys", interpolation="nearest", vmin=0, vmax=np.nanmax(c) * 4)
    blocked = np.ma.masked_where(np.isfinite(grid.cost), np.ones(grid.shape))
    ax.imshow(blocked, cmap="gray_r", vmin=0, vmax=1.2, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])


def alternatives_figures(df: Any, plan: Plan, results: list[dict[str, Any]], fig_dir: Path) -> None:
    """alternatives_summary.png and one alternatives_<map>.png per map (its first query)."""
    plt = _pyplot()
    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        return
    ok["case"] = [
        m if g == MARGIN else f"{m}@{g}" for m, g in zip(ok["map"], ok["margin"], strict=True)
    ]
    cases = list(dict.fromkeys(ok["case"]))
    methods = [m for m in _METHODS if m in set(ok["method"])]
    panels = [
        ("distinct", "distinct admissible routes"),
        ("classes", "homotopy classes covered"),
        ("total_distance_coarse", "totalDistance (route scale)"),
        ("decision_edges_coarse", "decisionEdges (route scale)"),
    ]
    fig, axs = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.4))
    width = 0.8 / max(1, len(methods))
    for ax, (col, label) in zip(axs, panels, strict=True):
        for k, m in enumerate(methods):
            vals = [ok[(ok["case"] == c) & (ok["method"] == m)][col].mean() for c in cases]
            xs = np.arange(len(cases)) + (k - (len(methods) - 1) / 2) * width
            ax.bar(xs, vals, width, label=m, color=_COLORS.get(m))
        ax.set_xticks(np.arange(len(cases)), cases, rotation=25, ha="right", fontsize=8)
        ax.set_title(label, fontsize=9)
    axs[0].legend(fontsize=7)
    fig.suptitle("Alternatives per planner (mean over queries)", fontsize=10)
    _save(fig, fig_dir / "alternatives_summary.png")

    by_key = {(r["row"]["map"], r["row"]["query"], r["row"]["method"]): r for r in results}
    for case in cases:
        sub = ok[ok["case"] == case]
        mp, q = sub["map"].iloc[0], sub["query"].iloc[0]
        grid = load_grid(mp)
        shown = [m for m in methods if (mp, q, m) in by_key and by_key[(mp, q, m)].get("cells")]
        if not shown:
            continue
        cols = min(4, len(shown))
        rows = math.ceil(len(shown) / cols)
        aspect = grid.height / grid.width
        fig, axs = plt.subplots(
            rows, cols, figsize=(3.2 * cols, 3.2 * rows * min(1.0, aspect) + 0.5), squeeze=False
        )
        for ax in axs.ravel():
            ax.axis("off")
        for ax, m in zip(axs.ravel(), shown, strict=False):
            ax.axis("on")
            _show_map(ax, grid)
            r = by_key[(mp, q, m)]
            for c in r["cells"]:
                ax.plot(c[:, 0], c[:, 1], lw=0.9, color=_COLORS.get(m), alpha=0.8)
            row = r["row"]
            ax.set_title(f"{m}: {row['n_paths']} paths, {row['distinct']} distinct", fontsize=8)
        fig.suptitle(f"{mp} {q}", fontsize=9)
        name = case.replace("@", "_at").replace("%", "")
        _save(fig, fig_dir / f"alternatives_{name}.png")


def _level_label(kind: str, level: int) -> str:
    return f"±{level}%" if kind == "noise" else f"jitter {level}"


def stability_figures(
    df: Any, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], fig_dir: Path
) -> None:
    """stability_switch.png, stability_plan.png and stability_paths.png."""
    plt = _pyplot()
    if df.empty:
        return
    levels = plan.settings["levels"]
    labels = [_level_label(k, v) for k, v in levels]
    groups = list(dict.fromkeys(zip(df["map"], df["query"], strict=True)))

    def series(sub, col):
        return [sub[(sub["kind"] == k) & (sub["level"] == v)][col].mean() for k, v in levels]

    n = len(groups)
    fig, axs = plt.subplots(1, n, figsize=(3.3 * n, 3.0), squeeze=False, sharey=True)
    for ax, (mp, q) in zip(axs[0], groups, strict=True):
        sub = df[(df["map"] == mp) & (df["query"] == q)]
        xs = np.arange(len(levels))
        ax.plot(xs, series(sub, "opt_switch"), "o-", color=_COLORS["optimal"], label="optimum")
        ax.plot(
            xs,
            series(sub, "opt_hswitch"),
            "v:",
            color=_COLORS["homotopy"],
            label="optimum (homotopy class)",
        )
        ax.plot(xs, series(sub, "plan_best_switch"), "s--", color="#8c564b", label="plan's best")
        ax.plot(
            xs,
            [1 - v for v in series(sub, "persistent")],
            "^-",
            color=_COLORS["corridors"],
            label="plan's best outside set",
        )
        ax.set_xticks(xs, labels, rotation=30, fontsize=7)
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{mp} {q}", fontsize=8)
    axs[0][0].set_ylabel("rate")
    axs[0][0].legend(fontsize=6)
    fig.suptitle("Route-class switches between successive perturbed plans", fontsize=9)
    _save(fig, fig_dir / "stability_switch.png")

    fig, axs = plt.subplots(1, n, figsize=(3.3 * n, 3.0), squeeze=False, sharey=True)
    for ax, (mp, q) in zip(axs[0], groups, strict=True):
        sub = df[(df["map"] == mp) & (df["query"] == q)]
        xs = np.arange(len(levels))
        ax.plot(xs, series(sub, "contained"), "o-", color=_COLORS["corridors"], label="contained")
        ax.plot(xs, series(sub, "plan_jaccard"), "s-", color=_COLORS["homotopy"], label="Jaccard")
        ax.plot(xs, series(sub, "opt_in_plan"), "^--", color="#7f7f7f", label="optimum in set")
        ax.set_xticks(xs, labels, rotation=30, fontsize=7)
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{mp} {q}", fontsize=8)
    axs[0][0].legend(fontsize=6)
    fig.suptitle("What the corridor plan keeps under perturbation", fontsize=9)
    _save(fig, fig_dir / "stability_plan.png")

    # Perturbed optima (strongest noise) over the unperturbed region.
    top = max((v for k, v in levels if k == "noise"), default=None)
    fig, axs = plt.subplots(1, n, figsize=(3.3 * n, 3.3), squeeze=False)
    for ax, (mp, q) in zip(axs[0], groups, strict=True):
        grid = load_grid(mp)
        _show_map(ax, grid)
        base = bases.get(f"stab-base-{mp}-{q}")
        if base is not None:
            ax.contour(base["mask"], [0.5], colors=_COLORS["corridors"], linewidths=0.8)
        for r in results:
            row = r["row"]
            if (row["map"], row["query"], row["kind"], row["level"]) == (mp, q, "noise", top):
                c = r["cells"]
                ax.plot(c[:, 0], c[:, 1], lw=0.7, color=_COLORS["optimal"], alpha=0.5)
        ax.set_title(f"{mp} {q}: optima at ±{top}%", fontsize=8)
    _save(fig, fig_dir / "stability_paths.png")


def mission_figures(df: Any, fig_dir: Path) -> None:
    """missions.png: mission time and success rate by scenario and strategy."""
    plt = _pyplot()
    if df.empty:
        return
    scen = list(dict.fromkeys(df["scenario"]))
    fig, axs = plt.subplots(1, 2, figsize=(8, 3.2))
    width = 0.8 / len(STRATEGIES)
    for k, st in enumerate(STRATEGIES):
        xs = np.arange(len(scen)) + (k - (len(STRATEGIES) - 1) / 2) * width
        sub = [df[(df["scenario"] == s) & (df["strategy"] == st)] for s in scen]
        axs[0].boxplot(
            [d["mission_time"].to_numpy() for d in sub], positions=xs, widths=width * 0.9
        )
        axs[0].plot(xs, [d["mission_time"].mean() for d in sub], "o", label=st)
        axs[1].bar(xs, [d["success"].mean() for d in sub], width, label=st)
    for ax in axs:
        ax.set_xticks(np.arange(len(scen)), scen, fontsize=8)
    axs[0].set_title("mission time (s)", fontsize=9)
    axs[1].set_title("success rate", fontsize=9)
    axs[1].set_ylim(0, 1.05)
    axs[0].legend(fontsize=7)
    _save(fig, fig_dir / "missions.png")

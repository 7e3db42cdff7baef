"""Generated benchmark sets: IPC-style domains and problems of growing size, from maps.

Each set is a directory with ``domain.pddl`` (or one ``pNN-domain.pddl`` per problem when the
domain names per-problem constants), problems ``p01.pddl``, ``p02.pddl``, ..., a ``README.md``
stating how it was made, its metric and each problem's optimum or best known value, and
``index.json`` with the same numbers for programs.

- ``margin``: the default outdoor map, margins 5 % ... 40 %: more corridors and sequences.
- ``size``: generated outdoor terrains of growing size (200 x 150 ... 800 x 600 cells).
- ``robots``: 1 ... 4 robots, each with its own corridor plan on the default map.
- ``surveys``: the outdoor mission with 1 ... 3 regions of unknown state that a UAV can survey
  (temporal: surveys to schedule against the rover's crossings; makespan).

Single-robot problems carry their optimum from the corridor plan (``best_cost_units``, exact);
robots do not interact in ``robots``, so its optimum is the sum of the robots' optima (exact);
``surveys`` states the best makespan tamer found with filterplan's deadline tightening and
whether that search proved it optimal.

Example::

    >>> index = generate_set("margin", "domains/generated")     # doctest: +SKIP
    >>> index["problems"][0]["optimum"]                         # doctest: +SKIP
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from filterplan.errors import InputError

__all__ = ["SETS", "generate", "generate_set"]

SETS: dict[str, str] = {
    "margin": "default outdoor map, margins 5 % to 40 %",
    "size": "generated outdoor terrains, 200 x 150 to 800 x 600 cells, margin 10 %",
    "robots": "1 to 4 robots on the default outdoor map, margin 10 %",
    "surveys": "outdoor mission with 1 to 3 uncertain regions a UAV can survey (temporal)",
}
_MARGINS = ("5%", "10%", "20%", "30%", "40%")
_SIZES = ((200, 150), (300, 225), (400, 300), (600, 450), (800, 600))


def _plan_row(plan: Any, **extra: Any) -> dict[str, Any]:
    return {
        **extra,
        "corridors": len(plan.corridors),
        "places": len(plan.end_regions),
        "sequences": plan.num_sequences,
        "optimum": int(plan.best_cost_units),
        "sequence_bound": int(plan.sequence_bound_units),
        "cost_scale": plan.cost_scale,
    }


def _write(out: Path, k: int, exported: Any, shared_domain: bool) -> str:
    from filterplan.symbolic.pddl import pddl_texts

    dom, prob = pddl_texts(exported)
    name = f"p{k:02d}"
    domain_file = out / ("domain.pddl" if shared_domain else f"{name}-domain.pddl")
    if shared_domain and domain_file.exists() and domain_file.read_text() != dom:
        raise AssertionError("problems of one set must share their domain")  # pragma: no cover
    domain_file.write_text(dom)
    (out / f"{name}.pddl").write_text(prob)
    return name


def _single(out: Path, items: list[tuple[Any, dict[str, Any]]]) -> list[dict[str, Any]]:
    from filterplan.symbolic.problems import to_problem

    rows = []
    for k, (plan, extra) in enumerate(items, 1):
        name = _write(out, k, to_problem(plan, "classical"), shared_domain=True)
        rows.append(_plan_row(plan, problem=name, **extra))
    return rows


def _margin_items(n: int) -> list[tuple[Any, dict[str, Any]]]:
    from filterplan.corridors.plan import plan_corridors
    from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map

    grid = load_default_map()
    return [
        (
            plan_corridors(grid, DEFAULT_START, DEFAULT_GOAL, m),
            {"map": "outdoor 400x300", "margin": m},
        )
        for m in _MARGINS[:n]
    ]


def _size_items(n: int) -> list[tuple[Any, dict[str, Any]]]:
    from filterplan.corridors.plan import plan_corridors
    from filterplan.maps.generate import generate_terrain, start_goal

    items = []
    for w, h in _SIZES[:n]:
        start, goal = start_goal(w, h)
        plan = plan_corridors(generate_terrain(w, h, seed=0), start, goal, "10%")
        items.append((plan, {"map": f"generated {w}x{h} seed 0", "margin": "10%"}))
    return items


def _robot_plans() -> list[tuple[str, Any]]:
    from filterplan.corridors.plan import plan_corridors
    from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map

    grid = load_default_map()
    (sx, sy), (gx, gy) = DEFAULT_START, DEFAULT_GOAL
    # the diagonal, back, and the other diagonal both ways
    a, b = _free_near(grid, (sx, gy)), _free_near(grid, (gx, sy))
    pairs = [((sx, sy), (gx, gy)), ((gx, gy), (sx, sy)), (a, b), (b, a)]
    return [(f"rover{i + 1}", plan_corridors(grid, s, g, "10%")) for i, (s, g) in enumerate(pairs)]


def _free_near(grid: Any, cell: tuple[int, int]) -> tuple[int, int]:
    """The passable cell nearest to ``cell`` (square rings outwards)."""
    x0, y0 = cell
    for r in range(max(grid.width, grid.height)):
        for dy in range(-r, r + 1):
            for dx in range(-r, r + 1):
                if max(abs(dx), abs(dy)) != r:
                    continue
                try:
                    return grid.check_cell((x0 + dx, y0 + dy), "cell")
                except InputError:
                    continue
    raise InputError(f"no passable cell near {cell}")  # pragma: no cover - maps have some


def _robots_problem(plans: list[tuple[str, Any]]) -> Any:
    """Independent robots: one problem, every robot's places and corridors named after it."""
    from unified_planning.model import Object, Problem

    from filterplan.symbolic.problems import to_problem

    exported = [to_problem(plan, "classical", robot=robot) for robot, plan in plans]
    first = exported[0].problem
    q = Problem(first.name, first.environment)
    for f in first.fluents:
        # no default for the cost function: the file defines it where crossings use it
        default = first.fluents_defaults.get(f) if f.type.is_bool_type() else None
        q.add_fluent(f, default_initial_value=default)
    q.add_actions(first.actions)
    for m in first.quality_metrics:
        q.add_quality_metric(m)
    for (robot, _), ex in zip(plans, exported, strict=True):
        b = ex.problem
        objects = {}
        for o in b.all_objects:
            name = o.name if o.name == robot else f"{robot}_{o.name}"
            objects[o.name] = Object(name, q.user_type(o.type.name))
            q.add_object(objects[o.name])
        # explicit values only: initial_values would add every default grounding
        for k, v in list(b.explicit_initial_values.items()):
            fluent = q.fluent(k.fluent().name)
            q.set_initial_value(fluent(*[objects[str(x)] for x in k.args]), v)
        for g in b.goals:
            q.add_goal(q.fluent(g.fluent().name)(*[objects[str(x)] for x in g.args]))
    return q


def _robots(out: Path, n: int) -> list[dict[str, Any]]:
    plans = _robot_plans()[:n]
    rows = []
    for k in range(1, n + 1):
        name = _write(out, k, _robots_problem(plans[:k]), shared_domain=True)
        rows.append(
            {
                "problem": name,
                "robots": k,
                "map": "outdoor 400x300",
                "margin": "10%",
                "corridors": sum(len(p.corridors) for _, p in plans[:k]),
                "places": sum(len(p.end_regions) for _, p in plans[:k]),
                "optimum": sum(int(p.best_cost_units) for _, p in plans[:k]),
                "optimum_note": "sum of the robots' optima (they do not interact): exact",
            }
        )
    return rows


def _survey_regions(plan: Any, k: int) -> list[dict[str, Any]]:
    """``k`` 10 x 10-cell regions of unknown state on distinct corridors, best sequence first."""
    best = plan.best().corridors if plan.best() else []
    order = list(dict.fromkeys([*best[1:-1], *(c.id for c in plan.corridors)]))
    regions = []
    for cid in order[:k]:
        median = plan.corridor[cid].median
        x, y = median[len(median) // 2]
        rect = [max(0, x - 5), max(0, y - 5), x + 5, y + 5]
        regions.append({"name": f"patch-{cid}", "rect": rect, "p_blocked": 0.3})
    return regions


def _surveys(out: Path, n: int) -> list[dict[str, Any]]:
    from filterplan.missions.scenario import load_scenario
    from filterplan.missions.survey import build_survey_problem, solve_survey
    from filterplan.resources import domain_path

    base = load_scenario(domain_path("scenarios", "outdoor.yaml"))
    plan = base.plan().plan
    rows = []
    for k in range(1, n + 1):
        scenario = base.derive(uncertain=_survey_regions(plan, k))
        result = scenario.plan()
        survey = build_survey_problem(scenario, result)
        problem = survey.problem.clone()
        if not problem.quality_metrics:  # the set's metric, written into every problem
            from unified_planning.model.metrics import MinimizeMakespan

            problem.add_quality_metric(MinimizeMakespan())
        name = _write(out, k, problem, shared_domain=False)
        best = solve_survey(survey)
        rows.append(
            {
                "problem": name,
                "uncertain_regions": k,
                "uavs": len(scenario.uavs),
                "corridors": len(result.plan.corridors),
                "best_known": round(best.makespan, 3),
                "proven_optimal": best.optimal,
                "best_known_note": "makespan (s) of tamer with filterplan's deadline tightening",
            }
        )
    return rows


def generate_set(name: str, out_root: str | Path, *, problems: int = 5) -> dict[str, Any]:
    """Write benchmark set ``name`` (see :data:`SETS`) into ``out_root/name``; its index."""
    if name not in SETS:
        raise InputError(f"unknown benchmark set {name!r}; choose from {', '.join(SETS)}")
    limit = {"margin": len(_MARGINS), "size": len(_SIZES), "robots": 4, "surveys": 3}[name]
    if isinstance(problems, bool) or not isinstance(problems, int) or problems < 1:
        raise InputError(f"problems must be a positive integer, got {problems!r}")
    n = min(problems, limit)
    out = Path(out_root) / name
    try:
        out.mkdir(parents=True, exist_ok=True)
        for old in [*out.glob("p*.pddl"), *out.glob("domain.pddl")]:
            old.unlink()  # a smaller set must not keep a bigger one's problems
        if name == "margin":
            rows = _single(out, _margin_items(n))
        elif name == "size":
            rows = _single(out, _size_items(n))
        elif name == "robots":
            rows = _robots(out, n)
        else:
            rows = _surveys(out, n)
        metric = "makespan" if name == "surveys" else "action costs (plan units)"
        index = {"set": name, "description": SETS[name], "metric": metric, "problems": rows}
        (out / "index.json").write_text(json.dumps(index, indent=1) + "\n")
        (out / "README.md").write_text(_readme(index))
    except OSError as exc:
        raise InputError(f"cannot write into {out}: {exc.strerror or exc}") from None
    return index


def generate(
    names: list[str] | None = None, out_root: str | Path = "domains/generated", *, problems: int = 5
) -> list[dict[str, Any]]:
    """Write the benchmark sets ``names`` (default: all) and a top-level README."""
    names = names or list(SETS)
    for n in names:
        if n not in SETS:
            raise InputError(f"unknown benchmark set {n!r}; choose from {', '.join(SETS)}")
    out = [generate_set(n, out_root, problems=problems) for n in names]
    lines = [
        "# Generated benchmark sets",
        "",
        "Written by `filterplan generate` (`filterplan.symbolic.benchmarks`); do not edit by hand.",
        "Each set has its own README with the optimum or best known value of every problem.",
        "",
        *[f"- `{n}/`: {SETS[n]}" for n in SETS if (Path(out_root) / n).is_dir()],
        "",
        "Compare planners on them: `filterplan compare domains/generated/margin --planners "
        "fast-downward-opt,symk --timeout 60`.",
        "",
    ]
    Path(out_root, "README.md").write_text("\n".join(lines))
    return out


def _readme(index: dict[str, Any]) -> str:
    rows = index["problems"]
    cols = [k for k in rows[0] if not k.endswith("_note")]
    notes = sorted({v for r in rows for k, v in r.items() if k.endswith("_note")})
    table = ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    table += ["| " + " | ".join(str(r.get(c, "")) for c in cols) + " |" for r in rows]
    domain = (
        "one domain per problem (`pNN-domain.pddl`: the sites are constants)"
        if index["set"] == "surveys"
        else "one domain (`domain.pddl`) for every problem"
    )
    return "\n".join(
        [
            f"# Benchmark set `{index['set']}`",
            "",
            f"{index['description']}; {domain}. Metric: {index['metric']}.",
            "Generated by `filterplan generate "
            f"{index['set']}` (`filterplan.symbolic.benchmarks`); do not edit by hand.",
            "",
            *table,
            "",
            *[f"- {n}" for n in notes],
            "- `optimum` (classical): the cheapest corridor sequence in plan units, exact "
            "(`cost_scale` units per second); plans costing more than `sequence_bound` are "
            "outside the margin."
            if index["set"] != "surveys"
            else "",
            "",
        ]
    )

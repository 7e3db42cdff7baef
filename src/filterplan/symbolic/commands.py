"""CLI glue: ``filterplan export`` and ``filterplan solve`` as plain functions plus ``register``.

Nothing here imports unified-planning at module level: the CLI's start-up stays light.
Exit codes: 0 solved, 1 no plan (unsolvable), 2 bad input, 3 the planner gave up (timeout...).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer

from filterplan.errors import InputError

__all__ = ["export_plan", "load_problem", "solve_input", "register"]

_FORMATS = ("pddl", "hddl", "anml")


def export_plan(
    plan_path: str | Path,
    out: str | Path,
    *,
    fmt: str = "pddl",
    kind: str | None = None,
    robot: str = "rover",
    profile: str = "ipc",
) -> list[Path]:
    """Read a plan JSON and write it as PDDL (classical/temporal), HDDL or ANML; the files."""
    from filterplan.corridors.model import read_plan
    from filterplan.symbolic.problems import to_problem

    if fmt not in _FORMATS:
        known = ", ".join((*_FORMATS, "nav2-route", "geojson"))
        raise InputError(f"unknown format {fmt!r}; choose from {known}")
    if fmt == "hddl":
        if kind not in (None, "hierarchical"):
            raise InputError(f"format hddl writes hierarchical problems, not {kind!r}")
        kind = "hierarchical"
    elif kind == "hierarchical":
        raise InputError("hierarchical problems are written as HDDL: use --format hddl")
    plan = read_plan(plan_path)  # size, depth and consistency checked
    exported = to_problem(plan, kind, robot=robot, profile=profile)
    if fmt == "anml":
        from filterplan.symbolic.anml import write_anml

        return [write_anml(exported, out)]
    from filterplan.symbolic.pddl import write_pddl

    return list(write_pddl(exported, out))


def load_problem(paths: list[str], kind: str | None = None) -> tuple[Any, dict[str, str]]:
    """The problem named by the CLI arguments and a PDDL name -> corridor id map.

    A directory with domain+problem files, a domain and a problem file, a plan JSON (exported
    as ``kind``, default classical) or a scenario YAML (``kind`` "mission", the default: the
    rover's crossings and the UAVs' surveys of filterplan.missions.survey; or one of the
    corridor plan's kinds for the rover alone).
    """
    from filterplan.symbolic.engines import read_problem

    if not paths or len(paths) > 2:
        raise InputError("give a problem directory, a domain and a problem file, or a plan.json")
    first = Path(paths[0])
    suffix = first.suffix.lower()
    if kind is not None and (len(paths) == 2 or suffix not in (".json", ".yaml", ".yml")):
        raise InputError("--kind applies to a plan .json or a scenario .yaml only")
    if len(paths) == 2:
        return read_problem(first, paths[1]), {}
    if suffix == ".json":
        from filterplan.corridors.model import read_plan
        from filterplan.symbolic.problems import to_problem

        if kind == "mission":
            raise InputError("--kind mission needs a scenario .yaml, not a plan .json")
        return to_problem(read_plan(first), kind or "classical"), {}
    if suffix in (".yaml", ".yml"):
        return _scenario(first, kind or "mission")
    if first.is_dir() or suffix == ".anml":
        return read_problem(first), _names(first) if first.is_dir() else {}
    if not first.exists():
        raise InputError(f"cannot read {first}: no such file or directory")
    raise InputError(
        f"{first}: expected a problem directory, a domain and a problem file, an .anml file, "
        "a plan .json or a scenario .yaml"
    )


def _names(directory: Path) -> dict[str, str]:
    f = directory / "names.json"
    if not f.is_file():
        return {}
    try:
        data = json.loads(f.read_text())
        return {str(k): str(v) for k, v in data.get("corridors", {}).items()}
    except (OSError, ValueError, AttributeError) as exc:
        raise InputError(f"cannot read {f}: {exc}") from None


def _scenario(path: Path, kind: str) -> tuple[Any, dict[str, str]]:
    """A scenario's task problem: its mission (crossings and surveys) or its rover's plan."""
    from filterplan.missions.scenario import load_scenario
    from filterplan.symbolic.problems import KINDS, to_problem

    if kind != "mission" and kind not in KINDS:
        raise InputError(f"unknown kind {kind!r}; choose from mission, {', '.join(KINDS)}")
    scenario = load_scenario(path)
    result = scenario.plan()
    if kind != "mission":
        return to_problem(result.plan, kind), {}
    from filterplan.missions.survey import build_survey_problem

    survey = build_survey_problem(scenario, result)
    return survey.problem, dict(survey.names)


def solve_input(
    paths: list[str],
    planner: str = "tamer",
    *,
    timeout: float | None = None,
    kind: str | None = None,
):
    """Load the problem named by ``paths`` and solve it; returns the SolveResult."""
    from filterplan.symbolic.engines import solve

    problem, names = load_problem(paths, kind)
    res = solve(problem, planner, timeout=timeout)
    if names and res.corridors:
        res = res.model_copy(update={"corridors": [names.get(c, c) for c in res.corridors]})
    return res


def _export_cmd(
    plan: str = typer.Argument(..., help="Corridor plan JSON (filterplan plan --out)"),
    fmt: str = typer.Option(
        "pddl", "--format", help="pddl, hddl (hierarchical), anml, nav2-route or geojson"
    ),
    kind: str | None = typer.Option(
        None, "--kind", help="classical (default for ipc) or temporal (plansys2, rosplan)"
    ),
    profile: str = typer.Option(
        "ipc", "--profile", help="ipc (default), plansys2 or rosplan: names and constructs"
    ),
    out: Path = typer.Option(
        ..., "--out", help="Output directory (the file for nav2-route, geojson)"
    ),
    robot: str = typer.Option("rover", "--robot", help="Name of the robot object"),
    frame: str = typer.Option("map", "--frame", help="nav2-route, geojson: the map frame id"),
) -> None:
    """Write the corridor plan as a planning problem (PDDL, HDDL or ANML), or as a Nav2 Route
    Server graph / GeoJSON file."""
    if fmt in ("nav2-route", "geojson"):
        from filterplan.corridors.model import read_plan
        from filterplan.corridors.nav2_route import export_geojson_file
        from filterplan.files import Outputs

        if kind is not None:
            raise InputError(f"--kind does not apply to --format {fmt}")
        read_plan(plan)  # size, depth and consistency checked; the plan is now an input
        Outputs().claim(out, "--out")  # never the plan file itself
        sys.stdout.write(f"wrote {export_geojson_file(plan, out, fmt, frame)}\n")
        return
    files = export_plan(plan, out, fmt=fmt, kind=kind, robot=robot, profile=profile)
    sys.stdout.write(f"wrote {' and '.join(str(f) for f in files)}\n")


def _solve_cmd(
    problem: list[str] = typer.Argument(
        ..., help="Problem directory, DOMAIN PROBLEM files, plan .json or scenario .yaml"
    ),
    planner: str = typer.Option(
        "tamer",
        "--planner",
        help="tamer, fast-downward-opt, fast-downward, symk, symk-opt, aries, enhsp, pyperplan",
    ),
    timeout: float | None = typer.Option(None, "--timeout", help="Seconds"),
    kind: str | None = typer.Option(
        None,
        "--kind",
        help="Plan .json: classical (default), temporal, hierarchical; scenario .yaml: "
        "mission (default: crossings and UAV surveys) or one of those for the rover alone",
    ),
    plan_out: Path | None = typer.Option(
        None, "--plan-out", help="Write the plan here in the IPC format VAL reads"
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout"),
) -> None:
    """Solve a problem with a real planner: engine, status, plan, cost and time."""
    res = solve_input(problem, planner, timeout=timeout, kind=kind)
    if plan_out is not None and res.solved:
        from filterplan.symbolic.val import write_plan

        write_plan(res, plan_out)
    if as_json:
        sys.stdout.write(json.dumps(res.model_dump(mode="json"), allow_nan=False) + "\n")
    else:
        lines = [f"{res.engine}: {res.status} in {res.time_s:.3f} s"]
        lines += [f"  {a}" for a in res.plan]
        if res.cost is not None:
            lines.append(f"cost {res.cost:g} ({res.metric})")
        if res.corridors:
            lines.append(f"corridors: {' '.join(res.corridors)}")
        lines += [f"note: {n}" for n in res.notes]
        sys.stdout.write("\n".join(lines) + "\n")
    res.check()


def _compare_cmd(
    problems: list[str] = typer.Argument(
        ..., help="Problem directories (domain+problem files, problem.anml, or a benchmark set)"
    ),
    planners: str = typer.Option(
        "tamer,fast-downward,symk,aries,enhsp,pyperplan",
        "--planners",
        help="Comma-separated planners",
    ),
    timeout: float = typer.Option(60.0, "--timeout", help="Seconds per planner and problem"),
    out: Path | None = typer.Option(
        None, "--out", help="Write compare.json, compare.csv and compare.png here"
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the rows as one JSON list"),
) -> None:
    """Run planners on problems, each in its own process with a hard timeout: a table."""
    from filterplan.symbolic.compare import compare, write_rows

    names = [p.strip() for p in planners.split(",") if p.strip()]
    progress = None
    if not as_json and sys.stderr.isatty():

        def progress(row: Any) -> None:
            sys.stderr.write(f"{row.planner} on {row.problem}: {row.status}\n")

    rows = compare(problems, names, timeout=timeout, progress=progress)
    if out is not None:
        write_rows(rows, out)
    if as_json:
        sys.stdout.write(json.dumps([r.model_dump(mode="json") for r in rows]) + "\n")
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("planner", "problem", "status", "time_s", "cost", "length", "valid", "VAL")

    def cell(x: Any) -> str:
        if x is None:
            return "-"
        return f"{x:.6g}" if isinstance(x, float) else str(x)

    for r in rows:
        table.add_row(
            r.planner,
            r.problem,
            r.status,
            cell(r.time_s),
            cell(r.cost),
            cell(r.length),
            cell(r.valid),
            cell(r.val),
        )
    Console(highlight=False, width=120).print(table)


def _generate_cmd(
    sets: list[str] = typer.Argument(None, help="margin, size, robots, surveys (default: all)"),
    out: Path = typer.Option(Path("domains/generated"), "--out", help="Output directory"),
    problems: int = typer.Option(5, "--problems", help="Problems per set (at most the set's)"),
    as_json: bool = typer.Option(False, "--json", help="Print the sets' indexes as JSON"),
) -> None:
    """Write IPC-style benchmark sets (a domain, growing problems, a README) from maps."""
    from filterplan.symbolic.benchmarks import generate

    indexes = generate(sets or None, out, problems=problems)
    if as_json:
        sys.stdout.write(json.dumps(indexes) + "\n")
        return
    for ix in indexes:
        sys.stdout.write(f"{out / ix['set']}: {len(ix['problems'])} problems ({ix['metric']})\n")


def register(app: typer.Typer) -> None:
    """Add the ``export``, ``solve``, ``compare`` and ``generate`` commands to the typer app."""
    app.command("export")(_export_cmd)
    app.command("solve")(_solve_cmd)
    app.command("compare")(_compare_cmd)
    app.command("generate")(_generate_cmd)

"""CLI glue: ``filterplan export`` and ``filterplan solve`` as plain functions plus ``register``.

Nothing here imports unified-planning at module level: the CLI's start-up stays light.
Exit codes: 0 solved, 1 no plan (unsolvable), 2 bad input, 3 the planner gave up (timeout...).
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

import typer

from filterplan.errors import InputError

__all__ = ["export_plan", "load_problem", "solve_input", "register"]

_FORMATS = ("pddl", "hddl")


def export_plan(
    plan_path: str | Path,
    out: str | Path,
    *,
    fmt: str = "pddl",
    kind: str | None = None,
    robot: str = "rover",
) -> tuple[Path, Path]:
    """Read a plan JSON and write its PDDL (classical/temporal) or HDDL (hierarchical) files."""
    from filterplan.planfile import read_plan
    from filterplan.symbolic.problems import to_problem, write_pddl

    if fmt not in _FORMATS:
        raise InputError(f"unknown format {fmt!r}; choose from {', '.join(_FORMATS)}")
    if fmt == "hddl":
        if kind not in (None, "hierarchical"):
            raise InputError(f"format hddl writes hierarchical problems, not {kind!r}")
        kind = "hierarchical"
    elif kind is None:
        kind = "classical"
    elif kind == "hierarchical":
        raise InputError("hierarchical problems are written as HDDL: use --format hddl")
    plan = read_plan(plan_path)  # size, depth and consistency checked
    return write_pddl(to_problem(plan, kind, robot=robot), out)


def load_problem(paths: list[str]) -> tuple[Any, dict[str, str]]:
    """The problem named by the CLI arguments and a PDDL name -> corridor id map.

    A directory with domain+problem files, a domain file and a problem file, a plan JSON
    (exported as classical on the fly) or a scenario YAML (when filterplan.missions exists).
    """
    from filterplan.symbolic.engines import read_problem

    if not paths or len(paths) > 2:
        raise InputError("give a problem directory, a domain and a problem file, or a plan.json")
    first = Path(paths[0])
    if len(paths) == 2:
        return read_problem(first, paths[1]), {}
    suffix = first.suffix.lower()
    if suffix == ".json":
        from filterplan.planfile import read_plan
        from filterplan.symbolic.problems import to_problem

        return to_problem(read_plan(first), "classical"), {}
    if suffix in (".yaml", ".yml"):
        return _scenario(first), {}
    if first.is_dir():
        return read_problem(first), _names(first)
    if not first.exists():
        raise InputError(f"cannot read {first}: no such file or directory")
    raise InputError(
        f"{first}: expected a problem directory, a domain and a problem file, a plan .json or "
        "a scenario .yaml"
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


def _scenario(path: Path) -> Any:
    # Scenarios belong to filterplan.missions: its load_problem(path) gives the problem.
    if importlib.util.find_spec("filterplan.missions") is None:
        raise InputError(f"{path}: scenario files need filterplan.missions, not available yet")
    missions = importlib.import_module("filterplan.missions")
    loader = getattr(missions, "load_problem", None)
    if loader is None:
        raise InputError(f"{path}: filterplan.missions has no load_problem(path) to read scenarios")
    return loader(path)


def solve_input(paths: list[str], planner: str = "tamer", *, timeout: float | None = None):
    """Load the problem named by ``paths`` and solve it; returns the SolveResult."""
    from filterplan.symbolic.engines import solve

    problem, names = load_problem(paths)
    res = solve(problem, planner, timeout=timeout)
    if names and res.corridors:
        res = res.model_copy(update={"corridors": [names.get(c, c) for c in res.corridors]})
    return res


def _export_cmd(
    plan: str = typer.Argument(..., help="Corridor plan JSON (filterplan plan --out)"),
    fmt: str = typer.Option(
        "pddl", "--format", help="pddl, hddl (hierarchical), nav2-route or geojson (files)"
    ),
    kind: str | None = typer.Option(None, "--kind", help="classical (default) or temporal"),
    out: Path = typer.Option(
        ..., "--out", help="Output directory (the file for nav2-route, geojson)"
    ),
    robot: str = typer.Option("rover", "--robot", help="Name of the robot object"),
    frame: str = typer.Option("map", "--frame", help="nav2-route, geojson: the map frame id"),
) -> None:
    """Write the corridor plan as a PDDL (classical, temporal) or HDDL (hierarchical) problem,
    or as a Nav2 Route Server graph / GeoJSON file."""
    if fmt not in (*_FORMATS, "nav2-route", "geojson"):
        raise InputError(f"unknown format {fmt!r}; choose from pddl, hddl, nav2-route, geojson")
    if fmt in ("nav2-route", "geojson"):
        from filterplan.corridors.nav2_route import export_geojson_file
        from filterplan.files import Outputs
        from filterplan.planfile import read_plan

        if kind is not None:
            raise InputError(f"--kind does not apply to --format {fmt}")
        read_plan(plan)  # size, depth and consistency checked; the plan is now an input
        Outputs().claim(out, "--out")  # never the plan file itself
        sys.stdout.write(f"wrote {export_geojson_file(plan, out, fmt, frame)}\n")
        return
    dom, prob = export_plan(plan, out, fmt=fmt, kind=kind, robot=robot)
    sys.stdout.write(f"wrote {dom} and {prob}\n")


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
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout"),
) -> None:
    """Solve a problem with a real planner: engine, status, plan, cost and time."""
    res = solve_input(problem, planner, timeout=timeout)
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


def register(app: typer.Typer) -> None:
    """Add the ``export`` and ``solve`` commands to the main typer app."""
    app.command("export")(_export_cmd)
    app.command("solve")(_solve_cmd)

"""The ``filterplan`` command line.

Exit codes: 0 success, 1 no path, 2 bad input or usage. Errors are one line on stderr. Heavy
modules (numba kernels, matplotlib, unified-planning) are imported inside the commands.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import typer

from filterplan.errors import FilterplanError, NoPathError

__all__ = ["app", "main"]

app = typer.Typer(
    name="filterplan",
    help="Planners as filters: near-optimal corridor plans for task planners and plan managers.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

_MAP = typer.Argument(
    ..., help="Map file: MovingAI .map, class raster .tif/.png/.pgm, ROS .yaml, .npy"
)
_CLASSES = typer.Option(None, "--classes", help="Class table for a class raster")
_RES = typer.Option(None, "--resolution", help="Metres per cell (overrides the file's)")
_JSON = typer.Option(False, "--json", help="Print machine-readable JSON on stdout")
_MAXC = typer.Option(None, "--max-cells", help="Refuse maps with more cells than this")


def _load(path: str, classes: str | None, resolution: float | None, max_cells: int | None):
    from filterplan.maps.grid import DEFAULT_MAX_CELLS
    from filterplan.maps.io import load_map

    return load_map(
        path,
        classes=classes,
        resolution=resolution,
        max_cells=max_cells if max_cells is not None else DEFAULT_MAX_CELLS,
    )


def _emit(data: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(data, indent=None, allow_nan=False) + "\n")


def _console():
    from rich.console import Console

    return Console(stderr=False, highlight=False)


@app.command()
def info(
    map: str = _MAP,
    classes: str | None = _CLASSES,
    resolution: float | None = _RES,
    max_cells: int | None = _MAXC,
    as_json: bool = _JSON,
) -> None:
    """Size, resolution, terrain classes with cell counts, passable and unknown fractions."""
    grid = _load(map, classes, resolution, max_cells)
    s = grid.summary()
    if as_json:
        _emit(s)
        return
    con = _console()
    con.print(
        f"[bold]{s['name'] or map}[/bold]: {s['width']} x {s['height']} cells, "
        f"{s['resolution']:g} m/cell, origin {tuple(s['origin'])}"
    )
    con.print(f"passable {s['passable_fraction']:.1%}, unknown {s['unknown_fraction']:.1%}")
    if "cost_min" in s:
        con.print(f"cost {s['cost_min']:.4g} .. {s['cost_max']:.4g} s/m")
    if "classes" in s:
        from rich.table import Table

        t = Table("grey", "class", "name", "max speed (m/s)", "cells")
        for c in s["classes"]:
            t.add_row(
                str(c["greyscale"]), str(c["id"]), c["name"], f"{c['max_speed']:g}", str(c["cells"])
            )
        con.print(t)


@app.command()
def path(
    map: str = _MAP,
    start: str = typer.Option(..., "--start", help="Start cell X,Y"),
    goal: str = typer.Option(..., "--goal", help="Goal cell X,Y"),
    classes: str | None = _CLASSES,
    resolution: float | None = _RES,
    max_cells: int | None = _MAXC,
    plot: Path | None = typer.Option(None, "--plot", help="Write a PNG of the path"),
    as_json: bool = _JSON,
) -> None:
    """One optimal path (8-connected, no corner cutting) and its cost in seconds."""
    from filterplan.navigation import extract_path, navigation_function

    grid = _load(map, classes, resolution, max_cells)
    s = grid.check_cell(start, "start")
    g = grid.check_cell(goal, "goal")
    t0 = time.perf_counter()
    nav = navigation_function(grid, s, stop_at=g)
    try:
        p = extract_path(grid, nav, g)
    except NoPathError:
        raise NoPathError(f"no path from start {s} to goal {g}") from None
    elapsed = time.perf_counter() - t0
    if plot is not None:
        from filterplan.plotting import plot_navigation

        plot_navigation(grid, nav, p, plot)
    if as_json:
        _emit(
            {
                "cost": p.cost,
                "length_cells": len(p.cells),
                "path": [list(c) for c in p.cells],
                "elapsed_s": elapsed,
            }
        )
        return
    _console().print(f"cost {p.cost:.3f} s over {len(p.cells)} cells ({elapsed:.3f} s)")


@app.command()
def scen(
    file: str = typer.Argument(..., help="MovingAI .scen scenario file"),
    as_json: bool = _JSON,
) -> None:
    """Check every scenario of a MovingAI .scen file against its optimal length."""
    from filterplan.navigation.check import check_scenarios

    progress = None
    if not as_json and sys.stderr.isatty():
        from rich.progress import Progress

        progress = Progress(transient=True)
    result = check_scenarios(file, progress=progress)
    if as_json:
        _emit(result)
    else:
        _console().print(
            f"{result['scenarios']} scenarios, {result['failed']} failed, max abs error "
            f"{result['max_abs_error']:.3g}, max rel error {result['max_rel_error']:.3g}, "
            f"{result['elapsed_s']:.2f} s"
        )
    if result["failed"]:
        raise typer.Exit(1)


@app.command()
def plan(
    map: str = _MAP,
    start: str = typer.Option(..., "--start", help="Start cell X,Y"),
    goal: str = typer.Option(..., "--goal", help="Goal cell X,Y"),
    margin: str = typer.Option("10%", "--margin", help="Seconds (25.0), share (10%) or 2sigma"),
    classes: str | None = _CLASSES,
    resolution: float | None = _RES,
    max_cells: int | None = _MAXC,
    min_hole_area: int = typer.Option(13, "--min-hole-area", help="Fill smaller holes (cells)"),
    out: Path | None = typer.Option(None, "--out", help="Write the plan JSON here"),
    plot: Path | None = typer.Option(None, "--plot", help="Write a figure of the plan (PNG)"),
    geojson: Path | None = typer.Option(None, "--geojson", help="Write the plan as GeoJSON"),
    as_json: bool = _JSON,
) -> None:
    """The corridor plan: every near-optimal corridor sequence from start to goal."""
    from filterplan.corridors.plan import plan_corridors_full

    grid = _load(map, classes, resolution, max_cells)
    t0 = time.perf_counter()
    res = plan_corridors_full(grid, start, goal, margin, min_hole_area=min_hole_area)
    elapsed = time.perf_counter() - t0
    p = res.plan
    if out is not None:
        p.save(out)
    if geojson is not None:
        geojson.write_text(json.dumps(p.to_geojson()) + "\n")
    if plot is not None:
        from filterplan.plotting import plot_plan

        plot_plan(grid, res, plot)
    summary = {**p.summary(), "elapsed_s": elapsed}
    if as_json:
        _emit(summary)
        return
    con = _console()
    con.print(
        f"optimal {p.optimal_cost:.2f} s, bound {p.bound:.2f} s (margin {p.margin}); "
        f"{len(p.corridors)} corridors, {len(p.end_regions)} end regions, "
        f"[bold]{p.num_sequences}[/bold] near-optimal sequences ({elapsed:.2f} s)"
    )
    con.print(f"best: {' '.join(summary['best']) or '(start = goal)'}")


def _register_stages() -> None:
    # each later stage adds its commands; their modules import nothing heavy at import time
    import importlib

    for module in (
        "filterplan.symbolic.commands",
        "filterplan.missions.commands",
        "filterplan.bench.commands",
    ):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        mod.register(app)


_register_stages()


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (errors are one line on stderr)."""
    try:
        # standalone mode: click reports usage errors itself (exit 2); ours propagate
        app(args=argv, prog_name="filterplan", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    except FilterplanError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return exc.exit_code
    except (FileNotFoundError, PermissionError, IsADirectoryError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

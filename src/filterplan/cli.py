"""The ``filterplan`` command line.

Exit codes: 0 success, 1 no path, 2 bad input or usage (any other error too), 130 interrupted
(Ctrl-C). Errors are one line on stderr. Outputs are written together once the command has
succeeded (never half a file, never an input overwritten). Heavy modules (numba kernels,
matplotlib, unified-planning) are imported inside the commands.
"""

from __future__ import annotations

import json
import math
import os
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


def _optimum_lower_bound(grid: Any, start: str, goal: str) -> float:
    """Seconds no start-goal path can beat: the octile distance at the cheapest cost."""
    import numpy as np

    (sx, sy), (gx, gy) = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    dx, dy = abs(sx - gx), abs(sy - gy)
    finite = grid.cost[np.isfinite(grid.cost)]
    octile = max(dx, dy) + (2**0.5 - 1) * min(dx, dy)
    return float(octile * finite.min() * grid.resolution)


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
    ox, oy, yaw = s["origin"]
    geo = f", yaw {math.degrees(yaw):.4g} deg" if yaw else ""
    geo += f", crs {s['crs']}" if s["crs"] else ""
    con.print(
        f"[bold]{s['name'] or map}[/bold]: {s['width']} x {s['height']} cells, "
        f"{s['resolution']:g} m/cell, origin ({ox:g}, {oy:g}){geo}"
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
    from filterplan.files import Outputs
    from filterplan.limits import check_stage_memory
    from filterplan.navigation import extract_path, navigation_function

    grid = _load(map, classes, resolution, max_cells)
    s = grid.check_cell(start, "start")
    g = grid.check_cell(goal, "goal")
    outs = Outputs()
    if plot is not None:
        outs.claim_figure(plot, "--plot")
    check_stage_memory(grid.cost.size, "path")
    t0 = time.perf_counter()
    nav = navigation_function(grid, s, stop_at=g)
    try:
        p = extract_path(grid, nav, g)
    except NoPathError:
        raise NoPathError(f"no path from start {s} to goal {g}") from None
    elapsed = time.perf_counter() - t0
    with outs:
        if plot is not None:
            from filterplan.plotting import plot_navigation

            plot_navigation(grid, nav, p, outs.temp(plot))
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
    from filterplan.files import referenced
    from filterplan.maps.movingai import read_scenarios
    from filterplan.navigation.check import check_scenarios

    # errors in the .scen itself are shown in full; the maps it names are read withheld
    read_scenarios(file)
    progress = None
    if not as_json and sys.stderr.isatty():
        from rich.progress import Progress

        progress = Progress(transient=True)
    with referenced(f"{file}: map column"):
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
    significance: float = typer.Option(
        1.0 / 3.0,
        "--significance",
        help="A hole is a route choice when a way round it is this share of the region's mean "
        "width (0: every hole, the fine plan)",
    ),
    out: Path | None = typer.Option(None, "--out", help="Write the plan JSON here"),
    plot: Path | None = typer.Option(None, "--plot", help="Write a figure of the plan (PNG)"),
    geojson: Path | None = typer.Option(None, "--geojson", help="Write the plan as GeoJSON"),
    as_json: bool = _JSON,
) -> None:
    """The corridor plan: every near-optimal corridor sequence from start to goal."""
    from filterplan.corridors.plan import plan_corridors_full
    from filterplan.files import Outputs
    from filterplan.limits import check_margin, check_plan_range, check_stage_memory

    grid = _load(map, classes, resolution, max_cells)
    s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    check_margin(margin, _optimum_lower_bound(grid, start, goal))
    # every output checked (not an input, its folder exists, a figure suffix) before planning
    outs = Outputs()
    for option, target in (("--out", out), ("--geojson", geojson)):
        if target is not None:
            outs.claim(target, option)
    if plot is not None:
        outs.claim_figure(plot, "--plot")
    check_stage_memory(grid.cost.size, "plan")
    t0 = time.perf_counter()
    res = plan_corridors_full(
        grid, s, g, margin, min_hole_area=min_hole_area, significance=significance
    )
    elapsed = time.perf_counter() - t0
    p = res.plan
    check_plan_range(p.optimal_cost, p.margin_s)
    with outs:
        if out is not None:
            outs.write(out, p.to_json(indent=1) + "\n")
        if geojson is not None:
            outs.write(geojson, json.dumps(p.to_geojson(grid), allow_nan=False) + "\n")
        if plot is not None:
            from filterplan.plotting import plot_plan

            plot_plan(grid, res, outs.temp(plot))
    best = p.best()
    route_cost = p.route(best, grid).cost if best is not None and best.corridors else None
    summary = {**p.summary(), "best_route_cost": route_cost, "elapsed_s": elapsed}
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
    if route_cost is not None:
        con.print(f"best route: {route_cost:.2f} s (the grid path the best sequence stands for)")


def _register_stages() -> None:
    # each later stage adds its commands; their modules import nothing heavy at import time
    import importlib

    for module in (
        "filterplan.symbolic.commands",
        "filterplan.missions.commands",
        "filterplan.bench.commands",
    ):
        # A broken or missing command module is an installation error: say so loudly rather
        # than drop its commands (a missing command once hid a broken `solve SCENARIO`).
        try:
            mod = importlib.import_module(module)
            register = mod.register
        except (ImportError, AttributeError) as exc:
            raise RuntimeError(f"filterplan cannot load its commands from {module}: {exc}") from exc
        register(app)


_register_stages()


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (every error is one line on stderr)."""
    import warnings

    from filterplan.files import interrupted, tracking_inputs

    try:
        with _signals_as_exits(), tracking_inputs(), warnings.catch_warnings():
            if not os.environ.get("FILTERPLAN_DEBUG"):
                # library warnings are for developers; a user gets results or one error line
                warnings.simplefilter("ignore")
                # and so are asyncio's logs: the futures of an interrupted Dask run, collected
                # while it unwinds, each log "exception was never retrieved" with a traceback
                import logging

                logging.getLogger("asyncio").disabled = True
            # not standalone: usage errors come here and are reported on one line like ours
            code = app(args=argv, prog_name="filterplan", standalone_mode=False)
    except BaseException as exc:  # noqa: BLE001 - every error ends as one line
        # (an interrupt that lands while the command's context unwinds comes here too: an
        # escaping KeyboardInterrupt would make Python end by SIGINT instead of exit code 130)
        try:
            return _report(exc)
        except KeyboardInterrupt:  # a second Ctrl-C while the first is reported
            return 130
        except BaseException:  # noqa: BLE001 - even a failing report stays one line
            sys.stderr.write(f"error: {type(exc).__name__}\n")
            return 2
    if code == 130 or interrupted():  # typer turns KeyboardInterrupt into Exit(130)
        return _report(KeyboardInterrupt())
    return code if isinstance(code, int) else 0


def _report(exc: BaseException) -> int:
    """Write the one-line message of ``exc`` on stderr and return its exit code."""
    click = _click_exceptions()
    code, message = 2, None
    if isinstance(exc, FilterplanError):
        code, message = exc.exit_code, str(exc)
    elif isinstance(exc, typer.Exit):
        return exc.exit_code
    elif isinstance(exc, click.NoArgsIsHelpError):
        exc.show()  # the help text, as click prints it
        return exc.exit_code
    elif isinstance(exc, click.UsageError):
        hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
        message = f"{exc.format_message()}{hint}"
    elif isinstance(exc, click.ClickException):
        message = exc.format_message()
        code = exc.exit_code if exc.exit_code not in (0, 1) else 2
    elif isinstance(exc, KeyboardInterrupt | typer.Abort):
        code, message = 130, "interrupted"
        _COMMAND["interrupted"] = True
    elif isinstance(exc, SystemExit):
        c = exc.code
        return c if isinstance(c, int) else (0 if c is None else 2)
    elif isinstance(exc, BrokenPipeError):
        # the reader of stdout went away (| head): nothing more to say to anyone
        _silence_stdout()
        return 141
    elif isinstance(exc, MemoryError):
        message = "out of memory: the input is too large for this machine (see --max-cells)"
    elif isinstance(exc, RecursionError):
        message = "input nested too deeply"
    elif isinstance(exc, OSError):
        where = f": {exc.filename}" if exc.filename else ""
        message = f"{exc.strerror or type(exc).__name__}{where}"
    else:
        if os.environ.get("FILTERPLAN_DEBUG"):
            import traceback

            traceback.print_exception(exc)
        first = str(exc).splitlines()[0][:200] if str(exc) else ""
        message = (
            f"internal error {type(exc).__name__}: {first} (a bug: please report it; "
            "FILTERPLAN_DEBUG=1 shows the traceback)"
        )
    text = " ".join(str(message).split())  # one line, whatever the message holds
    try:
        sys.stderr.write(f"error: {text}\n" if code != 130 else f"{text}\n")
        sys.stderr.flush()
        if code == 130:
            # interrupted libraries (dask's event loop, worker threads) report their own
            # cancelled tasks while the interpreter shuts down: the one line is said
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stderr.fileno())
    except (OSError, ValueError):
        pass
    return code


def _click_exceptions() -> Any:
    """The exception classes typer raises: its own copy of click's (typer >= 0.2x), or click's."""
    import importlib

    try:
        return importlib.import_module("typer._click.exceptions")
    except ImportError:
        return importlib.import_module("click.exceptions")


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


class _signals_as_exits:
    """While a command runs: SIGTERM raises SystemExit(143) and SIGINT KeyboardInterrupt in the
    main thread, both recorded so that no staged output is committed afterwards (files already
    there stay untouched), and an interrupt swallowed by a finalizer prints nothing."""

    def __enter__(self) -> None:
        import signal
        import threading

        from filterplan.files import mark_interrupted

        self._old: dict[int, Any] = {}
        mark_interrupted(False)
        if threading.current_thread() is not threading.main_thread():
            return

        def stop(signum: int, frame: Any) -> None:
            mark_interrupted()
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise SystemExit(128 + signum)

        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, stop)
        self._hook = sys.unraisablehook

        def unraisable(info: Any) -> None:
            if not isinstance(info.exc_value, KeyboardInterrupt | SystemExit):
                self._hook(info)

        sys.unraisablehook = unraisable

    def __exit__(self, *exc: Any) -> None:
        import signal

        from filterplan.files import interrupted

        for sig, handler in self._old.items():
            if sig == signal.SIGINT and _COMMAND["run"] and interrupted():
                # the command is over, by an interrupt: a SIGINT still pending (one sent while
                # the main thread sat in C code, its Python handler not yet run) or a second
                # one must not end the process by the signal once "interrupted" is reported
                handler = signal.SIG_IGN
            signal.signal(sig, handler)
        if self._old:
            sys.unraisablehook = self._hook


def run() -> None:
    """The ``filterplan`` command: :func:`main`, then exit with its code.

    Once an interrupt has been reported, a later SIGINT (a second Ctrl-C while Dask's threads
    and processes shut down) is ignored: Python would otherwise end by the signal itself, and
    the exit code would not be 130.
    """
    import signal
    import threading

    _COMMAND["run"] = True
    try:
        code = main()
        if code == 130 and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt:  # one landing between main's report and the line above
        code = 130
        if not _COMMAND["interrupted"]:
            sys.stderr.write("interrupted\n")
    sys.exit(code)


#: whether this process is the ``filterplan`` command itself (``run``), not a caller of ``main``
_COMMAND = {"run": False, "interrupted": False}


if __name__ == "__main__":  # pragma: no cover
    run()

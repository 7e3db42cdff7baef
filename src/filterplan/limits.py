"""Resource and numeric limits: what every reader and stage accepts before it allocates.

Maps are refused by their declared size (image and array headers, ``.map`` headers, plan files)
before any pixel is decoded; each stage also checks the memory it is about to allocate
(``bytes per cell x cells``) against what the process can still get. Numeric inputs are refused
outside the range the algorithms represent (float range, integer plan units), the limit named::

    >>> from filterplan.limits import number
    >>> number(0.5, "resolution", lo=MIN_RESOLUTION, hi=MAX_RESOLUTION)
    0.5
"""

from __future__ import annotations

import math
import numbers
import os
from typing import Any

from filterplan.errors import InputError

__all__ = [
    "DEFAULT_MAX_CELLS",
    "MIN_RESOLUTION",
    "MAX_RESOLUTION",
    "MIN_COST",
    "MAX_COST",
    "MAX_COORDINATE",
    "MAX_MARGIN_S",
    "MAX_MARGIN_FACTOR",
    "MIN_OPTIMAL_S",
    "MAX_SLACK_UNITS",
    "MAX_COST_UNITS",
    "STAGE_BYTES_PER_CELL",
    "number",
    "integer",
    "check_cells",
    "check_stage_memory",
    "available_memory",
    "check_margin",
    "check_plan_range",
]

#: Cells a map may have unless the caller raises the limit (``max_cells`` / ``--max-cells``):
#: 2**25 (5793 x 5793) admits the 4096 x 4096 plans of the benchmarks with room to spare, and a
#: plan of that size needs about 4 GB (STAGE_BYTES_PER_CELL["plan"]).
DEFAULT_MAX_CELLS = 2**25

#: Metres per cell: a micrometre to a thousand kilometres.
MIN_RESOLUTION, MAX_RESOLUTION = 1e-6, 1e6
#: Seconds per metre of a passable cell (1 / max speed). Any grid: at most 10^9 s/m (a metre
#: in 30 years: use +inf for an obstacle); with the resolution and DEFAULT_MAX_CELLS this keeps
#: every path cost below 10^23 s, far inside the float range, so no sum overflows to +inf and
#: reads as "no path". Class tables and ROS parameters: at least 1 ns/m too (10^9 m/s, above
#: the speed of light); grids built in Python may go lower (navigation handles subnormals).
MIN_COST, MAX_COST = 1e-9, 1e9
#: World coordinates (origins), metres: beyond this, cell positions lose their precision.
MAX_COORDINATE = 1e12

#: Corridor costs are counted in integer plan units; the plan chooses ``cost_scale`` (units
#: per second, 10^-6 .. 10^3) so that the margin is at most 2000 units. Above 2 * 10^9 s the
#: coarsest scale no longer holds the margin in 2000 units and counting would allocate
#: (margin x scale) entries per state: 10^15 s asked for 7.45 GiB.
MAX_MARGIN_S = 2e9
#: A margin of more than 10 times the optimum leaves the optimum fewer than 20 plan units (the
#: margin gets 200..2000): best costs would round to nothing ("best_cost 0.0" for a 10^6 s
#: margin on a 268 s route). Such a "near-optimal" set holds every route anyway.
MAX_MARGIN_FACTOR = 10.0
#: The finest plan unit is a millisecond (cost_scale 1000): a cheaper optimum cannot be told
#: apart from zero.
MIN_OPTIMAL_S = 1e-3
#: Counting allocates (slack + 1) int64 entries per state, slack = bound - best in plan units;
#: the planner itself stays under 2000.
MAX_SLACK_UNITS = 100_000
#: Cost units are int64 in the compiled counters; 2**53 keeps them exact as floats too.
MAX_COST_UNITS = 2**53

#: Peak bytes each stage allocates per map cell, measured (docs/maps.md): reading a class
#: raster (image, class lookup, cost, masks), one navigation function (costs, heap, labels),
#: the corridor planner (both navigation functions, region, skeleton, distances, partitions:
#: 1.8 GB at 4096 x 4096, about 110 B/cell), a figure (RGBA image and matplotlib's copies).
STAGE_BYTES_PER_CELL = {"read": 40, "path": 60, "plan": 120, "plot": 64, "plan file": 30}


def _is_real(value: Any) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and type(value).__name__ != "bool_"  # numpy.bool_ is not a number either
    )


def number(
    value: Any,
    name: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); InputError
    naming ``name`` and the limit otherwise. Bools, strings, complex numbers and NaN refused."""
    if not _is_real(value):
        raise InputError(f"{name} must be a number, got {_show(value)}")
    try:
        f = float(value)
    except (OverflowError, ValueError, TypeError):
        raise InputError(f"{name} must be finite, got {_show(value)}") from None
    if not math.isfinite(f):
        raise InputError(f"{name} must be finite, got {_show(value)}")
    u = f" {unit}" if unit else ""
    if lo is not None and (f <= lo if lo_open else f < lo):
        op = ">" if lo_open else ">="
        raise InputError(f"{name} must be {op} {lo:g}{u}, got {_show(value)}")
    if hi is not None and f > hi:
        raise InputError(f"{name} must be <= {hi:g}{u}, got {_show(value)}")
    return f


def integer(value: Any, name: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int in ``[lo, hi]``; floats with an integer value are accepted, bools not."""
    if not _is_real(value):
        raise InputError(f"{name} must be an integer, got {_show(value)}")
    if not isinstance(value, numbers.Integral):
        f = float(value)
        if not math.isfinite(f) or not f.is_integer():
            raise InputError(f"{name} must be an integer, got {_show(value)}")
    n = int(value)
    if lo is not None and n < lo:
        raise InputError(f"{name} must be >= {lo}, got {n}")
    if hi is not None and n > hi:
        raise InputError(f"{name} must be <= {hi}, got {n}")
    return n


def _show(value: Any) -> str:
    """A short representation of a bad value (never a whole array or file)."""
    text = repr(value)
    if len(text) > 60:
        text = f"{text[:57]}..."
    return f"{text} ({type(value).__name__})" if not isinstance(value, str) else text


def check_cells(n: int, max_cells: int, what: str) -> None:
    """Refuse a map of ``n`` cells over ``max_cells`` (before anything of that size exists)."""
    if n > max_cells:
        raise InputError(
            f"{what}: map has {n} cells, over the limit of {max_cells} "
            "(raise max_cells / --max-cells to allow it)"
        )


def available_memory() -> int | None:
    """Bytes this process can still allocate: the smaller of the address-space limit left
    (``ulimit -v``) and the system's available memory; None when neither is known."""
    limits = []
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            limits.append(max(0, soft - _vm_size()))
    except (ImportError, OSError, ValueError):
        pass
    try:
        with open("/proc/meminfo", "rb") as f:
            for line in f:
                if line.startswith(b"MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    return min(limits) if limits else None


def _vm_size() -> int:
    with open("/proc/self/status", "rb") as f:
        for line in f:
            if line.startswith(b"VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def check_stage_memory(
    cells: int, stage: str, what: str = "the map", *, extra_bytes: int = 0
) -> None:
    """Refuse to start ``stage`` when its allocation for ``cells`` (plus ``extra_bytes``)
    cannot fit in the memory left; ``FILTERPLAN_MEMORY_CHECK=0`` turns the check off (the
    limits on cells still hold)."""
    if os.environ.get("FILTERPLAN_MEMORY_CHECK", "1") == "0":
        return
    need = cells * STAGE_BYTES_PER_CELL[stage] + extra_bytes
    have = available_memory()
    if have is not None and need > have:
        raise InputError(
            f"{stage}: {what} has {cells} cells and needs about {_gib(need)}, "
            f"only {_gib(have)} of memory available"
        )


def _gib(n: int) -> str:
    return f"{n / 2**30:.2f} GiB" if n >= 2**28 else f"{n / 2**20:.0f} MiB"


def check_margin(margin: Any, optimal_at_least: float = 0.0) -> None:
    """Parse a margin (as the planner does) and refuse one over the limits before planning:
    seconds over MAX_MARGIN_S, a share of the optimum over MAX_MARGIN_FACTOR (1000%), or a
    share of an optimum known to cost at least ``optimal_at_least`` s over MAX_MARGIN_S."""
    from filterplan.margins import parse_margin  # pydantic: imported when a margin is checked

    m = parse_margin(margin)
    if m.kind == "ratio" and m.value * optimal_at_least > MAX_MARGIN_S:
        raise InputError(
            f"margin {margin!r} of an optimum of at least {optimal_at_least:.6g} s is over the "
            f"limit of {MAX_MARGIN_S:g} s (corridor costs are counted in plan units of at "
            "least 10^-6 s^-1): costs or resolution are too large for a corridor plan"
        )
    if m.kind == "absolute" and m.value > MAX_MARGIN_S:
        raise InputError(
            f"margin {margin!r} is over the limit of {MAX_MARGIN_S:g} s "
            "(corridor costs are counted in plan units of at least 10^-6 s^-1)"
        )
    if m.kind == "ratio" and m.value > MAX_MARGIN_FACTOR:
        raise InputError(
            f"margin {margin!r} is over the limit of {MAX_MARGIN_FACTOR * 100:g}% of the optimum "
            "(plan units could not resolve the costs)"
        )


def check_plan_range(optimal_s: float, margin_s: float) -> None:
    """Refuse an optimum and margin the plan units cannot represent (the limits named).

    Called once the optimal cost is known, before corridors are built and counted.
    """
    if margin_s > MAX_MARGIN_S:
        raise InputError(
            f"margin of {margin_s:.6g} s is over the limit of {MAX_MARGIN_S:g} s "
            "(corridor costs are counted in plan units of at least 10^-6 s^-1)"
        )
    if optimal_s <= 0:
        return  # start == goal: nothing to count
    if optimal_s < MIN_OPTIMAL_S:
        raise InputError(
            f"optimal cost {optimal_s:.6g} s is below the finest plan unit of "
            f"{MIN_OPTIMAL_S:g} s: costs or resolution are too small for a corridor plan"
        )
    if margin_s > MAX_MARGIN_FACTOR * optimal_s:
        raise InputError(
            f"margin of {margin_s:.6g} s is over {MAX_MARGIN_FACTOR:g} times the optimal cost "
            f"{optimal_s:.6g} s (at most {MAX_MARGIN_FACTOR * optimal_s:.6g} s, "
            f"{MAX_MARGIN_FACTOR * 100:g}%): plan units could not resolve the costs"
        )

"""Navigation functions: exact optimal travel cost from a source to every cell of a `CostGrid`.

8-connected moves; a step from a to b costs step_length * (c_a + c_b) / 2 with step_length the
resolution or resolution * sqrt(2); a diagonal needs both orthogonal neighbours passable. Costs
are symmetric, so the cost *from* the source is also the cost *to* it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, Literal

import numpy as np

from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import _kernels

__all__ = ["navigation_function", "cheapest_to_targets", "half_steps", "Queue"]

Queue = Literal["auto", "buckets", "heap"]

#: The bucket queue keeps (dearest step / cheapest step) + 3 buckets, rounded up to a power of
#: two; above this many buckets the heap is used instead (memory and empty-bucket scans grow
#: with the cost ratio, the heap does not care).
MAX_BUCKETS = 256
#: Even on request, the bucket queue refuses cost ranges needing more buckets than this.
HARD_MAX_BUCKETS = 1 << 16

# Flat cell indices are stored as int32 inside the bucket queue.
_MAX_KERNEL_CELLS = 2**31 - 1


def half_steps(resolution: float) -> tuple[float, float]:
    """(orthogonal, diagonal) step length / 2; a step costs (c_a + c_b) times this."""
    # step_length * (c_a + c_b) / 2 == (c_a + c_b) * (step_length / 2) exactly in floating
    # point (halving is exact), so every module computing step costs this way agrees bit for bit.
    return resolution / 2.0, resolution * math.sqrt(2.0) / 2.0


def _check_bound(bound: Any) -> float:
    if bound is None:
        return math.inf
    try:
        b = float(bound)
    except (TypeError, ValueError):
        raise InputError(f"bound must be a number, got {bound!r}") from None
    if math.isnan(b) or b < 0:
        raise InputError(f"bound must be >= 0 (seconds), got {bound!r}")
    return b


def _source_indices(grid: CostGrid, source: Any, sources: Iterable[Any] | None) -> np.ndarray:
    if (source is None) == (sources is None):
        raise InputError("give exactly one of source or sources")
    if source is not None:
        cells = [grid.check_cell(source, "source")]
    else:
        if isinstance(sources, np.ndarray) and sources.dtype.kind in "iu" and sources.ndim == 2:
            return _array_sources(grid, sources)
        if isinstance(sources, np.ndarray):
            sources = sources.tolist()  # rows become lists, which parse_cell accepts
        cells = [grid.check_cell(c, f"sources[{i}]") for i, c in enumerate(sources)]  # type: ignore[arg-type]
        if not cells:
            raise InputError("sources is empty")
    return np.array([y * grid.width + x for x, y in cells], dtype=np.int64)


def _array_sources(grid: CostGrid, sources: np.ndarray) -> np.ndarray:
    # Thousands of seeded sources are common (a whole zone): check them as one array.
    if sources.shape[1] != 2 or sources.shape[0] == 0:
        raise InputError(f"sources must be an (n, 2) array of cells (x, y), got {sources.shape}")
    x = sources[:, 0].astype(np.int64)
    y = sources[:, 1].astype(np.int64)
    bad = (x < 0) | (x >= grid.width) | (y < 0) | (y >= grid.height)
    if bad.any():
        k = int(np.argmax(bad))
        grid.check_cell((int(x[k]), int(y[k])), f"sources[{k}]")  # raises
    blocked = ~np.isfinite(grid.cost[y, x])
    if blocked.any():
        k = int(np.argmax(blocked))
        grid.check_cell((int(x[k]), int(y[k])), f"sources[{k}]")  # raises
    return y * grid.width + x


def _run(
    grid: CostGrid,
    src: np.ndarray,
    bound: float,
    target: int,
    queue: Queue,
    then: tuple[float, float] = (1.0, 0.0),
    seeds: np.ndarray | None = None,
) -> np.ndarray:
    if queue not in ("auto", "buckets", "heap"):
        raise InputError(f"queue must be 'auto', 'buckets' or 'heap', got {queue!r}")
    h, w = grid.shape
    if h * w > _MAX_KERNEL_CELLS:
        raise InputError(f"map has {h * w} cells; the navigation kernel supports at most 2**31 - 1")
    cost = np.ascontiguousarray(grid.cost, dtype=np.float64).reshape(-1)
    cmin, cmax = _kernels.cost_range(cost)
    half_orth, half_diag = half_steps(grid.resolution)
    dist = np.full(h * w, np.inf)
    width = 2.0 * half_orth * cmin  # the cheapest possible step
    ratio = 2.0 * half_diag * cmax / width
    if not (math.isfinite(ratio) and math.isfinite(1.0 / width)):
        # Subnormal or huge costs: bucket numbers would overflow; only the heap copes.
        nbuckets = HARD_MAX_BUCKETS * 2
    else:
        nbuckets = 1 << max(1, math.ceil(math.log2(ratio + 3.0)))
    if queue == "buckets" and nbuckets > HARD_MAX_BUCKETS:
        raise InputError(
            f"cost range {cmin:g}..{cmax:g} is too wide for the bucket queue "
            f"({nbuckets} buckets); use queue='heap' or 'auto'"
        )
    if seeds is not None and queue == "buckets":
        raise InputError("initial costs need queue='heap' or 'auto'")
    if seeds is None and (queue == "buckets" or (queue == "auto" and nbuckets <= MAX_BUCKETS)):
        _kernels.dijkstra_buckets(
            cost,
            w,
            src,
            half_orth,
            half_diag,
            bound,
            int(target),
            float(width),
            int(nbuckets),
            dist,
            float(then[0]),
            float(then[1]),
        )
    else:
        _kernels.dijkstra_heap(
            cost,
            w,
            src,
            half_orth,
            half_diag,
            bound,
            int(target),
            dist,
            float(then[0]),
            float(then[1]),
            np.empty(0) if seeds is None else seeds,
        )
    return dist.reshape(h, w)


def navigation_function(
    grid: CostGrid,
    source: Any = None,
    *,
    sources: Iterable[Any] | None = None,
    bound: float | None = None,
    stop_at: Any = None,
    then: tuple[float, float] = (1.0, 0.0),
    queue: Queue = "auto",
    initial: Any = None,
) -> np.ndarray:
    """Optimal cost from ``source`` (x, y), or the nearest of ``sources``, to every cell.

    Exact 8-connected Dijkstra (numba): a step costs its length times the mean of the two
    cells' costs, no corner cutting.

    Parameters
    ----------
    grid : CostGrid
    source : (x, y), optional
        One source cell; or give ``sources``.
    sources : iterable of (x, y), optional
        Several sources: the cost to the nearest.
    bound : float, optional
        Cells costlier than this stay +inf (the expansion stops there).
    stop_at : (x, y), optional
        Expansion ends once that cell is settled at cost d, or, with ``then=(ratio, add)``, goes
        on up to ``ratio * d + add`` (one sweep for "every cell within 10 % of the path's
        cost"): every finite value is exact, cells not settled are +inf.
    then : (float, float)
        See ``stop_at``.
    queue : {"auto", "buckets", "heap"}
        The priority queue (results are identical; "auto" is fastest).
    initial : array_like, optional
        One value >= 0 per cell of ``sources``: each source starts at that cost instead of 0.

    Returns
    -------
    numpy.ndarray
        float64 (height, width): seconds; +inf where unreachable or over ``bound``.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import navigation_function
    >>> cost = np.ones((3, 4))
    >>> cost[1, 1:3] = np.inf                         # a wall in the middle row
    >>> nav = navigation_function(CostGrid(cost), (0, 1))
    >>> float(nav[1, 3])            # no corner cutting: up, three cells along, down
    5.0
    >>> bool(np.isinf(nav[1, 1]))
    True
    """
    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    src = _source_indices(grid, source, sources)
    seeds = None
    if initial is not None:
        if sources is None:
            raise InputError("initial costs need sources, one value per source")
        seeds = _seeds(initial, src.shape[0])
    target = -1
    if stop_at is not None:
        tx, ty = grid.check_cell(stop_at, "stop_at")
        target = ty * grid.width + tx
    try:
        ratio, add = (float(v) for v in then)
    except (TypeError, ValueError):
        raise InputError(f"then must be a pair (ratio, add) of numbers, got {then!r}") from None
    if not (ratio >= 1.0 and add >= 0.0 and math.isfinite(ratio) and math.isfinite(add)):
        raise InputError(f"then must be (ratio >= 1, add >= 0), got {then!r}")
    return _run(grid, src, _check_bound(bound), target, queue, (ratio, add), seeds)


def cheapest_to_targets(
    grid: CostGrid,
    sources: Any,
    targets: np.ndarray,
    heuristic: np.ndarray,
    *,
    initial: Any = None,
    bound: float | None = None,
) -> float:
    """min over ``targets`` (bool mask) of the cost from ``sources`` + ``heuristic`` there.

    An A* search that stops at the first target it settles and never expands a cell whose
    cost + heuristic exceeds ``bound`` (+inf is returned when no target is within it).
    ``heuristic`` must be consistent (at most a step's cost plus its value at the next cell),
    as an exact cost to goal of this grid, or of a grid this one is a restriction of, is;
    ``initial`` starts the sources at given costs, as in :func:`navigation_function`.
    """
    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    src = _source_indices(grid, None, sources)
    seeds = np.zeros(src.shape[0]) if initial is None else _seeds(initial, src.shape[0])
    targets = np.asarray(targets)
    heuristic = np.asarray(heuristic, dtype=np.float64)
    for name, a in (("targets", targets), ("heuristic", heuristic)):
        if a.shape != grid.shape:
            raise InputError(f"{name} must have the grid's shape {grid.shape}, got {a.shape}")
    if np.isnan(heuristic).any() or (heuristic < 0).any():
        raise InputError("heuristic must be >= 0 (+inf allowed), without NaN")
    cost = np.ascontiguousarray(grid.cost, dtype=np.float64).reshape(-1)
    half_orth, half_diag = half_steps(grid.resolution)
    dist = np.full(cost.shape[0], np.inf)
    return float(
        _kernels.astar_to_targets(
            cost,
            grid.width,
            src,
            seeds,
            half_orth,
            half_diag,
            np.ascontiguousarray(heuristic).reshape(-1),
            np.ascontiguousarray(targets, dtype=np.bool_).reshape(-1),
            _check_bound(bound),
            dist,
        )
    )


def _seeds(initial: Any, n: int) -> np.ndarray:
    try:
        seeds = np.ascontiguousarray(initial, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError("initial must be numbers, one per source") from None
    if seeds.shape[0] != n:
        raise InputError(f"initial has {seeds.shape[0]} values for {n} sources")
    if not np.all(seeds >= 0) or not np.all(np.isfinite(seeds)):
        raise InputError("initial costs must be finite and >= 0")
    return seeds


def _nav_to_target(
    grid: CostGrid, start: tuple[int, int], goal: tuple[int, int], bound: float
) -> np.ndarray:
    # Stops as soon as the goal is settled: exact on every cell the goal's path can use.
    src = np.array([start[1] * grid.width + start[0]], dtype=np.int64)
    return _run(grid, src, bound, goal[1] * grid.width + goal[0], "auto")

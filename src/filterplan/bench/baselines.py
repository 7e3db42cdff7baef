"""Planners to compare with the corridor plan, each giving a set of start-goal grid paths.

Every method works on the same 8-connected grid with the same step costs as the navigation
functions (a step from a to b costs step_length * (c_a + c_b) / 2, no corner cutting), and every
returned path's cost is its exact cost on the *unmodified* grid.

* ``optimal``: the single optimal path (what a D*-style planner hands to the executive).
* ``ksp``: Yen's k shortest simple paths (networkx ``shortest_simple_paths``); small maps only.
* ``penalty``: repeat the optimal search with the costs raised by a factor along (and, with
  ``radius``, around) the paths found so far.
* ``homotopy``: the best path of each of the k cheapest homotopy classes within the corridor
  plan's cost bound (an exact, idealised stand-in for sampling homotopy planners).
* ``corridors``: the corridor plan's sequences, each turned into its route
  (:func:`sequence_path`).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit, types
from numba.typed import Dict
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage

from filterplan.errors import FilterplanError, InputError, NoPathError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import GridPath, half_steps, path_cost, shortest_path

__all__ = [
    "AlternativeSet",
    "KSP_MAX_CELLS",
    "METHODS",
    "corridor_paths",
    "homotopy_classes",
    "homotopy_holes",
    "homotopy_paths",
    "path_signatures",
    "k_shortest_paths",
    "optimal_paths",
    "penalty_paths",
    "run_method",
    "sequence_path",
]

#: Yen's algorithm on a grid graph needs about k * path length Dijkstra runs; measured here, a
#: 182 x 50 MovingAI map (5 619 free cells) took 60 s for k = 10. Bigger maps are refused.
KSP_MAX_CELLS = 4096

# (dx, dy) of the 8 moves; the index is the "direction" used by the homotopy crossing table.
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class AlternativeSet(BaseModel):
    """The paths one method proposes for one query, cheapest first where the method orders them."""

    model_config = ConfigDict(frozen=True)

    method: str
    paths: list[GridPath]
    info: dict[str, Any] = Field(default_factory=dict)


def _exact(grid: CostGrid, cells: list[tuple[int, int]]) -> GridPath:
    # Costs are always re-evaluated on the original grid, in path order (as Dijkstra sums).
    return GridPath(cells=cells, cost=path_cost(grid, cells))


def optimal_paths(grid: CostGrid, start: Any, goal: Any) -> AlternativeSet:
    """The single optimal path."""
    return AlternativeSet(method="optimal", paths=[shortest_path(grid, start, goal)])


# -- k shortest simple paths -----------------------------------------------------------------
def grid_graph(grid: CostGrid) -> Any:
    """The 8-connected grid as an undirected networkx graph (nodes y * w + x, weight = cost)."""
    import networkx as nx

    c = grid.cost
    h, w = grid.shape
    ok = np.isfinite(c)
    half_orth, half_diag = half_steps(grid.resolution)
    idx = np.arange(h * w).reshape(h, w)
    g = nx.Graph()
    g.add_nodes_from(idx[ok].tolist())
    # Each undirected edge once: E, S, SE, SW.
    for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
        x0, x1 = max(0, -dx), w - max(0, dx)  # sources whose target column is on the map
        ys, yt = slice(0, h - dy), slice(dy, h)
        xs, xt = slice(x0, x1), slice(x0 + dx, x1 + dx)
        a_ok, b_ok = ok[ys, xs], ok[yt, xt]
        valid = a_ok & b_ok
        if dx and dy:
            # No corner cutting: both orthogonal neighbours must be free.
            valid &= ok[ys, xt] & ok[yt, xs]
        step = half_diag if dx and dy else half_orth
        wgt = (c[ys, xs] + c[yt, xt]) * step
        g.add_weighted_edges_from(
            zip(
                idx[ys, xs][valid].tolist(),
                idx[yt, xt][valid].tolist(),
                wgt[valid].tolist(),
                strict=True,
            )
        )
    return g


def k_shortest_paths(
    grid: CostGrid, start: Any, goal: Any, k: int = 10, *, max_cells: int = KSP_MAX_CELLS
) -> AlternativeSet:
    """Yen's k shortest simple paths on the grid graph; InputError on maps over ``max_cells``."""
    import networkx as nx

    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    n = grid.width * grid.height
    if n > max_cells:
        raise InputError(
            f"k-shortest paths: the map has {n} cells, over the limit of {max_cells} "
            "(Yen's algorithm on a grid is far too slow there; use a smaller map)"
        )
    s = grid.check_cell(start, "start")
    t = grid.check_cell(goal, "goal")
    g = grid_graph(grid)
    w = grid.width
    src, dst = s[1] * w + s[0], t[1] * w + t[0]
    if src not in g or dst not in g:
        raise NoPathError(f"start {s} or goal {t} is blocked")
    try:
        found = list(itertools.islice(nx.shortest_simple_paths(g, src, dst, weight="weight"), k))
    except nx.NetworkXNoPath:
        raise NoPathError(f"goal {t} cannot be reached from start {s}") from None
    paths = [_exact(grid, [(v % w, v // w) for v in p]) for p in found]
    return AlternativeSet(method="ksp", paths=paths, info={"k": k})


# -- penalty method --------------------------------------------------------------------------
def penalty_paths(
    grid: CostGrid,
    start: Any,
    goal: Any,
    *,
    iterations: int = 10,
    factor: float = 1.4,
    radius: int = 0,
) -> AlternativeSet:
    """The penalty method: ``iterations`` optimal searches, raising costs by ``factor`` each time.

    After each search the cells of the path found (dilated by ``radius`` cells) have their cost
    multiplied by ``factor`` (cumulatively), so later searches avoid them. Distinct paths are
    kept in the order found; costs are on the original grid.
    """
    if iterations < 1:
        raise InputError(f"iterations must be >= 1, got {iterations}")
    if not (factor > 1 and math.isfinite(factor)):
        raise InputError(f"penalty factor must be > 1, got {factor!r}")
    if radius < 0:
        raise InputError(f"radius must be >= 0 cells, got {radius}")
    cost = grid.cost.copy()
    seen: set[tuple[tuple[int, int], ...]] = set()
    paths: list[GridPath] = []
    struct = np.ones((3, 3), dtype=bool)
    for _ in range(iterations):
        p = shortest_path(CostGrid(cost, resolution=grid.resolution), start, goal)
        key = tuple(p.cells)
        if key not in seen:
            seen.add(key)
            paths.append(_exact(grid, p.cells))
        hit = np.zeros(grid.shape, dtype=bool)
        xy = np.asarray(p.cells)
        hit[xy[:, 1], xy[:, 0]] = True
        if radius:
            hit = ndimage.binary_dilation(hit, struct, iterations=radius)
        cost[hit] *= factor  # +inf stays +inf
    return AlternativeSet(
        method="penalty",
        paths=paths,
        info={"iterations": iterations, "factor": factor, "radius": radius},
    )


# -- homotopy classes ------------------------------------------------------------------------
def _region_holes(
    grid: CostGrid, mask: np.ndarray, min_obstacle_area: int, max_holes: int
) -> list[tuple[int, int]]:
    """One obstacle cell per hole of the region that contains enough obstacle.

    Paths within the bound never leave the region, so their homotopy class (with respect to the
    obstacles) is fixed by how they wind round each hole of the region holding an obstacle; one
    ray per such hole is enough. Holes of pure costly terrain do not separate homotopy classes.
    """
    holes, n = ndimage.label(~mask)
    if n == 0:
        return []
    border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    blocked = ~np.isfinite(grid.cost)
    area = np.bincount(holes[blocked], minlength=n + 1)
    keep = [j for j in range(1, n + 1) if area[j] >= min_obstacle_area and j not in set(border)]
    keep.sort(key=lambda j: (-area[j], j))
    reps = []
    for j in keep[:max_holes]:
        ys, xs = np.nonzero((holes == j) & blocked)
        top = np.lexsort((xs, ys))[0]  # topmost, then leftmost obstacle cell
        reps.append((int(xs[top]), int(ys[top])))
    return reps


def _crossing_table(shape: tuple[int, int], reps: list[tuple[int, int]]):
    """CSR table: for each (cell, move) slot, the rays it crosses and the sign of the crossing.

    The ray of hole j is the vertical half-line between columns x_j and x_j + 1, from the
    representative obstacle cell's centre up to the map's top edge. A step crosses it when it
    goes between those columns with its midpoint above y_j; without corner cutting no free step
    can slip round the ray's foot, so the signed count is the winding round the hole.
    """
    h, w = shape
    slots, js, signs = [], [], []
    didx = {m: k for k, m in enumerate(_MOVES)}
    for j, (xj, yj) in enumerate(reps):
        if xj + 1 >= w:  # pragma: no cover - a hole never touches the border
            raise FilterplanError("internal error: hole representative on the right border")
        for ya in range(0, yj + 1):
            for dy in (-1, 0, 1):
                yb = ya + dy
                if not (0 <= yb < h) or ya + yb >= 2 * yj:
                    continue
                # left to right (+1) and its reverse (-1)
                slots.append((ya * w + xj) * 8 + didx[(1, dy)])
                js.append(j)
                signs.append(1)
                slots.append((yb * w + xj + 1) * 8 + didx[(-1, -dy)])
                js.append(j)
                signs.append(-1)
    order = np.argsort(np.asarray(slots, dtype=np.int64), kind="stable")
    slots_a = np.asarray(slots, dtype=np.int64)[order]
    ptr = np.searchsorted(slots_a, np.arange(h * w * 8 + 1)).astype(np.int64)
    return (
        ptr,
        np.asarray(js, dtype=np.int64)[order],
        np.asarray(signs, dtype=np.int64)[order],
    )


@njit(cache=True)
def _homotopy_search(
    cost, w, h, to_goal, src, dst, half_orth, half_diag, bound, ptr, cj, cs, nrays, k, max_states
):
    # A* on (cell, signature) states; the heuristic is the exact cost to goal ignoring classes
    # (consistent), so the goal is reached in each class at that class's optimal cost, classes
    # in non-decreasing cost. A signature is a base-3 number whose digit j is 1 + the signed
    # crossing count of ray j; windings beyond one crossing are never near-optimal and pruned.
    n = w * h
    v0 = np.int64(0)
    p3 = np.ones(max(1, nrays), dtype=np.int64)
    for j in range(1, nrays):
        p3[j] = p3[j - 1] * 3
    for j in range(nrays):
        v0 += p3[j]
    sig_index = Dict.empty(key_type=types.int64, value_type=types.int64)
    sig_index[v0] = 0
    sigs = [v0]
    dist = Dict.empty(key_type=types.int64, value_type=types.float64)
    parent = Dict.empty(key_type=types.int64, value_type=types.int64)
    closed = Dict.empty(key_type=types.int64, value_type=types.uint8)
    s0 = np.int64(src)
    dist[s0] = 0.0
    parent[s0] = -1
    heap = [(to_goal[src], 0.0, s0)]
    found = []
    found_cost = []
    truncated = False
    mx = (1, -1, 0, 0, 1, 1, -1, -1)
    my = (0, 0, 1, -1, 1, -1, 1, -1)
    tol = bound * (1.0 + 1e-9) + 1e-12
    while len(heap) > 0:
        f, g, st = heapq.heappop(heap)
        if st in closed or g > dist[st]:
            continue
        closed[st] = np.uint8(1)
        u = st % n
        si = st // n
        if u == dst:
            found.append(st)
            found_cost.append(g)
            if len(found) >= k:
                break
            continue
        y = u // w
        x = u - y * w
        cu = cost[u]
        sv = sigs[si]
        for d in range(8):
            nx_ = x + mx[d]
            ny_ = y + my[d]
            if nx_ < 0 or ny_ < 0 or nx_ >= w or ny_ >= h:
                continue
            v = ny_ * w + nx_
            cv = cost[v]
            if not cv < np.inf:
                continue
            if d >= 4:
                if not (cost[y * w + nx_] < np.inf and cost[ny_ * w + x] < np.inf):
                    continue
                ng = g + (cu + cv) * half_diag
            else:
                ng = g + (cu + cv) * half_orth
            nf = ng + to_goal[v]
            if not nf <= tol:
                continue
            nsv = sv
            ok = True
            slot = u * 8 + d
            for q in range(ptr[slot], ptr[slot + 1]):
                j = cj[q]
                digit = (nsv // p3[j]) % 3
                if cs[q] > 0:
                    if digit == 2:
                        ok = False
                        break
                    nsv += p3[j]
                else:
                    if digit == 0:
                        ok = False
                        break
                    nsv -= p3[j]
            if not ok:
                continue
            if nsv in sig_index:
                nsi = sig_index[nsv]
            else:
                nsi = len(sigs)
                sig_index[nsv] = nsi
                sigs.append(nsv)
            ns = np.int64(nsi) * n + v
            if ns in closed:
                continue
            if ns in dist and dist[ns] <= ng:
                continue
            if len(dist) >= max_states:
                truncated = True
                continue
            dist[ns] = ng
            parent[ns] = st
            heapq.heappush(heap, (nf, ng, ns))
    # Paths, goal back to start, concatenated.
    cells = []
    offsets = [0]
    for st in found:
        cur = st
        while cur != -1:
            cells.append(cur % n)
            cur = parent[cur]
        offsets.append(len(cells))
    return (
        np.array(cells, dtype=np.int64),
        np.array(offsets, dtype=np.int64),
        np.array(found_cost, dtype=np.float64),
        truncated,
        len(dist),
    )


def homotopy_paths(
    grid: CostGrid,
    start: Any,
    goal: Any,
    *,
    margin: str | float = "10%",
    k: int = 10,
    min_obstacle_area: int = 13,
    max_holes: int = 39,
    max_states: int = 20_000_000,
) -> AlternativeSet:
    """The best path of each of the ``k`` cheapest homotopy classes within the plan's bound.

    Classes are told apart by H-signatures (signed ray crossings) of the obstacles lying in
    holes of the near-optimal region; obstacles under ``min_obstacle_area`` cells are ignored,
    as the corridor plan fills holes that small, and at most ``max_holes`` (the largest) are
    used. The search is an exact A* on (cell, signature); ``info["truncated"]`` is True if
    ``max_states`` stopped it early.
    """
    from filterplan.corridors.region import navigation_region

    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    if not 0 < max_holes <= 39:
        raise InputError(f"max_holes must be in 1..39 (base-3 int64 signatures), got {max_holes}")
    s = grid.check_cell(start, "start")
    t = grid.check_cell(goal, "goal")
    reg = navigation_region(grid, s, t, margin, min_hole_area=0)
    reps = _region_holes(grid, reg.mask, min_obstacle_area, max_holes)
    ptr, cj, cs = _crossing_table(grid.shape, reps)
    half_orth, half_diag = half_steps(grid.resolution)
    cost = np.ascontiguousarray(grid.cost, dtype=np.float64).ravel()
    to_goal = np.ascontiguousarray(reg.to_goal, dtype=np.float64).ravel()
    w = grid.width
    cells, offsets, _costs, truncated, states = _homotopy_search(
        cost,
        w,
        grid.height,
        to_goal,
        s[1] * w + s[0],
        t[1] * w + t[0],
        half_orth,
        half_diag,
        float(reg.bound),
        ptr,
        cj,
        cs,
        len(reps),
        int(k),
        int(max_states),
    )
    paths = []
    for a, b in itertools.pairwise(offsets.tolist()):
        flat = cells[a:b][::-1]
        paths.append(_exact(grid, [(int(v % w), int(v // w)) for v in flat]))
    return AlternativeSet(
        method="homotopy",
        paths=paths,
        info={"holes": len(reps), "truncated": bool(truncated), "states": int(states), "k": k},
    )


def homotopy_holes(
    grid: CostGrid,
    start: Any,
    goal: Any,
    *,
    margin: str | float = "10%",
    min_obstacle_area: int = 13,
    max_holes: int = 39,
) -> list[tuple[int, int]]:
    """One obstacle cell per hole of the near-optimal region (see :func:`homotopy_paths`)."""
    from filterplan.corridors.region import navigation_region

    s = grid.check_cell(start, "start")
    t = grid.check_cell(goal, "goal")
    reg = navigation_region(grid, s, t, margin, min_hole_area=0)
    return _region_holes(grid, reg.mask, min_obstacle_area, max_holes)


def path_signatures(
    shape: tuple[int, int], holes: list[tuple[int, int]], paths: list[Any]
) -> list[tuple[int, ...]]:
    """H-signatures (signed ray crossings per hole) of paths, each a GridPath or cell list."""
    ptr, cj, cs = _crossing_table(shape, holes)
    didx = {m: k for k, m in enumerate(_MOVES)}
    w = shape[1]
    out = []
    for p in paths:
        c = np.asarray(getattr(p, "cells", p), dtype=np.int64).reshape(-1, 2)
        sig = np.zeros(len(holes), dtype=np.int64)
        if len(c) > 1 and holes:
            d = np.diff(c, axis=0)
            dirs = np.array([didx[(int(a), int(b))] for a, b in d], dtype=np.int64)
            slots = (c[:-1, 1] * w + c[:-1, 0]) * 8 + dirs
            lo, hi = ptr[slots], ptr[slots + 1]
            idx = [np.arange(x, y) for x, y in zip(lo, hi, strict=True) if y > x]
            if idx:
                k = np.concatenate(idx)
                np.add.at(sig, cj[k], cs[k])
        out.append(tuple(int(v) for v in sig))
    return out


def homotopy_classes(
    grid: CostGrid,
    start: Any,
    goal: Any,
    paths: list[GridPath],
    *,
    margin: str | float = "10%",
    min_obstacle_area: int = 13,
    max_holes: int = 39,
) -> list[tuple[int, ...]]:
    """The H-signature of each path with respect to the holes of :func:`homotopy_holes`.

    Two paths with the same signature go round every such hole on the same side.
    """
    holes = homotopy_holes(
        grid, start, goal, margin=margin, min_obstacle_area=min_obstacle_area, max_holes=max_holes
    )
    return path_signatures(grid.shape, holes, paths)


# -- corridor plan ---------------------------------------------------------------------------
def sequence_path(grid: CostGrid, result: Any, sequence: Any) -> GridPath:
    """The path a corridor sequence stands for: its route (:meth:`CorridorPlan.route`'s
    default, the cheaper of its tube route and its route by homotopy class), its cost
    re-evaluated on ``grid``. NoPathError if the sequence has no route.

    >>> import numpy as np
    >>> from filterplan.corridors.plan import plan_corridors_full
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> grid = CostGrid(cost)
    >>> res = plan_corridors_full(grid, (2, 20), (57, 20), "30%")
    >>> paths = [sequence_path(grid, res, s) for s in res.plan.sequences()]
    >>> sorted(p.cells[len(p.cells) // 2][1] < 20 for p in paths)   # one north, one south
    [False, True]
    """
    return _exact(grid, result.plan.route(sequence, grid).cells)


def corridor_paths(
    grid: CostGrid, start: Any, goal: Any, *, margin: str | float = "10%", k: int = 10
) -> AlternativeSet:
    """The k cheapest corridor sequences, each by the route it stands for
    (:func:`sequence_path`).

    Sequences without a route are counted in ``info["unrealised"]`` (none is expected: the
    corridor tests check that every sequence has one); identical routes are kept once.
    """
    from filterplan.corridors.plan import plan_corridors_full

    res = plan_corridors_full(grid, start, goal, margin)
    paths, seen, unrealised = [], set(), 0
    for seq in res.plan.sequences(limit=k):
        try:
            p = sequence_path(grid, res, seq)
        except NoPathError:
            unrealised += 1
            continue
        key = tuple(p.cells)
        if key not in seen:
            seen.add(key)
            paths.append(p)
    return AlternativeSet(
        method="corridors",
        paths=paths,
        info={
            "sequences": res.plan.num_sequences,
            "unrealised": unrealised,
            "best_sequence_cost": res.plan.best_cost,
            "optimal_cost": res.plan.optimal_cost,
        },
    )


#: name -> callable(grid, start, goal, **options) -> AlternativeSet
METHODS: dict[str, Callable[..., AlternativeSet]] = {
    "optimal": optimal_paths,
    "ksp": k_shortest_paths,
    "penalty": penalty_paths,
    "homotopy": homotopy_paths,
    "corridors": corridor_paths,
}


def run_method(name: str, grid: CostGrid, start: Any, goal: Any, **options: Any) -> AlternativeSet:
    """Run a method of :data:`METHODS` by name; InputError for an unknown name."""
    fn = METHODS.get(name)
    if fn is None:
        raise InputError(f"unknown method {name!r}; choose from {', '.join(METHODS)}")
    return fn(grid, start, goal, **options)

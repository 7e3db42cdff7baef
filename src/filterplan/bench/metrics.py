"""Quality measures for sets of alternative paths and for plan stability.

Admissibility follows the via-node criteria of alternative routes in road networks, relative to
the optimum P* (costs in seconds, so "length" is travel time):

* limited sharing: the part of P near P* costs at most ``max_sharing`` (80 %) of cost(P*);
* uniformly bounded stretch: every subpath costs at most ``max_stretch`` (1.25) times the
  optimum between its ends;
* local optimality: every subpath costing up to ``local_window`` (25 %) of cost(P*) is a
  shortest path.

On a grid these need three documented approximations:

* *Sharing* counts the steps of P whose both cells lie within ``share_radius`` cells of P*
  (default :func:`route_scale`: 2 % of the optimum's length in cells, at least 2). Exact edge
  sharing is also reported (``sharing_exact``) but is meaningless on grids: 8-connected grids
  have many equally optimal paths a cell apart that share almost no edge.
* *Stretch* is checked exactly for every subpath with an end at one of the anchors: start,
  goal and ``stretch_anchors`` cells spread evenly by cost (one navigation function each).
* Both subpath tests grant a slack: a subpath of cost a between cells at optimal cost d is
  scored (a - slack) / d, with slack = (sqrt 2 - 1) * ``share_radius`` cells at the optimum's
  mean cost per cell, the excess of a kink that steps ``share_radius`` cells aside. Without
  it, one kink (a diagonal replaced by two orthogonal steps, stretch 1.41 over two cells, and
  still 1 + 0.83 / L over any L cells round it) would fail every subpath test although it is
  grid noise below the route scale; detours and loops costing more than that are still
  caught.
* *Local optimality* is checked from anchors spaced by half the window: every subpath up to
  half the window is covered exactly, longer ones up to the full window from each anchor. A
  subpath counts as shortest if it costs at most ``1 + local_tolerance`` (1 %) times the optimum
  between its ends: grid paths realised through corridors kink at junctions by a fraction of a
  cell, which a strict test would reject.

Alternative graphs (Bader et al.): with H the union of the paths' edges, ``d_H`` distances in H
and ``d`` the optimum,

* totalDistance = sum over edges (u, v) of l(u, v) / (d_H(s, u) + l(u, v) + d_H(v, t))
  (k disjoint equal routes give k);
* averageDistance = sum of l(e) / (d * totalDistance) (the mean stretch);
* decisionEdges = sum over nodes v != t of (outdeg(v) - 1).

They are computed on exact grid edges and on a coarse graph whose nodes are square blocks of
``route_scale`` cells (a path's steps inside a block are charged to the edge leaving it; an
edge used by several paths gets their mean cost).

Route distinctness (:func:`route_distinctness`, the corridor benchmark's measure): two routes
are really different when each shares under 80 % of its length with the other (cells in
common, or within a tolerance) and the loop they form encloses an obstacle; the count is the
largest set of pairwise really different routes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict
from scipy import ndimage

from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import GridPath, navigation_function, shortest_path, step_costs

__all__ = [
    "PathCheck",
    "AlternativeEvaluator",
    "route_scale",
    "alternative_graph_measures",
    "distinct_count",
    "corridor_labels",
    "route_class",
    "RouteMatcher",
    "hausdorff",
    "jaccard",
    "inside_share",
    "RouteDistinctness",
    "shared_length",
    "encloses_obstacle",
    "largest_distinct_set",
    "route_distinctness",
]


def route_scale(optimum: GridPath) -> int:
    """Cells within which two paths count as the same route: 2 % of the optimum's length, >= 2."""
    return max(2, int(round(0.02 * len(optimum.cells))))


class PathCheck(BaseModel):
    """The admissibility measures of one path against the optimum.

    ``max_subpath_stretch`` and ``local_ratio`` are the worst checked subpath scores, after the
    slack of the module docstring (1.0 = no detour beyond it).
    """

    model_config = ConfigDict(frozen=True)

    cost: float
    stretch: float
    sharing: float
    sharing_exact: float
    max_subpath_stretch: float
    local_ratio: float
    sharing_ok: bool
    stretch_ok: bool
    local_ok: bool

    @property
    def admissible(self) -> bool:
        """All three via-node criteria hold."""
        return self.sharing_ok and self.stretch_ok and self.local_ok


def _flat(cells: np.ndarray, w: int) -> np.ndarray:
    return cells[:, 1].astype(np.int64) * w + cells[:, 0]


def _edge_keys(cells: np.ndarray, w: int, n: int) -> np.ndarray:
    f = _flat(cells, w)
    a, b = np.minimum(f[:-1], f[1:]), np.maximum(f[:-1], f[1:])
    return a * n + b


class AlternativeEvaluator:
    """Checks paths of one query (grid, start, goal) against its optimum; results are cached."""

    def __init__(
        self,
        grid: CostGrid,
        start: Any,
        goal: Any,
        *,
        max_sharing: float = 0.8,
        max_stretch: float = 1.25,
        local_window: float = 0.25,
        local_tolerance: float = 0.01,
        share_radius: int | None = None,
        stretch_anchors: int = 4,
    ) -> None:
        if not 0 < max_sharing <= 1:
            raise InputError(f"max_sharing must be in (0, 1], got {max_sharing}")
        if not max_stretch >= 1:
            raise InputError(f"max_stretch must be >= 1, got {max_stretch}")
        if not 0 < local_window <= 1:
            raise InputError(f"local_window must be in (0, 1], got {local_window}")
        self.grid = grid
        self.start = grid.check_cell(start, "start")
        self.goal = grid.check_cell(goal, "goal")
        self.max_sharing = max_sharing
        self.max_stretch = max_stretch
        self.local_window = local_window
        self.local_tolerance = local_tolerance
        self.stretch_anchors = stretch_anchors
        self.optimum = shortest_path(grid, self.start, self.goal)
        self.radius = route_scale(self.optimum) if share_radius is None else int(share_radius)
        self.nav_start = navigation_function(grid, self.start)
        self.nav_goal = navigation_function(grid, self.goal)
        opt = np.asarray(self.optimum.cells, dtype=np.int64)
        self._near_opt = self.near_mask(opt)
        # Deviations below the route scale are not detours (see the module docstring).
        per_cell = self.optimum.cost / max(1, len(self.optimum.cells))
        self.slack = (math.sqrt(2.0) - 1.0) * self.radius * per_cell * (1 + 1e-9)
        n = grid.width * grid.height
        self._opt_edges = np.unique(_edge_keys(opt, grid.width, n))
        self._cache: dict[tuple, PathCheck] = {}

    def near_mask(self, cells: np.ndarray) -> np.ndarray:
        """Cells within ``radius`` cells (Euclidean) of a path."""
        hit = np.ones(self.grid.shape, dtype=bool)
        hit[cells[:, 1], cells[:, 0]] = False
        return ndimage.distance_transform_edt(hit) <= self.radius

    def shared(self, path: GridPath, near: np.ndarray) -> float:
        """Cost of the steps of ``path`` with both cells in ``near`` (seconds)."""
        c = np.asarray(path.cells, dtype=np.int64)
        if len(c) < 2:
            return 0.0
        s = step_costs(self.grid, c)
        inside = near[c[:, 1], c[:, 0]]
        return float(s[inside[:-1] & inside[1:]].sum())

    def check(self, path: GridPath) -> PathCheck:
        """The admissibility measures of ``path`` (a start-goal path of this query)."""
        key = tuple(path.cells)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        g = self.grid
        c = np.asarray(path.cells, dtype=np.int64)
        if tuple(c[0]) != self.start or tuple(c[-1]) != self.goal:
            raise InputError("the path does not join this query's start and goal")
        opt = self.optimum.cost
        steps = step_costs(g, c)
        cum = np.concatenate([[0.0], np.cumsum(steps)])
        total = float(cum[-1])
        n = g.width * g.height
        exact = 0.0
        if len(c) > 1:
            same = np.isin(_edge_keys(c, g.width, n), self._opt_edges)
            exact = float(steps[same].sum())
        sharing = self.shared(path, self._near_opt) / opt if opt > 0 else 1.0
        ubs = self._subpath_stretch(c, cum)
        local = self._local_ratio(c, cum)
        out = PathCheck(
            cost=total,
            stretch=total / opt if opt > 0 else 1.0,
            sharing=sharing,
            sharing_exact=exact / opt if opt > 0 else 1.0,
            max_subpath_stretch=ubs,
            local_ratio=local,
            sharing_ok=sharing <= self.max_sharing,
            stretch_ok=ubs <= self.max_stretch * (1 + 1e-9),
            local_ok=local <= 1 + self.local_tolerance,
        )
        self._cache[key] = out
        return out

    def _ratios(self, nav: np.ndarray, c: np.ndarray, cum: np.ndarray, i: int, js: np.ndarray):
        d = nav[c[js, 1], c[js, 0]]
        along = np.abs(cum[js] - cum[i])
        ok = d > 0
        return np.maximum(along[ok] - self.slack, d[ok]) / d[ok]

    def _subpath_stretch(self, c: np.ndarray, cum: np.ndarray) -> float:
        n = len(c)
        if n < 2:
            return 1.0
        worst = 1.0
        anchors = {0: self.nav_start, n - 1: self.nav_goal}
        for k in range(1, self.stretch_anchors + 1):
            target = cum[-1] * k / (self.stretch_anchors + 1)
            i = int(np.searchsorted(cum, target))
            if 0 < i < n - 1 and i not in anchors:
                # Subpaths from the anchor reach at most its distance to either end.
                b = max(cum[i], cum[-1] - cum[i]) * (1 + 1e-9) + 1e-9
                anchors[i] = navigation_function(self.grid, tuple(c[i]), bound=b)
        js = np.arange(n)
        for i, nav in anchors.items():
            r = self._ratios(nav, c, cum, i, js[js != i])
            if r.size:
                worst = max(worst, float(r.max()))
        return worst

    def _local_ratio(self, c: np.ndarray, cum: np.ndarray) -> float:
        n = len(c)
        window = self.local_window * self.optimum.cost
        if n < 3 or window <= 0:
            return 1.0
        worst = 1.0
        i = 0
        while i < n - 1:
            end = int(np.searchsorted(cum, cum[i] + window, side="right"))
            js = np.arange(i + 1, min(end, n))
            if js.size:
                b = window * (1 + self.local_tolerance) + 1e-9
                nav = navigation_function(self.grid, tuple(c[i]), bound=b)
                r = self._ratios(nav, c, cum, i, js)
                if r.size:
                    worst = max(worst, float(r.max()))
            if end >= n:
                break
            nxt = int(np.searchsorted(cum, cum[i] + window / 2, side="right"))
            i = max(i + 1, min(nxt, n - 1))
        return worst

    def distinct(self, paths: list[GridPath]) -> int:
        """Admissible paths, counted once per route: greedily, in order, a path counts if it is
        admissible and shares at most ``max_sharing`` of its cost with each path counted before.
        """
        kept: list[np.ndarray] = []
        for p in paths:
            if not self.check(p).admissible:
                continue
            cost = max(p.cost, 1e-12)
            if all(self.shared(p, near) / cost <= self.max_sharing for near in kept):
                kept.append(self.near_mask(np.asarray(p.cells, dtype=np.int64)))
        return len(kept)


def distinct_count(evaluator: AlternativeEvaluator, paths: list[GridPath]) -> int:
    """:meth:`AlternativeEvaluator.distinct` as a function."""
    return evaluator.distinct(paths)


def _coarse(grid: CostGrid, path: GridPath, block: int) -> tuple[list[tuple], list[float]]:
    c = np.asarray(path.cells, dtype=np.int64)
    if len(c) < 2:
        return [(int(c[0, 0]) // block, int(c[0, 1]) // block)], []
    steps = step_costs(grid, c)
    nodes = [(int(c[0, 0]) // block, int(c[0, 1]) // block)]
    weights: list[float] = []
    pending = 0.0
    for k in range(1, len(c)):
        b = (int(c[k, 0]) // block, int(c[k, 1]) // block)
        pending += float(steps[k - 1])
        if b != nodes[-1]:
            nodes.append(b)
            weights.append(pending)
            pending = 0.0
    if weights:
        weights[-1] += pending
    return nodes, weights


def alternative_graph_measures(
    grid: CostGrid, paths: list[GridPath], optimal_cost: float, *, block: int = 1
) -> dict[str, float]:
    """totalDistance, averageDistance and decisionEdges of the union of ``paths``.

    ``block`` = 1 uses exact grid edges; larger values use a graph of ``block`` x ``block``
    cell blocks (see the module docstring).
    """
    import networkx as nx

    if block < 1:
        raise InputError(f"block must be >= 1, got {block}")
    if not paths:
        return {"total_distance": 0.0, "average_distance": math.nan, "decision_edges": 0.0}
    uses: dict[tuple, list[float]] = {}
    s = t = None
    for p in paths:
        nodes, weights = _coarse(grid, p, block)
        s, t = nodes[0], nodes[-1]
        for a, b, wgt in zip(nodes[:-1], nodes[1:], weights, strict=True):
            uses.setdefault((a, b), []).append(wgt)
    h = nx.DiGraph()
    h.add_node(s)
    h.add_node(t)
    for (a, b), ws in uses.items():
        h.add_edge(a, b, weight=float(np.mean(ws)))
    if s == t:
        return {"total_distance": 0.0, "average_distance": math.nan, "decision_edges": 0.0}
    ds = nx.single_source_dijkstra_path_length(h, s, weight="weight")
    dt = nx.single_source_dijkstra_path_length(h.reverse(copy=False), t, weight="weight")
    total = 0.0
    length = 0.0
    for a, b, data in h.edges(data=True):
        wgt = data["weight"]
        length += wgt
        through = ds.get(a, math.inf) + wgt + dt.get(b, math.inf)
        if math.isfinite(through) and through > 0:
            total += wgt / through
    decision = sum(max(0, h.out_degree(v) - 1) for v in h.nodes if v != t)
    avg = length / (optimal_cost * total) if total > 0 and optimal_cost > 0 else math.nan
    return {"total_distance": total, "average_distance": avg, "decision_edges": float(decision)}


# -- stability -------------------------------------------------------------------------------
def corridor_labels(result: Any) -> tuple[np.ndarray, float]:
    """(corridor index of every cell, -1 outside the region; share of region cells filled in).

    ``result.corridor_of_cell``, with every region cell it leaves unlabelled (-1) given to the
    corridor with the nearest median cell, so that each region cell belongs to a corridor and
    the experiments measure the plan even if the upstream partition leaves gaps.
    """
    lab = result.corridor_of_cell
    mask = result.region.mask
    corridors = result.plan.corridors
    gaps = mask & (lab < 0)
    total = int(np.count_nonzero(mask))
    if not corridors or not gaps.any():
        return lab, 0.0
    owner = np.zeros(mask.shape, dtype=np.int32)
    for n, c in enumerate(corridors, start=1):
        m = np.asarray(c.median, dtype=np.int64)
        owner[m[:, 1], m[:, 0]] = n
    _, idx = ndimage.distance_transform_edt(owner == 0, return_indices=True)
    nearest = owner[idx[0], idx[1]] - 1
    out = np.where(gaps, nearest, lab).astype(np.int32)
    return out, int(np.count_nonzero(gaps)) / max(1, total)


def route_class(
    cells: Any, corridor_of_cell: np.ndarray, corridor_ids: list[str], *, min_run: int = 3
) -> tuple[str, ...]:
    """The corridors a path passes through, in order: its cells mapped through
    ``corridor_of_cell``, cells outside the plan (-1) dropped, repeats collapsed, runs shorter
    than ``min_run`` cells dropped and repeats collapsed again.

    This raw label chain is fuzzy at junctions (a path cutting the corner of a neighbouring
    corridor's cells picks up that corridor); :class:`RouteMatcher` turns it into one of the
    plan's sequences.
    """
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    lab = corridor_of_cell[c[:, 1], c[:, 0]]
    lab = lab[lab >= 0]
    if lab.size == 0:
        return ()
    change = np.flatnonzero(np.diff(lab)) + 1
    starts = np.concatenate([[0], change])
    runs = np.diff(np.concatenate([starts, [lab.size]]))
    vals = lab[starts]
    long = vals[runs >= min_run] if (runs >= min_run).any() else vals[[int(np.argmax(runs))]]
    out: list[int] = []
    for v in long.tolist():
        if not out or out[-1] != v:
            out.append(v)
    return tuple(corridor_ids[v] for v in out)


class RouteMatcher:
    """The route class of a path: the plan sequence whose corridors hold most of its cells.

    A path "follows" sequence S if at least ``threshold`` (80 %, the sharing bound of the
    admissibility criteria) of its cells lie in cells of
    S's corridors (``corridor_of_cell``); among the sequences that hold the most, the one whose
    corridors cover the least area wins (a sequence with extra corridors holds as many cells),
    then the cheaper one. A path that follows no sequence has the class ``()``.
    """

    def __init__(
        self,
        corridor_of_cell: np.ndarray,
        corridor_ids: list[str],
        sequences: list[tuple[str, ...]],
        *,
        threshold: float = 0.8,
    ) -> None:
        self.labels = corridor_of_cell
        self.threshold = threshold
        self.sequences = list(sequences)
        index = {c: k for k, c in enumerate(corridor_ids)}
        n = len(corridor_ids)
        self.member = np.zeros((len(self.sequences), n), dtype=bool)
        for i, seq in enumerate(self.sequences):
            self.member[i, [index[c] for c in seq]] = True
        lab = corridor_of_cell[corridor_of_cell >= 0]
        self.area = self.member @ np.bincount(lab, minlength=n).astype(np.float64)

    def match(self, cells: Any, *, skip_near: Any = None, skip: int = 0):
        """(route class, share of the path's cells in it); cells near ``skip_near`` ignored."""
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if skip_near is not None and skip > 0:
            c = c[np.abs(c - np.asarray(skip_near)).max(axis=1) > skip]
        if c.size == 0 or not self.sequences:
            return (), 0.0
        lab = self.labels[c[:, 1], c[:, 0]]
        counts = np.bincount(lab[lab >= 0], minlength=self.member.shape[1]).astype(np.float64)
        held = self.member @ counts
        best = held.max()
        # ties on cells held -> least area -> first (cheapest) sequence: argmin keeps the first
        cand = np.flatnonzero(held == best)
        k = int(cand[np.argmin(self.area[cand])])
        share = float(best / len(c))
        if share < self.threshold:
            return (), share
        return self.sequences[k], share


def hausdorff(a: Any, b: Any) -> float:
    """Symmetric Hausdorff distance between two cell chains, in cells."""
    from scipy.spatial.distance import directed_hausdorff

    pa = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    pb = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    return float(max(directed_hausdorff(pa, pb)[0], directed_hausdorff(pb, pa)[0]))


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    """|a & b| / |a | b| of two boolean masks (1 for two empty masks)."""
    union = int(np.count_nonzero(a | b))
    return 1.0 if union == 0 else int(np.count_nonzero(a & b)) / union


def inside_share(cells: Any, mask: np.ndarray, *, skip_near: Any = None, skip: int = 0) -> float:
    """Share of a path's cells inside ``mask``; cells within ``skip`` cells (Chebyshev) of
    ``skip_near`` are ignored (a jittered start may lie outside the unperturbed region)."""
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if skip_near is not None and skip > 0:
        far = np.abs(c - np.asarray(skip_near)).max(axis=1) > skip
        c = c[far]
    if c.size == 0:
        return 1.0
    return float(mask[c[:, 1], c[:, 0]].mean())


# -- route distinctness ----------------------------------------------------------------------
#: Above this many routes the exact largest-set search (exponential in the worst case) is refused.
MAX_DISTINCT_ROUTES = 32


class RouteDistinctness(BaseModel):
    """How many of a list of routes are *really different* (see :func:`route_distinctness`).

    ``count``: the size of the largest set of pairwise really different routes (exact);
    ``members``: one such set (indices into the routes, the earliest routes preferred);
    ``greedy``: the size of the set kept greedily in the routes' order; ``pairs``: every really
    different pair (i < j); ``tolerance``: the sharing tolerance used, in cells.
    """

    model_config = ConfigDict(frozen=True)

    count: int
    members: list[int]
    greedy: int
    pairs: list[tuple[int, int]]
    tolerance: float


def _route_cells(route: Any, shape: tuple[int, int], what: str) -> np.ndarray:
    c = np.asarray(getattr(route, "cells", route), dtype=np.int64)
    if c.ndim != 2 or c.shape[1] != 2 or len(c) < 2:
        raise InputError(f"{what} must be a chain of at least two (x, y) cells")
    h, w = shape
    if (c[:, 0] < 0).any() or (c[:, 1] < 0).any() or (c[:, 0] >= w).any() or (c[:, 1] >= h).any():
        raise InputError(f"{what} has cells outside the {w}x{h} map")
    if (np.abs(np.diff(c, axis=0)).max(axis=1) != 1).any():
        raise InputError(f"{what} is not an 8-connected chain of distinct neighbouring cells")
    return c


def _step_lengths(c: np.ndarray) -> np.ndarray:
    return np.where(np.abs(np.diff(c, axis=0)).sum(axis=1) == 2, math.sqrt(2.0), 1.0)


def shared_length(a: np.ndarray, b: np.ndarray, *, tolerance: float = 0.0) -> float:
    """Length (cells; a diagonal step is sqrt 2) of the steps of ``a`` whose two cells are cells
    of ``b`` (``tolerance`` = 0) or lie within ``tolerance`` cells (Euclidean) of one.

    >>> a = np.array([[0, 0], [1, 0], [2, 0], [3, 0]])
    >>> shared_length(a, np.array([[1, 0], [2, 0], [3, 1]])), shared_length(a, a[:3] + [0, 1])
    (1.0, 0.0)
    """
    a = np.asarray(a, dtype=np.int64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.int64).reshape(-1, 2)
    if tolerance > 0:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(b).query(a, distance_upper_bound=tolerance * (1 + 1e-9))
        on = np.isfinite(d)
    else:
        w = int(max(a[:, 0].max(), b[:, 0].max())) + 1
        on = np.isin(a[:, 1] * w + a[:, 0], b[:, 1] * w + b[:, 0])
    return float(_step_lengths(a)[on[:-1] & on[1:]].sum())


def encloses_obstacle(blocked: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """True if the closed curve made of routes ``a`` and ``b`` (same two ends) encloses a cell
    of ``blocked``.

    Inside = the cells in a bounded component of the rest of the map once the cells of both
    routes are removed (4-connected components: an 8-connected chain of cells separates them).
    Every cell of nonzero winding number is inside; so is the rare pocket of winding 0 that a
    self-touching loop can close.

    >>> blocked = np.zeros((5, 5), bool); blocked[2, 2] = True
    >>> above = np.array([[0, 2], [1, 1], [2, 1], [3, 1], [4, 2]])
    >>> below = np.array([[0, 2], [1, 3], [2, 3], [3, 3], [4, 2]])
    >>> outside = np.zeros((5, 5), bool); outside[4, 2] = True
    >>> encloses_obstacle(blocked, above, below), encloses_obstacle(outside, above, below)
    (True, False)
    """
    both = np.concatenate([a, b])
    x0, y0 = both.min(axis=0)
    x1, y1 = both.max(axis=0) + 1
    # one free ring round the box: every cell outside the loop joins that ring's component
    curve = np.zeros((y1 - y0 + 2, x1 - x0 + 2), dtype=bool)
    curve[both[:, 1] - y0 + 1, both[:, 0] - x0 + 1] = True
    labels, _ = ndimage.label(~curve)
    inside = (labels > 0) & (labels != labels[0, 0])
    box = np.zeros_like(curve)
    box[1:-1, 1:-1] = blocked[y0:y1, x0:x1]
    return bool((inside & box).any())


def largest_distinct_set(n: int, pairs: Any) -> list[int]:
    """The largest set of indices 0..n-1 that are pairwise in ``pairs`` (a maximum clique).

    Exact branch and bound; among the largest sets, the one with the earliest indices.

    >>> largest_distinct_set(4, [(0, 3), (1, 2), (1, 3), (2, 3)])
    [1, 2, 3]
    """
    adj = [0] * n
    for i, j in pairs:
        adj[i] |= 1 << j
        adj[j] |= 1 << i
    best: list[int] = []

    def grow(chosen: list[int], cand: int) -> None:
        nonlocal best
        if len(chosen) + bin(cand).count("1") <= len(best):
            return  # cannot beat the best set found (ties keep the earlier one)
        if cand == 0:
            best = list(chosen)
            return
        i = (cand & -cand).bit_length() - 1  # the earliest candidate: with it, then without it
        grow([*chosen, i], cand & adj[i])
        grow(chosen, cand & ~(1 << i))

    grow([], (1 << n) - 1)
    return best


def route_distinctness(
    grid: CostGrid, routes: list[Any], *, max_sharing: float = 0.8, tolerance: float = 0.0
) -> RouteDistinctness:
    """How many ``routes`` (GridPaths or cell chains, same start and goal) are really different.

    Two routes are *really different* when each shares under ``max_sharing`` of its length
    with the other (:func:`shared_length`: cells in common, or within ``tolerance`` cells) and
    the loop the two form encloses an obstacle (:func:`encloses_obstacle`, a cell of cost
    +inf). The count is the largest set of pairwise really different routes, found exactly
    (:func:`largest_distinct_set`); the greedy count in the routes' order is reported too.

    >>> cost = np.ones((5, 5)); cost[2, 2] = np.inf
    >>> above = [(0, 2), (1, 1), (2, 1), (3, 1), (4, 2)]
    >>> below = [(0, 2), (1, 3), (2, 3), (3, 3), (4, 2)]
    >>> route_distinctness(CostGrid(cost), [above, below, above]).count
    2
    """
    if not 0 < max_sharing <= 1:
        raise InputError(f"max_sharing must be in (0, 1], got {max_sharing}")
    if not (tolerance >= 0 and math.isfinite(tolerance)):
        raise InputError(f"tolerance must be a number of cells >= 0, got {tolerance!r}")
    if len(routes) > MAX_DISTINCT_ROUTES:
        raise InputError(f"at most {MAX_DISTINCT_ROUTES} routes, got {len(routes)}")
    cells = [_route_cells(r, grid.shape, f"route {k}") for k, r in enumerate(routes)]
    for k, c in enumerate(cells):
        if (c[0] != cells[0][0]).any() or (c[-1] != cells[0][-1]).any():
            raise InputError(f"route {k} does not join the same start and goal as route 0")
        if not np.isfinite(grid.cost[c[:, 1], c[:, 0]]).all():
            raise InputError(f"route {k} passes through an obstacle")
    blocked = ~np.isfinite(grid.cost)
    length = [float(_step_lengths(c).sum()) for c in cells]
    pairs = []
    for i in range(len(cells)):
        for j in range(i + 1, len(cells)):
            a, b = cells[i], cells[j]
            if (
                shared_length(a, b, tolerance=tolerance) < max_sharing * length[i]
                and shared_length(b, a, tolerance=tolerance) < max_sharing * length[j]
                and encloses_obstacle(blocked, a, b)
            ):
                pairs.append((i, j))
    kept: list[int] = []
    linked = set(pairs)
    for k in range(len(cells)):
        if all((i, k) in linked for i in kept):
            kept.append(k)
    members = largest_distinct_set(len(cells), pairs)
    return RouteDistinctness(
        count=len(members), members=members, greedy=len(kept), pairs=pairs, tolerance=tolerance
    )

"""The optimum's own sequence first: crossing costs mended where a cut misreads the optimum.

Crossing regrets are measured across the corridors' cuts (:mod:`filterplan.corridors.costs`).
Where a cut does not reach from the hole on one side to the hole on the other (partition cells
past its end, a start or goal inside a corridor's cells), the optimal path slips round it: the
sequence it stands for shows regrets it does not have, another one is enumerated first, and that
one's route is dearer than the optimum. The optimal path's word of ray crossings
(:mod:`filterplan.corridors.homotopy`) names its sequence whatever the cuts say, and every
crossing of that sequence has regret 0 by definition (the best path through it is the optimum).
So those regrets are set to 0 and the plan is counted again: the optimum's sequence comes first,
and each sequence that shares its crossings loses what was wrongly charged to them. Where the
cut read a crossing that the optimum does not take as the optimum's own (regret 0 too), the two
sequences tie; the other one's crossings are then charged what its route costs above the
optimum, which is what its regrets should have said.

Not where the optimum's sequence has a dearer route through its cuts (``CorridorPlan.route``'s
default) than the first one: there a cut is crossed from the side and the two rules disagree
about which sequence the optimum is; the plan stays as the cuts made it, so that mending never
makes the default route of the first sequence worse.

When the optimal path steps on exactly the cuts of the first sequence's corridors it is that
sequence's by the cuts' own account, and no word is computed; most such plans need nothing.
Where that sequence was charged regrets all the same (the optimum touches a merged corridor's
cuts several times and passes one's end: the through costs, which leave out paths that cross a
cut twice, miss it), those regrets are set to 0 as above, so that the first sequence's crossing
cost is the optimum (in 32 of the 320 worlds of the default mission family it was 0.1-5.2 %
above it; on random 160² blob clutter at 15 % up to 3.9 %).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from filterplan.corridors.costs import crossing_costs
from filterplan.corridors.parts import BACKWARD, FORWARD, labels_decode
from filterplan.corridors.recount import plan_topology, recounted

if TYPE_CHECKING:
    from filterplan.corridors.model import Corridor, CorridorPlan, Sequence
    from filterplan.maps.grid import CostGrid

__all__ = ["LOOKAHEAD", "optimum_first", "optimum_sequence"]

#: how many sequences, in crossing-cost order, are searched for the optimum's own
LOOKAHEAD = 256

#: how many times a plan is mended at most (each round settles one sequence that came first)
_ROUNDS = 3


def _pairs(seq: Sequence) -> list[tuple[str, int]]:
    return list(zip(seq.corridors, seq.directions, strict=True))


def _crosses_its_cuts(plan: CorridorPlan, seq: Sequence, path: np.ndarray) -> bool:
    """Whether ``path`` steps on the cuts of the sequence's corridors (those that have one)
    and on no other cut: then the optimum goes the sequence's way by the cuts' own account."""
    cut = labels_decode(plan.cuts, (plan.map.height, plan.map.width))
    hit = {int(k) for k in np.unique(cut[path[:, 1], path[:, 0]]) if k >= 0}
    index = {c.id: k for k, c in enumerate(plan.corridors)}
    own = {index[c] for c in seq.corridors}
    has_cut = set(np.unique(cut[cut >= 0]).tolist())
    return hit <= own and (own & has_cut) <= hit


def optimum_sequence(
    plan: CorridorPlan, path: np.ndarray, *, limit: int = LOOKAHEAD
) -> Sequence | None:
    """The sequence whose chain goes round the route choices as ``path`` (cells (x, y), start
    to goal) does, the first of the ``limit`` cheapest by crossing costs; None if none does.

    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import shortest_path
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 22), "30%")
    >>> south = np.asarray(shortest_path(grid, (2, 20), (57, 22)).cells)
    >>> optimum_sequence(plan, south).corridors == plan.best().corridors
    True
    """
    from filterplan.corridors.homotopy import chain_word, reduced, word_of

    rays = plan.rays
    word = reduced(word_of(np.asarray(path, dtype=np.int64).reshape(-1, 2), rays))
    for seq in plan.sequences(limit=limit):
        if chain_word(plan, _pairs(seq), rays) == word:
            return seq
    return None


def optimum_first(
    plan: CorridorPlan, grid: CostGrid, path: np.ndarray, h: np.ndarray
) -> CorridorPlan:
    """The plan with the optimal path's own sequence first (itself when it already is).

    ``path``: an optimal grid path, cells (x, y) from start to goal; ``h``: the cost to goal
    the plan was made with. The crossings of the optimum's sequence get regret 0 and the
    crossing costs and the count are made again within optimum + margin
    (:func:`filterplan.corridors.recount.recounted`). Should another sequence then still tie
    with it, that one's own crossings are charged what its route costs above the optimum
    (at most ``_ROUNDS`` times; a route that costs the optimum too is a true tie).

    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import navigation_function, shortest_path
    >>> cost = np.ones((40, 60)); cost[12:28, 25:35] = np.inf   # one way north, one south
    >>> grid = CostGrid(cost)
    >>> plan = plan_corridors(grid, (2, 20), (57, 22), "30%")
    >>> path = np.asarray(shortest_path(grid, (2, 20), (57, 22)).cells)
    >>> optimum_first(plan, grid, path, navigation_function(grid, (57, 22))) is plan
    True
    """
    path = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    mended: list[tuple[str, int]] | None = None
    for _ in range(_ROUNDS):
        first = plan.best()
        if first is None or _pairs(first) == mended:
            return plan  # the sequence just mended comes first: nothing more to look at
        regrets = {p: r for c in plan.corridors for p, r in _regrets_of(c)}
        # the optimum steps on the first sequence's cuts and no other: it is the first's by
        # the cuts' own account, without a word
        seq = first if _crosses_its_cuts(plan, first, path) else optimum_sequence(plan, path)
        if seq is None:
            return plan
        on = set(_pairs(seq))
        is_first = _pairs(seq) == _pairs(first)
        # first already, but charged regrets that its route does not have (a cut it crosses
        # from the side; None: not measured, the median's time stood in): they go, and so does
        # what the sequences sharing them were charged
        if is_first and all(regrets[p] == 0.0 for p in on):
            return plan
        if not is_first and _route_dearer(plan, grid, seq, first):
            return plan
        regrets.update(dict.fromkeys(on, 0.0))
        if not is_first and seq.cost_units == first.cost_units:  # a tie the other way
            excess = plan.route(first, grid, by="homotopy").cost - plan.optimal_cost
            extra = [p for p in _pairs(first) if p not in on]
            if excess <= 1e-9 * plan.optimal_cost or not extra:
                return plan
            for p in extra:
                regrets[p] = max(float(regrets[p] or 0.0), excess / len(extra))
        plan, mended = _recosted(plan, regrets, h), _pairs(seq)
    return plan


def _route_dearer(plan: CorridorPlan, grid: CostGrid, seq: Sequence, first: Sequence) -> bool:
    """Whether the optimum's sequence has a dearer route (``route``'s default, the cheaper of
    its tube route and its route by homotopy class) than the first one: then putting it first
    would make the first sequence's route worse, not better. Its route by homotopy class costs
    the optimum (the optimal path has its word), so that is the default route unless it is
    another sequence's way by the cuts (``routes._goes_another_way``), and nothing else need be
    searched."""
    from filterplan.corridors.routes import _goes_another_way

    by_class = plan.route(seq, grid, by="homotopy")
    optimal = by_class.cost <= plan.optimal_cost * (1 + 1e-9)
    if optimal and not _goes_another_way(plan, _pairs(seq), by_class, own_start=True):
        return False  # the optimum: no route of the first sequence is cheaper
    return plan.route(seq, grid).cost > plan.route(first, grid).cost * (1 + 1e-9)


def _regrets_of(c: Corridor) -> list[tuple[tuple[str, int], float | None]]:
    return [((c.id, FORWARD), c.regret), ((c.id, BACKWARD), c.backward_regret)]


def _recosted(
    plan: CorridorPlan, regrets: dict[tuple[str, int], float | None], h: np.ndarray
) -> CorridorPlan:
    """The plan with these regrets (seconds per (corridor id, direction)), counted again."""
    topo, _ = plan_topology(plan)
    pairs = [(regrets[(c.id, FORWARD)], regrets[(c.id, BACKWARD)]) for c in plan.corridors]
    portals = np.array([r.rep for r in topo.regions], dtype=np.int64).reshape(-1, 2)
    margin_units = int(np.floor(plan.margin_s * plan.cost_scale + 1e-9))
    costs, pot = crossing_costs(topo, pairs, portals, h, plan.cost_scale, margin_units)
    bound = int(pot[topo.start]) + margin_units
    return recounted(plan, topo, costs, h, plan.optimal_cost, bound)

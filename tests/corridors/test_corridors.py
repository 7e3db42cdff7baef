"""Corridor plans on designed maps with known answers, and the plan's invariants."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from filterplan import CorridorPlan, CostGrid, plan_corridors
from filterplan.corridors.model import BACKWARD, FORWARD
from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError, NoPathError
from filterplan.navigation import navigation_function

ROOM_COST = 0.05
H = 31
TUNNELS_Y = [(3, 8), (23, 28)]
WALL = 20
ROOM = 12


def staged_map(tunnel_costs: list[list[float]]) -> tuple[np.ndarray, list[list[tuple]]]:
    """Rooms joined, stage after stage, by parallel tunnels through thick walls.

    Returns the cost array and, per wall, the (x0, x1, y0, y1) box of each tunnel.
    """
    n = len(tunnel_costs)
    w = ROOM + n * (WALL + ROOM)
    cost = np.full((H, w), ROOM_COST)
    boxes = []
    x = ROOM
    for costs in tunnel_costs:
        cost[:, x : x + WALL] = np.inf
        wall_boxes = []
        for (y0, y1), c in zip(TUNNELS_Y, costs, strict=False):
            cost[y0:y1, x : x + WALL] = c
            wall_boxes.append((x, x + WALL, y0, y1))
        boxes.append(wall_boxes)
        x += WALL + ROOM
    return cost, boxes


def combo_costs(cost, boxes, start, goal):
    """True optimum of each tunnel combination: every other tunnel closed, then Dijkstra."""
    out = {}
    for combo in itertools.product(*[range(len(b)) for b in boxes]):
        c = cost.copy()
        for wall, pick in zip(boxes, combo, strict=True):
            for k, (x0, x1, y0, y1) in enumerate(wall):
                if k != pick:
                    c[y0:y1, x0:x1] = np.inf
        nav = navigation_function(CostGrid(c), start)
        out[combo] = float(nav[goal[1], goal[0]])
    return out


def tunnel_of(plan: CorridorPlan, boxes, seq) -> tuple[int, ...]:
    """Which tunnel of each wall a sequence's corridors go through (by their median cells)."""
    picks = []
    for wall in boxes:
        hit = set()
        for cid in seq.corridors:
            for x, y in plan.corridor[cid].median:
                for k, (x0, x1, y0, y1) in enumerate(wall):
                    if x0 <= x < x1 and y0 <= y < y1:
                        hit.add(k)
        assert len(hit) == 1, f"sequence {seq.corridors} crosses wall via {hit}"
        picks.append(hit.pop())
    return tuple(picks)


@pytest.mark.parametrize(
    ("tunnel_costs", "margin"),
    [
        ([[1.0, 1.5], [1.0, 2.0], [1.0, 1.0]], 15.0),
        ([[1.0, 1.5], [1.0, 2.0], [1.0, 1.0]], 5.0),
        ([[1.0, 1.5], [1.0, 2.0], [1.0, 1.0]], 45.0),
        ([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0]], 6.0),
        ([[1.0, 3.0], [2.0, 1.0]], 10.0),
    ],
)
def test_staged_tunnels_count_matches_independent_dijkstra(tunnel_costs, margin):
    cost, boxes = staged_map(tunnel_costs)
    start, goal = (2, H // 2), (cost.shape[1] - 3, H // 2)
    truth = combo_costs(cost, boxes, start, goal)
    best = min(truth.values())
    within = {k for k, v in truth.items() if v <= best + margin}
    # the design keeps every combination clearly inside or outside the bound
    assert all(abs(v - (best + margin)) > 2.0 for v in truth.values())
    plan = plan_corridors(CostGrid(cost), start, goal, margin)
    seqs = list(plan.sequences())
    assert plan.num_sequences == len(within) == len(seqs)
    assert {tunnel_of(plan, boxes, s) for s in seqs} == within
    assert plan.optimal_cost == pytest.approx(best, rel=1e-9)


def test_sequences_well_formed_bounded_and_ordered():
    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]])
    start, goal = (2, H // 2), (cost.shape[1] - 3, H // 2)
    plan = plan_corridors(CostGrid(cost), start, goal, "40%")
    seqs = list(plan.sequences())
    assert len(seqs) == plan.num_sequences == plan.recount() == 8
    costs = [s.cost_units for s in seqs]
    assert costs == sorted(costs)
    assert costs[0] == plan.best_cost_units
    g = plan.graph
    for s in seqs:
        assert s.cost_units <= plan.sequence_bound_units
        assert s.places[0] == plan.start_region and s.places[-1] == plan.goal_region
        assert len(set(s.places)) == len(s.places)
        assert len(set(s.corridors)) == len(s.corridors)
        # the sequence is a path of the topological plan, alternating intra and inter edges
        nodes = ["start"]
        for cid, d in zip(s.corridors, s.directions, strict=True):
            a, b = (
                (f"{cid}.entry", f"{cid}.exit") if d == FORWARD else (f"{cid}.exit", f"{cid}.entry")
            )
            nodes += [a, b]
        nodes.append("goal")
        kinds = [g.edges[u, v]["kind"] for u, v in zip(nodes, nodes[1:], strict=False)]
        assert kinds == ["inter", "intra"] * len(s.corridors) + ["inter"]
        steps = list(zip(s.corridors, s.directions, strict=True))
        assert sum(plan.corridor[c].units_of(d) for c, d in steps) == s.cost_units
        # costs telescope: at least the optimum + the crossings' regrets (rounding aside),
        # exactly that unless a crossing's cost was clamped at zero
        regrets = sum(
            plan.corridor[c].regret if d == FORWARD else plan.corridor[c].backward_regret
            for c, d in steps
        )
        tol = len(steps) / plan.cost_scale + 1e-9
        assert s.crossing_cost >= plan.optimal_cost + regrets - tol
        if all(plan.corridor[c].units_of(d) > 0 for c, d in steps):
            assert s.crossing_cost == pytest.approx(plan.optimal_cost + regrets, abs=tol)
        # without the map, its cost adds its connections' costs to its crossings'
        chained = {
            (k.from_corridor, k.from_direction, k.to_corridor, k.to_direction): k.cost
            for k in plan.connections
        }
        extra = sum(chained[(*a, *b)] for a, b in zip(steps, steps[1:], strict=False))
        assert s.cost == pytest.approx(s.crossing_cost + extra)
    # every corridor and connection is used by some sequence
    used = {c for s in seqs for c in s.corridors}
    assert used == {c.id for c in plan.corridors}
    for c in plan.corridors:
        assert c.redundancy == sum(c.id in s.corridors for s in seqs)
        assert c.critical == (c.redundancy == len(seqs))
        assert c.cost_to_goal_entry >= c.cost_to_goal_exit
        assert 0 < c.min_width <= c.mean_width
        assert c.cost_units >= 0 and c.backward_cost_units >= 0 and c.length > 0
        assert c.regret >= 0 and c.backward_regret >= 0


def test_k_best_and_limit():
    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]])
    plan = plan_corridors(CostGrid(cost), (2, 15), (cost.shape[1] - 3, 15), "20%")
    assert [s.corridors for s in plan.k_best(3)] == [s.corridors for s in plan.sequences(limit=3)]
    assert len(plan.k_best(100)) == plan.num_sequences
    with pytest.raises(InputError):
        list(plan.sequences(limit=-1))


def test_json_round_trip_exact_and_byte_stable(tmp_path):
    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1]])
    grid = CostGrid(cost, resolution=0.5, origin=(10.0, -3.0))
    a = plan_corridors(grid, (2, 15), (cost.shape[1] - 3, 15), "20%")
    b = plan_corridors(grid, (2, 15), (cost.shape[1] - 3, 15), "20%")
    assert a.to_json() == b.to_json()
    back = CorridorPlan.from_json(a.to_json())
    assert back == a
    assert back.to_json() == a.to_json()
    assert [s.corridors for s in back.sequences()] == [s.corridors for s in a.sequences()]
    p = tmp_path / "plan.json"
    a.save(p)
    assert CorridorPlan.load(p) == a
    with pytest.raises(InputError, match="invalid corridor plan"):
        CorridorPlan.from_json('{"format_version": 3}')
    with pytest.raises(InputError, match="format_version 2 is not supported"):
        CorridorPlan.from_json('{"format_version": 2}')
    with pytest.raises(InputError, match="format_version 1 is not supported"):
        CorridorPlan.from_json('{"format_version": 1}')
    with pytest.raises(InputError, match="plan file not found"):
        CorridorPlan.load(tmp_path / "missing.json")


def test_geojson_world_coordinates():
    cost, _ = staged_map([[1.0, 1.2]])
    grid = CostGrid(cost, resolution=0.5, origin=(100.0, 200.0))
    plan = plan_corridors(grid, (2, 15), (cost.shape[1] - 3, 15), "30%")
    gj = json.loads(json.dumps(plan.to_geojson()))
    lines = [f for f in gj["features"] if f["geometry"]["type"] == "LineString"]
    polys = [f for f in gj["features"] if f["geometry"]["type"] == "Polygon"]
    assert len(lines) == len(polys) == len(plan.corridors)
    for f in lines:
        c = plan.corridor[f["properties"]["id"]]
        x, y = c.median[0]
        wx, wy = f["geometry"]["coordinates"][0]
        assert wx == pytest.approx(100.0 + (x + 0.5) * 0.5)
        assert wy == pytest.approx(200.0 + (grid.height - y - 0.5) * 0.5)
    for f in polys:
        ring = f["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1] and len(ring) >= 4


def test_bidirectional_rung():
    # a ladder: two rails joined by a short rung; the rung is crossed both ways (figure 4)
    cost = np.full((41, 81), np.inf)
    cost[5:10, 5:76] = 1.0  # top rail
    cost[31:36, 5:76] = 1.0  # bottom rail
    cost[5:36, 5:10] = 1.0  # left post
    cost[5:36, 71:76] = 1.0  # right post
    cost[5:36, 38:43] = 1.0  # rung in the middle
    start, goal = (7, 20), (73, 20)
    plan = plan_corridors(CostGrid(cost), start, goal, "60%")
    seqs = list(plan.sequences())
    assert len(seqs) == plan.num_sequences
    rung = [c for c in plan.corridors if all(38 <= x < 43 for x, _ in c.median[3:-3])]
    assert rung, "the rung should be a corridor"
    assert rung[0].bidirectional
    dirs = {
        d
        for s in seqs
        for cid, d in zip(s.corridors, s.directions, strict=True)
        if cid == rung[0].id
    }
    assert dirs == {FORWARD, BACKWARD}


def test_start_equals_goal_is_trivial():
    plan = plan_corridors(CostGrid(np.ones((10, 10))), (3, 3), (3, 3))
    assert plan.num_sequences == 1
    assert plan.optimal_cost == 0
    assert [s.corridors for s in plan.sequences()] == [[]]


def test_single_corridor_map_has_one_sequence():
    cost = np.full((9, 60), np.inf)
    cost[2:7, :] = 1.0
    plan = plan_corridors(CostGrid(cost), (0, 4), (59, 4), "10%")
    assert plan.num_sequences == 1
    assert len(plan.corridors) == 1
    assert plan.corridors[0].critical
    assert plan.corridors[0].cost == pytest.approx(59.0, rel=0.05)


def test_start_and_goal_on_the_border():
    cost, _ = staged_map([[1.0, 1.2]])
    plan = plan_corridors(CostGrid(cost), (0, 0), (cost.shape[1] - 1, H - 1), "30%")
    assert plan.num_sequences == 2


@pytest.mark.parametrize("margin", [0, -1, "0%", "-5%", "nan", "abc", "2 sigmas", float("nan")])
def test_bad_margins(margin):
    with pytest.raises(InputError, match="margin"):
        plan_corridors(CostGrid(np.ones((10, 10))), (0, 0), (9, 9), margin)


def test_sigma_margin_needs_std_and_uses_it():
    with pytest.raises(InputError, match="standard deviation"):
        plan_corridors(CostGrid(np.ones((10, 10))), (0, 0), (9, 9), "2sigma")
    cost, _ = staged_map([[1.0, 1.2]])
    grid = CostGrid(cost, cost_std=np.full(cost.shape, 0.2))
    res = plan_corridors_full(grid, (2, 15), (cost.shape[1] - 3, 15), "2sigma")
    assert res.region.margin_s > 0
    assert res.plan.margin == "2sigma"


def test_unreachable_goal():
    cost = np.ones((10, 10))
    cost[:, 5] = np.inf
    with pytest.raises(NoPathError):
        plan_corridors(CostGrid(cost), (0, 0), (9, 9))


@pytest.mark.parametrize(
    ("start", "goal", "match"),
    [
        ((-1, 0), (5, 5), "outside"),
        ((0, 0), (10, 3), "outside"),
        ((5, 5), (0, 0), "obstacle"),
        ("a,b", (0, 0), "X,Y"),
    ],
)
def test_bad_cells(start, goal, match):
    cost = np.ones((10, 10))
    cost[5, 5] = np.inf
    with pytest.raises(InputError, match=match):
        plan_corridors(CostGrid(cost), start, goal)


def test_model_copy_drops_cached_views():
    cost, _ = staged_map([[1.0, 1.2]])
    plan = plan_corridors(CostGrid(cost), (2, 15), (cost.shape[1] - 3, 15), "30%")
    assert len(plan.crossings) == sum(len(c.directions) for c in plan.corridors) > 1
    one = plan.model_copy(update={"corridors": plan.corridors[:1]})
    assert len(one.crossings) == len(plan.corridors[0].directions)
    assert set(one.corridor) == {plan.corridors[0].id}
    assert one.graph.number_of_edges() < plan.graph.number_of_edges()


@pytest.mark.parametrize("margin", ["5%", "10%", "20%"])
def test_symmetric_crossroads_keeps_both_routes(margin):
    # one disc between start and goal on its axis: north and south cost exactly the same, so
    # both must be in the plan at any margin (start and goal join the skeleton on the axis)
    n = 100
    cost = np.ones((n, n))
    yy, xx = np.ogrid[:n, :n]
    cost[(xx - (n - 1) / 2) ** 2 + (yy - n // 2) ** 2 <= (0.2 * n) ** 2] = np.inf
    plan = plan_corridors(CostGrid(cost, resolution=0.5), (10, n // 2), (n - 11, n // 2), margin)
    assert plan.num_sequences == 2
    sides = set()
    for s in plan.sequences():
        ys = [y for cid in s.corridors for _, y in plan.corridor[cid].median]
        sides.add("north" if min(ys) < n // 2 - 0.2 * n else "south")
    assert sides == {"north", "south"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_geodesic_nearest_skeleton_is_exact(seed):
    """Every region cell gets a skeleton cell at the least chamfer (5-7) distance through it."""
    import heapq

    from scipy import ndimage

    from filterplan.corridors.plan import nearest_skeleton

    rng = np.random.default_rng(seed)
    mask = ndimage.gaussian_filter(rng.random((28, 34)), 2) > 0.47
    skel = np.zeros_like(mask)
    ys, xs = np.nonzero(mask)
    pick = rng.choice(len(ys), size=min(6, len(ys)), replace=False)
    skel[ys[pick], xs[pick]] = True
    h, w = mask.shape

    def chamfer(sources):
        dist = np.full(mask.shape, np.inf)
        heap = [(0, y, x) for y, x in sources]
        for _, y, x in heap:
            dist[y, x] = 0
        while heap:
            d, y, x = heapq.heappop(heap)
            if d > dist[y, x]:
                continue
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if (dy or dx) and 0 <= yy < h and 0 <= xx < w and mask[yy, xx]:
                        nd = d + (7 if dy and dx else 5)
                        if nd < dist[yy, xx]:
                            dist[yy, xx] = nd
                            heapq.heappush(heap, (nd, yy, xx))
        return dist

    best = chamfer(list(zip(*np.nonzero(skel), strict=True)))
    near = nearest_skeleton(skel, mask)
    assert near.shape == mask.shape
    assert (near[~mask] == -1).all()
    from_each = {f: chamfer([divmod(f, w)]) for f in np.flatnonzero(skel)}
    for y, x in zip(*np.nonzero(mask), strict=True):
        f = near[y, x]
        if np.isfinite(best[y, x]):
            assert skel.ravel()[f]
            assert from_each[f][y, x] == best[y, x]


def test_junction_discs_are_the_union_of_the_discs():
    from filterplan.corridors.geometry import paint_discs as _paint_discs

    rng = np.random.default_rng(0)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(5, 40, 2))
        k = int(rng.integers(1, 6))
        cells = np.stack([rng.integers(-3, w + 3, k), rng.integers(-3, h + 3, k)], 1)
        rad = rng.uniform(0, 12, k)
        x0, y0 = int(rng.integers(-2, 3)), int(rng.integers(-2, 3))
        got = np.zeros((h, w), bool)
        _paint_discs(got, x0, y0, cells.astype(np.int64), rad)
        yy, xx = np.mgrid[0:h, 0:w]
        want = np.zeros((h, w), bool)
        for (cx, cy), r in zip(cells, rad, strict=True):
            want |= (xx - (cx - x0)) ** 2 + (yy - (cy - y0)) ** 2 <= r * r
        np.testing.assert_array_equal(got, want)


def test_warm_up_compiles_every_kernel_a_plan_uses():
    """In a fresh interpreter (other tests may have compiled them already)."""
    import subprocess
    import sys

    # every numba dispatcher of the package, found by walking its modules (none listed by hand)
    code = """
import importlib, pkgutil
import filterplan
from numba.core.registry import CPUDispatcher
mods = [importlib.import_module(m.name)
        for m in pkgutil.walk_packages(filterplan.__path__, 'filterplan.')
        if m.name.split('.')[1] in ('corridors', 'navigation')]
kernels = {id(v): v for mod in mods for v in vars(mod).values() if isinstance(v, CPUDispatcher)}
# helpers called only from other kernels compile inside their callers
inner = {n for k in kernels.values() for n in k.py_func.__code__.co_names}
kernels = {i: k for i, k in kernels.items() if k.py_func.__name__ not in inner}
assert len(kernels) >= 9, len(kernels)
from filterplan.corridors.plan import warm_up
warm_up()
print(sorted(k.py_func.__name__ for k in kernels.values() if not k.signatures))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_plan_zones_are_the_junction_discs():
    from filterplan.corridors.skeleton import BorderDistance

    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1]])
    plan = plan_corridors(CostGrid(cost), (2, H // 2), (cost.shape[1] - 3, H // 2), "20%")
    mask = plan.region_mask()
    border = BorderDistance(mask)
    for r in plan.end_regions:
        zone = plan.zones[r.id]
        inside = {tuple(p) for p in zone.tolist()}
        assert {tuple(p) for p in r.cells} <= inside
        assert mask[zone[:, 1], zone[:, 0]].all()
        # exactly the region's cells within (distance to the border + 2) of a region cell
        cells = np.asarray(r.cells, dtype=float)
        rad = border(cells) + 2.0
        ys, xs = np.nonzero(mask)
        d2 = (xs[:, None] - cells[None, :, 0]) ** 2 + (ys[:, None] - cells[None, :, 1]) ** 2
        want = {
            (int(x), int(y))
            for x, y, hit in zip(xs, ys, (d2 <= rad**2).any(axis=1), strict=True)
            if hit
        }
        assert inside == want | {tuple(p) for p in r.cells}


def test_corridor_without_cells_of_its_own_is_costed():
    # found by hypothesis: a corridor whose cells all went to its neighbours (IndexError once)
    from scipy import ndimage

    rng = np.random.default_rng(323)
    cost = ndimage.gaussian_filter(rng.random((30, 30)), 3)
    cost = 1.0 + 2.0 * (cost - cost.min()) / np.ptp(cost)
    blobs = ndimage.gaussian_filter(rng.random((30, 30)), 2.5)
    cost[blobs > np.quantile(blobs, 0.9)] = np.inf
    cost[:3, :3] = 1.0
    cost[-3:, -3:] = 1.0
    grid = CostGrid(cost)
    plan = plan_corridors(grid, (1, 1), (28, 28), "8%")
    assert plan.num_sequences >= 1
    assert plan.route(plan.best(), grid).cost == pytest.approx(plan.optimal_cost, rel=1e-3)

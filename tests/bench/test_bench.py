"""Planner-comparison experiments: baselines, metrics, the Dask runner and the bench command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from filterplan.bench import baselines as B
from filterplan.bench import metrics as M
from filterplan.bench.experiments import (
    crossroads_grid,
    crossroads_query,
    get_experiment,
    stability_base,
    stability_task,
)
from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.navigation import GridPath, path_cost, shortest_path


def _side(path: GridPath, n: int) -> int:
    """-1 if the path passes north of the crossroads disc at its middle column, +1 if south."""
    c = np.asarray(path.cells)
    mid = c[np.abs(c[:, 0] - (n - 1) / 2) <= 0.5]
    return int(np.sign(mid[:, 1].mean() - n // 2))


# -- maps ------------------------------------------------------------------------------------
def test_crossroads_map_is_exactly_symmetric():
    n = 40
    g = crossroads_grid(n)
    s, t = crossroads_query(n)
    p = shortest_path(g, s, t)
    mirror = [(x, 2 * (n // 2) - y) for x, y in p.cells]
    assert path_cost(g, mirror) == p.cost  # the other side costs exactly the same
    assert not np.isfinite(g.cost[n // 2, n // 2])
    with pytest.raises(InputError):
        crossroads_grid(5)


# -- baselines -------------------------------------------------------------------------------
def test_k_shortest_paths_small_map():
    g = crossroads_grid(24)
    s, t = crossroads_query(24)
    a = B.k_shortest_paths(g, s, t, k=5)
    costs = [p.cost for p in a.paths]
    assert len(a.paths) == 5
    assert costs == sorted(costs)
    assert math.isclose(costs[0], shortest_path(g, s, t).cost, rel_tol=1e-12)
    assert len({tuple(p.cells) for p in a.paths}) == 5
    for p in a.paths:
        assert p.cells[0] == s and p.cells[-1] == t
        assert p.cost == path_cost(g, p.cells)  # legal steps, exact costs


def test_k_shortest_paths_refuses_big_maps():
    g = crossroads_grid(80)
    with pytest.raises(InputError, match="over the limit of 4096"):
        B.k_shortest_paths(g, *crossroads_query(80))
    with pytest.raises(InputError):
        B.k_shortest_paths(g, *crossroads_query(80), k=0)


def test_penalty_paths_are_distinct_and_costed_on_the_original_grid():
    g = crossroads_grid(40)
    s, t = crossroads_query(40)
    a = B.penalty_paths(g, s, t, iterations=6, factor=1.5, radius=1)
    assert 2 <= len(a.paths) <= 6
    assert a.paths[0].cost == shortest_path(g, s, t).cost
    assert len({tuple(p.cells) for p in a.paths}) == len(a.paths)
    for p in a.paths:
        assert p.cost == path_cost(g, p.cells)
        assert p.cost >= a.paths[0].cost
    with pytest.raises(InputError):
        B.penalty_paths(g, s, t, factor=1.0)
    with pytest.raises(InputError):
        B.run_method("nope", g, s, t)


def test_homotopy_finds_both_sides_of_the_obstacle():
    n = 40
    g = crossroads_grid(n)
    s, t = crossroads_query(n)
    a = B.homotopy_paths(g, s, t, margin="10%")
    assert a.info["holes"] == 1 and not a.info["truncated"]
    assert len(a.paths) == 2  # one class per side; windings cost far more than 10 %
    assert a.paths[0].cost == a.paths[1].cost  # exact symmetry
    assert {_side(p, n) for p in a.paths} == {-1, 1}
    sigs = B.homotopy_classes(g, s, t, a.paths)
    assert sorted(sigs) == [(0,), (1,)]  # the ray goes north: only the northern path crosses it
    pen = B.penalty_paths(g, s, t, iterations=4)
    assert set(B.homotopy_classes(g, s, t, pen.paths)) <= {(0,), (1,)}


def test_homotopy_without_obstacles_has_one_class():
    g = CostGrid(np.ones((20, 30)))
    a = B.homotopy_paths(g, (1, 10), (28, 10))
    assert len(a.paths) == 1 and a.info["holes"] == 0


def test_homotopy_ignores_costly_terrain_holes():
    # A slow patch (not an obstacle) between start and goal: two near-optimal routes round
    # it, but a single homotopy class.
    c = np.ones((40, 40))
    c[12:28, 14:26] = 50.0
    a = B.homotopy_paths(CostGrid(c), (2, 20), (37, 20), margin="30%")
    assert len(a.paths) == 1


def test_corridor_paths_realise_each_sequence_on_its_side():
    n = 40
    g = crossroads_grid(n)
    s, t = crossroads_query(n)
    a = B.corridor_paths(g, s, t, margin="20%")
    assert a.info["sequences"] == 2 and a.info["unrealised"] == 0
    assert len(a.paths) == 2
    assert {_side(p, n) for p in a.paths} == {-1, 1}
    opt = shortest_path(g, s, t).cost
    for p in a.paths:
        assert p.cost == path_cost(g, p.cells)
        assert opt - 1e-9 <= p.cost <= opt * 1.2


# -- metrics ---------------------------------------------------------------------------------
def test_evaluator_on_the_two_sides():
    n = 60
    g = crossroads_grid(n)
    s, t = crossroads_query(n)
    ev = M.AlternativeEvaluator(g, s, t)
    own = ev.check(ev.optimum)
    assert own.sharing == pytest.approx(1.0) and own.sharing_exact == pytest.approx(1.0)
    assert not own.admissible and own.stretch_ok and own.local_ok
    other = [p for p in B.homotopy_paths(g, s, t).paths if _side(p, n) != _side(ev.optimum, n)]
    chk = ev.check(other[0])
    assert chk.admissible
    assert chk.sharing < 0.3 and chk.stretch == pytest.approx(1.0)
    assert ev.distinct([ev.optimum, other[0], other[0]]) == 1


def test_evaluator_rejects_detours_and_accepts_grid_kinks():
    g = CostGrid(np.ones((40, 200)))
    s, t = (0, 20), (199, 20)
    ev = M.AlternativeEvaluator(g, s, t)
    assert ev.radius == 4  # 2 % of 200 cells
    # up to the top row, across, back down: a long detour at both ends
    detour = (
        [(0, y) for y in range(20, -1, -1)]
        + [(x, 0) for x in range(1, 200)]
        + [(199, y) for y in range(1, 21)]
    )
    d = ev.check(GridPath(cells=detour, cost=path_cost(g, detour)))
    assert not d.stretch_ok and not d.local_ok and d.max_subpath_stretch > 1.25
    # a straight line with one kink: grid noise below the route scale
    kink = [(x, 20) for x in range(0, 100)] + [(100, 21)] + [(x, 20) for x in range(101, 200)]
    k = ev.check(GridPath(cells=kink, cost=path_cost(g, kink)))
    assert k.stretch_ok and k.local_ok and not k.sharing_ok
    # a step 10 cells aside and back over 20 cells: a detour above the route scale
    bump = (
        [(x, 20) for x in range(0, 91)]
        + [(90 + k, 20 - k) for k in range(1, 11)]
        + [(100 + k, 10 + k) for k in range(1, 11)]
        + [(x, 20) for x in range(111, 200)]
    )
    b = ev.check(GridPath(cells=bump, cost=path_cost(g, bump)))
    assert not b.local_ok and b.local_ratio > 1.1
    with pytest.raises(InputError):
        ev.check(GridPath(cells=[(1, 1), (2, 2)], cost=1.0))


def test_alternative_graph_measures():
    g = CostGrid(np.ones((11, 11)))
    top = [(0, 5), *[(x, 4) for x in range(1, 10)], (10, 5)]
    bottom = [(0, 5), *[(x, 6) for x in range(1, 10)], (10, 5)]
    paths = [GridPath(cells=c, cost=path_cost(g, c)) for c in (top, bottom)]
    opt = paths[0].cost
    m = M.alternative_graph_measures(g, paths, opt)
    assert m["total_distance"] == pytest.approx(2.0)
    assert m["average_distance"] == pytest.approx(1.0)
    assert m["decision_edges"] == 1.0
    one = M.alternative_graph_measures(g, paths[:1], opt)
    assert one == pytest.approx(
        {"total_distance": 1.0, "average_distance": 1.0, "decision_edges": 0.0}
    )
    # the same two paths twice: nothing new
    assert M.alternative_graph_measures(g, paths * 2, opt) == pytest.approx(m)
    # coarse blocks of 3 cells: the two rows 4 and 6 fall in different blocks only partly
    coarse = M.alternative_graph_measures(g, paths, opt, block=3)
    assert 1.0 <= coarse["total_distance"] <= 2.0 + 1e-9
    with pytest.raises(InputError):
        M.alternative_graph_measures(g, paths, opt, block=0)


def test_route_class_and_matcher():
    lab = np.full((3, 12), -1, dtype=np.int32)
    lab[1, 0:5] = 0
    lab[1, 5:6] = 1  # a one-cell corner cut through corridor 1
    lab[1, 6:12] = 2
    lab[0, :] = 3
    ids = ["c1", "c2", "c3", "c4"]
    cells = [(x, 1) for x in range(12)]
    assert M.route_class(cells, lab, ids) == ("c1", "c3")
    seqs = [("c4",), ("c1", "c4", "c2", "c3"), ("c1", "c2", "c3"), ("c1", "c3")]
    m = M.RouteMatcher(lab, ids, seqs)
    cls, share = m.match(cells)
    assert cls == ("c1", "c2", "c3") and share == 1.0  # holds most; the tie: least area
    cls, share = m.match(cells[:5] + cells[6:])
    assert cls == ("c1", "c3") and share == 1.0
    assert m.match([(x, 2) for x in range(12)]) == ((), 0.0)  # outside every corridor
    assert m.match([(x, 0) for x in range(12)])[0] == ("c4",)


def test_small_stability_helpers():
    assert M.hausdorff([(0, 0), (5, 0)], [(0, 3), (5, 3)]) == pytest.approx(3.0)
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    a[:2] = True
    b[1:3] = True
    assert M.jaccard(a, b) == pytest.approx(4 / 12)
    assert M.jaccard(a & False, b & False) == 1.0
    assert M.inside_share([(0, 0), (0, 3)], a) == 0.5
    assert M.inside_share([(0, 0), (0, 3)], a, skip_near=(0, 3), skip=1) == 1.0


def test_stability_task_without_perturbation_matches_the_base():
    n = 60
    q = {"map": f"crossroads-{n}", "query": "q0@20%", "margin": "20%"}
    s, t = crossroads_query(n)
    base = stability_base(start=s, goal=t, **q)
    assert base["sequences"] == 2
    r = stability_task(base, start=s, goal=t, kind="noise", level=0, seed=0, **q)["row"]
    assert r["opt_in_plan"] and r["contained"] and r["persistent"]
    assert r["plan_jaccard"] == 1.0
    assert r["opt_class"] == ">".join(base["opt_class"])
    assert r["opt_homotopy"] in ("0", "1")  # one hole: the disc
    noisy = stability_task(base, start=s, goal=t, kind="noise", level=3, seed=1, **q)
    again = stability_task(base, start=s, goal=t, kind="noise", level=3, seed=1, **q)
    assert noisy["row"] == again["row"]  # seeded by the task's key
    j = stability_task(base, start=s, goal=t, kind="jitter", level=3, seed=2, **q)["row"]
    x, y = map(int, j["start"].split(","))
    assert max(abs(x - s[0]), abs(y - s[1])) <= 3


# -- runner ----------------------------------------------------------------------------------
def test_summarize_statistics():
    import pandas as pd

    from filterplan.bench.runner import summarize, summary_markdown

    df = pd.DataFrame({"g": ["a"] * 4 + ["b"] * 2, "x": [1.0, 2, 3, 4, 5, np.nan], "r": [1, 0] * 3})
    metrics = {"x": ("lower", "x value"), "r": ("higher", "a rate")}
    s = summarize(df, ["g"], metrics, {"r"})
    xa = s[(s["g"] == "a") & (s["metric"] == "x")].iloc[0]
    assert (xa["n"], xa["median"], xa["mean"], xa["worst"]) == (4, 2.5, 2.5, 4.0)
    # t interval: 2.5 +- 3.182 * 1.291 / 2
    assert xa["ci_low"] == pytest.approx(2.5 - 2.054, abs=1e-3)
    ra = s[(s["g"] == "a") & (s["metric"] == "r")].iloc[0]
    assert ra["worst"] == 0.0 and 0.15 < ra["ci_low"] < 0.5 < ra["ci_high"] < 0.85  # Wilson
    xb = s[(s["g"] == "b") & (s["metric"] == "x")].iloc[0]
    assert xb["n"] == 1 and math.isnan(xb["ci_low"])  # NaN left out, no interval from one value
    text = summary_markdown(s, ["g"], metrics, "T")
    assert "## x value (`x`, lower is better)" in text and "| a | 4 | 2.5 |" in text


def test_run_experiment_bad_input(tmp_path):
    from filterplan.bench.runner import run_experiment

    with pytest.raises(InputError, match="unknown experiment"):
        run_experiment("nope", tmp_path)
    with pytest.raises(InputError, match="seeds"):
        run_experiment("stability", tmp_path, seeds=0)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="not a folder"):
        run_experiment("stability", f, quick=True)
    with pytest.raises(InputError, match="workers"):
        run_experiment("stability", tmp_path, quick=True, scheduler="tcp://x:1", workers=2)


def test_missions_experiment_states_what_it_needs():
    try:
        import filterplan.missions.run  # noqa: F401
    except ImportError:
        with pytest.raises(InputError, match="run_mission"):
            get_experiment("missions").plan(quick=True, seeds=1)
    else:
        plan = get_experiment("missions").plan(quick=True, seeds=2)
        assert plan.tasks and {t.kwargs["strategy"] for t in plan.tasks} == {
            "filter",
            "moveto",
            "moveto-scout",
            "oracle",
        }


@pytest.fixture(scope="module")
def clusters():
    """Two in-process LocalClusters (1 and 2 workers): process start-up would cost ~4 s each."""
    from dask.distributed import LocalCluster

    made = [
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=False,
            dashboard_address=":0",
            silence_logs=40,
        )
        for n in (1, 2)
    ]
    yield made
    for c in made:
        c.close()


def test_same_results_with_one_and_two_workers(tmp_path, clusters, shared_data):
    from filterplan.bench.runner import run_experiment

    outs = []
    for cluster in clusters:
        out = tmp_path / f"w{len(cluster.workers)}"
        df = run_experiment("stability", out, quick=True, seeds=3, scheduler=cluster)
        assert len(df) == 2 * 2 * 3  # maps x perturbations x seeds
        outs.append(out)
    a, b = ((o / "results.csv").read_bytes() for o in outs)
    assert a == b
    assert "w1" in str(outs[0]) and "w2" in str(outs[1])
    for name in ("summary.md", "timings.csv", "meta.json", "figures/stability_switch.png"):
        assert (outs[1] / name).is_file(), name
    text = (outs[1] / "summary.md").read_text()
    assert "95 % CI" in text and "2 workers" in text


def test_bench_command(tmp_path, clusters, shared_data):
    # The default LocalCluster of worker processes is exercised by the missions notebook
    # (tests/package/test_notebooks.py); here an in-process cluster keeps the test fast.
    import typer
    from typer.testing import CliRunner

    from filterplan.bench.commands import register

    app = typer.Typer()
    register(app)

    @app.callback()
    def _main() -> None:  # a group, so that "bench" is a subcommand as in the real CLI
        pass

    out = tmp_path / "alt"
    args = ["bench", "alternatives", "--out", str(out), "--quick", "--json"]
    res = CliRunner().invoke(app, [*args, "--scheduler", clusters[1].scheduler_address])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout.strip().splitlines()[-1])
    assert data["experiment"] == "alternatives" and data["rows"] == 2 * 7
    assert {"results.csv", "paths.csv", "summary.md", "figures/alternatives_summary.png"} <= set(
        data["files"]
    )
    import pandas as pd

    df = pd.read_csv(out / "results.csv")
    ksp = df[df["method"] == "ksp"].set_index("map")["status"]
    assert ksp["crossroads-32"] == "ok" and ksp["rmtst01"] == "refused"
    best = df[(df["map"] == "crossroads-32") & (df["method"] == "homotopy")].iloc[0]
    assert best["n_paths"] == 2 and best["distinct"] >= 1
    bad = CliRunner().invoke(app, ["bench", "nope", "--out", str(out)])
    assert isinstance(bad.exception, InputError)

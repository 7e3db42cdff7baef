"""``filterplan export PLAN --format nav2-route``: a graph that follows the rules of Nav2's GeoJSON
graph loader (checked here rule by rule), whose cheapest route is the plan's best sequence."""

from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

from filterplan.cli import main
from filterplan.corridors.nav2_route import plan_to_nav2_route
from filterplan.corridors.plan import plan_corridors_full
from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, load_default_map
from filterplan.maps.grid import CostGrid


def check_nav2_graph(gj: dict) -> tuple[dict, list]:
    """What nav2_route's GeoJsonGraphFileLoader requires; returns (nodes by id, edges)."""
    assert gj["type"] == "FeatureCollection"
    nodes, edges = {}, []
    for f in gj["features"]:
        kind = f["geometry"]["type"]
        props = f["properties"]
        if kind == "Point":
            assert isinstance(props["id"], int) and props["id"] >= 0  # unsigned int
            assert isinstance(props["frame"], str) and props["frame"]
            x, y = f["geometry"]["coordinates"]
            assert isinstance(x, float) and isinstance(y, float)
            nodes[props["id"]] = f
        elif kind in ("LineString", "MultiLineString"):
            for key in ("id", "startid", "endid"):
                assert isinstance(props[key], int) and props[key] >= 0, key
            assert isinstance(props["cost"], float) and props["cost"] >= 0
            edges.append(f)
    assert nodes and edges  # the loader refuses a graph without either
    for e in edges:
        assert e["properties"]["startid"] in nodes and e["properties"]["endid"] in nodes
    ids = list(nodes) + [e["properties"]["id"] for e in edges]
    assert len(ids) == len(set(ids))  # unique across nodes and edges
    return nodes, edges


@pytest.fixture(scope="module")
def plan():
    return plan_corridors_full(load_default_map(), DEFAULT_START, DEFAULT_GOAL, "10%").plan


def test_route_graph_follows_the_loader_rules(plan):
    gj = json.loads(json.dumps(plan_to_nav2_route(plan, frame="odom")))
    nodes, edges = check_nav2_graph(gj)
    assert len(nodes) == len(plan.end_regions)
    assert all(n["properties"]["frame"] == "odom" for n in nodes.values())
    # one edge per corridor and direction of travel
    crossings = {(c.id, d) for c in plan.corridors for d in c.directions}
    got = {
        (e["properties"]["metadata"]["corridor"], e["properties"]["metadata"]["direction"])
        for e in edges
    }
    assert len(edges) == len(crossings) == len(got)
    assert got == {(c, "forward" if d == 1 else "backward") for c, d in crossings}
    by_region = {n["properties"]["metadata"]["region"]: i for i, n in nodes.items()}
    for e in edges:
        p = e["properties"]
        c = plan.corridor[p["metadata"]["corridor"]]
        d = 1 if p["metadata"]["direction"] == "forward" else -1
        src, dst = c.ends(d)
        assert (p["startid"], p["endid"]) == (by_region[src], by_region[dst])
        assert p["cost"] == p["metadata"]["abs_time_taken"] == pytest.approx(c.cost_of(d))
        line = e["geometry"]["coordinates"]
        assert line[0] == nodes[p["startid"]]["geometry"]["coordinates"]
        assert line[-1] == nodes[p["endid"]]["geometry"]["coordinates"]
    assert "crs" not in gj


def test_a_corridor_crossed_both_ways_gives_two_edges():
    # a ladder: two rails joined by a rung that near-optimal sequences cross both ways
    cost = np.full((41, 81), np.inf)
    cost[5:10, 5:76] = 0.8
    cost[31:36, 5:76] = 1.0
    for x0 in (5, 38, 71):
        cost[5:36, x0 : x0 + 5] = 1.0
    p = plan_corridors_full(CostGrid(cost), (7, 20), (73, 20), "60%").plan
    both = [c for c in p.corridors if c.bidirectional]
    assert both
    _, edges = check_nav2_graph(plan_to_nav2_route(p))
    for c in both:
        mine = [e["properties"] for e in edges if e["properties"]["metadata"]["corridor"] == c.id]
        assert len(mine) == 2
        assert (mine[0]["startid"], mine[0]["endid"]) == (mine[1]["endid"], mine[1]["startid"])
        assert {m["cost"] for m in mine} == {c.cost, c.backward_cost}


def test_cheapest_route_in_the_graph_is_the_best_sequence(plan):
    nodes, edges = check_nav2_graph(plan_to_nav2_route(plan))
    g = nx.MultiDiGraph()
    for e in edges:
        p = e["properties"]
        g.add_edge(p["startid"], p["endid"], weight=p["cost"], corridor=p["metadata"]["corridor"])
    ids = {n["properties"]["metadata"]["region"]: i for i, n in nodes.items()}
    cost = nx.dijkstra_path_length(g, ids[plan.start_region], ids[plan.goal_region])
    # plan units round each crossing to 1 / cost_scale s
    assert cost == pytest.approx(plan.best().cost, abs=len(plan.best().corridors) / plan.cost_scale)


def test_crs_member_for_a_georeferenced_plan():
    grid = load_default_map().copy(origin=(690000.0, 5330000.0), crs="EPSG:32632")
    p = plan_corridors_full(grid, DEFAULT_START, DEFAULT_GOAL, "10%").plan
    gj = plan_to_nav2_route(p)
    assert gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32632"
    nodes, _ = check_nav2_graph(gj)
    x, y = nodes[0]["geometry"]["coordinates"]  # map-frame metres: the UTM coordinates
    assert 690000 < x < 690000 + 400 * 0.5 and 5330000 < y < 5330000 + 300 * 0.5


def test_cli_export_nav2_route_and_geojson(plan, tmp_path, capsys):
    pj = tmp_path / "plan.json"
    plan.save(pj)
    out = tmp_path / "graph.geojson"
    assert main(["export", str(pj), "--format", "nav2-route", "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    check_nav2_graph(json.loads(out.read_text()))
    gj = tmp_path / "plan.geojson"
    args = ["export", str(pj), "--format", "geojson", "--out", str(gj), "--frame", "odom"]
    assert main(args) == 0
    feats = json.loads(gj.read_text())["features"]
    assert {f["properties"]["frame"] for f in feats} == {"odom"}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--format", "nav2"], "unknown format 'nav2'; choose from pddl, hddl, anml, nav2-route"),
        (["--format", "nav2-route", "--kind", "temporal"], "--kind does not apply"),
        (["--format", "nav2-route", "--out", "."], "is a directory"),
        (["--format", "nav2-route", "--out", "missing/g.geojson"], "does not exist"),
        (["--format", "nav2-route", "--frame", ""], "frame must be a non-empty"),
    ],
)
def test_cli_export_bad_input(plan, tmp_path, capsys, monkeypatch, extra, message):
    monkeypatch.chdir(tmp_path)
    plan.save(tmp_path / "plan.json")
    args = ["export", "plan.json", "--out", "g.geojson", *extra]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1

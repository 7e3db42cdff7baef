"""BehaviorTree.CPP v4 (behaviortreepy) loads every exported tree with filterplan's Python node
library and ticks it against the simulated world: the tree's runs are the plan's near-optimal
sequences, a Fallback takes another corridor when one is blocked and the tree fails when all
are."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import behaviortreepy as bt
import numpy as np
import pytest
from filterplan_bt import (
    model_ids,
    parse_node_id,
    register_nodes,
    sample_blocked,
    tick_tree,
    to_btcpp_xml,
)
from filterplan_bt.sim import World

from filterplan.errors import InputError
from filterplan.missions.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[3] / "domains" / "scenarios"
CONTROLS = {"Fallback", "Sequence", "Parallel", "ForceFailure", "SubTree"}


SHARED = SCENARIOS.parents[2] / "shared" / "data"


@pytest.fixture(scope="module", params=["crossroads", "outdoor", "dfki"])
def exported(request):
    if request.param == "dfki" and not SHARED.is_dir():
        # the DFKI scenario's map is shared data: skip without it, except under CI
        if os.environ.get("CI") == "true":
            pytest.fail(f"shared data folder {SHARED} not found")
        pytest.skip(f"shared data folder {SHARED} not found")
    sc = load_scenario(SCENARIOS / f"{request.param}.yaml")
    plan = sc.plan().plan
    return request.param, sc, plan, to_btcpp_xml(plan, scenario=sc)


def runs(root: ET.Element, tree_id: str) -> set[tuple[str, ...]]:
    """Every run of a tree through its SubTrees: the crossings, one option per Fallback."""
    trees = {t.get("ID"): t for t in root.findall("BehaviorTree")}

    def of(el: ET.Element) -> list[tuple[str, ...]]:
        if el.tag == "SubTree":
            return of(trees[el.get("ID")][0])
        if el.tag == "Fallback":
            # an option, or (after a crossing) the way on; ForceFailure branches never succeed
            return [r for k in el if k.tag != "ForceFailure" for r in of(k)]
        if el.tag == "Sequence":
            out: list[tuple[str, ...]] = [()]
            for k in el:
                out = [a + b for a in out for b in of(k)]
            return out
        if el.tag == "Parallel":  # the rover's branch (the UAVs' end in ForceFailure)
            return [r for k in el if k.tag == "SubTree" for r in of(k)]
        kind, p = parse_node_id(el.tag)
        assert kind == "cross"
        return [(("-" if p["direction"] < 0 else "") + p["corridor"],)]

    return set(of(trees[tree_id][0]))


def test_tree_loads_in_behaviortree_cpp_and_its_model_is_what_is_registered(exported):
    name, sc, plan, xml = exported
    root = ET.fromstring(xml)
    assert root.get("BTCPP_format") == "4"
    used = {
        el.tag
        for t in root.findall("BehaviorTree")
        for el in t.iter()
        if el.tag not in CONTROLS and el is not t
    }
    assert used == set(model_ids(xml))  # the model lists exactly the node IDs the trees use
    for t in root.findall("BehaviorTree"):
        for el in t.iter():
            if el.tag in used:
                assert set(el.attrib) == {"name"}  # no ports: parameters are in the ID
    for node_id in used:
        parse_node_id(node_id)
    factory = bt.BehaviorTreeFactory()
    register_nodes(factory, model_ids(xml), World.of(sc, plan))
    tree = factory.create_tree_from_text(xml)
    assert tree.root_node() is not None


def test_tree_runs_are_the_plans_sequences_and_subtrees_are_shared(exported):
    name, _, plan, xml = exported
    root = ET.fromstring(xml)
    expected = {
        tuple(("-" if d < 0 else "") + c for c, d in zip(s.corridors, s.directions, strict=True))
        for s in plan.sequences()
    }
    assert runs(root, root.get("main_tree_to_execute")) == expected
    assert len(expected) == plan.num_sequences
    subtrees = len(root.findall("BehaviorTree")) - 1
    prefixes = {s[:k] for s in expected for k in range(len(s))}
    assert subtrees <= len(prefixes)
    if name == "dfki":  # ~150 sequences: states with the same future share their SubTree
        assert plan.num_sequences > 100 and subtrees < len(prefixes) / 4


def _corridor_at(plan, cell) -> str:
    """Id of the corridor a cell belongs to."""
    k = int(plan.corridor_partition()[cell[1], cell[0]])
    assert k >= 0, cell
    return plan.corridors[k].id


def test_crossroads_fallback_takes_the_other_channel_when_the_north_is_blocked():
    sc = load_scenario(SCENARIOS / "crossroads.yaml")
    plan = sc.plan().plan
    # the channels' corridors, found on the map rather than by name
    north = _corridor_at(plan, (80, 14))
    (south,) = {c.id for c in plan.corridors} - {north}
    blind = to_btcpp_xml(plan)  # no UAV: the rover finds the blockage itself
    clear = tick_tree(blind, sc, plan=plan, blocked={"north-channel": False})
    assert clear.status == "SUCCESS" and clear.at_goal and clear.events("crossed") == [north]
    shut = tick_tree(blind, sc, plan=plan, blocked={"north-channel": True})
    assert shut.status == "SUCCESS" and shut.at_goal
    # found blocked on the way (driven back, "-north") or at its entry: then the south channel
    crossed = shut.events("crossed")
    assert shut.events("blocked") == [north] and crossed[-1] == south
    assert set(crossed[:-1]) <= {f"-{north}"}
    assert shut.time > clear.time
    # with the UAV's survey the rover hears of it on the way and turns back sooner
    with_uav = to_btcpp_xml(plan, scenario=sc)
    informed = tick_tree(with_uav, sc, plan=plan, blocked={"north-channel": True})
    assert informed.status == "SUCCESS" and informed.events("surveyed") == ["north-channel blocked"]
    assert informed.events("turned back") == [north] and informed.time < shut.time
    # the seed draws the world as the mission simulator does
    for seed in range(4):
        r = tick_tree(blind, sc, seed, plan=plan)
        draw = np.random.default_rng(seed).random() < 0.3
        assert r.blocked == {"north-channel": bool(draw)} == sample_blocked(sc, seed)
        assert r.status == "SUCCESS" and (r.events("blocked") == [north]) == draw


def test_outdoor_tree_fails_when_every_sequence_is_blocked():
    sc = load_scenario(SCENARIOS / "outdoor.yaml")
    plan = sc.plan().plan
    xml = to_btcpp_xml(plan, scenario=sc)
    ok = tick_tree(xml, sc, plan=plan, blocked={"east-patch": False})
    assert ok.status == "SUCCESS" and ok.at_goal
    r = tick_tree(xml, sc, plan=plan, blocked={"east-patch": True})
    assert r.status == "FAILURE" and not r.at_goal
    # dead ends drive back before the next option: the rover ends where it started
    assert r.place == plan.start_region and r.events("returned")
    from filterplan.missions.scenario import uncertain_corridors

    assert set(r.events("skipped")) <= set(uncertain_corridors(sc, plan)["east-patch"])


def ladder_scenario(tmp_path: Path) -> Scenario:
    """Two rails joined by three rungs; a gate on the top rail, a patch on the bottom one."""
    cost = np.full((41, 81), np.inf)
    cost[5:10, 5:76] = 0.8
    cost[31:36, 5:76] = 1.0
    for x0 in (5, 38, 71):
        cost[5:36, x0 : x0 + 5] = 1.0
    np.save(tmp_path / "ladder.npy", cost)
    data = {
        "name": "ladder",
        "map": "ladder.npy",
        "margin": "60%",
        "robots": {"rover": {"kind": "rover", "start": [7, 20]}},
        "goal": {"robot": "rover", "at": [73, 20]},
        "uncertain": [
            {"name": "gate", "rect": [55, 5, 58, 10], "p_blocked": 0.2},
            {"name": "south", "rect": [55, 31, 58, 36], "p_blocked": 0.2},
        ],
    }
    return Scenario.from_dict(data, base_dir=tmp_path).check()


@pytest.mark.parametrize(
    ("gate", "south", "status"),
    [
        (False, False, "SUCCESS"),
        (True, False, "SUCCESS"),
        (False, True, "SUCCESS"),
        (True, True, "FAILURE"),
    ],
)
def test_ladder_choices(tmp_path, gate, south, status):
    sc = ladder_scenario(tmp_path)
    plan = sc.plan().plan
    xml = to_btcpp_xml(plan)
    r = tick_tree(xml, sc, plan=plan, blocked={"gate": gate, "south": south})
    assert r.status == status and r.at_goal == (status == "SUCCESS")
    crossed = [c.lstrip("-") for c in r.events("crossed")]
    cut = {
        c
        for reg, b in (("gate", gate), ("south", south))
        if b
        for c in World.of(sc, plan).cuts[reg]
    }
    assert not cut & set(crossed)  # never through a blocked corridor
    if gate and not south:
        assert r.events("blocked")  # found on the way, then round by a rung


def test_bad_trees_and_plans_are_refused_in_one_line(tmp_path):
    sc = load_scenario(SCENARIOS / "crossroads.yaml")
    plan = sc.plan().plan
    xml = to_btcpp_xml(plan)
    c = plan.corridors[-1]
    node, label = f"Cross.{c.id}.fwd", f'name="{c.id}: {c.entry} -&gt; {c.exit}"'
    assert node in xml and label in xml
    cases = [
        (xml.replace(node, "Cross.c99.fwd"), "no corridor 'c99'"),
        (xml.replace(node, "CorridorExec"), "'CorridorExec' is not one of filterplan's"),
        (xml.replace(f'<Action ID="{node}" />', ""), node),
        (xml.replace(label, f'name="{c.id}" corridor="{c.id}"'), "port"),
        ("<root", "behavior tree XML"),
        ("<root BTCPP_format='3'/>", 'expected <root BTCPP_format="4">'),
    ]
    for text, message in cases:
        with pytest.raises(InputError) as exc:
            tick_tree(text, sc, plan=plan)
        assert message in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    with pytest.raises(InputError, match="over max_sequences=1"):
        to_btcpp_xml(plan, max_sequences=1)
    with pytest.raises(InputError, match="blocked states given for"):
        tick_tree(xml, sc, plan=plan, blocked={"elsewhere": True})
    with pytest.raises(InputError, match="dt must be"):
        tick_tree(xml, sc, plan=plan, dt=0)
    with pytest.raises(InputError, match="still running after 3 ticks"):
        tick_tree(xml, sc, plan=plan, max_ticks=3)

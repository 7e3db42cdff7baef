"""BehaviorTree.CPP v4 export: the XML's structure, and the tree loaded into py_trees and
ticked against the simulator world reaches the goal through the open branch."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from functools import partial

import numpy as np
import pytest

from filterplan.corridors.plan import plan_corridors_full
from filterplan.errors import InputError
from filterplan.manager.build import CorridorContext, build_plan_graph
from filterplan.manager.export import (
    BT_ACTION_ID,
    behavior_tree_from_xml,
    to_behavior_tree_xml,
)
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.simulation import World
from filterplan.maps.grid import CostGrid

py_trees = pytest.importorskip("py_trees")


def region(name: str, rect: tuple[int, int, int, int], p: float = 0.5) -> UncertainRegion:
    return UncertainRegion(name=name, rect=rect, p_blocked=p)


START, GOAL = (7, 20), (73, 20)
GATE = region("gate", (55, 5, 58, 10), 0.2)  # top rail, right of the rung
SOUTH = region("south", (55, 31, 58, 36), 0.2)  # bottom rail, right of the rung


def ladder() -> CostGrid:
    cost = np.full((41, 81), np.inf)
    cost[5:10, 5:76] = 0.8  # the top rail is the nominal route
    cost[31:36, 5:76] = 1.0
    cost[5:36, 5:10] = 1.0
    cost[5:36, 71:76] = 1.0
    cost[5:36, 38:43] = 1.0
    return CostGrid(cost)


def sequences(ctx: CorridorContext) -> list[list[tuple[str, int]]]:
    """The plan's near-optimal sequences as (corridor, direction) lists, cheapest first."""
    return [list(zip(s.corridors, s.directions, strict=True)) for s in ctx.plan.sequences()]


@pytest.fixture(scope="module")
def exported():
    grid = ladder()
    res = plan_corridors_full(grid, START, GOAL, "60%")
    ctx = CorridorContext.from_result(res, grid, [GATE, SOUTH])
    pg = build_plan_graph(ctx, regions=[GATE, SOUTH])
    return grid, ctx, pg, to_behavior_tree_xml(pg)


class Sim:
    """The simulator world as the tree's actions see it: where the rover is, which corridors
    the world's blocked regions cut, the clock."""

    def __init__(self, world: World, ctx: CorridorContext, dt: float = 5.0) -> None:
        self.blocked = {c for r, b in world.blocked.items() if b for c in ctx.blocks[r]}
        self.place = ctx.plan.start_region
        self.goal = ctx.plan.goal_region
        self.t = 0.0
        self.dt = dt
        self.log: list[tuple[str, str]] = []


def _update(node, sim: Sim):
    if sim.place != node.src:
        sim.log.append(("misplaced", node.corridor))
        return py_trees.common.Status.FAILURE
    if node.corridor in sim.blocked:
        sim.log.append(("blocked", node.corridor))
        return py_trees.common.Status.FAILURE
    node.remaining -= 1
    sim.t += sim.dt
    if node.remaining > 0:
        return py_trees.common.Status.RUNNING
    sim.place = node.dst
    sim.log.append(("crossed", ("-" if node.backward else "") + node.corridor))
    return py_trees.common.Status.SUCCESS


class CorridorAction(py_trees.behaviour.Behaviour):
    """A crossing that takes cost / dt ticks, fails at once when the world blocks it."""

    def __init__(self, attrs: dict[str, str], sim: Sim) -> None:
        super().__init__(name=attrs["name"])
        assert attrs["ID"] == BT_ACTION_ID
        self.corridor = attrs["corridor"]
        self.backward = attrs["direction"] == "backward"
        self.src, self.dst = attrs["from"], attrs["to"]
        self.cost = float(attrs["cost"])
        self.sim = sim

    def initialise(self) -> None:
        self.remaining = max(1, math.ceil(self.cost / self.sim.dt))

    def update(self):
        return _update(self, self.sim)


def tick(root, sim: Sim, limit: int = 2000):
    tree = py_trees.trees.BehaviourTree(root)
    for _ in range(limit):
        tree.tick()
        if root.status in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE):
            return root.status
    raise AssertionError("the tree did not finish")


def test_xml_structure(exported):
    _, ctx, pg, xml = exported
    root = ET.fromstring(xml)
    assert root.tag == "root" and root.get("BTCPP_format") == "4"
    main = root.get("main_tree_to_execute")
    (bt,) = root.findall("BehaviorTree")
    assert bt.get("ID") == main
    fallbacks = bt.findall(".//Fallback")
    assert len(fallbacks) == len(pg.choices()) == 3
    for fb in fallbacks:
        kids = list(fb)
        assert len(kids) == 2 and all(k.tag == "Sequence" for k in kids)
        assert all(k[0].tag == "Action" for k in kids)
        # the nominal branch first: the cheapest chain
        costs = [sum(float(a.get("cost")) for a in k.iter("Action")) for k in kids]
        assert costs[0] <= costs[1] or any(k.find(".//Fallback") is not None for k in kids)
    actions = bt.findall(".//Action")
    assert {a.get("ID") for a in actions} == {BT_ACTION_ID}
    assert all(a.get("direction") in ("forward", "backward") for a in actions)
    assert len({a.get("name") for a in actions}) == len(actions)  # unique instance names
    model = root.find("TreeNodesModel/Action")
    assert model.get("ID") == BT_ACTION_ID
    assert {p.get("name") for p in model.findall("input_port")} >= {"corridor", "direction"}
    # the tree's runs (one outcome per Fallback) are exactly the near-optimal sequences
    runs = {tuple(r) for r in _runs(bt[0])}
    assert runs == {tuple(s) for s in sequences(ctx)} and len(runs) == 4


def _runs(el: ET.Element) -> list[list[tuple[str, int]]]:
    if el.tag == "Action":
        return [[(el.get("corridor"), 1 if el.get("direction") == "forward" else -1)]]
    if el.tag == "Fallback":
        return [r for k in el for r in _runs(k)]
    out: list[list[tuple[str, int]]] = [[]]
    for k in el:
        out = [a + b for a in out for b in _runs(k)]
    return out


@pytest.mark.parametrize(
    ("gate", "south", "expect"),
    [
        (False, False, "nominal"),
        (True, False, "round by the rung"),
        (False, True, "nominal"),
        (True, True, "fails"),
    ],
)
def test_tree_ticked_against_the_world(exported, gate, south, expect):
    grid, ctx, _, xml = exported
    world = World(grid, [GATE, SOUTH], {"gate": gate, "south": south})
    sim = Sim(world, ctx)
    root = behavior_tree_from_xml(xml, partial(CorridorAction, sim=sim))
    status = tick(root, sim)
    crossed = [c for k, c in sim.log if k == "crossed"]
    blocked = [c for k, c in sim.log if k == "blocked"]
    nominal = [f"{'-' if d < 0 else ''}{c}" for c, d in sequences(ctx)[0]]
    if expect == "fails":
        assert status == py_trees.common.Status.FAILURE and sim.place != sim.goal
        return
    assert status == py_trees.common.Status.SUCCESS and sim.place == sim.goal
    if expect == "nominal":
        assert crossed == nominal and not blocked
    else:
        # the nominal corridor is tried, found blocked, and the Fallback takes the open branch
        assert blocked == [nominal[1]] and crossed[0] == nominal[0]
        labels = [[f"{'-' if d < 0 else ''}{c}" for c, d in s] for s in sequences(ctx)]
        assert nominal[1] not in crossed and crossed in labels  # one of the plan's sequences
        assert {c.lstrip("-") for c in crossed[1:]}.isdisjoint(sim.blocked)


def test_py_trees_own_xml_parser_reads_the_export(exported, tmp_path):
    parser = pytest.importorskip("py_trees.parsers.behaviour_tree_xml")
    from py_trees.ports import PortsMixin

    grid, ctx, _, xml = exported
    world = World(grid, [GATE, SOUTH], {"gate": True, "south": False})
    sim = Sim(world, ctx)

    class PortsCorridor(PortsMixin, py_trees.behaviour.Behaviour):
        INPUT_PORTS: dict = {}
        OUTPUT_PORTS: dict = {}

        def __init__(self, name: str, behaviour_class_name: str = "", **attrs: str) -> None:
            super().__init__(name=name)
            self.corridor = attrs["corridor"]
            self.backward = attrs["direction"] == "backward"
            self.src, self.dst = attrs["from"], attrs["to"]
            self.cost = float(attrs["cost"])

        def initialise(self) -> None:
            self.remaining = max(1, math.ceil(self.cost / sim.dt))

        def update(self):
            return _update(self, sim)

    path = tmp_path / "mission.xml"
    path.write_text(xml)
    root = parser.parse_behaviour_tree_xml(str(path), node_registry={"Action": PortsCorridor})
    assert tick(root, sim) == py_trees.common.Status.SUCCESS and sim.place == sim.goal
    assert ("blocked", sequences(ctx)[0][1][0]) in sim.log


def test_bad_behavior_tree_xml():
    with pytest.raises(InputError, match="BTCPP_format"):
        behavior_tree_from_xml("<root><BehaviorTree ID='a'/></root>", lambda a: None)
    with pytest.raises(InputError, match="unsupported node <Parallel>"):
        behavior_tree_from_xml(
            '<root BTCPP_format="4"><BehaviorTree ID="a"><Parallel/></BehaviorTree></root>',
            lambda a: None,
        )
    with pytest.raises(InputError, match="behavior tree XML"):
        behavior_tree_from_xml("<root", lambda a: None)

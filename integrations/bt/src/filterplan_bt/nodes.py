"""The Python node library: filterplan's action nodes registered in a BehaviorTree.CPP factory.

:func:`register_nodes` registers exactly the IDs of a tree's ``TreeNodesModel`` (after checking
that each is one of filterplan's and names a corridor of the plan, or a UAV and region of the
scenario) as stateful actions acting on a :class:`~filterplan_bt.sim.World`: ``Cross.*`` and
``Return.*`` drive the rover, ``Survey.*`` flies a UAV. Each action takes the simulated time of
what it does, in ticks of ``dt`` seconds (at least one), and is RUNNING meanwhile.

>>> import behaviortreepy
>>> register_nodes(behaviortreepy.BehaviorTreeFactory(), [], world)  # doctest: +SKIP
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from typing import Any

from filterplan.errors import InputError
from filterplan_bt.export import parse_node_id
from filterplan_bt.sim import Drive, World

__all__ = ["register_nodes", "model_ids"]


def model_ids(xml: str) -> list[str]:
    """The node IDs a tree's ``TreeNodesModel`` declares (InputError for unreadable XML)."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as e:
        raise InputError(f"behavior tree XML: {e}") from None
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        raise InputError('behavior tree XML: expected <root BTCPP_format="4">')
    return [el.get("ID", "") for model in root.findall("TreeNodesModel") for el in model]


def register_nodes(factory: Any, ids: Iterable[str], world: World, *, dt: float = 1.0) -> None:
    """Register each node ID in ``factory``, acting on ``world`` (see the module docstring)."""
    import behaviortreepy as bt

    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a number of seconds > 0, got {dt!r}")
    # node uid -> [ticks done, ticks in all, the work, what to do when done, corridor watched]
    under_way: dict[int, list[Any]] = {}

    def begin(node: Any, work: Drive | float | None, done: Any, watch: str | None = None) -> Any:
        if work is None:
            return bt.NodeStatus.FAILURE
        seconds = work.seconds if isinstance(work, Drive) else work
        under_way[node.uid()] = [0, _ticks(seconds, dt), work, done, watch]
        return step(node)

    def step(node: Any) -> Any:
        job = under_way[node.uid()]
        job[0] += 1
        work, watch = job[2], job[4]
        going = watch is not None and job[0] * dt < work.out_seconds
        if going and world.blocking(watch, known=True):
            # told on the way (a UAV's survey): turn back where the rover is
            job[2] = work.turned_back(job[0] * dt, world.place, world.cell)
            job[1], job[4] = 2 * job[0], None
            world.note("turned back", watch)
        if job[0] < job[1]:
            return bt.NodeStatus.RUNNING
        del under_way[node.uid()]
        return bt.NodeStatus.SUCCESS if job[3](job[2]) else bt.NodeStatus.FAILURE

    def halted(node: Any) -> None:
        under_way.pop(node.uid(), None)

    for node_id in dict.fromkeys(ids):
        kind, p = parse_node_id(node_id)
        _check(kind, p, world, node_id)
        factory.register_simple_stateful_action(
            node_id, _starter(kind, p, world, begin), step, halted
        )


def _ticks(seconds: float, dt: float) -> int:
    """Ticks of ``dt`` an action of ``seconds`` lasts (at least one)."""
    return max(1, math.ceil(seconds / dt - 1e-9))


def _starter(kind: str, p: dict[str, Any], world: World, begin: Any) -> Any:
    if kind == "survey":
        uav, region = p["uav"], p["region"]

        def done_survey(_: Any) -> bool:
            world.surveyed(uav, region)
            return True

        return lambda node: begin(node, world.survey_seconds(uav, region), done_survey)
    corridor, direction = p["corridor"], p["direction"]
    if kind == "cross":

        def done_cross(drive: Drive) -> bool:
            world.finish(drive, "crossed", corridor, direction)
            return drive.success

        return lambda node: begin(
            node, world.start_crossing(corridor, direction), done_cross, corridor
        )

    def done_return(drive: Drive) -> bool:
        world.finish(drive, "returned", corridor, direction)
        return True

    return lambda node: begin(node, world.start_return(corridor, direction), done_return)


def _check(kind: str, p: dict[str, Any], world: World, node_id: str) -> None:
    if kind == "survey":
        if p["uav"] not in world.scenario.uavs:
            raise InputError(f"behavior tree: {node_id}: no UAV {p['uav']!r} in the scenario")
        if p["region"] not in world.scenario.region:
            raise InputError(f"behavior tree: {node_id}: no uncertain region {p['region']!r}")
        return
    c = world.plan.corridor.get(p["corridor"])
    if c is None:
        raise InputError(
            f"behavior tree: {node_id}: the plan has no corridor {p['corridor']!r} "
            "(was the tree exported from this scenario's plan?)"
        )
    if p["direction"] not in c.directions:
        raise InputError(f"behavior tree: {node_id}: the plan never crosses {c.id} that way")

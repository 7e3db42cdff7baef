"""Corridor plans as BehaviorTree.CPP v4 XML that stock BehaviorTree.CPP loads and ticks.

Parameters without ports: behaviortreepy cannot declare ports for nodes written in Python, so
a node's parameters are carried by its **node ID**, one registered ID per crossing:
``Cross.<corridor>.fwd`` / ``Cross.<corridor>.bwd`` (cross the corridor entry -> exit / exit ->
entry), ``Return.<corridor>.<dir>`` (drive back over a corridor just crossed that way) and
``Survey.<uav>.<region>`` (a UAV surveys an uncertain region); dots cannot occur in corridor,
robot or region names, so an ID always reads back unambiguously. The ``TreeNodesModel`` lists
exactly these IDs, without ports, and :mod:`filterplan_bt.nodes` registers exactly the IDs of
the model. ``name`` attributes only make the tree readable (``c3: r1 -> r2``).

Choices as SubTrees: every state of the topological plan (the end region reached, the regions
visited so far and the plan units left within the plan's bound) is one ``BehaviorTree``, a
``Fallback`` over the crossings that continue a near-optimal sequence from there, cheapest
completion first; each option is ``Sequence[Cross_X, Fallback[SubTree next, ForceFailure[
Return_X]]]``, so a dead end drives the rover back before the next option is tried. States
with the same future share one SubTree, so the XML grows with the plan's states, not with its
sequences, and the tree's runs are exactly the plan's near-optimal sequences. BehaviorTree.CPP
instantiates a SubTree at every place it is used, so the loaded tree holds one node per step of
every sequence prefix: plans over ``max_sequences`` sequences are refused.

With a scenario, UAV surveys of the uncertain regions that cut the plan's corridors run in a
``Parallel`` beside the rover (nearest region first, regions shared out between UAVs); the
rover's crossings skip corridors that a survey has found blocked.

>>> xml = to_btcpp_xml(plan)  # doctest: +SKIP
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from typing import Any

from filterplan.errors import InputError

__all__ = [
    "to_btcpp_xml",
    "cross_id",
    "return_id",
    "survey_id",
    "parse_node_id",
    "MAX_SEQUENCES",
]

#: Plans with more near-optimal sequences than this are refused (see the module docstring).
MAX_SEQUENCES = 4096
_DEAD = ""  # a state from which no near-optimal sequence goes on (all ways lead back)
_DIR = {1: "fwd", -1: "bwd"}
_ID = re.compile(r"^(Cross|Return)\.(?P<corridor>[A-Za-z0-9_-]+)\.(?P<dir>fwd|bwd)$")
_SURVEY = re.compile(
    r"^Survey\.(?P<uav>[A-Za-z][A-Za-z0-9_-]*)\.(?P<region>[A-Za-z][A-Za-z0-9_-]*)$"
)


def cross_id(corridor: str, direction: int) -> str:
    """The node ID that crosses ``corridor`` in ``direction`` (+1 entry -> exit)."""
    return f"Cross.{corridor}.{_DIR[direction]}"


def return_id(corridor: str, direction: int) -> str:
    """The node ID that drives back over ``corridor`` after crossing it in ``direction``."""
    return f"Return.{corridor}.{_DIR[direction]}"


def survey_id(uav: str, region: str) -> str:
    """The node ID with which ``uav`` surveys uncertain region ``region``."""
    return f"Survey.{uav}.{region}"


def parse_node_id(node_id: str) -> tuple[str, dict[str, Any]]:
    """(kind, parameters) of a node ID made here; InputError for any other ID."""
    m = _ID.match(node_id)
    if m:
        d = 1 if m["dir"] == "fwd" else -1
        return m[1].lower(), {"corridor": m["corridor"], "direction": d}
    m = _SURVEY.match(node_id)
    if m:
        return "survey", {"uav": m["uav"], "region": m["region"]}
    raise InputError(f"behavior tree: node ID {node_id!r} is not one of filterplan's")


class _States:
    """Hash-consing of the plan's states into SubTrees (see the module docstring)."""

    def __init__(self, plan: Any) -> None:
        from filterplan.corridors.enumeration import min_cost_to

        self.plan = plan
        self.cs = plan.crossings
        self.goal = plan.goal_region
        self.h = min_cost_to(self.cs, self.goal)
        self.out: dict[str, list[int]] = {}
        for i, c in enumerate(self.cs):
            if c.dst in self.h and c.src != self.goal:
                self.out.setdefault(c.src, []).append(i)
        self.memo: dict[tuple[str, frozenset[str], int], str | None] = {}
        self.trees: dict[tuple, str] = {}  # signature -> SubTree ID
        self.body: dict[str, list[tuple[int, str | None]]] = {}  # SubTree ID -> options
        self.place: dict[str, str] = {}  # SubTree ID -> its end region

    def tree(self, place: str, visited: frozenset[str], budget: int) -> str | None:
        """SubTree ID of a state, None for the goal (nothing left to do), _DEAD for none."""
        if place == self.goal:
            return None
        key = (place, visited, budget)
        if key in self.memo:
            return self.memo[key]
        options = []
        for i in self.out.get(place, ()):
            c = self.cs[i]
            if c.dst in visited or c.cost + self.h[c.dst] > budget:
                continue
            child = self.tree(c.dst, visited | {c.dst}, budget - c.cost)
            if child != _DEAD:  # a way on that leads to the goal within the budget
                options.append((c.cost + self.h[c.dst], i, child))
        if not options:
            self.memo[key] = _DEAD
            return _DEAD
        options.sort(key=lambda o: (o[0], o[1]))
        sig = tuple((i, child) for _, i, child in options)
        if (place, sig) not in self.trees:
            n = sum(p == place for p in self.place.values())
            tid = f"At_{place}" + (f"_{n + 1}" if n else "")
            self.trees[(place, sig)] = tid
            self.body[tid] = list(sig)
            self.place[tid] = place
        self.memo[key] = self.trees[(place, sig)]
        return self.memo[key]


def to_btcpp_xml(
    plan: Any,
    *,
    scenario: Any = None,
    tree_id: str = "Mission",
    max_sequences: int = MAX_SEQUENCES,
) -> str:
    """The plan (and, with a scenario, its UAV surveys) as BehaviorTree.CPP v4 XML."""
    from filterplan.corridors.model import CorridorPlan

    if not isinstance(plan, CorridorPlan):
        raise InputError(f"plan must be a CorridorPlan, got {type(plan).__name__}")
    if not plan.corridors or plan.num_sequences == 0:
        raise InputError("the plan has no corridor sequence: nothing for a behavior tree to run")
    if plan.num_sequences > max_sequences:
        raise InputError(
            f"the plan has {plan.num_sequences} near-optimal sequences, over max_sequences="
            f"{max_sequences}: BehaviorTree.CPP instantiates one branch per sequence; plan with "
            "a smaller margin or raise the limit"
        )
    states = _States(plan)
    start = plan.start_region
    root_tree = states.tree(start, frozenset([start]), plan.sequence_bound_units)
    root = ET.Element("root", BTCPP_format="4", main_tree_to_execute=tree_id)
    main = ET.SubElement(root, "BehaviorTree", ID=tree_id)
    # the start is not the goal (the plan has corridors) and a sequence leaves it
    assert root_tree is not None and root_tree != _DEAD
    rover = ET.Element("SubTree", ID=root_tree, name="rover")
    surveys = _survey_branches(plan, scenario) if scenario is not None else []
    if surveys:
        par = ET.SubElement(
            main,
            "Parallel",
            name="rover and uavs",
            success_count="1",
            failure_count=str(len(surveys) + 1),
        )
        for uav, regions in surveys:
            ff = ET.SubElement(par, "ForceFailure", name=f"{uav} done")
            seq = ET.SubElement(ff, "Sequence", name=f"{uav} surveys")
            for r in regions:
                ET.SubElement(seq, survey_id(uav, r), name=f"{uav} surveys {r}")
        par.append(rover)
    else:
        main.append(rover)
    used: list[str] = []
    for tid, options in states.body.items():
        bt = ET.SubElement(root, "BehaviorTree", ID=tid)
        fb = ET.SubElement(bt, "Fallback", name=f"at {states.place[tid]}")
        for i, child in options:
            c = states.cs[i]
            label = f"{c.corridor}: {c.src} -> {c.dst}"
            cross = ET.Element(cross_id(c.corridor, c.direction), name=label)
            used.append(cross.tag)
            if child is None:
                fb.append(cross)
                continue
            seq = ET.SubElement(fb, "Sequence", name=f"via {c.corridor}")
            seq.append(cross)
            alt = ET.SubElement(seq, "Fallback", name=f"after {c.corridor}")
            ET.SubElement(alt, "SubTree", ID=child, name=f"from {c.dst}")
            ff = ET.SubElement(alt, "ForceFailure", name=f"dead end after {c.corridor}")
            back = return_id(c.corridor, c.direction)
            ET.SubElement(ff, back, name=f"back over {c.corridor} to {c.src}")
            used.append(back)
    used += [survey_id(u, r) for u, regions in surveys for r in regions]
    model = ET.SubElement(root, "TreeNodesModel")
    for node_id in sorted(set(used)):
        ET.SubElement(model, "Action", ID=node_id)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _survey_branches(plan: Any, scenario: Any) -> list[tuple[str, list[str]]]:
    """(uav, regions in flight order) per UAV: the regions that cut a corridor of the plan,
    each given to the UAV that can reach it first, nearest first."""
    from filterplan.missions.scenario import uncertain_corridors

    cut = uncertain_corridors(scenario, plan)
    regions = [r for r, corridors in cut.items() if corridors]
    uavs = list(scenario.uavs)
    if not uavs or not regions:
        return []
    pos = {u: scenario.start_world(u) for u in uavs}
    free_at = dict.fromkeys(uavs, 0.0)
    plan_of: dict[str, list[str]] = {u: [] for u in uavs}
    left = list(regions)
    while left:
        best = None
        for u in uavs:
            speed = scenario.robots[u].speed
            for r in left:
                cx, cy = scenario.region_world_centre(r)
                t = free_at[u] + math.hypot(cx - pos[u][0], cy - pos[u][1]) / speed
                if best is None or (t, u, r) < best:
                    best = (t, u, r)
        t, u, r = best
        free_at[u] = t + scenario.robots[u].survey_time
        pos[u] = scenario.region_world_centre(r)
        plan_of[u].append(r)
        left.remove(r)
    return [(u, rs) for u, rs in plan_of.items() if rs]

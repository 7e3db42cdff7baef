"""Exports of the plan graph: GraphViz DOT (like figure 5) and BehaviorTree.CPP v4 XML.

In the behavior tree a choice is a ``Fallback`` over its outcomes, cheapest first; each outcome
is a ``Sequence`` of ``Action ID="CorridorExec"`` nodes (corridor, direction, from, to, cost as
attributes) and of the choices after it. Shared suffixes of the plan graph are copied, as a
tree needs. :func:`behavior_tree_from_xml` reads the node types emitted here back into a
py_trees tree (py_trees is optional: ``pip install filterplan[bt]``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from typing import Any

from filterplan.errors import InputError
from filterplan.manager.build import REACH_GOAL
from filterplan.manager.model import INFLUENCES, PlanGraph

__all__ = [
    "to_dot",
    "to_behavior_tree_xml",
    "behavior_tree_from_xml",
    "BT_ACTION_ID",
    "BT_RETURN_ID",
]

BT_ACTION_ID = "CorridorExec"
BT_RETURN_ID = "RoverReturn"

_STATUS_COLOUR = {
    "pending": "black",
    "running": "blue",
    "success": "darkgreen",
    "failed": "red",
}


def _q(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(pg: PlanGraph, *, hierarchy: bool = False, failed_events: bool = False) -> str:
    """The plan graph as GraphViz DOT: tasks are boxes holding their events, choices crossed
    circles, precedence plain arrows, signals bold, influences dashed from the choice to the
    task that informs it ("influenced by", as in figure 5)."""
    out = [
        "digraph plan {",
        "  rankdir=LR; compound=true; newrank=true;",
        '  node [fontsize=9, fontname="Helvetica"]; edge [fontsize=8, fontname="Helvetica"];',
    ]
    g = pg.g
    by_robot: dict[str, list[str]] = {}
    for t in pg.tasks():
        if g.nodes[t]["action"] in (REACH_GOAL, "UAV::Surveys"):
            continue
        by_robot.setdefault(str(g.nodes[t].get("robot") or "-"), []).append(t)
    shown: set[str] = set()
    for robot, tasks in sorted(by_robot.items()):
        out.append(f"  subgraph {_q('cluster_robot_' + robot)} {{")
        out.append(f"    label={_q(robot)}; style=dotted; fontsize=11;")
        for t in tasks:
            d = g.nodes[t]
            colour = _STATUS_COLOUR.get(d["status"], "black")
            out.append(f"    subgraph {_q('cluster_' + t)} {{")
            out.append(
                f"      label={_q(d.get('label', t))}; style=rounded; color={colour}; "
                f"fontcolor={colour};"
            )
            roles = ["start", "success"] + (["failed"] if failed_events else [])
            if d["status"] == "failed" and "failed" not in roles:
                roles.append("failed")
            for role in roles:
                e = pg.event_of(t, role)
                fill = "grey80" if g.nodes[e]["status"] == "emitted" else "white"
                out.append(
                    f"      {_q(e)} [shape=circle, width=0.3, fixedsize=true, style=filled, "
                    f'fillcolor={fill}, label="", xlabel={_q(role)}];'
                )
                shown.add(e)
            out.append("    }")
        out.append("  }")
    for e in pg.events():
        d = g.nodes[e]
        if d["task"] is not None and e not in shown:
            if g.nodes[d["task"]]["action"] in (REACH_GOAL, "UAV::Surveys"):
                out.append(
                    f'  {_q(e)} [shape=doublecircle, width=0.25, label="", '
                    f"xlabel={_q(d['task'] + '.' + d['role'])}];"
                )
                shown.add(e)
            continue
        if d["task"] is None:
            if d["choice"]:
                out.append(
                    f'  {_q(e)} [shape=circle, width=0.35, fixedsize=true, label="⊗", '
                    f"fontsize=16, xlabel={_q(d.get('label', e))}];"
                )
            else:
                out.append(f"  {_q(e)} [shape=point, width=0.12, xlabel={_q(d.get('label', e))}];")
            shown.add(e)
    for u, v, d in g.edges(data=True):
        rel = d["relation"]
        if rel in ("precedence", "signal"):
            if u not in shown or v not in shown:
                continue
            style = "bold" if rel == "signal" else "solid"
            out.append(f"  {_q(u)} -> {_q(v)} [style={style}];")
        elif rel in INFLUENCES:
            target = pg.event_of(u, "start")
            out.append(
                f"  {_q(v)} -> {_q(target)} [style=dashed, color=darkorange, "
                f"lhead={_q('cluster_' + u)}, label={_q(rel + ' ' + _short(pg, d['option']))}];"
            )
        elif rel == "hierarchy" and hierarchy:
            su, sv = pg.event_of(u, "start"), pg.event_of(v, "start")
            if su in shown and sv in shown:
                out.append(f"  {_q(su)} -> {_q(sv)} [style=dotted, color=grey50, arrowhead=none];")
    out.append("}")
    return "\n".join(out) + "\n"


def _short(pg: PlanGraph, option: str) -> str:
    t = pg.task_of(option)
    if t is None:
        return option
    d = pg.node(t)
    if "corridor" in d:
        return ("-" if d.get("direction", 1) < 0 else "") + d["corridor"]
    return t


# -- BehaviorTree.CPP v4 ----------------------------------------------------------------------
def to_behavior_tree_xml(
    pg: PlanGraph, *, start: str | None = None, tree_id: str = "RoverMission"
) -> str:
    """The rover's remaining plan (from ``start``, default its mission start) as a
    BehaviorTree.CPP v4 XML document."""
    if start is None:
        start = pg.event_of(REACH_GOAL, "start")
    if start not in pg.g:
        raise InputError(f"no event {start!r} in the plan")
    names: dict[str, int] = {}

    def unique(base: str) -> str:
        n = names.get(base, 0) + 1
        names[base] = n
        return base if n == 1 else f"{base}#{n}"

    def cheapest(event: str) -> float:
        return min(
            (sum(pg.node(t).get("cost", 0.0) for t in ch) for ch in pg.iter_paths(event)),
            default=0.0,
        )

    def steps(event: str) -> list[ET.Element]:
        """What follows ``event``, as a list of sibling nodes of a Sequence."""
        nxt = pg.next_events(event)
        if not nxt:
            return []
        if len(nxt) != 1:
            raise InputError(f"the flow forks after {event!r}: cannot export a single tree")
        s = nxt[0]
        d = pg.node(s)
        if d["task"] is not None and d["role"] != "start":
            return []  # the end of the mission
        if d["task"] is None and d["choice"]:
            fb = ET.Element("Fallback", name=unique(s))
            opts = sorted(pg.options(s), key=lambda o: (cheapest_from(o), o))
            for o in opts:
                seq = ET.SubElement(fb, "Sequence", name=unique(f"{s}/{_short(pg, o)}"))
                seq.extend(from_start(o))
            return [fb]
        if d["task"] is None:
            return steps(s)
        return from_start(s)

    def cheapest_from(start_event: str) -> float:
        t = pg.task_of(start_event)
        assert t is not None  # an option starts with a task's start event
        return float(pg.node(t).get("cost", 0.0)) + cheapest(pg.event_of(t, "success"))

    def from_start(start_event: str) -> list[ET.Element]:
        t = pg.task_of(start_event)
        assert t is not None  # called on the start event of a task
        d = pg.node(t)
        if d["action"] == "Corr::Exec":
            # one attribute dict ("from" is a keyword), in the order they are written
            a = ET.Element(
                "Action",
                {
                    "ID": BT_ACTION_ID,
                    "name": unique(t),
                    "corridor": str(d["corridor"]),
                    "direction": "forward" if d["direction"] > 0 else "backward",
                    "from": str(d["place_from"]),
                    "to": str(d["place_to"]),
                    "cost": f"{float(d['cost']):.3f}",
                },
            )
        elif d["action"] == "Rover::Return":
            a = ET.Element("Action", ID=BT_RETURN_ID, name=unique(t), to=str(d["place_to"]))
        else:
            raise InputError(f"cannot export task {t!r} ({d['action']}) to a behavior tree")
        return [a, *steps(pg.event_of(t, "success"))]

    root = ET.Element("root", BTCPP_format="4", main_tree_to_execute=tree_id)
    bt = ET.SubElement(root, "BehaviorTree", ID=tree_id)
    top = ET.SubElement(bt, "Sequence", name=unique("mission"))
    top.extend(steps(start))
    model = ET.SubElement(root, "TreeNodesModel")
    act = ET.SubElement(model, "Action", ID=BT_ACTION_ID)
    for port, doc in (
        ("corridor", "corridor id"),
        ("direction", "forward (entry to exit) or backward"),
        ("from", "end region left"),
        ("to", "end region reached"),
        ("cost", "expected crossing time, seconds"),
    ):
        ET.SubElement(act, "input_port", name=port).text = doc
    ret = ET.SubElement(model, "Action", ID=BT_RETURN_ID)
    ET.SubElement(ret, "input_port", name="to").text = "end region to return to"
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=False) + "\n"


def behavior_tree_from_xml(text: str, make_action: Callable[[dict[str, str]], Any]) -> Any:
    """Build a py_trees tree from XML written by :func:`to_behavior_tree_xml`.

    Handles root / BehaviorTree / Sequence / Fallback / Action; ``make_action`` turns an
    Action's attributes into a py_trees behaviour. Sequences and Fallbacks keep memory
    (a running child is resumed), as BehaviorTree.CPP's do.
    """
    import py_trees

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"behavior tree XML: {exc}") from None
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        raise InputError('behavior tree XML: expected <root BTCPP_format="4">')
    main = root.get("main_tree_to_execute")
    trees = {bt.get("ID"): bt for bt in root.findall("BehaviorTree")}
    if main is None and len(trees) == 1:
        main = next(iter(trees))
    if main not in trees:
        raise InputError(f"behavior tree XML: no BehaviorTree with ID {main!r}")

    def build(el: ET.Element) -> Any:
        name = el.get("name") or el.tag
        if el.tag == "Sequence":
            return py_trees.composites.Sequence(name, memory=True, children=[build(c) for c in el])
        if el.tag == "Fallback":
            return py_trees.composites.Selector(name, memory=True, children=[build(c) for c in el])
        if el.tag == "Action":
            return make_action(dict(el.attrib))
        raise InputError(f"behavior tree XML: unsupported node <{el.tag}>")

    body = list(trees[main])
    if len(body) != 1:
        raise InputError(f"behavior tree XML: BehaviorTree {main!r} must have one root node")
    return build(body[0])

"""The plan manager's plan: events (time points) and tasks (processes) in one networkx graph.

Every node has ``node`` = ``"event"`` or ``"task"``; every edge has ``relation`` (one of
:data:`RELATIONS`) and is keyed by it, so two nodes can be joined by several relations.

- Event relations: ``precedence`` (the target cannot be emitted before the source) and
  ``signal`` (emitting the source commands the target: a task's start).
- Task relations: ``hierarchy`` (parent -> subtask) and ``depends_on`` (the source needs the
  target's success; a failure of the target is the source's failure unless repaired).
- Influence relations, task -> choice event, TAEMS-like: ``enables``, ``disables``,
  ``facilitates``, ``hinders`` (edge attribute ``option``: the outcome they act on). Their
  semantics are in ``docs/plan_manager.md``.

A *choice* is an event whose precedence successors are its outcomes: once it is reached exactly
one of them is taken; resolving it removes the choice node and prunes the outcomes not taken.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import networkx as nx

from filterplan.errors import FilterplanError

__all__ = [
    "PlanGraph",
    "PlanInvariantError",
    "ResolvedChoice",
    "EVENT_RELATIONS",
    "TASK_RELATIONS",
    "INFLUENCES",
    "RELATIONS",
    "FLOW",
]

EVENT_RELATIONS = ("precedence", "signal")
TASK_RELATIONS = ("hierarchy", "depends_on")
INFLUENCES = ("enables", "disables", "facilitates", "hinders")
RELATIONS = EVENT_RELATIONS + TASK_RELATIONS + INFLUENCES
#: the relations that order events in time (the execution flow)
FLOW = EVENT_RELATIONS

TASK_EVENTS = ("start", "success", "failed")


class PlanInvariantError(FilterplanError):
    """The plan broke one of its invariants (a bug, never bad input)."""

    exit_code = 3


@dataclass
class ResolvedChoice:
    """What became of a choice: the outcome kept, the ones dropped and why."""

    choice: str
    time: float
    chosen: str
    dropped: list[str]
    predecessors: list[str]
    reason: str
    attrs: dict[str, Any] = field(default_factory=dict)


class PlanGraph:
    """Events, tasks and their relations; choices resolved late, pruning as the plan runs."""

    def __init__(self) -> None:
        self.g = nx.MultiDiGraph()
        self.resolved: list[ResolvedChoice] = []
        #: every node id ever used: a pruned task's id is never given to a new one
        self._used: set[str] = set()

    # -- construction -------------------------------------------------------------------------
    def add_event(self, eid: str, *, choice: bool = False, **attrs: Any) -> str:
        """A free event (a milestone, or a choice when ``choice``); returns its id."""
        if eid in self.g:
            raise PlanInvariantError(f"node {eid!r} already exists")
        attrs.setdefault("label", eid)
        self._used.add(eid)
        self.g.add_node(
            eid, node="event", choice=choice, task=None, role=None, status="pending", **attrs
        )
        return eid

    def add_task(self, tid: str, action: str, *, robot: str | None = None, **attrs: Any) -> str:
        """A task with its start, success and failed events (start precedes both ends)."""
        if tid in self.g:
            raise PlanInvariantError(f"node {tid!r} already exists")
        attrs.setdefault("label", action)
        self._used.add(tid)
        self.g.add_node(tid, node="task", action=action, robot=robot, status="pending", **attrs)
        for role in TASK_EVENTS:
            self.g.add_node(
                self.event_of(tid, role),
                node="event",
                choice=False,
                task=tid,
                role=role,
                status="pending",
                label=role,
            )
        self.relate(self.event_of(tid, "start"), self.event_of(tid, "success"), "precedence")
        self.relate(self.event_of(tid, "start"), self.event_of(tid, "failed"), "precedence")
        return tid

    def unique_id(self, base: str) -> str:
        """``base`` if never used, else ``base#2``, ``base#3``... (tasks rebuilt by a repair)."""
        if base not in self._used:
            return base
        n = 2
        while f"{base}#{n}" in self._used:
            n += 1
        return f"{base}#{n}"

    @staticmethod
    def event_of(task: str, role: str) -> str:
        """Id of a task's ``start``, ``success`` or ``failed`` event."""
        return f"{task}.{role}"

    def relate(self, u: str, v: str, relation: str, **attrs: Any) -> None:
        """Add a relation u -> v (idempotent for the same relation and option)."""
        if relation not in RELATIONS:
            raise PlanInvariantError(f"unknown relation {relation!r}")
        for n in (u, v):
            if n not in self.g:
                raise PlanInvariantError(f"relation {relation} on a missing node {n!r}")
        key = relation if "option" not in attrs else f"{relation}:{attrs['option']}"
        self.g.add_edge(u, v, key=key, relation=relation, **attrs)

    # -- queries ------------------------------------------------------------------------------
    def node(self, n: str) -> dict[str, Any]:
        """The attributes of node ``n``."""
        return self.g.nodes[n]

    def is_task(self, n: str) -> bool:
        """Whether ``n`` is a task of the plan."""
        return n in self.g and self.g.nodes[n]["node"] == "task"

    def is_choice(self, n: str) -> bool:
        """Whether ``n`` is an open choice."""
        return n in self.g and self.g.nodes[n]["node"] == "event" and self.g.nodes[n]["choice"]

    def tasks(self, **match: Any) -> list[str]:
        """Task ids whose attributes equal every ``match`` value."""
        return [
            n
            for n, d in self.g.nodes(data=True)
            if d["node"] == "task" and all(d.get(k) == v for k, v in match.items())
        ]

    def events(self) -> list[str]:
        """Every event id."""
        return [n for n, d in self.g.nodes(data=True) if d["node"] == "event"]

    def choices(self) -> list[str]:
        """The choices still open."""
        return [n for n, d in self.g.nodes(data=True) if d["node"] == "event" and d["choice"]]

    def related(self, n: str, relation: str | Iterable[str], *, reverse: bool = False) -> list[str]:
        """Targets (or sources with ``reverse``) of ``n`` through the given relation(s)."""
        rels = {relation} if isinstance(relation, str) else set(relation)
        edges = self.g.in_edges(n, data=True) if reverse else self.g.out_edges(n, data=True)
        out: list[str] = []
        for u, v, d in edges:
            if d["relation"] in rels:
                other = u if reverse else v
                if other not in out:
                    out.append(other)
        return out

    def successors(self, event: str) -> list[str]:
        """Flow successors of an event, in insertion order."""
        return self.related(event, FLOW)

    def next_events(self, event: str) -> list[str]:
        """Where the flow goes after ``event``: its flow successors except the ends of its own
        task that it merely precedes (a start precedes its task's success and failure)."""
        task = self.g.nodes[event]["task"]
        out: list[str] = []
        for _, v, d in self.g.out_edges(event, data=True):
            if d["relation"] not in FLOW or v in out:
                continue
            if (
                d["relation"] == "precedence"
                and task is not None
                and self.g.nodes[v]["task"] == task
                and not self.g.has_edge(event, v, key="signal")
            ):
                continue
            out.append(v)
        return out

    def options(self, choice: str) -> list[str]:
        """Outcomes of a choice: the events its branches begin with."""
        return self.related(choice, "precedence")

    def task_of(self, event: str) -> str | None:
        """The task an event belongs to (None for a free event)."""
        return self.g.nodes[event]["task"]

    def flow_graph(self) -> nx.DiGraph:
        """Events joined by precedence and signal (the execution flow)."""
        h = nx.DiGraph()
        h.add_nodes_from(self.events())
        for u, v, d in self.g.edges(data=True):
            if d["relation"] in FLOW:
                h.add_edge(u, v)
        return h

    def relation_graph(self, relations: Iterable[str]) -> nx.DiGraph:
        """The nodes joined by the given relations, as a plain DiGraph."""
        rels = set(relations)
        h = nx.DiGraph()
        for u, v, d in self.g.edges(data=True):
            if d["relation"] in rels:
                h.add_edge(u, v)
        return h

    def influences(self, choice: str) -> list[tuple[str, str, str]]:
        """(task, kind, option) of every influence relation acting on a choice."""
        return [
            (u, d["relation"], d["option"])
            for u, _, d in self.g.in_edges(choice, data=True)
            if d["relation"] in INFLUENCES
        ]

    def iter_paths(self, event: str, *, robot: str | None = None) -> Iterator[list[str]]:
        """Every chain of tasks the flow can still run from ``event`` (each ends at a sink)."""
        memo: dict[str, list[list[str]]] = {}

        def rec(e: str) -> list[list[str]]:
            if e in memo:
                return memo[e]
            res: list[list[str]] = []
            succ = self.next_events(e)
            for s in succ:
                d = self.g.nodes[s]
                if d["task"] is not None and d["role"] == "start":
                    t = d["task"]
                    if robot is not None and self.g.nodes[t].get("robot") != robot:
                        continue
                    for tail in rec(self.event_of(t, "success")):
                        res.append([t, *tail])
                elif d["task"] is None:
                    res.extend(rec(s) or [[]])
                else:  # the end of another task (the parent's success): the chain ends here
                    res.append([])
            if not succ:
                res.append([])
            memo[e] = res
            return res

        yield from rec(event)

    # -- changes ------------------------------------------------------------------------------
    def emit(self, event: str, time: float) -> None:
        """Mark an event emitted at ``time`` (a task event also moves the task's status)."""
        d = self.g.nodes[event]
        if d["status"] == "emitted":
            raise PlanInvariantError(f"event {event!r} emitted twice")
        d["status"] = "emitted"
        d["time"] = float(time)
        t = d["task"]
        if t is not None:
            td = self.g.nodes[t]
            if d["role"] == "start":
                td["status"] = "running"
                td["started"] = float(time)
            else:
                td["status"] = "success" if d["role"] == "success" else "failed"
                td["ended"] = float(time)

    def resolve_choice(
        self, choice: str, option: str, time: float, reason: str, **attrs: Any
    ) -> ResolvedChoice:
        """Take one outcome of a choice: the choice is removed, its predecessors now precede
        the chosen outcome directly, and whatever only the dropped outcomes led to is pruned."""
        if not self.is_choice(choice):
            raise PlanInvariantError(f"{choice!r} is not an open choice")
        opts = self.options(choice)
        if option not in opts:
            raise PlanInvariantError(f"{option!r} is not an outcome of {choice!r}")
        preds = self.related(choice, FLOW, reverse=True)
        self.g.remove_node(choice)
        for p in preds:
            self.relate(p, option, "signal")
        rec = ResolvedChoice(
            choice=choice,
            time=float(time),
            chosen=option,
            dropped=[o for o in opts if o != option],
            predecessors=preds,
            reason=reason,
            attrs=dict(attrs),
        )
        self.resolved.append(rec)
        self.prune()
        return rec

    def drop_option(self, choice: str, option: str) -> None:
        """Remove one outcome from a choice (an influence disabled it); prunes what it led to."""
        if option not in self.options(choice):
            raise PlanInvariantError(f"{option!r} is not an outcome of {choice!r}")
        if len(self.options(choice)) < 2:
            raise PlanInvariantError(f"cannot drop the last outcome of {choice!r}")
        self.g.remove_edge(choice, option, key="precedence")
        self.prune()

    def remove_pending(self, robot: str) -> None:
        """Remove every pending task of ``robot`` and the choices only they could follow."""
        for t in self.tasks(robot=robot, status="pending"):
            self._remove_task(t)
        self.prune()

    def _remove_task(self, t: str) -> None:
        self.g.remove_nodes_from([t, *(self.event_of(t, r) for r in TASK_EVENTS)])

    def prune(self) -> None:
        """Garbage-collect: pending tasks and free events the flow can no longer reach.

        Roots are the emitted events and the mission's root event; a pending task whose start
        no root reaches, or a pending choice or milestone no root reaches, can never run and is
        removed.
        """
        while True:
            flow = self.flow_graph()
            # the unemitted end of a task that already ended can never happen: it leads nowhere
            flow.remove_nodes_from(
                [
                    e
                    for e in list(flow)
                    if self.g.nodes[e]["status"] == "pending"
                    and self.g.nodes[e]["task"] is not None
                    and self.g.nodes[self.g.nodes[e]["task"]]["status"] in ("success", "failed")
                ]
            )
            roots = [
                n
                for n in flow
                if self.g.nodes[n]["status"] == "emitted" or self.g.nodes[n].get("root", False)
            ]
            alive: set[str] = set(roots)
            for r in roots:
                alive |= nx.descendants(flow, r)
            dead_tasks = [
                t
                for t in self.tasks(status="pending")
                if self.event_of(t, "start") not in alive and not self.node(t).get("root", False)
            ]
            dead_events = [
                e
                for e in self.events()
                if self.task_of(e) is None
                and e not in alive
                and self.node(e)["status"] == "pending"
                and not self.node(e).get("root", False)
            ]
            if not dead_tasks and not dead_events:
                return
            for t in dead_tasks:
                self._remove_task(t)
            self.g.remove_nodes_from(dead_events)

    # -- invariants ---------------------------------------------------------------------------
    def check(self) -> None:
        """Raise PlanInvariantError unless: acyclic, every resolved choice kept exactly one
        outcome, no dangling event, every open choice has an outcome."""
        if not nx.is_directed_acyclic_graph(self.g):
            cycle = nx.find_cycle(self.g)
            raise PlanInvariantError(f"plan graph has a cycle: {cycle[:4]}")
        for rel_set, name in ((FLOW, "flow"), (("hierarchy",), "hierarchy")):
            h = self.relation_graph(rel_set)
            if not nx.is_directed_acyclic_graph(h):
                raise PlanInvariantError(f"the {name} relation has a cycle")
        for n, d in self.g.nodes(data=True):
            if d["node"] != "event":
                continue
            t = d["task"]
            if t is not None:
                if t not in self.g or self.g.nodes[t]["node"] != "task":
                    raise PlanInvariantError(f"event {n!r} belongs to a missing task {t!r}")
                continue
            has_in = any(dd["relation"] in FLOW for _, _, dd in self.g.in_edges(n, data=True))
            has_out = any(dd["relation"] in FLOW for _, _, dd in self.g.out_edges(n, data=True))
            if not (has_in or has_out) and not d.get("root", False):
                raise PlanInvariantError(f"event {n!r} is dangling: no flow relation")
            if d["choice"] and not self.options(n):
                raise PlanInvariantError(f"choice {n!r} has no outcome left")
        for u, v, d in self.g.edges(data=True):
            if d["relation"] in INFLUENCES:
                if not self.is_task(u) or not self.is_choice(v):
                    raise PlanInvariantError(f"influence {d['relation']} {u}->{v} not task->choice")
                if d["option"] not in self.options(v):
                    raise PlanInvariantError(
                        f"influence {d['relation']} on {v!r} names a missing outcome "
                        f"{d['option']!r}"
                    )
        for rec in self.resolved:
            if rec.choice in self.g:
                raise PlanInvariantError(f"resolved choice {rec.choice!r} is still in the plan")
            alive_preds = [p for p in rec.predecessors if p in self.g]
            for p in alive_preds:
                kept = [o for o in self.successors(p) if o == rec.chosen or o in rec.dropped]
                if kept and kept != [rec.chosen]:
                    raise PlanInvariantError(
                        f"choice {rec.choice!r} kept {len(kept)} outcomes after {p!r}: {kept}"
                    )
            for o in rec.dropped:
                if o in self.g and self.g.nodes[o]["status"] == "emitted":
                    raise PlanInvariantError(
                        f"outcome {o!r} dropped by {rec.choice!r} was executed anyway"
                    )

    # -- views --------------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Counts of tasks by action and status, open choices and relations."""
        rel: dict[str, int] = {}
        for _, _, d in self.g.edges(data=True):
            rel[d["relation"]] = rel.get(d["relation"], 0) + 1
        by_action: dict[str, int] = {}
        for t in self.tasks():
            a = self.node(t)["action"]
            by_action[a] = by_action.get(a, 0) + 1
        return {
            "tasks": by_action,
            "events": len(self.events()),
            "choices": len(self.choices()),
            "resolved": len(self.resolved),
            "relations": rel,
        }

    def copy(self) -> PlanGraph:
        """An independent copy (graph, resolved choices, used ids)."""
        other = PlanGraph()
        other.g = self.g.copy()
        other.resolved = list(self.resolved)
        other._used = set(self._used)
        return other

"""The task planner as a filter (paper, section 4.1): all near-optimal task plans as a choice tree.

An optimal planner gives the optimum, a top-k planner (SymK, simple plans in non-decreasing
cost) every plan of a classical problem costing at most ``(1 + cost_bound_ratio)`` times it;
the plans are merged into a tree whose shared prefixes are stored once. A node is an action; a
node with several children is a *choice node*, left open to the plan manager; every complete
plan ends at a node that records it (a leaf, unless the plan is a prefix of another one).
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from filterplan.errors import InputError

__all__ = ["ChoiceNode", "TreePlan", "ChoiceTree", "build_choice_tree", "task_alternatives"]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ChoiceNode(_Model):
    """An action in the tree (the root, id 0, stands for the initial state and has none)."""

    id: int
    action: str | None = Field(description="PDDL action, e.g. '(cross rover c3 rstart r2)'")
    parent: int | None
    children: list[int]
    depth: int = Field(description="number of actions from the root, this one included")
    plans: list[int] = Field(description="indices of the plans through this node")
    plan: int | None = Field(default=None, description="index of the plan ending here")

    @property
    def is_choice(self) -> bool:
        return len(self.children) > 1


class TreePlan(_Model):
    """One complete plan of the tree."""

    actions: list[str]
    cost: float = Field(description="action costs (plan units for corridor problems)")
    corridors: list[str] | None = Field(default=None, description="corridor problems: ids")
    leaf: int = Field(description="node where the plan ends")


class ChoiceTree(_Model):
    """Near-optimal task plans with shared prefixes merged."""

    engine: str
    optimal_cost: float
    cost_bound: float = Field(description="plans cost at most this (inclusive)")
    cost_bound_ratio: float
    complete: bool = Field(description="every plan within the bound is in the tree")
    nodes: list[ChoiceNode]
    plans: list[TreePlan] = Field(description="in non-decreasing cost")

    @property
    def root(self) -> ChoiceNode:
        return self.nodes[0]

    def choices(self) -> list[ChoiceNode]:
        """The choice nodes: where plans diverge (the root included when it branches)."""
        return [n for n in self.nodes if n.is_choice]

    def leaves(self) -> list[ChoiceNode]:
        return [n for n in self.nodes if not n.children]

    def path(self, node: int) -> list[str]:
        """The actions from the root down to ``node``."""
        out = []
        n = self.nodes[node]
        while n.parent is not None:
            out.append(n.action or "")
            n = self.nodes[n.parent]
        return out[::-1]

    def to_dot(self) -> str:
        """GraphViz text of the tree: choice nodes as diamonds, leaves with their costs."""
        lines = ["digraph choices {", '  rankdir="LR";', '  n0 [label="start", shape=circle];']
        for n in self.nodes[1:]:
            label = (n.action or "").replace('"', "'")
            if n.plan is not None:
                label += f"\\ncost {self.plans[n.plan].cost:g}"
            shape = "diamond" if n.is_choice else ("box" if n.children else "doubleoctagon")
            lines.append(f'  n{n.id} [label="{label}", shape={shape}];')
        for n in self.nodes[1:]:
            lines.append(f"  n{n.parent} -> n{n.id};")
        lines.append("}")
        return "\n".join(lines) + "\n"


def build_choice_tree(
    plans: list[tuple[list[str], float, list[str] | None]],
    *,
    engine: str = "",
    cost_bound: float = math.inf,
    cost_bound_ratio: float = 0.0,
    complete: bool = True,
) -> ChoiceTree:
    """Merge plans (actions, cost, corridor ids or None) into a tree; shared prefixes once."""
    if not plans:
        raise InputError("a choice tree needs at least one plan")
    order = sorted(range(len(plans)), key=lambda i: plans[i][1])
    children: list[dict[str, int]] = [{}]
    actions: list[str | None] = [None]
    parents: list[int | None] = [None]
    through: list[list[int]] = [[]]
    ends: dict[int, int] = {}
    out_plans = []
    for k, i in enumerate(order):
        acts, cost, corridors = plans[i]
        node = 0
        through[0].append(k)
        for a in acts:
            nxt = children[node].get(a)
            if nxt is None:
                nxt = len(actions)
                children[node][a] = nxt
                children.append({})
                actions.append(a)
                parents.append(node)
                through.append([])
            node = nxt
            through[node].append(k)
        if node in ends:
            continue  # the same plan twice (a planner may repeat one): keep the first
        ends[node] = k
        out_plans.append(TreePlan(actions=list(acts), cost=cost, corridors=corridors, leaf=node))
    depth = [0] * len(actions)
    for n in range(1, len(actions)):
        p = parents[n]
        assert p is not None
        depth[n] = depth[p] + 1
    nodes = [
        ChoiceNode(
            id=n,
            action=actions[n],
            parent=parents[n],
            children=list(children[n].values()),
            depth=depth[n],
            plans=through[n],
            plan=ends.get(n),
        )
        for n in range(len(actions))
    ]
    # plan indices refer to out_plans; duplicates were skipped so renumber
    index = {ends[n]: j for j, n in enumerate(sorted(ends, key=lambda n: ends[n]))}
    nodes = [
        n.model_copy(
            update={
                "plans": sorted({index[k] for k in n.plans if k in index}),
                "plan": None if n.plan is None else index[n.plan],
            }
        )
        for n in nodes
    ]
    return ChoiceTree(
        engine=engine,
        optimal_cost=min(p.cost for p in out_plans),
        cost_bound=cost_bound,
        cost_bound_ratio=cost_bound_ratio,
        complete=complete,
        nodes=nodes,
        plans=out_plans,
    )


def task_alternatives(
    problem: Any,
    *,
    cost_bound_ratio: float = 0.1,
    max_plans: int = 100,
    timeout: float | None = None,
    optimum_planner: str = "fast-downward-opt",
) -> ChoiceTree:
    """Every task plan of a classical problem within ``(1 + ratio) x`` the optimum, as a tree.

    ``problem``: a unified-planning Problem with action costs or a ``filterplan.symbolic``
    ExportedProblem. The optimum comes from ``optimum_planner``, the plans within the bound
    from SymK (loopless top-k); ``timeout`` (seconds) applies to each planner call.
    """
    from filterplan.symbolic import solve, top_k

    if isinstance(cost_bound_ratio, bool) or not (
        isinstance(cost_bound_ratio, int | float) and math.isfinite(cost_bound_ratio)
    ):
        raise InputError(f"cost_bound_ratio must be a number >= 0, got {cost_bound_ratio!r}")
    if cost_bound_ratio < 0:
        raise InputError(f"cost_bound_ratio must be >= 0, got {cost_bound_ratio!r}")
    if isinstance(max_plans, bool) or not isinstance(max_plans, int) or max_plans < 1:
        raise InputError(f"max_plans must be a positive integer, got {max_plans!r}")
    _quiet()
    # an optimal planner first: SymK's own first plan can take minutes where Fast Downward's
    # A* takes a second (measured on the DFKI corridor problem)
    first = solve(problem, optimum_planner, timeout=timeout).check()
    if first.cost is None:
        raise InputError(f"planner '{optimum_planner}' reports no plan cost: no action costs?")
    best = first.cost
    # costs are integers (plan units): the bound is the largest integer cost admitted
    bound = int(math.floor(best * (1.0 + cost_bound_ratio) + 1e-9))
    # one more than asked for tells whether the bound was exhausted
    res = top_k(problem, max_plans + 1, loopless=True, cost_bound=bound, timeout=timeout)
    found = [(list(p.plan), float(p.cost), p.corridors) for p in res.plans if p.cost is not None]
    complete = len(found) <= max_plans and res.status.startswith(("solved", "unsolvable"))
    if not any(cost == best for _, cost, _ in found):
        found.insert(0, (list(first.plan), float(best), first.corridors))
    return build_choice_tree(
        found[:max_plans],
        engine="symk",
        cost_bound=float(bound),
        cost_bound_ratio=float(cost_bound_ratio),
        complete=complete,
    )


def _quiet() -> None:
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None

"""``tick_tree``: a filterplan behavior tree loaded in BehaviorTree.CPP and ticked against the
simulated world of a scenario (:mod:`filterplan_bt.sim`) until it succeeds or fails.

>>> result = tick_tree(to_btcpp_xml(plan, scenario=sc), sc, seed=2)  # doctest: +SKIP
>>> result.status
'SUCCESS'
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from filterplan.errors import InputError
from filterplan_bt.nodes import model_ids, register_nodes
from filterplan_bt.sim import World

__all__ = ["tick_tree", "TickResult", "MAX_TICKS"]

#: Ticks after which a tree that is still running is reported as an error.
MAX_TICKS = 1_000_000


@dataclass(frozen=True)
class TickResult:
    """How the tree ended: ``status`` "SUCCESS" or "FAILURE", the mission time (seconds, ticks x
    dt), the number of ticks, where the rover ended and what happened (time, kind, what)."""

    status: str
    time: float
    ticks: int
    place: str
    at_goal: bool
    blocked: dict[str, bool]
    log: list[tuple[float, str, str]]

    def events(self, kind: str) -> list[str]:
        """What happened of one kind (crossed, blocked, skipped, returned, surveyed), in order."""
        return [what for _, k, what in self.log if k == kind]


def tick_tree(
    xml: str,
    scenario: Any,
    seed: int = 0,
    *,
    plan: Any = None,
    blocked: dict[str, bool] | None = None,
    dt: float = 1.0,
    max_ticks: int = MAX_TICKS,
) -> TickResult:
    """Load ``xml`` in BehaviorTree.CPP with filterplan's node library and tick it against the
    world of ``seed`` (or of the given ``blocked`` states) until it is no longer RUNNING.

    ``scenario``: a Scenario or a scenario file; ``plan``: its corridor plan (default
    ``scenario.plan().plan``, the plan the tree is meant to have been exported from).
    """
    import behaviortreepy as bt

    from filterplan.missions.scenario import Scenario, load_scenario

    sc = scenario if isinstance(scenario, Scenario) else None
    if sc is None:
        if not isinstance(scenario, str | os.PathLike):
            kind = type(scenario).__name__
            raise InputError(f"scenario must be a Scenario or a file, got {kind}")
        sc = load_scenario(scenario)
    if plan is None:
        plan = sc.plan().plan
    if isinstance(max_ticks, bool) or not isinstance(max_ticks, int) or max_ticks < 1:
        raise InputError(f"max_ticks must be an integer >= 1, got {max_ticks!r}")
    world = World.of(sc, plan, seed, blocked=blocked)
    factory = bt.BehaviorTreeFactory()
    register_nodes(factory, model_ids(xml), world, dt=dt)
    try:
        tree = factory.create_tree_from_text(xml)
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"BehaviorTree.CPP refused the tree: {first}") from None
    status = bt.NodeStatus.RUNNING
    ticks = 0
    while status == bt.NodeStatus.RUNNING:
        if ticks >= max_ticks:
            tree.halt_tree()
            raise InputError(f"the tree was still running after {max_ticks} ticks")
        status = tree.tick_exactly_once()
        ticks += 1
        world.clock = ticks * dt
    return TickResult(
        status=status.name,
        time=ticks * dt,
        ticks=ticks,
        place=world.place,
        at_goal=world.place == plan.goal_region,
        blocked=dict(world.blocked),
        log=list(world.log),
    )

"""filterplan behavior trees for stock BehaviorTree.CPP v4 (through behaviortreepy): corridor
plans exported as XML whose choices are SubTrees, a Python node library (corridor crossing,
return, UAV survey) that carries parameters in node IDs, and ``tick_tree`` to run a tree
against a scenario's simulated world.

>>> import filterplan_bt
>>> filterplan_bt.cross_id("c3", -1)
'Cross.c3.bwd'
"""

from __future__ import annotations

from filterplan_bt.export import (
    MAX_SEQUENCES,
    cross_id,
    parse_node_id,
    return_id,
    survey_id,
    to_btcpp_xml,
)
from filterplan_bt.nodes import model_ids, register_nodes
from filterplan_bt.sim import World, sample_blocked
from filterplan_bt.tick import TickResult, tick_tree

__all__ = [
    "MAX_SEQUENCES",
    "TickResult",
    "World",
    "cross_id",
    "model_ids",
    "parse_node_id",
    "register_nodes",
    "return_id",
    "sample_blocked",
    "survey_id",
    "tick_tree",
    "to_btcpp_xml",
]

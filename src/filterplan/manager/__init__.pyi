"""The plan manager: plan graph, executor with repair, the simulated world (lazy names)."""

from .build import CorridorContext as CorridorContext
from .build import ScheduledSurvey as ScheduledSurvey
from .build import build_plan_graph as build_plan_graph
from .executor import Execution as Execution
from .executor import Executor as Executor
from .export import to_behavior_tree_xml as to_behavior_tree_xml
from .export import to_dot as to_dot
from .model import PlanGraph as PlanGraph
from .model import PlanInvariantError as PlanInvariantError
from .policies import POLICIES as POLICIES
from .policies import get_policy as get_policy
from .regions import UncertainRegion as UncertainRegion
from .simulation import UavSpec as UavSpec
from .simulation import World as World

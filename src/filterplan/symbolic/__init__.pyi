"""Corridor plans as unified-planning problems, written as PDDL/HDDL/ANML and solved."""

from .anml import write_anml as write_anml
from .commands import register as register
from .demo import export_demo as export_demo
from .engines import PLANNERS as PLANNERS
from .engines import PlannerError as PlannerError
from .engines import SolveResult as SolveResult
from .engines import TopKPlan as TopKPlan
from .engines import TopKResult as TopKResult
from .engines import read_problem as read_problem
from .engines import solve as solve
from .engines import top_k as top_k
from .pddl import pddl_texts as pddl_texts
from .pddl import write_pddl as write_pddl
from .problems import ExportedProblem as ExportedProblem
from .problems import to_problem as to_problem
from .profiles import PROFILES as PROFILES

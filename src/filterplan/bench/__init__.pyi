"""Planner-comparison experiments (the ``filterplan bench`` command)."""

from .baselines import METHODS as METHODS
from .experiments import EXPERIMENTS as EXPERIMENTS
from .runner import run_experiment as run_experiment

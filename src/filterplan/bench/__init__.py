"""Planner-comparison experiments: baselines, metrics, sweeps on Dask, summaries and figures.

Nothing heavy is imported here: ``filterplan.bench.commands`` is loaded by the CLI at start-up,
and dask, pandas and matplotlib load inside the functions that use them.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "run_experiment": "filterplan.bench.runner",
    "EXPERIMENTS": "filterplan.bench.experiments",
    "METHODS": "filterplan.bench.baselines",
}

__all__ = ["EXPERIMENTS", "METHODS", "run_experiment"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'filterplan.bench' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__

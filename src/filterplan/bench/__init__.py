"""Planner-comparison experiments: baselines, metrics, sweeps on Dask, summaries and figures.

Nothing heavy is imported here: ``filterplan.bench.commands`` is loaded by the CLI at start-up,
and dask, pandas and matplotlib load inside the functions that use them.
"""

from __future__ import annotations

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "run_experiment": "filterplan.bench.runner",
    "EXPERIMENTS": "filterplan.bench.experiments",
    "METHODS": "filterplan.bench.baselines",
}

__all__ = ["EXPERIMENTS", "METHODS", "run_experiment"]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)

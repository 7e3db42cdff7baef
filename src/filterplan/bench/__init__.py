"""Planner-comparison experiments: baselines, metrics, sweeps on Dask, summaries and figures.

Nothing heavy is imported here: ``filterplan.bench.commands`` is loaded by the CLI at start-up,
and dask, pandas and matplotlib load inside the functions that use them. Names are listed in
``__init__.pyi``.

Examples
--------
>>> from filterplan.bench import EXPERIMENTS
>>> sorted(EXPERIMENTS)
['alternatives', 'missions', 'stability']
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)

"""Check navigation functions against MovingAI scenario files (data no one here wrote)."""

from __future__ import annotations

import math
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from filterplan.errors import InputError

__all__ = ["check_scenarios"]

#: .scen files give optimal lengths rounded to a few decimals; 1e-4 relative is the contract
REL_TOL = 1e-4


def check_scenarios(path: str | Path, *, progress: Any = None, rel_tol: float = REL_TOL) -> dict:
    """Solve every scenario of a .scen file; count failures and the largest errors.

    One navigation function per distinct start cell serves all its scenarios. A no-path
    scenario passes when the goal is found unreachable. ``progress`` is an optional
    ``rich.progress.Progress``.
    """
    from filterplan.maps.movingai import read_movingai_map, read_scenarios
    from filterplan.navigation.dijkstra import navigation_function

    t0 = time.perf_counter()
    scens = read_scenarios(path)
    if not scens:
        raise InputError(f"{path}: no scenarios")
    grids: dict[Path, Any] = {}
    comps: dict[Path, np.ndarray] = {}
    groups: dict[tuple[Path, tuple[int, int]], list] = defaultdict(list)
    for s in scens:
        if s.map_path is None:  # read_scenarios always sets it; a hand-made Scenario may not
            raise InputError(f"{path}: scenario map {s.map!r} is not resolved to a file")
        groups[(s.map_path, s.start)].append(s)
    failed = 0
    max_abs = max_rel = 0.0
    failures: list[dict] = []
    task = progress.add_task("scenarios", total=len(scens)) if progress is not None else None
    if progress is not None:
        progress.start()
    try:
        for (mp, start), group in groups.items():
            if mp not in grids:
                grids[mp] = read_movingai_map(mp)
            grid = grids[mp]
            for s in group:
                if (s.width, s.height) != (grid.width, grid.height):
                    raise InputError(
                        f"{path}: scenario says {s.width}x{s.height}, map {mp.name} is "
                        f"{grid.width}x{grid.height}"
                    )
            # a sweep only as far as the group's longest expected path: exact within the bound
            longest = max(s.optimal_length for s in group)
            nav = navigation_function(grid, start, bound=longest * (1 + 10 * rel_tol) + 1.0)
            labels = comps.get(mp)
            if labels is None:
                labels = comps[mp] = _components(grid)
            for s in group:
                got = float(nav[s.goal[1], s.goal[0]])
                if s.no_path:
                    # unreachable: the goal lies in another 8-connected component (corner rule)
                    ok = labels[s.start[1], s.start[0]] != labels[s.goal[1], s.goal[0]]
                    got = math.inf if ok else got
                    err = 0.0 if ok else math.inf
                else:
                    err = abs(got - s.optimal_length) if math.isfinite(got) else math.inf
                    ok = err <= rel_tol * max(1.0, s.optimal_length)
                    if math.isfinite(err):
                        max_abs = max(max_abs, err)
                        max_rel = max(max_rel, err / max(s.optimal_length, 1e-12))
                if not ok:
                    failed += 1
                    if len(failures) < 20:
                        failures.append(
                            {
                                "start": list(s.start),
                                "goal": list(s.goal),
                                "expected": s.optimal_length,
                                "got": got if np.isfinite(got) else None,
                            }
                        )
            if progress is not None:
                progress.advance(task, len(group))
    finally:
        if progress is not None:
            progress.stop()
    return {
        "scenarios": len(scens),
        "failed": failed,
        "max_abs_error": max_abs,
        "max_rel_error": max_rel,
        "elapsed_s": time.perf_counter() - t0,
        "failures": failures,
    }


def _components(grid: Any) -> np.ndarray:
    """Connected components of the passable cells under the no-corner-cutting rule."""
    from scipy import ndimage

    # diagonal moves need both orthogonal neighbours, so 4-connectivity is exactly reachability
    labels, _ = ndimage.label(grid.passable)
    return labels

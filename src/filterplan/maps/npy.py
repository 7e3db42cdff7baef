"""NumPy ``.npy`` cost grids: a 2-D numeric array of seconds per metre, +inf = obstacle."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from filterplan import files
from filterplan.errors import InputError
from filterplan.limits import check_cells, check_stage_memory
from filterplan.maps.classes import _short
from filterplan.maps.grid import DEFAULT_MAX_CELLS, CostGrid

__all__ = ["load_npy", "save_npy"]


def load_npy(
    path: str | os.PathLike[str],
    *,
    resolution: float = 1.0,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> CostGrid:
    """Load a 2-D float/int ``.npy`` array of costs (s/m, +inf = obstacle) as a CostGrid."""
    p = Path(path)
    files.check_input_file(p, "map")
    try:
        with p.open("rb") as f:
            # Read the header first so shape, dtype and size are refused before any data loads.
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(f)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(f)
            else:
                # Version 3.0 only adds UTF-8 field names, i.e. structured dtypes we refuse anyway.
                raise InputError(f"{p.name}: unsupported .npy format version {version}")
    except InputError:
        raise
    except Exception as e:  # ValueError for bad magic/header, EOFError for truncated files
        raise InputError(f"{p.name}: not a valid .npy file ({_short(e)})") from None
    if dtype.hasobject or dtype.fields is not None or dtype.kind not in "uif":
        raise InputError(
            f"{p.name}: array dtype {dtype} is not a plain number type (need float or int)"
        )
    if len(shape) != 2:
        raise InputError(f"{p.name}: expected a 2-D array, got shape {tuple(shape)}")
    n = int(np.prod(shape))
    check_cells(n, max_cells, p.name)
    check_stage_memory(n, "read", p.name, extra_bytes=n * dtype.itemsize)
    try:
        arr = np.load(p, allow_pickle=False)
    except Exception as e:
        raise InputError(f"{p.name}: cannot read .npy array ({_short(e)})") from None
    try:
        return CostGrid(arr, resolution=resolution, name=p.stem, max_cells=max_cells)
    except InputError as e:
        raise InputError(f"{p.name}: {e}") from None


def save_npy(grid: CostGrid, path: str | os.PathLike[str]) -> Path:
    """Save the cost array (float64, +inf = obstacle); resolution and masks are not stored."""
    p = Path(path)
    if p.suffix.lower() != ".npy":
        raise InputError(f"{p.name}: a NumPy map is written as .npy")
    with files.Outputs() as outs:
        tmp = outs.temp(p)
        try:
            with tmp.open("wb") as f:
                np.save(f, np.asarray(grid.cost, dtype=np.float64), allow_pickle=False)
        except OSError as e:
            raise InputError(f"cannot write {p}: {_short(e)}") from None
    return p

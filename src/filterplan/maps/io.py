"""``load_map`` / ``save_map``: choose the reader or writer from the file suffix.

``.map`` MovingAI, ``.tif/.tiff/.png/.pgm`` class raster (with a class table), ``.yaml/.yml`` ROS
map_server, ``.npy`` NumPy cost array.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from filterplan.errors import InputError
from filterplan.limits import MAX_RESOLUTION, MIN_RESOLUTION, integer, number
from filterplan.maps.classes import RASTER_SUFFIXES, _check_file
from filterplan.maps.grid import DEFAULT_MAX_CELLS, ClassTable, CostGrid

__all__ = ["load_map", "save_map", "find_class_table", "MAP_SUFFIXES"]

#: Suffixes load_map and save_map understand.
MAP_SUFFIXES = (".map", *RASTER_SUFFIXES, ".yaml", ".yml", ".npy")

# Keyword options each reader accepts besides path, resolution and max_cells.
_OPTIONS = {
    "movingai": ("water_passable",),
    "raster": ("unknown_cost",),
    "ros": ("free_cost", "unknown_cost", "max_cost"),
    "npy": (),
}


def _kind(p: Path) -> str:
    suffix = p.suffix.lower()
    if suffix == ".map":
        return "movingai"
    if suffix in RASTER_SUFFIXES:
        return "raster"
    if suffix in (".yaml", ".yml"):
        return "ros"
    if suffix == ".npy":
        return "npy"
    raise InputError(
        f"{p.name}: unknown map format {p.suffix or '(no suffix)'!r}; "
        f"expected one of {', '.join(MAP_SUFFIXES)}"
    )


def find_class_table(raster: str | os.PathLike[str]) -> Path | None:
    """The class table next to a raster: ``<stem>.classes.txt``, ``<stem>_classes.txt`` or
    ``terrain_classes.txt`` in its directory, the first that exists; None if none does."""
    p = Path(raster)
    for name in (f"{p.stem}.classes.txt", f"{p.stem}_classes.txt", "terrain_classes.txt"):
        candidate = p.with_name(name)
        if candidate.is_file():
            return candidate
    return None


def load_map(
    path: str | os.PathLike[str],
    *,
    classes: ClassTable | str | os.PathLike[str] | None = None,
    resolution: float | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
    **options: Any,
) -> CostGrid:
    """Load any supported map as a CostGrid, the reader chosen by suffix.

    Parameters
    ----------
    path : str or PathLike
        ``.png``/``.tif`` class rasters (with ``classes``), ``.map`` (MovingAI), ``.yaml`` (ROS
        map_server), ``.npy`` (costs in s/m) and GeoTIFFs (docs/maps.md).
    classes : ClassTable, str, PathLike or None
        The class table of a class raster (greyscale -> class, max speed).
    resolution : float or None
        Metres per cell; overrides the file's.
    max_cells : int
        Maps with more cells are refused before they are read.
    **options
        Format options; None is ignored, others must apply to the format (``water_passable``;
        ``unknown_cost``; ``free_cost``, ``max_cost``).

    Returns
    -------
    CostGrid

    Raises
    ------
    InputError
        For a missing or unreadable file, an unknown suffix or an option of another format.

    Examples
    --------
    >>> from filterplan.maps import load_map
    >>> from filterplan.resources import domain_path
    >>> d = domain_path("outdoor")
    >>> grid = load_map(d / "outdoor.png", classes=d / "outdoor_classes.txt", resolution=0.5)
    >>> grid.shape, grid.resolution
    ((300, 400), 0.5)
    """
    p = _path(path, "map path")
    kind = _kind(p)
    _check_file(p, "map")
    max_cells = integer(max_cells, "max_cells", lo=1)
    if resolution is not None:
        res = number(resolution, "resolution", lo=MIN_RESOLUTION, hi=MAX_RESOLUTION, unit="m/cell")
        resolution = res
    if classes is not None and not isinstance(classes, ClassTable):
        classes = _path(classes, "classes (a class table file or ClassTable)")
    opts = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(opts) - set(_OPTIONS[kind]))
    if unknown:
        allowed = ", ".join(_OPTIONS[kind]) or "none"
        raise InputError(
            f"{p.name}: option(s) {', '.join(unknown)} do not apply to {p.suffix} maps "
            f"(options for this format: {allowed})"
        )
    if classes is not None and kind != "raster":
        raise InputError(f"{p.name}: a class table only applies to class rasters, not {p.suffix}")

    if kind == "raster":
        from filterplan.maps.classes import load_class_raster

        table = classes if classes is not None else find_class_table(p)
        if table is None:
            raise InputError(
                f"{p.name} is a class raster and needs a class table: pass --classes TABLE "
                f"(none found next to it as {p.stem}.classes.txt, {p.stem}_classes.txt or "
                "terrain_classes.txt; for a ROS map load its .yaml)"
            )
        return load_class_raster(p, table, resolution=resolution, max_cells=max_cells, **opts)
    if kind == "npy":
        from filterplan.maps.npy import load_npy

        return load_npy(
            p, resolution=1.0 if resolution is None else resolution, max_cells=max_cells
        )
    if kind == "ros":
        from filterplan.maps.ros import load_ros_map

        grid = load_ros_map(p, max_cells=max_cells, **opts)
    else:
        from filterplan.maps.movingai import read_movingai_map

        grid = read_movingai_map(p, max_cells=max_cells, **opts)
    if resolution is not None:
        grid.resolution = res
    return grid


def _path(value: Any, what: str) -> Path:
    """A path argument as a Path; InputError for None, numbers and other non-paths."""
    if isinstance(value, bytes):
        value = os.fsdecode(value)
    if not isinstance(value, str | os.PathLike):
        raise InputError(f"{what} must be a file path, got {type(value).__name__}")
    p = Path(value)
    if not str(p) or str(p) == ".":
        raise InputError(f"{what} must be a file path, got an empty one")
    return p


def save_map(grid: CostGrid, path: str | os.PathLike[str]) -> list[Path]:
    """Write ``grid`` in the format its suffix names; returns the files written.

    Class rasters also write their table as ``<stem>.classes.txt``; ROS maps a ``.pgm`` image.
    Each file is written atomically (a temporary file renamed into place).

    Parameters
    ----------
    grid : CostGrid
    path : str or PathLike
        The main file; its suffix picks the format.

    Returns
    -------
    list of Path
        Every file written, the main one first.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from filterplan.maps import CostGrid, load_map, save_map
    >>> grid = CostGrid(np.full((4, 6), 2.0), resolution=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     (f,) = save_map(grid, pathlib.Path(d) / "g.npy")
    ...     bool((load_map(f, resolution=0.5).cost == grid.cost).all())
    True
    """
    if not isinstance(grid, CostGrid):
        raise InputError(f"grid must be a CostGrid, got {type(grid).__name__}")
    p = _path(path, "map path")
    kind = _kind(p)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot write {p}: directory {parent} does not exist")
    if p.is_dir():
        raise InputError(f"cannot write {p}: it is a directory")
    if kind == "raster":
        from filterplan.maps.classes import write_class_raster

        return list(write_class_raster(grid, p))
    if kind == "ros":
        from filterplan.maps.ros import write_ros_map

        return list(write_ros_map(grid, p))
    if kind == "npy":
        from filterplan.maps.npy import save_npy

        return [save_npy(grid, p)]
    from filterplan.maps.movingai import write_movingai_map

    write_movingai_map(grid, p)
    return [p]

"""Map loading and writing: every format becomes a :class:`~filterplan.maps.grid.CostGrid`.

Names are imported lazily so that importing the package does not pull in Pillow, tifffile or
PyYAML, and so that it works whichever format modules are installed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from filterplan._lazy import lazy_exports

_EXPORTS = {
    "CostGrid": "filterplan.maps.grid",
    "ClassTable": "filterplan.maps.grid",
    "TerrainClass": "filterplan.maps.grid",
    "DEFAULT_MAX_CELLS": "filterplan.maps.grid",
    "load_map": "filterplan.maps.io",
    "save_map": "filterplan.maps.io",
    "read_class_table": "filterplan.maps.classes",
    "write_class_table": "filterplan.maps.classes",
    "load_class_raster": "filterplan.maps.classes",
    "write_class_raster": "filterplan.maps.classes",
    "load_ros_map": "filterplan.maps.ros",
    "write_ros_map": "filterplan.maps.ros",
    "load_npy": "filterplan.maps.npy",
    "save_npy": "filterplan.maps.npy",
    "read_movingai_map": "filterplan.maps.movingai",
    "write_movingai_map": "filterplan.maps.movingai",
    "read_scenarios": "filterplan.maps.movingai",
    "generate_terrain": "filterplan.maps.generate",
    "default_map_path": "filterplan.maps.generate",
    "load_default_map": "filterplan.maps.generate",
}

__all__ = [
    "ClassTable",
    "CostGrid",
    "DEFAULT_MAX_CELLS",
    "TerrainClass",
    "default_map_path",
    "generate_terrain",
    "load_class_raster",
    "load_default_map",
    "load_map",
    "load_npy",
    "load_ros_map",
    "read_class_table",
    "read_movingai_map",
    "read_scenarios",
    "save_map",
    "save_npy",
    "write_class_raster",
    "write_class_table",
    "write_movingai_map",
    "write_ros_map",
]

if TYPE_CHECKING:  # pragma: no cover
    from filterplan.maps.classes import (
        load_class_raster,
        read_class_table,
        write_class_raster,
        write_class_table,
    )
    from filterplan.maps.generate import default_map_path, generate_terrain, load_default_map
    from filterplan.maps.grid import DEFAULT_MAX_CELLS, ClassTable, CostGrid, TerrainClass
    from filterplan.maps.io import load_map, save_map
    from filterplan.maps.movingai import read_movingai_map, read_scenarios, write_movingai_map
    from filterplan.maps.npy import load_npy, save_npy
    from filterplan.maps.ros import load_ros_map, write_ros_map


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)

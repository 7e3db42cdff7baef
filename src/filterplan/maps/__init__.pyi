"""Map formats: every reader returns a CostGrid; writers take one."""

from .classes import load_class_raster as load_class_raster
from .classes import read_class_table as read_class_table
from .classes import write_class_raster as write_class_raster
from .classes import write_class_table as write_class_table
from .generate import default_map_path as default_map_path
from .generate import generate_terrain as generate_terrain
from .generate import load_default_map as load_default_map
from .grid import DEFAULT_MAX_CELLS as DEFAULT_MAX_CELLS
from .grid import ClassTable as ClassTable
from .grid import CostGrid as CostGrid
from .grid import TerrainClass as TerrainClass
from .io import load_map as load_map
from .io import save_map as save_map
from .movingai import read_movingai_map as read_movingai_map
from .movingai import read_scenarios as read_scenarios
from .movingai import write_movingai_map as write_movingai_map
from .npy import load_npy as load_npy
from .npy import save_npy as save_npy
from .ros import load_ros_map as load_ros_map
from .ros import write_ros_map as write_ros_map
from .synthetic import blob_terrain as blob_terrain
from .synthetic import forest_terrain as forest_terrain

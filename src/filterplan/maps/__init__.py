"""Map loading and writing: every format becomes a :class:`~filterplan.maps.grid.CostGrid`.

Names (listed in ``__init__.pyi``) are imported lazily so that importing the package does not
pull in Pillow, tifffile or PyYAML, and so that it works whichever format modules are
installed.

Examples
--------
>>> from filterplan.maps import load_default_map
>>> grid = load_default_map()
>>> grid.width, grid.height, grid.resolution
(400, 300, 0.5)
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)

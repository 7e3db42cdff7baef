"""The embedded default outdoor map: a seeded, smoothed-noise terrain with a lake and a ridge.

Between a start near the lower-left and a goal near the upper-right lie a lake (across the
straight line) and, nearer the goal, a rock ridge with three gaps, so several routes of nearly
equal travel time exist. ``python -m filterplan.maps.generate --out domains/outdoor`` writes the
committed files.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

from filterplan.errors import InputError
from filterplan.files import atomic_write
from filterplan.maps.grid import ClassTable, CostGrid, TerrainClass

__all__ = [
    "OUTDOOR_CLASSES",
    "DEFAULT_RESOLUTION",
    "DEFAULT_START",
    "DEFAULT_GOAL",
    "generate_terrain",
    "start_goal",
    "default_map_path",
    "load_default_map",
    "write_outdoor_domain",
    "main",
]

#: The outdoor class table: greyscale values are distinct, brighter = faster.
OUTDOOR_CLASSES = ClassTable(
    classes=[
        TerrainClass(greyscale=235, id=1, max_speed=1.5, name="paved road"),
        TerrainClass(greyscale=205, id=2, max_speed=1.25, name="gravel path"),
        TerrainClass(greyscale=170, id=3, max_speed=1.0, name="grass"),
        TerrainClass(greyscale=140, id=4, max_speed=0.6, name="rough"),
        TerrainClass(greyscale=110, id=5, max_speed=0.4, name="forest"),
        TerrainClass(greyscale=85, id=6, max_speed=0.25, name="mud"),
        TerrainClass(greyscale=60, id=7, max_speed=0.0, name="water"),
        TerrainClass(greyscale=35, id=8, max_speed=0.0, name="rock"),
        TerrainClass(greyscale=10, id=9, max_speed=0.0, name="building"),
    ]
)
_G = {c.name: c.greyscale for c in OUTDOOR_CLASSES.classes}

#: Metres per cell of the default map.
DEFAULT_RESOLUTION = 0.5

_MIN_SIDE = 60

# Layout, in cells of a 300-cell-high map along / across the start -> goal line.
_LAKE_ALONG, _LAKE_ACROSS, _MUD_RING = 30.0, 60.0, 1.2
_RIDGE_AT, _RIDGE_HALF = 75.0, 7.0
_GAPS, _GAP_HALF = (-80.0, 0.0, 80.0), 9.0
_ROUGH_T, _FOREST_T, _MUD_T = 0.8, 0.9, 1.5
# Buildings as (x, y, width, height) fractions of the map.
_BUILDINGS = (
    (0.12, 0.22, 0.05, 0.04),
    (0.19, 0.2, 0.03, 0.06),
    (0.6, 0.02, 0.04, 0.03),
    (0.82, 0.5, 0.03, 0.03),
)


def start_goal(width: int = 400, height: int = 300) -> tuple[tuple[int, int], tuple[int, int]]:
    """The start (lower-left) and goal (upper-right) cells of a generated map of this size."""
    mx, my = round(width * 0.05), round(height / 15)
    return (mx, height - 1 - my), (width - 1 - mx, my)


#: Start and goal cells (x, y) of the default 400 x 300 map: (20, 279) and (379, 20).
DEFAULT_START, DEFAULT_GOAL = start_goal()


def generate_terrain(
    width: int = 400,
    height: int = 300,
    seed: int = 0,
    *,
    resolution: float = DEFAULT_RESOLUTION,
) -> CostGrid:
    """A deterministic outdoor terrain (class raster + OUTDOOR_CLASSES) for a seed.

    Grass with rough, forest and mud patches from smoothed noise, a road and a gravel path,
    a lake in the middle, a rock ridge with three gaps, scattered boulders and a few buildings.

    Examples
    --------
    >>> from filterplan.maps import generate_terrain
    >>> grid = generate_terrain(120, 90, seed=1)
    >>> grid.shape, grid.resolution
    ((90, 120), 0.5)
    """
    if not (isinstance(width, int) and isinstance(height, int)):
        raise InputError(f"width and height must be integers, got {width!r} x {height!r}")
    if width < _MIN_SIDE or height < _MIN_SIDE:
        raise InputError(f"map must be at least {_MIN_SIDE} x {_MIN_SIDE}, got {width} x {height}")
    rng = np.random.default_rng(seed)
    h, w = height, width
    s, along, across, d, n = _frame(w, h)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    start, goal = start_goal(w, h)
    cx, cy = w / 2.0, h / 2.0

    def noise(sigma: float) -> np.ndarray:
        f = ndimage.gaussian_filter(rng.random((h, w)), sigma * s, mode="reflect")
        return (f - f.mean()) / (f.std() + 1e-12)

    # The fields are drawn in a fixed order: changing it changes every map.
    rough_f, forest_f, wet_f, edge_f, ridge_f, boulder_f = (
        noise(10),
        noise(14),
        noise(12),
        noise(6),
        noise(20),
        noise(1.2),
    )

    g = np.full((h, w), _G["grass"], dtype=np.uint8)
    g[rough_f > _ROUGH_T] = _G["rough"]
    g[forest_f > _FOREST_T] = _G["forest"]
    g[wet_f > _MUD_T] = _G["mud"]

    # Lake across the straight line, elongated across it so both ways round are similar.
    r = np.hypot(along / (_LAKE_ALONG * s), across / (_LAKE_ACROSS * s)) + 0.1 * edge_f
    g[(r < _MUD_RING) & (g != _G["forest"])] = _G["mud"]
    g[r < 1.0] = _G["water"]

    # Rock ridge parallel to the lake, nearer the goal, with gaps in the middle and both sides.
    ridge = np.abs(along - _RIDGE_AT * s - 4 * s * ridge_f) < _RIDGE_HALF * s * (1 + 0.2 * edge_f)
    for centre in _GAPS:
        ridge &= np.abs(across - centre * s) > _GAP_HALF * s
    g[ridge] = _G["rock"]

    # Scattered boulders, sparse and small.
    g[(boulder_f > 3.2) & (g != _G["water"])] = _G["rock"]

    # A paved road from the left edge through the north-west gap to the top edge, and a gravel
    # path from the bottom edge through the south-east gap to the right edge.
    nw_gap = _point(cx, cy, d, n, _RIDGE_AT * s, _GAPS[0] * s)
    se_gap = _point(cx, cy, d, n, _RIDGE_AT * s, _GAPS[2] * s)
    road = [(0.0, h * 0.3), (w * 0.3, h * 0.22), nw_gap, (w * 0.58, 0.0)]
    path = [(w * 0.5, h - 1.0), (w * 0.62, h * 0.75), se_gap, (w - 1.0, h * 0.45)]
    _draw(g, _polyline(road, h, w) <= 2.2 * s, _G["paved road"])
    _draw(g, _polyline(path, h, w) <= 1.6 * s, _G["gravel path"])

    # Farm buildings beside the road and a hut by the path (drawn last: they sit on anything).
    for bx, by, bw, bh in _BUILDINGS:
        _rect(g, bx * w, by * h, bw * w, bh * h, _G["building"])

    # Keep start and goal on open grass.
    for x0, y0 in (start, goal):
        g[np.hypot(xx - x0, yy - y0) <= 6 * s] = _G["grass"]

    return _grid_from_classes(g, resolution)


def _frame(w: int, h: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Length scale, and each cell's coordinates along and across the start -> goal line
    (through the map centre), with the two unit vectors."""
    s = min(w, h) / 300.0  # length scale, so other sizes keep the same layout
    start, goal = start_goal(w, h)
    d = np.array([goal[0] - start[0], goal[1] - start[1]], dtype=np.float64)
    d /= np.hypot(*d)
    n = np.array([-d[1], d[0]])
    if n[1] < 0:  # across points from the upper-left to the lower-right
        n = -n
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    along = (xx - w / 2.0) * d[0] + (yy - h / 2.0) * d[1]
    across = (xx - w / 2.0) * n[0] + (yy - h / 2.0) * n[1]
    return s, along, across, d, n


def _grid_from_classes(g: np.ndarray, resolution: float) -> CostGrid:
    cost_of = {
        c.greyscale: (1.0 / c.max_speed if c.max_speed > 0 else np.inf)
        for c in OUTDOOR_CLASSES.classes
    }
    lut = np.full(256, np.nan)
    for grey, cost in cost_of.items():
        lut[grey] = cost
    return CostGrid(
        lut[g],
        resolution=resolution,
        classes=g,
        class_table=OUTDOOR_CLASSES,
        name="outdoor",
    )


def _point(cx: float, cy: float, d: np.ndarray, n: np.ndarray, a: float, c: float) -> tuple:
    return (cx + a * d[0] + c * n[0], cy + a * d[1] + c * n[1])


def _polyline(points: list[tuple[float, float]], h: int, w: int) -> np.ndarray:
    """Distance (cells) from every cell to a smooth curve through ``points``."""
    pts = np.asarray(points, dtype=np.float64)
    # Catmull-Rom through the control points gives a road without kinks.
    padded = np.vstack([pts[0], pts, pts[-1]])
    samples = []
    t = np.linspace(0, 1, 200, endpoint=False)[:, None]
    for i in range(1, len(padded) - 2):
        p0, p1, p2, p3 = padded[i - 1], padded[i], padded[i + 1], padded[i + 2]
        samples.append(
            0.5
            * (
                2 * p1
                + (-p0 + p2) * t
                + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t**2
                + (-p0 + 3 * p1 - 3 * p2 + p3) * t**3
            )
        )
    samples.append(pts[-1:])
    curve = np.vstack(samples)
    mask = np.ones((h, w), dtype=bool)
    ix = np.clip(np.round(curve[:, 0]).astype(int), 0, w - 1)
    iy = np.clip(np.round(curve[:, 1]).astype(int), 0, h - 1)
    mask[iy, ix] = False
    return ndimage.distance_transform_edt(mask)


def _draw(g: np.ndarray, mask: np.ndarray, grey: int) -> None:
    # Roads bridge over mud and through rock, but not over the lake.
    g[mask & (g != _G["water"])] = grey


def _rect(g: np.ndarray, x: float, y: float, bw: float, bh: float, grey: int) -> None:
    x0, y0 = int(round(x)), int(round(y))
    g[y0 : y0 + max(1, int(round(bh))), x0 : x0 + max(1, int(round(bw)))] = grey


# -- committed files ---------------------------------------------------------------------------
def default_map_path() -> Path:
    """Path of the default map ``domains/outdoor/outdoor.png``, shipped as package data.

    Examples
    --------
    >>> from filterplan.maps.generate import default_map_path
    >>> default_map_path().name
    'outdoor.png'
    """
    from filterplan.resources import domain_path

    return domain_path("outdoor", "outdoor.png")


def load_default_map() -> CostGrid:
    """The default outdoor map (packaged ``domains/outdoor``) with its class table.

    Returns
    -------
    CostGrid
        400 x 300 cells at :data:`DEFAULT_RESOLUTION` (0.5 m/cell); default start and goal are
        :data:`DEFAULT_START` and :data:`DEFAULT_GOAL`.

    Examples
    --------
    >>> from filterplan.maps import load_default_map
    >>> grid = load_default_map()
    >>> grid.shape, sorted(c.name for c in grid.class_table.classes)[:2]
    ((300, 400), ['building', 'forest'])
    """
    from filterplan.maps.io import load_map

    p = default_map_path()
    return load_map(p, classes=p.with_name("outdoor_classes.txt"), resolution=DEFAULT_RESOLUTION)


def write_outdoor_domain(
    out: str | os.PathLike[str], *, width: int = 400, height: int = 300, seed: int = 0
) -> list[Path]:
    """Write ``outdoor.png``, ``outdoor_classes.txt`` and ``README.md`` into ``out``."""
    from filterplan.maps.classes import write_class_raster

    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    grid = generate_terrain(width, height, seed)
    png, table = write_class_raster(
        grid, out_dir / "outdoor.png", table_path=out_dir / "outdoor_classes.txt"
    )
    start, goal = start_goal(width, height)
    readme = out_dir / "README.md"
    atomic_write(readme, _readme(grid, seed, start, goal))
    return [png, table, readme]


def _readme(grid: CostGrid, seed: int, start: tuple[int, int], goal: tuple[int, int]) -> str:
    counts = {c["name"]: c["cells"] for c in grid.summary()["classes"]}
    rows = "\n".join(
        f"| {c.greyscale} | {c.id} | {c.name} | {c.max_speed:g} | {counts[c.name]} |"
        for c in OUTDOOR_CLASSES.classes
    )
    args = (
        ""
        if (grid.width, grid.height, seed) == (400, 300, 0)
        else (f" --width {grid.width} --height {grid.height} --seed {seed}")
    )
    return f"""# Default outdoor map

Generated by `python -m filterplan.maps.generate --out domains/outdoor{args}`, i.e.
`filterplan.maps.generate.generate_terrain(width={grid.width}, height={grid.height}, seed={seed})`.
Do not edit by hand: regenerate. `tests/maps/test_generate.py` checks that regenerating gives the
committed raster and table.

- `outdoor.png`: 8-bit greyscale class raster, {grid.width} x {grid.height} cells.
- `outdoor_classes.txt`: its class table (`greyscale class max_speed name`).
- Resolution: {DEFAULT_RESOLUTION} m/cell ({grid.width * DEFAULT_RESOLUTION:g} m x \
{grid.height * DEFAULT_RESOLUTION:g} m). Image files do not store it: load with
  `load_map(path, resolution={DEFAULT_RESOLUTION})` or `load_default_map()`.
- Default start cell (x, y) = {start}, goal cell = {goal} (column, row; origin top-left).

Between start and goal a lake lies across the straight line and, nearer the goal, a rock ridge
has three gaps; a paved road runs through the north-west gap and a gravel path through the
south-east one, so several routes take nearly the same time.

| greyscale | class | name | max speed (m/s) | cells |
|---|---|---|---|---|
{rows}
"""


def main(argv: list[str] | None = None) -> int:
    """Command line: write the outdoor domain files."""
    ap = argparse.ArgumentParser(prog="python -m filterplan.maps.generate", description=__doc__)
    ap.add_argument("--out", default="domains/outdoor", help="output directory")
    ap.add_argument("--width", type=int, default=400)
    ap.add_argument("--height", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        for p in write_outdoor_domain(
            args.out, width=args.width, height=args.height, seed=args.seed
        ):
            print(p)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

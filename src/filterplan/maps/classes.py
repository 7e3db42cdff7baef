"""Terrain class tables and class rasters (greyscale images whose values name terrain classes).

A class table has one line per class, ``greyscale class max_speed name`` (name may contain
spaces, ``#`` starts a comment). A raster cell's cost is ``1 / max_speed`` seconds per metre;
``max_speed`` 0 is an obstacle, except for a class named ``unknown``, which marks unknown cells.
"""

from __future__ import annotations

import numbers
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from filterplan import files
from filterplan.errors import InputError
from filterplan.files import shown
from filterplan.limits import MAX_COST, MIN_COST, check_cells, check_stage_memory
from filterplan.maps.grid import DEFAULT_MAX_CELLS, ClassTable, CostGrid, TerrainClass

__all__ = [
    "read_class_table",
    "write_class_table",
    "read_image",
    "load_class_raster",
    "write_class_raster",
    "default_unknown_cost",
    "RASTER_SUFFIXES",
]

#: Image suffixes read as class rasters.
RASTER_SUFFIXES = (".tif", ".tiff", ".png", ".pgm")

_TIFF_SUFFIXES = (".tif", ".tiff")
_MAX_GREY = 65535


# -- class tables ------------------------------------------------------------------------------
def read_class_table(path: str | os.PathLike[str]) -> ClassTable:
    """Read a ``greyscale class max_speed name`` table; InputError naming file and line if bad."""
    p = Path(path)
    text = _read_text(p, "class table")
    rows: list[TerrainClass] = []
    line_of: dict[int, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split(None, 3)
        where = f"{p.name} line {lineno}"
        if len(parts) < 4:
            raise InputError(
                f"{where}: expected 'greyscale class max_speed name', got {shown(line)}"
            )
        grey_s, id_s, speed_s, name = parts
        grey = _parse_int(grey_s, where, "greyscale value")
        if grey > _MAX_GREY:
            raise InputError(f"{where}: greyscale value {grey} is over {_MAX_GREY}")
        cls_id = _parse_int(id_s, where, "class id")
        try:
            speed = float(speed_s)
        except ValueError:
            raise InputError(f"{where}: max_speed must be a number, got {shown(speed_s)}") from None
        if not np.isfinite(speed) or speed < 0:
            raise InputError(f"{where}: max_speed must be finite and >= 0, got {shown(speed_s)}")
        if speed and not 1 / MAX_COST <= speed <= 1 / MIN_COST:
            # the cell cost is 1 / max_speed s/m, which must be within [MIN_COST, MAX_COST]
            raise InputError(
                f"{where}: max_speed must be 0 (obstacle) or within "
                f"[{1 / MAX_COST:g}, {1 / MIN_COST:g}] m/s, got {shown(speed_s)}"
            )
        if grey in line_of:
            raise InputError(
                f"{where}: greyscale value {grey} is already defined on line {line_of[grey]}"
            )
        line_of[grey] = lineno
        rows.append(
            TerrainClass(greyscale=grey, id=cls_id, max_speed=speed, name=" ".join(name.split()))
        )
    if not rows:
        raise InputError(f"{p.name}: class table has no classes")
    return ClassTable(classes=rows)


def write_class_table(table: ClassTable, path: str | os.PathLike[str]) -> Path:
    """Write ``table`` in the format :func:`read_class_table` reads; returns the path."""
    p = Path(path)
    files.atomic_write(p, _table_text(table))
    return p


def _table_text(table: ClassTable) -> str:
    lines = ["# greyscale class max_speed name"]
    # repr() keeps every float exactly, so a table survives a write/read round trip.
    lines += [f"{c.greyscale} {c.id} {c.max_speed!r} {c.name}" for c in table.classes]
    return "\n".join(lines) + "\n"


def default_unknown_cost(table: ClassTable) -> float | None:
    """Prior cost of unknown cells: the slowest ``unknown`` class with a speed, else the slowest
    passable class of the table; None when the table has no passable class."""
    unknown_speeds = [c.max_speed for c in table.classes if c.is_unknown and c.max_speed > 0]
    if unknown_speeds:
        return 1.0 / min(unknown_speeds)
    speeds = [c.max_speed for c in table.classes if not c.is_unknown and c.max_speed > 0]
    return 1.0 / min(speeds) if speeds else None


# -- images ------------------------------------------------------------------------------------
def read_image(
    path: str | os.PathLike[str],
    *,
    max_cells: int = DEFAULT_MAX_CELLS,
    palette_colours: bool = False,
) -> np.ndarray:
    """Pixels of a TIFF (tifffile) or PNG/PGM (Pillow) image, (h, w) or (h, w, channels).

    Palette images give their indices, or their colours when ``palette_colours`` is set.
    """
    p = Path(path)
    files.check_input_file(p, "image")
    if p.suffix.lower() in _TIFF_SUFFIXES:
        return _read_tiff(p, max_cells, palette_colours)
    return _read_pillow(p, max_cells, palette_colours)


def _read_tiff(p: Path, max_cells: int, palette_colours: bool) -> np.ndarray:
    import logging

    import tifffile

    # tifffile logs what it finds wrong in a damaged file on stderr, several lines; the error
    # raised below says it in one
    log = logging.getLogger("tifffile")
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        return _read_tiff_pages(tifffile, p, max_cells, palette_colours)
    finally:
        log.setLevel(level)


def _read_tiff_pages(tifffile: Any, p: Path, max_cells: int, palette_colours: bool) -> np.ndarray:
    try:
        with tifffile.TiffFile(p) as tif:
            # Later pages of a GeoTIFF are overviews or masks; the first page is the map (and
            # len(tif.pages) would walk every page of the file).
            try:
                page = tif.pages.first
            except (IndexError, AttributeError):
                raise InputError(f"{p.name}: TIFF file has no image") from None
            shape = tuple(page.shape) if page.shape else (0, 0)
            _check_size(p, shape[:2], max_cells, int(np.prod(shape)) * page.dtype.itemsize)
            arr = page.asarray()
            if palette_colours and page.colormap is not None and arr.ndim == 2:
                cmap = np.asarray(page.colormap)
                if cmap.max() > 255:
                    cmap = cmap >> 8
                arr = np.moveaxis(cmap[:, arr], 0, -1).astype(np.uint8)
    except InputError:
        raise
    except Exception as e:  # tifffile raises many types for damaged files
        raise InputError(f"{p.name}: cannot read TIFF image ({_short(e)})") from None
    return np.asarray(arr)


def _read_pillow(p: Path, max_cells: int, palette_colours: bool) -> np.ndarray:
    from PIL import Image

    try:
        with warnings.catch_warnings():
            # Size is checked against max_cells below; Pillow's own bomb warning is redundant.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img: Image.Image = Image.open(p)
        with img:
            bands = len(img.getbands())
            _check_size(p, (img.size[1], img.size[0]), max_cells, img.size[0] * img.size[1] * bands)
            mode = img.mode
            if mode == "1":
                img = img.convert("L")
            elif mode in ("P", "PA"):
                if palette_colours:
                    img = img.convert("RGBA" if _has_alpha(img) else "RGB")
                # else: np.asarray gives the palette indices, like tifffile does.
            elif mode not in ("L", "LA", "RGB", "RGBA", "I", "I;16", "I;16B", "I;16L", "F"):
                raise InputError(f"{p.name}: unsupported image mode {mode!r}")
            arr = np.array(img)
    except InputError:
        raise
    except Image.DecompressionBombError:
        raise InputError(f"{p.name}: image is too large for Pillow to open") from None
    except Exception as e:  # PIL.UnidentifiedImageError, OSError for truncated data, ...
        raise InputError(f"{p.name}: cannot read image ({_short(e)})") from None
    return arr


def _has_alpha(img: Any) -> bool:
    return img.mode == "PA" or "transparency" in img.info


def _to_greyscale(arr: np.ndarray, name: str) -> np.ndarray:
    """The greyscale values of an image array; refuses colour, transparency and non-integers."""
    if arr.ndim == 3:
        nch = arr.shape[2]
        if nch not in (1, 2, 3, 4):
            raise InputError(f"{name}: image has {nch} channels; expected a greyscale image")
        colour = arr[..., : (3 if nch >= 3 else 1)]
        if nch in (2, 4):
            alpha = arr[..., -1]
            full = np.iinfo(arr.dtype).max if arr.dtype.kind in "ui" else 1.0
            n_transparent = int((alpha != full).sum())
            if n_transparent:
                raise InputError(
                    f"{name}: image has {n_transparent} transparent pixel(s); a class raster "
                    "must be opaque"
                )
        grey = colour[..., 0]
        if colour.shape[2] == 3:
            differ = (colour[..., 1] != grey) | (colour[..., 2] != grey)
            if differ.any():
                y, x = np.argwhere(differ)[0]
                rgb = tuple(int(v) for v in colour[y, x])
                raise InputError(
                    f"{name}: colour image ({int(differ.sum())} pixel(s) with R, G, B not "
                    f"equal, e.g. cell ({x}, {y}) = {rgb}); a class raster must be greyscale"
                )
        arr = grey
    elif arr.ndim != 2:
        raise InputError(f"{name}: expected a 2-D image, got an array of shape {arr.shape}")
    if arr.dtype == np.bool_:
        return arr.astype(np.uint8) * 255
    if arr.dtype.kind == "f":
        if not np.isfinite(arr).all() or (arr != np.round(arr)).any():
            raise InputError(
                f"{name}: class raster has non-integer pixel values ({arr.dtype}); "
                "expected integer greyscale values"
            )
    elif arr.dtype.kind not in "ui":
        raise InputError(f"{name}: unsupported pixel type {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() > _MAX_GREY):
        raise InputError(
            f"{name}: pixel values must be in 0..{_MAX_GREY}, found {arr.min()}..{arr.max()}"
        )
    return arr.astype(np.uint8 if arr.max(initial=0) <= 255 else np.uint16)


# -- class rasters -----------------------------------------------------------------------------
def load_class_raster(
    path: str | os.PathLike[str],
    classes: ClassTable | str | os.PathLike[str],
    *,
    resolution: float | None = None,
    unknown_cost: float | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> CostGrid:
    """Load a greyscale class raster with its class table (a ClassTable or a table file).

    ``resolution`` defaults to the GeoTIFF's pixel size (its origin, yaw and CRS are kept too,
    see :mod:`filterplan.maps.geotiff`), else 1.0 m/cell; ``unknown_cost`` defaults to
    :func:`default_unknown_cost`.
    """
    p = Path(path)
    if isinstance(classes, ClassTable):
        table, table_name = classes, "the class table"
    else:
        table, table_name = read_class_table(classes), Path(classes).name
    if unknown_cost is not None and (
        isinstance(unknown_cost, bool)
        or not isinstance(unknown_cost, numbers.Real)
        or not np.isfinite(unknown_cost)
        or unknown_cost <= 0
    ):
        raise InputError(f"unknown_cost must be a finite number > 0, got {unknown_cost!r}")
    grey = _to_greyscale(read_image(p, max_cells=max_cells), p.name)
    geo = None
    if p.suffix.lower() in _TIFF_SUFFIXES:
        from filterplan.maps.geotiff import read_georeference

        geo = read_georeference(p, height=grey.shape[0])
        if geo is not None and geo.flip_rows:
            grey = np.ascontiguousarray(grey[::-1])

    values, inverse, counts = np.unique(grey, return_inverse=True, return_counts=True)
    by_grey = {c.greyscale: c for c in table.classes}
    missing = [(int(v), int(n)) for v, n in zip(values, counts, strict=True) if v not in by_grey]
    if missing:
        shown = ", ".join(f"{v} ({n} cells)" for v, n in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise InputError(
            f"{p.name}: {len(missing)} greyscale value(s) not in {table_name}: {shown}{more} "
            "(is it the right table? choose one with --classes)"
        )
    rows = [by_grey[int(v)] for v in values]
    is_unknown = np.array([c.is_unknown for c in rows])
    has_unknown_class = any(c.is_unknown for c in table.classes)
    prior = unknown_cost if unknown_cost is not None else default_unknown_cost(table)
    if is_unknown.any() and prior is None:
        raise InputError(
            f"{p.name}: cannot choose a cost for unknown cells: {table_name} has no passable "
            "class; pass unknown_cost"
        )
    cost_of = np.array(
        [
            (prior if c.is_unknown else (1.0 / c.max_speed if c.max_speed > 0 else np.inf))
            for c in rows
        ],
        dtype=np.float64,
    )
    inverse = inverse.reshape(grey.shape)
    try:
        return CostGrid(
            cost_of[inverse],
            resolution=(1.0 if geo is None else geo.resolution)
            if resolution is None
            else resolution,
            origin=(0.0, 0.0) if geo is None else geo.origin,
            yaw=0.0 if geo is None else geo.yaw,
            crs=None if geo is None else geo.crs,
            unknown=is_unknown[inverse] if has_unknown_class else None,
            unknown_cost=prior if has_unknown_class else None,
            classes=grey,
            class_table=table,
            name=p.stem,
            max_cells=max_cells,
        )
    except InputError as e:
        raise InputError(f"{p.name}: {e}") from None


def write_class_raster(
    grid: CostGrid,
    path: str | os.PathLike[str],
    *,
    table_path: str | os.PathLike[str] | None = None,
) -> tuple[Path, Path]:
    """Write the class raster (PNG, PGM or TIFF) and its table (default ``<stem>.classes.txt``).

    A TIFF carries the grid's georeferencing (GeoTIFF tags) unless the grid is at the defaults.

    A grid without classes, or whose costs no longer match its table, gets a table derived from
    its distinct costs. Returns (raster path, table path).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in RASTER_SUFFIXES:
        raise InputError(
            f"{p.name}: class rasters are written as {', '.join(RASTER_SUFFIXES)}, "
            f"not {p.suffix or 'no suffix'}"
        )
    tp = Path(table_path) if table_path is not None else p.with_name(p.stem + ".classes.txt")
    if grid.classes is not None and grid.class_table is not None and _table_matches(grid):
        raster = np.asarray(grid.classes)
        table = grid.class_table
    else:
        raster, table = _derive_classes(grid)
    raster = raster.astype(np.uint8 if raster.max(initial=0) <= 255 else np.uint16)
    extratags: list[Any] = []
    if suffix in _TIFF_SUFFIXES:
        from filterplan.maps.geotiff import georeference_tags

        extratags = georeference_tags(grid)
    # both files or neither: a raster beside a table that does not match it reads wrongly
    with files.Outputs() as outs:
        _write_image(outs.temp(p), raster, extratags, target=p)
        outs.write(tp, _table_text(table))
    return p, tp


def _table_matches(grid: CostGrid) -> bool:
    """Whether the grid's costs are still those its class table gives (unknown cells aside)."""
    assert grid.classes is not None and grid.class_table is not None
    by_grey = {c.greyscale: c for c in grid.class_table.classes}
    values, inverse = np.unique(grid.classes, return_inverse=True)
    if any(int(v) not in by_grey for v in values):
        return False
    rows = [by_grey[int(v)] for v in values]
    cost_of = np.array([1.0 / c.max_speed if c.max_speed > 0 else np.inf for c in rows])
    unknown_of = np.array([c.is_unknown for c in rows])
    inverse = inverse.reshape(grid.shape)
    expected = cost_of[inverse]
    known = ~unknown_of[inverse]
    return bool(np.array_equal(expected[known], grid.cost[known]))


def _derive_classes(grid: CostGrid) -> tuple[np.ndarray, ClassTable]:
    """One class per distinct finite cost, plus ``obstacle`` (0) and ``unknown`` (1)."""
    unknown = grid.unknown_mask & grid.passable
    known = grid.passable & ~unknown
    costs, inverse = np.unique(grid.cost[known], return_inverse=True)
    k = len(costs)
    if k + 2 > _MAX_GREY + 1:
        raise InputError(
            f"grid has {k} distinct costs, too many for a class raster; save it as .npy"
        )
    if k + 2 <= 256:
        # Spread 8-bit values so the image is readable: fastest terrain brightest.
        greys = np.round(np.linspace(255, 2, k)).astype(np.int64) if k > 1 else np.array([255])
    else:
        greys = np.arange(2, k + 2)
    raster = np.zeros(grid.shape, dtype=np.int64)
    raster[known] = greys[:k][inverse] if k else 0
    raster[unknown] = 1
    rows = [TerrainClass(greyscale=0, id=0, max_speed=0.0, name="obstacle")]
    rows += [
        TerrainClass(
            greyscale=int(g), id=i + 1, max_speed=1.0 / float(c), name=f"cost {float(c):.6g}"
        )
        for i, (g, c) in enumerate(zip(greys[:k], costs, strict=True))
    ]
    if unknown.any():
        speed = 1.0 / grid.unknown_cost if grid.unknown_cost else 0.0
        rows.append(TerrainClass(greyscale=1, id=k + 1, max_speed=speed, name="unknown"))
    return raster, ClassTable(classes=rows)


def _write_image(
    p: Path, arr: np.ndarray, extratags: list[Any] | None = None, target: Path | None = None
) -> None:
    """Write ``arr`` to ``p`` (a temporary file of ``target``, whose name errors use)."""
    target = p if target is None else target
    try:
        if p.suffix.lower() in _TIFF_SUFFIXES:
            import tifffile

            tifffile.imwrite(p, arr, photometric="minisblack", extratags=extratags or ())
        else:
            from PIL import Image

            # uint8 arrays become mode "L", uint16 ones "I;16" (16-bit PNG / PGM).
            Image.fromarray(np.ascontiguousarray(arr)).save(p)
    except OSError as e:
        raise InputError(f"cannot write {target}: {_short(e)}") from None


# -- small helpers -----------------------------------------------------------------------------
def _parse_int(text: str, where: str, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{where}: {what} must be an integer, got {text!r}") from None
    if value < 0:
        raise InputError(f"{where}: {what} must be >= 0, got {value}")
    return value


def _check_file(p: Path, what: str) -> None:
    files.check_input_file(p, what)


def _read_text(p: Path, what: str) -> str:
    return files.read_text(p, what)


def _check_size(p: Path, shape: tuple[int, ...], max_cells: int, pixel_bytes: int = 0) -> None:
    """Refuse an image by its header: empty, over max_cells, or too big to decode now."""
    n = int(np.prod(shape)) if len(shape) else 0
    if n == 0:
        raise InputError(f"{p.name}: image is empty")
    check_cells(n, max_cells, p.name)
    # the decoded pixels, whatever their type, on top of the class lookup and cost layers
    check_stage_memory(n, "read", p.name, extra_bytes=pixel_bytes)


def _short(e: BaseException) -> str:
    """A one-line description of an exception from a third-party reader."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__

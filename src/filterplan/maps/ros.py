"""ROS ``map_server`` maps: a YAML file naming an occupancy image (PGM/PNG/TIFF).

Pixels are read as nav2's ``map_server`` reads them (ROS 2 ``nav2_map_server/map_io.cpp``):
``shade`` = mean of R, G, B (alpha averaged in too in trinary mode) scaled to 0..1, occupancy
``p = 1 - shade`` (``shade`` if ``negate``). ``trinary``: p > occupied_thresh obstacle,
p < free_thresh free, else unknown. ``scale``: transparent pixels unknown, thresholds as trinary,
in between the occupancy ``rint((p - free) / (occupied - free) * 100)``. ``raw``: the pixel value
is the occupancy, 0..100, anything above 100 unknown. Occupancy 100 is an obstacle, 0 costs
``free_cost`` and 1..99 cost ``free_cost + (max_cost - free_cost) * occupancy / 100``.
``origin: [x, y, yaw]`` is the lower-left corner of the map and its rotation (radians,
counter-clockwise), kept as the grid's ``origin`` and ``yaw``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from filterplan import files
from filterplan.errors import InputError
from filterplan.files import shown
from filterplan.limits import MAX_COORDINATE, MAX_COST, MAX_RESOLUTION, MIN_COST, MIN_RESOLUTION
from filterplan.maps.classes import RASTER_SUFFIXES, _short, read_image
from filterplan.maps.grid import DEFAULT_MAX_CELLS, CostGrid

__all__ = ["load_ros_map", "write_ros_map", "occupancy_from_image", "MODES"]

#: map_server's image interpretation modes.
MODES = ("trinary", "scale", "raw")

_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")

# Pixel values map_saver writes; the thresholds below keep 205 clearly between free and occupied.
_FREE_PIXEL, _UNKNOWN_PIXEL, _OCCUPIED_PIXEL = 254, 205, 0
_WRITE_FREE_THRESH, _WRITE_OCCUPIED_THRESH = 0.1, 0.65


def load_ros_map(
    yaml_path: str | os.PathLike[str],
    *,
    free_cost: float = 1.0,
    unknown_cost: float | None = None,
    max_cost: float | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
) -> CostGrid:
    """Load a ROS map_server map (YAML + image) as a CostGrid.

    Free cells cost ``free_cost`` s/m, unknown cells ``unknown_cost`` (default 2 * free_cost),
    intermediate occupancies (scale/raw modes) up to ``max_cost`` (default 10 * free_cost).
    """
    yp = Path(yaml_path)
    free_cost = _positive(free_cost, "free_cost")
    unknown_cost = (
        2.0 * free_cost if unknown_cost is None else _positive(unknown_cost, "unknown_cost")
    )
    max_cost = 10.0 * free_cost if max_cost is None else _positive(max_cost, "max_cost")
    if max_cost < free_cost:
        raise InputError(f"max_cost ({max_cost}) must be >= free_cost ({free_cost})")
    meta = _read_yaml(yp)
    # relative to the YAML, an image suffix, a regular file: checked before anything is read
    image_path = files.resolve_data_path(
        meta["image"], yp, "key 'image'", RASTER_SUFFIXES, "map image"
    )
    with files.referenced(f"{yp.name}: image"):
        pixels = read_image(image_path, max_cells=max_cells, palette_colours=True)
    occ = occupancy_from_image(
        pixels,
        mode=meta["mode"],
        negate=meta["negate"],
        occupied_thresh=meta["occupied_thresh"],
        free_thresh=meta["free_thresh"],
        name=image_path.name,
    )
    unknown = occ < 0
    cost = free_cost + (max_cost - free_cost) * np.clip(occ, 0, 100) / 100.0
    cost[occ >= 100] = np.inf
    cost[unknown] = unknown_cost
    try:
        return CostGrid(
            cost,
            resolution=meta["resolution"],
            origin=(meta["origin"][0], meta["origin"][1]),
            yaw=meta["origin"][2],
            unknown=unknown,
            unknown_cost=unknown_cost,
            name=yp.stem,
            max_cells=max_cells,
        )
    except InputError as e:
        raise InputError(f"{yp.name}: {e}") from None


def occupancy_from_image(
    pixels: np.ndarray,
    *,
    mode: str = "trinary",
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.25,
    name: str = "image",
) -> np.ndarray:
    """Occupancy (int16: 0..100, -1 unknown) of image pixels, as nav2's map_server computes it."""
    if mode not in MODES:
        raise InputError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    arr = np.asarray(pixels)
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8) * 255
    if arr.dtype.kind not in "ui":
        raise InputError(f"{name}: unsupported pixel type {arr.dtype} for a ROS map image")
    # 16-bit sources arrive as uint16 or (Pillow mode "I") int32; both are scaled from 65535.
    full = 255.0 if arr.dtype == np.uint8 else 65535.0
    if arr.ndim == 2:
        arr = arr[..., None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 2, 3, 4):
        raise InputError(f"{name}: expected a greyscale or RGB(A) image, got shape {arr.shape}")
    nch = arr.shape[2]
    has_alpha = nch in (2, 4)
    colour = arr[..., : nch - 1 if has_alpha else nch].astype(np.float64)
    if colour.shape[2] == 1:
        colour = np.repeat(colour, 3, axis=2)
    alpha = arr[..., -1].astype(np.float64) if has_alpha else np.full(arr.shape[:2], full)
    if mode == "trinary" and has_alpha:
        # map_server averages alpha in with the colours in trinary mode ("existing behaviour").
        shade = (colour.sum(axis=2) + alpha) / 4.0 / full
    else:
        shade = colour.sum(axis=2) / 3.0 / full
    out = np.empty(shade.shape, dtype=np.int16)
    if mode == "raw":
        value = np.round(shade * 255.0)
        inside = (value >= 0) & (value <= 100)
        out[:] = -1
        out[inside] = value[inside].astype(np.int16)
        return out
    occ = shade if negate else 1.0 - shade
    occupied = occupied_thresh < occ
    free = occ < free_thresh
    if mode == "trinary":
        out[:] = -1
    else:
        ratio = (occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0
        out[:] = np.clip(np.rint(ratio), 0, 100).astype(np.int16)
    out[free] = 0
    out[occupied] = 100
    if mode == "scale":
        out[alpha != full] = -1
    return out


def write_ros_map(grid: CostGrid, yaml_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write a trinary map_server map: ``<stem>.pgm`` (free 254, unknown 205, obstacle 0) + YAML.

    Only obstacle / free / unknown survive; costs do not. Returns (yaml path, image path).
    """
    import yaml

    yp = Path(yaml_path)
    if yp.suffix.lower() not in (".yaml", ".yml"):
        raise InputError(f"{yp.name}: a ROS map is written as .yaml or .yml")
    ip = yp.with_suffix(".pgm")
    img = np.full(grid.shape, _FREE_PIXEL, dtype=np.uint8)
    img[grid.unknown_mask] = _UNKNOWN_PIXEL
    img[grid.obstacles] = _OCCUPIED_PIXEL
    meta = {
        "image": ip.name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(grid.origin[0]), float(grid.origin[1]), float(grid.yaw)],
        "negate": 0,
        "occupied_thresh": _WRITE_OCCUPIED_THRESH,
        "free_thresh": _WRITE_FREE_THRESH,
    }
    from PIL import Image

    text = yaml.safe_dump(meta, sort_keys=False, default_flow_style=None)
    # the YAML and its image together or neither
    with files.Outputs() as outs:
        try:
            Image.fromarray(img).save(outs.temp(ip), format="PPM")
        except OSError as e:
            raise InputError(f"cannot write ROS map image {ip}: {_short(e)}") from None
        outs.write(yp, text)
    return yp, ip


# -- YAML metadata -----------------------------------------------------------------------------
def _read_yaml(yp: Path) -> dict[str, Any]:
    # size, nesting and aliases bounded: a 479-byte file once expanded to gigabytes
    doc = files.load_yaml(yp, "ROS map YAML")
    if not isinstance(doc, dict):
        raise InputError(f"{yp.name}: expected a YAML mapping with keys {', '.join(_REQUIRED)}")
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise InputError(f"{yp.name}: missing key(s) {', '.join(repr(k) for k in missing)}")

    def bad(key: str, what: str) -> InputError:
        return InputError(f"{yp.name}: key {key!r} must be {what}, got {shown(doc[key])}")

    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise bad("image", "an image file name")
    resolution = _number(doc["resolution"])
    if resolution is None or not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        limits = f"metres per cell, {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g}"
        raise bad("resolution", f"a number > 0 ({limits})")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise bad("origin", "a list [x, y, yaw]")
    origin_f = [_number(v) for v in origin]
    if any(v is None or abs(v) > MAX_COORDINATE for v in origin_f):
        raise bad("origin", f"a list of three numbers [x, y, yaw] within +-{MAX_COORDINATE:g}")
    negate = doc["negate"]
    if isinstance(negate, bool):
        negate = int(negate)
    if negate not in (0, 1) or isinstance(negate, float):
        raise bad("negate", "0 or 1")
    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        v = _number(doc[key])
        if v is None or not 0 <= v <= 1:
            raise bad(key, "a number in [0, 1]")
        thresholds[key] = v
    if thresholds["free_thresh"] >= thresholds["occupied_thresh"]:
        raise InputError(
            f"{yp.name}: free_thresh ({thresholds['free_thresh']}) must be below "
            f"occupied_thresh ({thresholds['occupied_thresh']})"
        )
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(
            f"{yp.name}: key 'mode' must be one of {', '.join(MODES)}, got {shown(mode)}"
        )
    return {
        "image": image,
        "resolution": resolution,
        "origin": origin_f,
        "negate": bool(negate),
        "mode": mode,
        **thresholds,
    }


def _number(v: Any) -> float | None:
    """``v`` as a finite float, None for bools, strings and non-finite values."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def _positive(v: Any, name: str) -> float:
    f = _number(v)
    if f is None or not MIN_COST <= f <= MAX_COST:
        raise InputError(
            f"{name} must be a finite number > 0 (s/m, {MIN_COST:g} to {MAX_COST:g}), got {v!r}"
        )
    return f

"""GeoTIFF georeferencing: where a raster lies in the world, read into and written from a CostGrid.

A GeoTIFF maps raster corners ``(I, J)`` (column, row) to model coordinates by a
ModelTransformation (an affine map, possibly rotated) or by ModelPixelScale + ModelTiepoint
(north up). A CostGrid can hold any map whose two pixel axes are orthogonal and equally scaled:
``resolution`` is the pixel size, ``yaw`` the direction of the columns, ``origin`` the lower-left
corner. A north-up raster's rows run *down* (row 0 is the top, as in CostGrid); a raster whose
rows run *up* (a positive determinant, like the DFKI DEM grids and ROS maps) is flipped so that
row 0 is the top. Shear, unequal scales, ground control points and geographic (degree) or
non-metre coordinate systems cannot be represented and are refused with one line.

>>> geo = Georeference.from_matrix(((0.5, 0.0, 10.0), (0.0, -0.5, 20.0)), height=4)
>>> geo.resolution, geo.origin, geo.yaw, geo.flip_rows
(0.5, (10.0, 18.0), 0.0, False)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from filterplan.errors import InputError

__all__ = ["Georeference", "read_georeference", "georeference_tags", "check_crs"]

# TIFF tags (GeoTIFF 1.1).
_PIXEL_SCALE, _TIEPOINT, _TRANSFORMATION = 33550, 33922, 34264
_GEOKEYS, _GEO_DOUBLES, _GEO_ASCII = 34735, 34736, 34737
# GeoKeys.
_MODEL_TYPE, _RASTER_TYPE, _GEOGRAPHIC_TYPE, _PROJECTED_TYPE, _LINEAR_UNITS = (
    1024,
    1025,
    2048,
    3072,
    3076,
)
_PROJECTED, _GEOGRAPHIC, _GEOCENTRIC = 1, 2, 3
_PIXEL_IS_AREA, _PIXEL_IS_POINT = 1, 2
_USER_DEFINED = 32767
_METRE = 9001
# Relative tolerance for "equal scales" and "orthogonal axes": float32 tags are exact to ~1e-7.
_TOL = 1e-6


@dataclass(frozen=True)
class Georeference:
    """The georeferencing of a raster as a CostGrid holds it.

    ``flip_rows``: the raster's rows run up, so its row ``H - 1 - y`` is the grid's row ``y``.
    """

    resolution: float
    origin: tuple[float, float]
    yaw: float
    crs: str | None
    flip_rows: bool

    @classmethod
    def from_matrix(
        cls, m: Any, *, height: int, crs: str | None = None, name: str = "raster"
    ) -> Georeference:
        """From the 2 x 3 affine ``[[a, b, d], [e, f, h]]``: X = a I + b J + d, Y = e I + f J + h
        (``I``, ``J``: raster corner coordinates)."""
        (a, b, d), (e, f, h) = ((float(v) for v in row) for row in m)
        if not all(math.isfinite(v) for v in (a, b, d, e, f, h)):
            raise InputError(f"{name}: GeoTIFF transformation has non-finite values")
        su, sv = math.hypot(a, e), math.hypot(b, f)
        if su == 0 or sv == 0:
            raise InputError(f"{name}: GeoTIFF transformation is degenerate (a zero pixel size)")
        if abs(su - sv) > _TOL * max(su, sv):
            raise InputError(
                f"{name}: GeoTIFF pixels are not square ({su:.9g} x {sv:.9g} m); "
                "a CostGrid needs one resolution: resample the raster"
            )
        if abs(a * b + e * f) > _TOL * su * sv:
            shear = math.degrees(math.asin(min(1.0, abs(a * b + e * f) / (su * sv))))
            raise InputError(
                f"{name}: GeoTIFF transformation is sheared ({shear:.3g} deg between the pixel "
                "axes and a right angle); a CostGrid can only rotate: warp the raster"
            )
        yaw = math.atan2(e, a)
        if yaw == 0.0:
            yaw = 0.0  # no -0.0
        flip = a * f - b * e > 0
        # rows up: the corner of raster pixel (0, 0) is the grid's lower-left corner; rows down:
        # the lower-left corner is H rows below the top-left one
        origin = (d, h) if flip else (d + height * b, h + height * f)
        return cls(su, (origin[0] + 0.0, origin[1] + 0.0), yaw, crs, flip)


def read_georeference(path: str | Path, *, height: int | None = None) -> Georeference | None:
    """The georeferencing of a TIFF's first page, None when it has none; InputError if it
    cannot be represented (see the module docstring)."""
    import tifffile

    p = Path(path)
    try:
        with tifffile.TiffFile(p) as tif:
            page = tif.pages[0]
            tags = {
                code: page.tags[code].value
                for code in (_PIXEL_SCALE, _TIEPOINT, _TRANSFORMATION, _GEOKEYS, _GEO_ASCII)
                if code in page.tags
            }
            rows = int(page.shape[0]) if height is None else height
    except InputError:
        raise
    except Exception as e:  # tifffile raises many types for damaged files
        raise InputError(f"{p.name}: cannot read TIFF tags ({type(e).__name__}: {e})") from None
    if _TRANSFORMATION not in tags and _TIEPOINT not in tags:
        return None
    keys = _geokeys(tags.get(_GEOKEYS), p.name)
    crs = _crs_of(keys, p.name)
    if _TRANSFORMATION in tags:
        t = [float(v) for v in tags[_TRANSFORMATION]]
        if len(t) != 16:
            raise InputError(f"{p.name}: ModelTransformation must have 16 values, has {len(t)}")
        m = [[t[0], t[1], t[3]], [t[4], t[5], t[7]]]
    else:
        m = _from_tiepoint(tags, p.name)
    if keys.get(_RASTER_TYPE) == _PIXEL_IS_POINT:
        # the transformation places pixel centres at whole raster coordinates: shift to corners
        for row in m:
            row[2] -= 0.5 * (row[0] + row[1])
    return Georeference.from_matrix(m, height=rows, crs=crs, name=p.name)


def _from_tiepoint(tags: dict[int, Any], name: str) -> list[list[float]]:
    tie = [float(v) for v in tags[_TIEPOINT]]
    if len(tie) % 6 or not tie:
        raise InputError(f"{name}: ModelTiepoint must have 6 values per tie point")
    if len(tie) > 6:
        raise InputError(
            f"{name}: georeferenced by {len(tie) // 6} tie points (ground control points), "
            "which a CostGrid cannot represent: warp the raster to an affine grid"
        )
    if _PIXEL_SCALE not in tags:
        raise InputError(f"{name}: GeoTIFF has a tie point but no ModelPixelScale")
    scale = [float(v) for v in tags[_PIXEL_SCALE]]
    if len(scale) < 2:
        raise InputError(f"{name}: ModelPixelScale must have 3 values")
    i0, j0, _, x0, y0, _ = tie
    sx, sy = scale[0], scale[1]
    # Y decreases with the row for a positive sy (north up), the GeoTIFF convention
    return [[sx, 0.0, x0 - i0 * sx], [0.0, -sy, y0 + j0 * sy]]


def _geokeys(directory: Any, name: str) -> dict[int, int]:
    """Short-valued GeoKeys (the ones needed here) from a GeoKeyDirectory."""
    if directory is None:
        return {}
    v = [int(x) for x in directory]
    if len(v) < 4 or len(v) < 4 + 4 * v[3]:
        raise InputError(f"{name}: GeoKeyDirectory is truncated")
    out = {}
    for k in range(v[3]):
        key, location, _count, value = v[4 + 4 * k : 8 + 4 * k]
        if location == 0:
            out[key] = value
    return out


def _crs_of(keys: dict[int, int], name: str) -> str | None:
    model = keys.get(_MODEL_TYPE)
    if model == _GEOGRAPHIC:
        raise InputError(
            f"{name}: GeoTIFF is in geographic coordinates (degrees), not metres: "
            "reproject it to a projected CRS (e.g. UTM)"
        )
    if model == _GEOCENTRIC:
        raise InputError(f"{name}: GeoTIFF is in geocentric coordinates, not a map projection")
    units = keys.get(_LINEAR_UNITS)
    if units is not None and units not in (_METRE, _USER_DEFINED):
        raise InputError(
            f"{name}: GeoTIFF linear units are EPSG unit {units}, not metres: reproject it"
        )
    code = keys.get(_PROJECTED_TYPE)
    if model == _PROJECTED and code is not None and 0 < code < _USER_DEFINED:
        crs = f"EPSG:{code}"
        check_crs(crs, name)
        return crs
    # no EPSG code (user-defined or missing): the coordinates stay a local metric frame
    return None


def check_crs(crs: str, name: str = "crs") -> None:
    """Refuse a CRS that pyproj does not know or whose coordinates are not metres."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        c = CRS.from_user_input(crs)
    except CRSError:
        raise InputError(f"{name}: unknown coordinate reference system {crs!r}") from None
    if c.is_geographic:
        raise InputError(
            f"{name}: {crs} is geographic (degrees), not metres: use a projected CRS (e.g. UTM)"
        )
    units = {a.unit_name for a in c.axis_info[:2]}
    if units and units != {"metre"}:
        raise InputError(f"{name}: {crs} is in {', '.join(sorted(units))}, not metres")


def georeference_tags(grid: Any) -> list[tuple[int, str, int, Any, bool]]:
    """tifffile ``extratags`` that georeference ``grid`` (rows down, north up when yaw is 0).

    Empty for a grid at the defaults (1 m per cell at (0, 0), no yaw, no CRS).
    """
    if grid.resolution == 1.0 and grid.origin == (0.0, 0.0) and grid.yaw == 0.0 and not grid.crs:
        return []
    res, (ox, oy), h = grid.resolution, grid.origin, grid.height
    code = _USER_DEFINED
    if grid.crs:
        m = re.fullmatch(r"\s*EPSG:(\d+)\s*", grid.crs, flags=re.IGNORECASE)
        if m is None or not 0 < int(m.group(1)) < _USER_DEFINED:
            raise InputError(
                f"cannot write CRS {grid.crs!r} as GeoTIFF keys: only EPSG codes (EPSG:NNNN)"
            )
        code = int(m.group(1))
    tags: list[tuple[int, str, int, Any, bool]] = []
    if grid.yaw == 0.0:
        tags.append((_PIXEL_SCALE, "d", 3, (res, res, 0.0), True))
        tags.append((_TIEPOINT, "d", 6, (0.0, 0.0, 0.0, ox, oy + h * res, 0.0), True))
    else:
        c, s = math.cos(grid.yaw), math.sin(grid.yaw)
        # columns along (cos, sin), rows along (sin, -cos): down the rotated map
        tx, ty = ox - h * res * s, oy + h * res * c  # the top-left corner
        matrix: tuple[float, ...] = (res * c, res * s, 0.0, tx, res * s, -res * c, 0.0, ty)
        matrix += (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        tags.append((_TRANSFORMATION, "d", 16, matrix, True))
    keys = [(_MODEL_TYPE, 0, 1, _PROJECTED), (_RASTER_TYPE, 0, 1, _PIXEL_IS_AREA)]
    keys.append((_PROJECTED_TYPE, 0, 1, code))
    keys.append((_LINEAR_UNITS, 0, 1, _METRE))
    directory = [1, 1, 0, len(keys)] + [v for k in keys for v in k]
    tags.append((_GEOKEYS, "H", len(directory), tuple(directory), True))
    return tags

"""MovingAI benchmark formats: octile ``.map`` grids and ``.scen`` scenario lists.

A ``.map`` file is a header (``type octile``, ``height H``, ``width W``, ``map``) followed by H
rows of W symbols; a ``.scen`` file is ``version 1`` followed by one problem per line (bucket,
map, map width, map height, start x, start y, goal x, goal y, optimal length).
See https://movingai.com/benchmarks/formats.html.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from filterplan import files
from filterplan.errors import InputError
from filterplan.files import shown
from filterplan.limits import check_cells, check_stage_memory, integer
from filterplan.maps.grid import DEFAULT_MAX_CELLS, CostGrid

__all__ = [
    "PASSABLE_SYMBOLS",
    "BLOCKED_SYMBOLS",
    "read_movingai_map",
    "write_movingai_map",
    "Scenario",
    "read_scenarios",
    "write_scenarios",
]

#: Symbols read as free terrain of cost 1 (ground, ground, swamp).
PASSABLE_SYMBOLS = ".GS"
#: Symbols read as obstacles (out of bounds, out of bounds, trees). ``W`` (water) is blocked too
#: unless ``water_passable``.
BLOCKED_SYMBOLS = "@OT"


def _read_text(path: Path, what: str, max_bytes: int = files.MAX_TEXT_BYTES) -> str:
    # a FIFO, a device or a directory is refused before it is opened; size capped
    data = files.read_bytes(path, f"{what}", max_bytes)
    # latin-1 maps every byte to one character, so a stray byte becomes an "unknown symbol"
    # with its line and column instead of a decoding error.
    return data.decode("latin-1")


def _header_int(fname: str, lineno: int, key: str, value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        raise InputError(
            f"{fname}:{lineno}: {key} must be an integer, got {shown(value)}"
        ) from None
    if n <= 0:
        raise InputError(f"{fname}:{lineno}: {key} must be > 0, got {n}")
    return n


def read_movingai_map(
    path: str | Path, *, water_passable: bool = False, max_cells: int = DEFAULT_MAX_CELLS
) -> CostGrid:
    """Read an octile ``.map`` file into a CostGrid (free cells cost 1, resolution 1)."""
    path = Path(path)
    fname = str(path)
    max_cells = integer(max_cells, "max_cells", lo=1)
    # a row is at most its symbols and "\r\n": a bigger file cannot be a map within max_cells
    lines = _read_text(path, "map", 2 * max_cells + 3 * 65536).splitlines()
    header: dict[str, tuple[int, str]] = {}
    i = 0
    while True:
        if i >= len(lines):
            raise InputError(f"{fname}: header ends before the 'map' line (file truncated?)")
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line == "map":
            break
        parts = line.split()
        if len(parts) != 2 or parts[0] not in ("type", "height", "width"):
            raise InputError(
                f"{fname}:{i}: malformed header line {shown(line)} "
                "(expected 'type octile', 'height H', 'width W' then 'map')"
            )
        if parts[0] in header:
            raise InputError(f"{fname}:{i}: duplicate header field {parts[0]!r}")
        header[parts[0]] = (i, parts[1])
    for key in ("type", "height", "width"):
        if key not in header:
            raise InputError(f"{fname}: header has no '{key}' line before 'map'")
    tline, tvalue = header["type"]
    if tvalue != "octile":
        raise InputError(
            f"{fname}:{tline}: map type {shown(tvalue)} is not supported (only octile)"
        )
    height = _header_int(fname, header["height"][0], "height", header["height"][1])
    width = _header_int(fname, header["width"][0], "width", header["width"][1])
    check_cells(height * width, max_cells, fname)
    check_stage_memory(height * width, "read", fname)
    rows = lines[i : i + height]
    first = i + 1  # line number of the first map row
    if len(rows) < height:
        raise InputError(
            f"{fname}: expected {height} map rows after the header, found {len(rows)} "
            "(file truncated?)"
        )
    for k, extra in enumerate(lines[i + height :]):
        if extra.strip():
            raise InputError(
                f"{fname}:{i + height + k + 1}: extra line after the {height} map rows "
                f"(height says {height})"
            )
    table = np.full(256, -1, dtype=np.int8)  # -1 unknown, 0 blocked, 1 passable
    for ch in PASSABLE_SYMBOLS:
        table[ord(ch)] = 1
    for ch in BLOCKED_SYMBOLS:
        table[ord(ch)] = 0
    table[ord("W")] = 1 if water_passable else 0
    cells = np.empty((height, width), dtype=np.int8)
    for r, row in enumerate(rows):
        row = row.rstrip()
        if len(row) != width:
            raise InputError(
                f"{fname}:{first + r}: map row {r} has {len(row)} symbols, width says {width}"
            )
        codes = table[np.frombuffer(row.encode("latin-1"), dtype=np.uint8)]
        if (codes < 0).any():
            col = int(np.argmax(codes < 0))
            raise InputError(
                f"{fname}:{first + r}: unknown map symbol {shown(row[col])} at column {col + 1} "
                f"(cell ({col}, {r}))"
            )
        cells[r] = codes
    cost = np.where(cells == 1, 1.0, np.inf)
    return CostGrid(cost, resolution=1.0, name=path.stem, max_cells=max_cells)


def write_movingai_map(grid: CostGrid, path: str | Path) -> None:
    """Write the grid as an octile ``.map`` (obstacles ``@``, every passable cell ``.``)."""
    symbols = np.where(grid.passable, ord("."), ord("@")).astype(np.uint8)
    body = "\n".join(row.tobytes().decode("ascii") for row in symbols)
    text = f"type octile\nheight {grid.height}\nwidth {grid.width}\nmap\n{body}\n"
    files.atomic_write(path, text.encode("ascii"))


class Scenario(BaseModel):
    """One MovingAI problem: start and goal cells on a map, with the optimal path length."""

    model_config = ConfigDict(frozen=True)

    bucket: int
    map: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float
    #: ``map`` resolved against the folder of the ``.scen`` file it was read from.
    map_path: Path | None = None

    @property
    def no_path(self) -> bool:
        """True for problems marked unsolvable (length 0 between two different cells)."""
        return self.optimal_length == 0 and self.start != self.goal


_COLUMNS = ("bucket", "map", "width", "height", "start x", "start y", "goal x", "goal y")


def read_scenarios(path: str | Path) -> list[Scenario]:
    """Read a ``version 1`` ``.scen`` file; InputError naming the line for malformed entries."""
    path = Path(path)
    fname = str(path)
    lines = _read_text(path, "scenario").splitlines()
    k = 0
    while k < len(lines) and not lines[k].strip():
        k += 1
    if k == len(lines):
        raise InputError(f"{fname}: empty scenario file (expected 'version 1')")
    head = lines[k].split()
    if len(head) != 2 or head[0] != "version" or head[1] not in ("1", "1.0"):
        raise InputError(f"{fname}:{k + 1}: expected 'version 1', got {shown(lines[k].strip())}")
    folder = path.resolve().parent
    out: list[Scenario] = []
    for lineno, line in enumerate(lines[k + 1 :], start=k + 2):
        if not line.strip():
            continue
        fields = line.rstrip("\r\n").split("\t") if "\t" in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 9:
            raise InputError(f"{fname}:{lineno}: expected 9 columns, found {len(fields)}")
        ints: list[int] = []
        for col, name in enumerate(_COLUMNS):
            if col == 1:
                continue
            try:
                ints.append(int(fields[col]))
            except ValueError:
                raise InputError(
                    f"{fname}:{lineno}: {name} must be an integer, got {shown(fields[col])}"
                ) from None
        bucket, width, height, sx, sy, gx, gy = ints
        try:
            length = float(fields[8])
        except ValueError:
            raise InputError(
                f"{fname}:{lineno}: optimal length must be a number, got {shown(fields[8])}"
            ) from None
        if not np.isfinite(length) or length < 0:
            raise InputError(
                f"{fname}:{lineno}: optimal length must be >= 0, got {shown(fields[8])}"
            )
        if width <= 0 or height <= 0:
            raise InputError(f"{fname}:{lineno}: map size {width}x{height} must be positive")
        for what, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < width and 0 <= y < height):
                raise InputError(
                    f"{fname}:{lineno}: {what} ({x}, {y}) is outside the {width}x{height} map"
                )
        if not fields[1]:
            raise InputError(f"{fname}:{lineno}: empty map name")
        if not fields[1].lower().endswith(".map") or "\x00" in fields[1]:
            # the column names the map to read: only a .map file, never any file at all
            raise InputError(
                f"{fname}:{lineno}: map column must name a .map file, got {fields[1]!r}"
            )
        out.append(
            Scenario(
                bucket=bucket,
                map=fields[1],
                width=width,
                height=height,
                start=(sx, sy),
                goal=(gx, gy),
                optimal_length=length,
                map_path=(folder / fields[1]).resolve(),
            )
        )
    return out


def _format_length(value: float) -> str:
    # Six significant digits, like the published files (C++ stream default precision).
    return f"{value:g}"


def write_scenarios(scenarios: Any, path: str | Path) -> None:
    """Write scenarios as a ``version 1`` ``.scen`` file (tab separated, lengths as ``%g``)."""
    rows = ["version 1"]
    for s in scenarios:
        rows.append(
            "\t".join(
                [
                    str(s.bucket),
                    s.map,
                    str(s.width),
                    str(s.height),
                    str(s.start[0]),
                    str(s.start[1]),
                    str(s.goal[0]),
                    str(s.goal[1]),
                    _format_length(s.optimal_length),
                ]
            )
        )
    files.atomic_write(path, "\n".join(rows) + "\n")

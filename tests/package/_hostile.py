"""Helpers of the hostile-input tests: the CLI in a capped subprocess, bombs made at test time.

The caps (60 s, 2 GB of address space) are guards that turn a hang or a blow-up into a failure;
they are not speed assertions.
"""

from __future__ import annotations

import hashlib
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import filterplan

CAP_SECONDS = 60
CAP_BYTES = 2 << 30
SRC = str(Path(filterplan.__file__).resolve().parents[1])


def _caps() -> None:  # runs in the child, before exec
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (CAP_BYTES, CAP_BYTES))


def env(**extra: str) -> dict[str, str]:
    """The environment of a child: this checkout's filterplan first on the path."""
    e = dict(os.environ)
    e["PYTHONPATH"] = SRC + os.pathsep + e.get("PYTHONPATH", "")
    e.update(extra)
    return e


@dataclass
class Result:
    code: int
    out: str
    err: str


def cli(*args: str, cwd: Path, **extra_env: str) -> Result:
    """Run ``filterplan ARGS`` under the caps; a hang fails the test (TimeoutExpired)."""
    p = subprocess.run(
        [sys.executable, "-m", "filterplan.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=CAP_SECONDS,
        preexec_fn=_caps,
        env=env(**extra_env),
    )
    return Result(p.returncode, p.stdout, p.stderr)


def start(*args: str, cwd: Path) -> subprocess.Popen:
    """Start ``filterplan ARGS`` under the caps (for signal tests)."""
    return subprocess.Popen(
        [sys.executable, "-m", "filterplan.cli", *map(str, args)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_caps,
        env=env(),
    )


def interrupt_when_busy(proc: subprocess.Popen, cpu_seconds: float) -> Result:
    """Send SIGINT once the child has used ``cpu_seconds`` of CPU (it is then past start-up
    and inside the work), then wait for it."""
    deadline = time.monotonic() + CAP_SECONDS
    while proc.poll() is None and _cpu(proc.pid) < cpu_seconds:
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError("the command never got busy")
        time.sleep(0.05)
    assert proc.poll() is None, "the command ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=CAP_SECONDS)
    return Result(proc.returncode, out, err)


def _cpu(pid: int) -> float:
    """User + system CPU seconds of a process and its threads (Linux /proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_line_error(r: Result, code: int = 2) -> str:
    """Assert ``r`` failed with ``code`` and exactly one line on stderr; returns that line."""
    assert r.code == code, (r.code, r.err[-2000:])
    assert "Traceback" not in r.err, r.err[-2000:]
    assert r.err.count("\n") == 1 and r.err.endswith("\n"), r.err[-2000:]
    return r.err.strip()


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` with a hash of its content (to show nothing changed)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.is_symlink():
            out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


# -- bombs (small files that declare or expand to something huge) -----------------------------
def png_bomb(path: Path, width: int, height: int) -> Path:
    """A valid greyscale PNG of ``width`` x ``height`` zero pixels, compressed to almost nothing
    (10000 x 10000 is about 100 KB); written row by row, never held whole in memory."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    z = zlib.compressobj(9)
    row = bytes(width + 1)  # filter byte 0, then the pixels
    parts = [z.compress(row) for _ in range(height)]
    idat = b"".join(parts) + z.flush()
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )
    return path


def tiff_bomb(path: Path, width: int, height: int) -> Path:
    """A 16 x 16 TIFF whose header claims ``width`` x ``height`` pixels."""
    import numpy as np
    import tifffile

    tifffile.imwrite(path, np.zeros((16, 16), np.uint8))
    with tifffile.TiffFile(path, mode="r+b") as tif:
        page = tif.pages[0]
        page.tags["ImageWidth"].overwrite(width)
        page.tags["ImageLength"].overwrite(height)
    return path


def npy_bomb(path: Path, shape: tuple[int, int]) -> Path:
    """A .npy header declaring a float64 array of ``shape`` and no data at all."""
    import numpy as np

    with path.open("wb") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f8", "fortran_order": False, "shape": shape}
        )
    return path


def yaml_laughs(levels: int = 9, fan: int = 9) -> str:
    """'Billion laughs': each level aliases the previous one ``fan`` times (about 600 bytes)."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * fan)}]"]
    for i in range(1, levels + 1):
        lines.append(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * fan)}]")
    return "\n".join(lines) + "\n"

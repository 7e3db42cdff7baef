"""A read-only installed copy used by a user without a writable home still plans.

numba caches compiled kernels beside their sources or in ``~/.cache``; when neither is
writable every kernel failed ("cannot cache function ...: no locator available").
``filterplan._numba_cache`` then points numba at a private folder of the user. The copy is
made read-only and run without privileges: as root, with every capability dropped (setpriv),
so that file modes apply as to anyone else.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import filterplan

SRC = Path(filterplan.__file__).resolve().parent
MAP = Path(__file__).resolve().parents[2] / "domains" / "outdoor" / "outdoor.png"
KERNEL = "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"


def _unprivileged() -> list[str]:
    if os.getuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: cannot drop the privileges")
    return [setpriv, "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs"]


def _read_only(root: Path) -> None:
    for p in [root, *root.rglob("*")]:
        mode = stat.S_IMODE(p.stat().st_mode) & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH)
        p.chmod(mode)


@pytest.fixture
def installed(tmp_path: Path):
    """A read-only copy of the package (no compiled caches) and a private temp folder."""
    site = tmp_path / "site"
    shutil.copytree(SRC, site / "filterplan", ignore=shutil.ignore_patterns("__pycache__"))
    (site / "kernel_probe.py").write_text(KERNEL)
    shutil.copy(MAP, site / "map.png")
    shutil.copy(MAP.with_name("outdoor_classes.txt"), site / "map_classes.txt")
    _read_only(site)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    yield site, tmp
    for p in [site, *site.rglob("*")]:
        p.chmod(stat.S_IMODE(p.stat().st_mode) | stat.S_IWUSR)


def _run(site: Path, tmp: Path, code: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(PYTHONPATH=str(site), HOME="/proc/nonexistent", TMPDIR=str(tmp))
    return subprocess.run(
        [*_unprivileged(), sys.executable, "-c", code],
        cwd=site,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,  # compiling every kernel from scratch: about 20 s here
    )


def test_the_copy_really_is_unwritable(installed):
    site, tmp = installed
    # without filterplan's configuration numba has nowhere to cache: the setting is hostile
    r = _run(site, tmp, "import kernel_probe; print(kernel_probe.twice(2))")
    assert r.returncode != 0 and "no locator available" in r.stderr


def test_read_only_copy_plans(installed):
    site, tmp = installed
    code = (
        "import filterplan, kernel_probe\n"
        "from filterplan.cli import main\n"
        "assert kernel_probe.twice(2) == 4\n"
        "raise SystemExit(main(['plan', 'map.png', '--resolution', '0.5', '--start', '20,279',"
        " '--goal', '379,20', '--json']))\n"
    )
    r = _run(site, tmp, code)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads(r.stdout.strip().splitlines()[-1])["sequences"] >= 1
    # the kernels went to a private folder of this user in its temporary directory
    caches = list(tmp.glob("filterplan-numba-*"))
    assert len(caches) == 1 and stat.S_IMODE(caches[0].stat().st_mode) == 0o700
    assert any(caches[0].rglob("*.nbi"))

"""Where numba caches the compiled kernels: never a place that makes them fail.

Kernels are compiled with ``cache=True``. numba caches next to the sources (``__pycache__``)
when that folder is writable, else in the user's cache folder (``~/.cache/numba``); when neither
is writable (a read-only installed copy run by a user without a home, e.g. ``nobody``) every
kernel fails with "cannot cache function ...: no locator available". :func:`configure` runs from
``filterplan/__init__.py``, before any kernel module imports numba, and in that case points
``NUMBA_CACHE_DIR`` at a private folder of this user (``$XDG_CACHE_HOME/filterplan/numba``,
else a 0700 folder of the user in the temporary directory). It costs two ``os.access`` calls
when the package folder is writable::

    >>> configure()  # idempotent
"""

from __future__ import annotations

import os
import sys

__all__ = ["configure", "cache_dir_in_use"]

_PACKAGE = os.path.dirname(os.path.abspath(__file__))
# the folders holding compiled kernels (numba caches next to each source file)
_KERNEL_DIRS = ("navigation", "corridors", "bench")


def _writable(folder: str) -> bool:
    """Whether numba could create its cache files in ``folder`` (made if missing)."""
    probe = folder
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            return False
        probe = parent
    return os.path.isdir(probe) and os.access(probe, os.W_OK | os.X_OK)


def _in_tree_ok() -> bool:
    return all(_writable(os.path.join(_PACKAGE, d, "__pycache__")) for d in _KERNEL_DIRS)


def _user_cache_base() -> str | None:
    """numba's user-wide cache folder on this platform (its appdirs rule, Linux and macOS)."""
    home = os.path.expanduser("~")
    if sys.platform == "darwin":
        return os.path.join(home, "Library", "Caches")
    if os.name == "nt":
        local = os.environ.get("LOCALAPPDATA")
        return local or None
    # as numba's appdirs: an empty XDG_CACHE_HOME means a *relative* folder, in the cwd
    return os.getenv("XDG_CACHE_HOME", os.path.join(home, ".cache"))


def _private_dir(path: str) -> bool:
    """Make ``path`` (mode 0700) or accept it if it is already ours and private."""
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return False
    import stat

    # a folder someone else owns or can write could hold planted cache files (pickles)
    own = not hasattr(os, "getuid") or st.st_uid == os.getuid()
    return (
        stat.S_ISDIR(st.st_mode)
        and own
        and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
        and os.access(path, os.W_OK | os.X_OK)
    )


def _fallback_dir() -> str:
    base = _user_cache_base()
    if base is not None and os.path.isabs(base) and _writable(base):
        path = os.path.join(base, "filterplan", "numba")
        if _private_dir(path):
            return path
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    path = os.path.join(tempfile.gettempdir(), f"filterplan-numba-{uid}")
    if _private_dir(path):
        return path
    # nothing shared is safe: a fresh private folder (the cache lives as long as the process)
    return tempfile.mkdtemp(prefix="filterplan-numba-")


def configure() -> None:
    """Point numba's cache at a writable private folder when its defaults would fail."""
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured:
        if _writable(configured):
            return  # the user's choice, and it works
    elif _in_tree_ok():
        return
    else:
        base = _user_cache_base()
        if base is not None and _writable(os.path.join(base, "numba")):
            return  # numba's own user-wide locator will work
    path = _fallback_dir()
    os.environ["NUMBA_CACHE_DIR"] = path
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before filterplan: its configuration is already read
        numba.config.CACHE_DIR = path


def cache_dir_in_use() -> str | None:
    """``NUMBA_CACHE_DIR`` when configure() (or the user) set one, else None (numba's default)."""
    return os.environ.get("NUMBA_CACHE_DIR") or None

"""Where filterplan's data lives: the packaged domains and the optional external data folder.

Two kinds of data, one function each:

- **Packaged domains** (:func:`domain_path`): the default outdoor map and the mission scenarios
  the code itself needs (``domains/outdoor``, ``domains/scenarios`` of the repository). They
  travel with the wheel as package data and are read through :mod:`importlib.resources`, so
  they are found whether filterplan runs from a source checkout or from an installed wheel. In
  a checkout ``src/filterplan/_domains`` is a link to ``domains/``, the folder people browse;
  the build copies the files the code needs (``pyproject.toml``, package data).
- **External data** (:func:`data_dir`, :func:`data_path`): the DFKI test track and the
  MovingAI maps, too big to ship and optional. ``$FILTERPLAN_DATA`` names the folder; without
  it, ``../shared/data`` beside the source checkout (or, for an installed copy, beside the
  current folder) is used when it exists. The demo, the bench and the tests all ask here.

Examples
--------
>>> from filterplan.resources import domain_path
>>> domain_path("outdoor", "outdoor.png").name
'outdoor.png'
>>> sorted(p.name for p in domain_path("scenarios").glob("*.yaml"))[:2]
['crossroads.yaml', 'dfki.yaml']
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from filterplan.errors import InputError

__all__ = ["DATA_ENV", "data_dir", "data_path", "domain_path", "source_checkout"]

#: Environment variable naming the external data folder (DFKI track, MovingAI maps).
DATA_ENV = "FILTERPLAN_DATA"

_PACKAGED = "_domains"


def domain_path(*parts: str) -> Path:
    """Path of a packaged domain file or folder, e.g. ``domain_path("scenarios", "x.yaml")``.

    Parameters
    ----------
    *parts : str
        Path components below the domains folder (``"outdoor"``, ``"scenarios"``, ...).

    Returns
    -------
    Path
        A path on the file system (scenario files name their maps relative to themselves, so
        the folder layout of ``domains/`` is kept).

    Raises
    ------
    InputError
        When the file is not part of this installation (the name is wrong, or the package was
        installed without its data).

    Examples
    --------
    >>> from filterplan.resources import domain_path
    >>> (domain_path("outdoor") / "outdoor_classes.txt").is_file()
    True
    """
    root = resources.files("filterplan") / _PACKAGED
    target = root.joinpath(*parts) if parts else root
    if not isinstance(target, Path):  # e.g. a zipped install: scenarios need real folders
        raise InputError(f"filterplan's packaged data is not on a file system ({target})")
    if not target.exists():
        name = "/".join(parts) or "the domains folder"
        raise InputError(f"packaged domain file {name!r} not found in {root}")
    return target


def source_checkout() -> Path | None:
    """Root of the source checkout filterplan runs from, or None for an installed copy.

    Examples
    --------
    >>> from filterplan.resources import source_checkout
    >>> root = source_checkout()
    >>> root is None or (root / "pyproject.toml").is_file()
    True
    """
    package = Path(__file__).resolve().parent
    root = package.parents[1]
    # src layout: <root>/src/filterplan with the project's pyproject.toml at <root>
    if package.parent.name == "src" and (root / "pyproject.toml").is_file():
        return root
    return None


def data_dir(*, required: bool = False) -> Path | None:
    """The external data folder: ``$FILTERPLAN_DATA``, else ``../shared/data``.

    ``../shared/data`` is taken beside the source checkout when filterplan runs from one,
    beside the current folder otherwise.

    Parameters
    ----------
    required : bool
        Raise instead of returning None when no folder is found.

    Returns
    -------
    Path or None
        The folder, or None when there is none (the data is optional).

    Raises
    ------
    InputError
        When ``$FILTERPLAN_DATA`` is set but is not a folder (a wrong setting is never
        ignored), or when ``required`` and no folder is found.

    Examples
    --------
    >>> from unittest import mock
    >>> from filterplan.resources import data_dir
    >>> with mock.patch.dict("os.environ", {"FILTERPLAN_DATA": "/nonexistent/data"}):
    ...     data_dir()
    Traceback (most recent call last):
    ...
    filterplan.errors.InputError: FILTERPLAN_DATA=/nonexistent/data is not a folder
    """
    env = os.environ.get(DATA_ENV)
    if env:
        p = Path(env).expanduser()
        if not p.is_dir():
            raise InputError(f"{DATA_ENV}={env} is not a folder")
        return p
    base = source_checkout() or Path.cwd()
    p = base.parent / "shared" / "data"
    if p.is_dir():
        return p
    if required:
        raise InputError(f"the external data folder is needed: set {DATA_ENV} (tried {p})")
    return None


def data_path(*parts: str) -> Path | None:
    """A file or folder of the external data (``data_path("dfki_test_track")``), or None.

    None when there is no data folder or the entry is missing from it; a wrong
    ``$FILTERPLAN_DATA`` raises :class:`~filterplan.errors.InputError` (see :func:`data_dir`).

    Examples
    --------
    >>> from filterplan.resources import data_path
    >>> p = data_path("dfki_test_track", "terrain.tif")
    >>> p is None or p.is_file()
    True
    """
    d = data_dir()
    if d is None:
        return None
    p = d.joinpath(*parts)
    return p if p.exists() else None

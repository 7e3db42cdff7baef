"""A working directory of its own for a planner engine run.

Fast Downward's driver (and so SymK's) translates the task into ``output.sas`` in the *current
working directory*. Two planner runs started from one directory at the same time — two bench
workers, two notebooks, a mission and a test — then overwrite each other's task: one fails
(``INTERNAL_ERROR``) or, worse, reads the other's and returns its plan. A mission's surveys
then depended on what else the machine was doing (family world 135: 1225.9 s alone, 1273.0 or
1321.5 s with other missions running beside it). Every planner run of filterplan
(``symbolic.engines``, the survey planners of ``missions``) is inside :func:`private_workdir`.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["private_workdir"]


@contextmanager
def private_workdir() -> Iterator[str]:
    """Change into a fresh temporary directory for the duration of the block, then back (and
    remove it). The working directory is the process's: do not run planners in threads.

    >>> import os
    >>> here = os.getcwd()
    >>> with private_workdir() as d:
    ...     os.getcwd() == d != here
    True
    >>> os.getcwd() == here
    True
    """
    back = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="filterplan-planner-") as d:
        os.chdir(d)
        try:
            yield os.getcwd()
        finally:
            os.chdir(back)

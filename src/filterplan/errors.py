"""Exceptions shared by every stage.

The CLI maps :class:`InputError` to exit code 2 and :class:`NoPathError` to exit code 1; both
carry a one-line message meant for the user.
"""

from __future__ import annotations

__all__ = ["FilterplanError", "InputError", "NoPathError"]


class FilterplanError(Exception):
    """Base class of every error filterplan raises on purpose.

    Examples
    --------
    >>> from filterplan.errors import FilterplanError, InputError, NoPathError
    >>> issubclass(InputError, FilterplanError) and issubclass(NoPathError, FilterplanError)
    True
    """

    exit_code = 2


class InputError(FilterplanError, ValueError):
    """Bad input: a file, a value or a parameter that cannot be used as given.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.errors import InputError
    >>> from filterplan.maps import CostGrid
    >>> try:
    ...     CostGrid(np.ones((3, 3))).check_cell((5, 1), "start")
    ... except InputError as e:
    ...     print(e)
    start (5, 1) is outside the map (width 3, height 3)
    """

    exit_code = 2


class NoPathError(FilterplanError):
    """The goal cannot be reached from the start (a valid answer, not a bug).

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.errors import NoPathError
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.navigation import shortest_path
    >>> cost = np.ones((3, 3))
    >>> cost[:, 1] = np.inf                           # a wall across the map
    >>> try:
    ...     shortest_path(CostGrid(cost), (0, 1), (2, 1))
    ... except NoPathError as e:
    ...     print(e)
    goal (2, 1) cannot be reached from start (0, 1)
    """

    exit_code = 1

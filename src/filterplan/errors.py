"""Exceptions shared by every stage.

The CLI maps :class:`InputError` to exit code 2 and :class:`NoPathError` to exit code 1; both
carry a one-line message meant for the user.
"""

from __future__ import annotations

__all__ = ["FilterplanError", "InputError", "NoPathError"]


class FilterplanError(Exception):
    """Base class of every error filterplan raises on purpose."""

    exit_code = 2


class InputError(FilterplanError, ValueError):
    """Bad input: a file, a value or a parameter that cannot be used as given."""

    exit_code = 2


class NoPathError(FilterplanError):
    """The goal cannot be reached from the start (a valid answer, not a bug)."""

    exit_code = 1

"""Margins: how far above the optimum a near-optimal path may cost.

A margin is seconds (``25.0``), a share of the optimum (``"10%"``) or k standard deviations of
the optimal path's cost (``"2sigma"``). Parsing lives here, below every stage, so that input
limits (:mod:`filterplan.limits`), the CLI and the corridor planner share one rule.

Examples
--------
>>> from filterplan.margins import parse_margin
>>> m = parse_margin("10%")
>>> m.kind, m.value, str(m)
('ratio', 0.1, '10%')
>>> m.seconds(optimal=250.0)
25.0
"""

from __future__ import annotations

import math
import re
from typing import Literal

from pydantic import BaseModel, ConfigDict

from filterplan.errors import InputError

__all__ = ["Margin", "parse_margin"]

_SIGMA = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(?:sigma|σ)\s*$")


class Margin(BaseModel):
    """How far above the optimum a path may be: seconds, a ratio of the optimum, or k sigma.

    Examples
    --------
    >>> from filterplan.margins import Margin
    >>> Margin(kind="sigma", value=2.0).seconds(optimal=100.0, sigma=3.0)
    6.0
    """

    model_config = ConfigDict(frozen=True)

    kind: Literal["absolute", "ratio", "sigma"]
    value: float

    def seconds(self, optimal: float, sigma: float | None = None) -> float:
        """The margin in seconds for a given optimal cost (and its standard deviation)."""
        if self.kind == "absolute":
            return self.value
        if self.kind == "ratio":
            return self.value * optimal
        if sigma is None:
            raise InputError("a sigma margin needs a map with per-cell cost standard deviations")
        return self.value * sigma

    def __str__(self) -> str:
        if self.kind == "ratio":
            return f"{self.value * 100:g}%"
        if self.kind == "sigma":
            return f"{self.value:g}sigma"
        return f"{self.value:g}"


def parse_margin(value: str | float | int | Margin) -> Margin:
    """Parse ``25.0`` (seconds), ``"10%"`` (of the optimum) or ``"2sigma"``; InputError if bad.

    Examples
    --------
    >>> from filterplan.margins import parse_margin
    >>> str(parse_margin(25)), str(parse_margin("10%")), str(parse_margin("2sigma"))
    ('25', '10%', '2sigma')
    """
    if isinstance(value, Margin):
        return value
    if isinstance(value, bool):
        raise InputError(f"margin must be seconds, a percentage or k sigma, got {value!r}")
    if isinstance(value, int | float):
        kind, v = "absolute", float(value)
    else:
        text = str(value).strip()
        m = _SIGMA.match(text)
        try:
            if text.endswith("%"):
                kind, v = "ratio", float(text[:-1]) / 100.0
            elif m:
                kind, v = "sigma", float(m.group(1))
            else:
                kind, v = "absolute", float(text)
        except ValueError:
            raise InputError(
                f"margin {value!r} does not parse: use seconds (25.0), a percentage (10%) "
                "or k sigma (2sigma)"
            ) from None
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"margin must be > 0 and finite, got {value!r}")
    return Margin(kind=kind, value=v)

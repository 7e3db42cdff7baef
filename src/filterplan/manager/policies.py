"""Choice policies: how the rover picks among its options at a decision.

At every decision (an end region with several ways on, or new information on the way) the
executor builds a :class:`ChoiceView`: per option — a crossing to start, turning back, waiting
for a survey result — its optimistic cost (unknown regions presumed clear), its expected cost
(:func:`filterplan.manager.decisions.evaluate`), the bottleneck width of its crossing and how
many near-optimal sequences of the plan graph stay open through it. A policy turns the view
into a :class:`Decision`.

>>> view = ChoiceView("here", 0.0, [OptionView("c1", "edge", 10.0, 17.0, 2.0, 1),
...                                   OptionView("c2", "edge", 14.0, 14.0, 1.0, 3)])
>>> get_policy("informed").choose(view).option, get_policy("cheapest").choose(view).option
('c2', 'c1')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from filterplan.errors import InputError

__all__ = [
    "OptionView",
    "ChoiceView",
    "Decision",
    "Policy",
    "CheapestPolicy",
    "WidestPolicy",
    "RedundantPolicy",
    "InformedPolicy",
    "POLICIES",
    "get_policy",
]


@dataclass
class OptionView:
    """One option as a policy sees it."""

    name: str  # "c5", "-c5" (a crossing), "back" (turn back), "wait(...)" (a survey result)
    kind: str  # "edge" or "wait"
    nominal_cost: float  # seconds to the goal, unknown regions presumed clear
    expected_cost: float  # seconds to the goal, expected (rollouts)
    width: float = math.inf  # bottleneck width of the crossing, metres
    sequences: int = 0  # near-optimal sequences of the plan graph through it (0: none)
    wait_until: float | None = None
    #: (survey task, influence kind, its status) acting on this option in the plan graph
    influences: list[tuple[str, str, str]] = field(default_factory=list)


@dataclass
class ChoiceView:
    """What a policy gets at a decision."""

    place: str
    time: float
    options: list[OptionView]
    #: the survey results the expected costs already use
    informed_by: list[str] = field(default_factory=list)

    def moves(self) -> list[OptionView]:
        """The options that move the rover (not waits), finite ones first."""
        ok = [o for o in self.options if o.kind == "edge" and math.isfinite(o.nominal_cost)]
        return ok or [o for o in self.options if o.kind == "edge"]


@dataclass
class Decision:
    """A policy's answer: the option taken (its name), why, and whether it used information."""

    option: str
    reason: str
    wait_until: float | None = None
    informed: bool = False


class Policy:
    """Base class: ``choose`` returns a Decision."""

    name = "base"

    def choose(self, view: ChoiceView) -> Decision:  # pragma: no cover - abstract
        """Pick an option."""
        raise NotImplementedError

    @staticmethod
    def _best(options: Sequence[OptionView], key) -> OptionView:
        # ties broken by expected then nominal cost, then by name, so runs are reproducible
        return min(options, key=lambda o: (key(o), o.expected_cost, o.nominal_cost, o.name))


class CheapestPolicy(Policy):
    """The cheapest way presuming every unknown region clear (what MoveTo(goal) does, inside
    the corridor plan)."""

    name = "cheapest"

    def choose(self, view: ChoiceView) -> Decision:
        """The move with the lowest optimistic cost."""
        best = self._best(view.moves(), lambda o: o.nominal_cost)
        why = f"cheapest: {best.name} {_s(best.nominal_cost)} " + _others(
            view, best, lambda o: _s(o.nominal_cost), moves=True
        )
        return Decision(best.name, why.strip())


class WidestPolicy(Policy):
    """The move through the widest bottleneck (safest corridors)."""

    name = "widest"

    def choose(self, view: ChoiceView) -> Decision:
        """The move with the widest crossing."""
        best = self._best(view.moves(), lambda o: -o.width)
        why = f"widest: {best.name} {best.width:.2f} m " + _others(
            view, best, lambda o: f"{o.width:.2f} m", moves=True
        )
        return Decision(best.name, why.strip())


class RedundantPolicy(Policy):
    """The move that keeps the most near-optimal sequences open (least commitment)."""

    name = "redundant"

    def choose(self, view: ChoiceView) -> Decision:
        """The move keeping the most sequences open."""
        best = self._best(view.moves(), lambda o: -o.sequences)
        why = f"redundant: {best.name} keeps {best.sequences} sequences " + _others(
            view, best, lambda o: str(o.sequences), moves=True
        )
        return Decision(best.name, why.strip())


class InformedPolicy(Policy):
    """The option with the lowest expected time to the goal given everything known and every
    survey result still to come; waiting for one is an option like the others."""

    name = "informed"

    def choose(self, view: ChoiceView) -> Decision:
        """The option with the lowest expected cost."""
        best = self._best(view.options, lambda o: o.expected_cost)
        used = list(view.informed_by)
        why = f"informed: {best.name} expected {_s(best.expected_cost)}"
        if used:
            why += f" using {', '.join(used)}"
        why += " " + _others(view, best, lambda o: _s(o.expected_cost))
        return Decision(best.name, why.strip(), wait_until=best.wait_until, informed=bool(used))


def _s(x: float) -> str:
    return f"{x:.1f} s" if math.isfinite(x) else "blocked"


def _others(view: ChoiceView, best: OptionView, fmt, *, moves: bool = False) -> str:
    pool = view.moves() if moves else view.options
    rest = [f"{o.name} {fmt(o)}" for o in pool if o.name != best.name]
    return f"(others: {', '.join(rest)})" if rest else ""


POLICIES: dict[str, type[Policy]] = {
    p.name: p for p in (CheapestPolicy, WidestPolicy, RedundantPolicy, InformedPolicy)
}


def get_policy(name: str | Policy) -> Policy:
    """A policy by name; InputError listing the valid names otherwise."""
    if isinstance(name, Policy):
        return name
    cls = POLICIES.get(str(name))
    if cls is None:
        raise InputError(f"unknown policy {name!r}; valid policies: {', '.join(sorted(POLICIES))}")
    return cls()

"""Choice policies and the expected-cost model they share.

At a choice the executor builds a :class:`ChoiceView`: per outcome, the cheapest chain's cost,
the expected cost given what the rover knows (priors for the rest), the widest chain's
bottleneck width, the number of sequences still open through it, and the influence relations
acting on it. A policy turns the view into a :class:`Decision` (an outcome, or a wait).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from filterplan.errors import InputError

__all__ = [
    "Chain",
    "OptionView",
    "PendingInfo",
    "ChoiceView",
    "Decision",
    "Policy",
    "CheapestPolicy",
    "WidestPolicy",
    "RedundantPolicy",
    "InformedPolicy",
    "POLICIES",
    "get_policy",
    "expected_costs",
    "value_with_information",
    "REPLAN_FACTOR",
    "MAX_ENUMERATED_REGIONS",
]

#: cost of a replan when no chain is left, as a multiple of the cheapest nominal chain
REPLAN_FACTOR = 1.5
#: unknown regions whose outcomes are enumerated jointly; the rest take their likelier state
MAX_ENUMERATED_REGIONS = 8


@dataclass(frozen=True)
class Chain:
    """One way to the goal from a choice: its tasks' corridors and costs (seconds)."""

    corridors: tuple[str, ...]
    costs: tuple[float, ...]
    widths: tuple[float, ...] = ()
    directions: tuple[int, ...] = ()

    @property
    def cost(self) -> float:
        """Nominal cost of the chain, seconds."""
        return float(sum(self.costs))

    @property
    def width(self) -> float:
        """Bottleneck width of the chain, metres."""
        return float(min(self.widths)) if self.widths else math.inf


@dataclass
class OptionView:
    """One outcome of a choice as a policy sees it."""

    option: str
    task: str
    corridor: str
    direction: int
    nominal_cost: float
    expected_cost: float
    width: float
    sequences: int
    available: bool = True
    #: pending surveys whose ``enables`` relation holds this outcome back
    held_by: list[str] = field(default_factory=list)
    #: finished surveys whose result removed this outcome
    disabled_by: list[str] = field(default_factory=list)
    #: (survey task, kind, status) of every influence relation on this outcome
    influences: list[tuple[str, str, str]] = field(default_factory=list)

    @property
    def name(self) -> str:
        """``c5`` or ``-c5`` (the crossing the outcome begins with)."""
        sign = "" if self.direction > 0 else "-"
        return f"{sign}{self.corridor}"


@dataclass
class PendingInfo:
    """An influencing survey not finished yet: when its result comes, what it is worth."""

    task: str
    region: str
    ready_at: float
    #: expected remaining cost if the choice waits for the result (waiting excluded)
    expected_cost_with_info: float


@dataclass
class ChoiceView:
    """What a policy gets at a choice."""

    choice: str
    place: str
    time: float
    options: list[OptionView]
    pending: list[PendingInfo] = field(default_factory=list)
    #: finished surveys whose results the view's expected costs use
    informed_by: list[str] = field(default_factory=list)

    def available(self) -> list[OptionView]:
        """Outcomes a policy may take now (all of them when none is available)."""
        ok = [o for o in self.options if o.available]
        return ok or list(self.options)


@dataclass
class Decision:
    """A policy's answer: take ``option`` (a start event), or wait until ``wait_until``."""

    option: str | None
    reason: str
    wait_until: float | None = None
    informed: bool = False


class Policy:
    """Base class: ``choose`` returns a Decision; ``uses_influences`` lets the executor show
    the policy the results of finished influencing tasks."""

    name = "base"
    uses_influences = False

    def choose(self, view: ChoiceView) -> Decision:  # pragma: no cover - abstract
        """Pick an outcome of the choice, or wait."""
        raise NotImplementedError

    @staticmethod
    def _best(options: Sequence[OptionView], key) -> OptionView:
        # ties broken by expected cost then by name, so runs are reproducible
        return min(options, key=lambda o: (key(o), o.expected_cost, o.nominal_cost, o.name))


class CheapestPolicy(Policy):
    """The outcome with the lowest expected cost (priors for unknown regions)."""

    name = "cheapest"

    def choose(self, view: ChoiceView) -> Decision:
        """The cheapest available outcome."""
        best = self._best(view.available(), lambda o: o.expected_cost)
        return Decision(
            best.option,
            f"cheapest: {best.name} expected {_s(best.expected_cost)} "
            + _others(view, best, lambda o: _s(o.expected_cost)),
        )


class WidestPolicy(Policy):
    """The outcome whose widest chain has the widest bottleneck (safest corridors)."""

    name = "widest"

    def choose(self, view: ChoiceView) -> Decision:
        """The available outcome with the widest bottleneck."""
        best = self._best(view.available(), lambda o: -o.width)
        return Decision(
            best.option,
            f"widest: {best.name} bottleneck {best.width:.2f} m "
            + _others(view, best, lambda o: f"{o.width:.2f} m"),
        )


class RedundantPolicy(Policy):
    """The outcome that keeps the most near-optimal sequences open (least commitment)."""

    name = "redundant"

    def choose(self, view: ChoiceView) -> Decision:
        """The available outcome keeping the most sequences open."""
        best = self._best(view.available(), lambda o: -o.sequences)
        return Decision(
            best.option,
            f"redundant: {best.name} keeps {best.sequences} sequences "
            + _others(view, best, lambda o: f"{o.sequences}"),
        )


class InformedPolicy(Policy):
    """Uses the results of finished influencing tasks; waits for a pending one when the wait
    costs less than the expected detour of deciding without it."""

    name = "informed"
    uses_influences = True

    def choose(self, view: ChoiceView) -> Decision:
        """The cheapest outcome given the survey results, or a wait for a pending one."""
        options = view.available()
        best = self._best(options, lambda o: o.expected_cost)
        blind = best.expected_cost
        wait = None
        for p in view.pending:
            total = max(0.0, p.ready_at - view.time) + p.expected_cost_with_info
            if total < blind - 1e-6 and (wait is None or total < wait[0]):
                wait = (total, p)
        if wait is not None:
            total, p = wait
            return Decision(
                None,
                f"informed: wait {p.ready_at - view.time:.1f} s for {p.task}: "
                f"{total:.1f} s expected with its result vs {blind:.1f} s deciding now",
                wait_until=p.ready_at,
            )
        used = list(view.informed_by)
        held = [o.name for o in view.options if o.held_by and not o.available]
        gone = [
            f"{o.name} (disabled by {', '.join(o.disabled_by)})"
            for o in view.options
            if o.disabled_by
        ]
        why = f"informed: {best.name} expected {best.expected_cost:.1f} s"
        if used:
            why += f" using {', '.join(used)}"
        if gone:
            why += f"; removed {', '.join(gone)}"
        if held:
            why += f"; held until surveyed: {', '.join(held)}"
        why += " " + _others(view, best, lambda o: _s(o.expected_cost))
        return Decision(best.option, why.strip(), informed=bool(used))


def _s(x: float) -> str:
    return f"{x:.1f} s" if math.isfinite(x) else "blocked"


def _others(view: ChoiceView, best: OptionView, fmt) -> str:
    rest = [f"{o.name} {fmt(o)}" for o in view.options if o.option != best.option]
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


# -- the expected-cost model ----------------------------------------------------------------
def expected_costs(
    chains: Mapping[str, Sequence[Chain]],
    cuts: Mapping[str, set[str]],
    known: Mapping[str, bool],
    priors: Mapping[str, float],
    approach: Mapping[tuple[str, str, int], float] | None = None,
) -> dict[str, float]:
    """Expected remaining cost of each option, seconds.

    Regions with a known state are fixed (chains through a known-blocked region are gone);
    the others are blocked with their prior, independently. In a world where an option has no
    clear chain, the rover drives its cheapest chain to the first blockage and back (twice that
    prefix, which ends where the region lies along the blocked corridor: ``approach``, else
    its entry) and then takes the cheapest clear chain of another option, or pays a replan
    (REPLAN_FACTOR x the cheapest nominal chain) when none is left.
    """
    opts = list(chains)
    flat: list[tuple[int, Chain]] = [
        (i, ch) for i, o in enumerate(opts) for ch in chains[o] if not _crosses(ch, cuts, known)
    ]
    nominal_all = min((ch.cost for o in opts for ch in chains[o]), default=0.0)
    replan = REPLAN_FACTOR * nominal_all
    if not flat:
        return {o: math.inf for o in opts}
    owner = np.array([i for i, _ in flat])
    cost = np.array([ch.cost for _, ch in flat])
    involved = sorted(
        r
        for r, cut in cuts.items()
        if r not in known and any(set(ch.corridors) & cut for _, ch in flat)
    )
    # the most uncertain regions are enumerated; the others take their likelier state
    involved.sort(key=lambda r: (abs(priors.get(r, 0.5) - 0.5), r))
    enum = involved[:MAX_ENUMERATED_REGIONS]
    fixed_blocked = [r for r in involved[MAX_ENUMERATED_REGIONS:] if priors.get(r, 0.5) >= 0.5]
    prefix = np.full((len(flat), len(enum)), np.inf)
    gone = np.zeros(len(flat), dtype=bool)
    for n, (_, ch) in enumerate(flat):
        acc = np.cumsum((0.0, *ch.costs))
        for j, r in enumerate(enum):
            for k, c in enumerate(ch.corridors):
                if c in cuts.get(r, ()):
                    d = ch.directions[k] if k < len(ch.directions) else 1
                    share = approach.get((r, c, d), 0.0) if approach else 0.0
                    prefix[n, j] = acc[k] + share * ch.costs[k]
                    break
        gone[n] = any(c in cuts.get(r, ()) for r in fixed_blocked for c in ch.corridors)
    combos = np.array(list(itertools.product((False, True), repeat=len(enum))), dtype=bool)
    combos = combos.reshape(max(1, 2 ** len(enum)), len(enum))
    p = np.array([priors.get(r, 0.5) for r in enum])
    prob = np.prod(np.where(combos, p, 1.0 - p), axis=1) if len(enum) else np.ones(1)
    first = np.where(combos[:, None, :], prefix[None, :, :], np.inf).min(axis=2, initial=np.inf)
    blocked = np.isfinite(first) | gone[None, :]
    clear_cost = np.where(blocked, np.inf, cost[None, :])  # combos x chains
    n_opt = len(opts)
    best_clear = np.full((len(combos), n_opt), np.inf)
    cheapest_chain = np.zeros(n_opt, dtype=int)
    present = np.zeros(n_opt, dtype=bool)
    for i in range(n_opt):
        idx = np.flatnonzero(owner == i)
        if idx.size == 0:
            continue
        present[i] = True
        best_clear[:, i] = clear_cost[:, idx].min(axis=1)
        cheapest_chain[i] = idx[np.argmin(cost[idx])]
    out: dict[str, float] = {}
    for i, o in enumerate(opts):
        if not present[i]:
            out[o] = math.inf
            continue
        others = np.delete(best_clear, i, axis=1)
        fallback = others.min(axis=1, initial=np.inf)
        fallback = np.where(np.isfinite(fallback), fallback, replan)
        probe = first[:, cheapest_chain[i]]
        probe = np.where(np.isfinite(probe), probe, 0.0)
        fail = 2.0 * probe + fallback
        per = np.where(np.isfinite(best_clear[:, i]), best_clear[:, i], fail)
        out[o] = float(np.dot(prob, per))
    return out


def _crosses(ch: Chain, cuts: Mapping[str, set[str]], known: Mapping[str, bool]) -> bool:
    return any(
        blocked and any(c in cuts.get(r, ()) for c in ch.corridors) for r, blocked in known.items()
    )


def value_with_information(
    chains: Mapping[str, Sequence[Chain]],
    cuts: Mapping[str, set[str]],
    known: Mapping[str, bool],
    priors: Mapping[str, float],
    region: str,
    approach: Mapping[tuple[str, str, int], float] | None = None,
) -> float:
    """Expected remaining cost when the state of ``region`` is learnt before choosing."""
    p = float(priors.get(region, 0.5))
    nominal_all = min((ch.cost for o in chains for ch in chains[o]), default=0.0)
    total = 0.0
    for state, w in ((True, p), (False, 1.0 - p)):
        if w == 0:
            continue
        e = expected_costs(chains, cuts, {**known, region: state}, priors, approach)
        best = min(e.values(), default=math.inf)
        if not math.isfinite(best):
            best = REPLAN_FACTOR * nominal_all
        total += w * best
    return total

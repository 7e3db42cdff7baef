"""What the rover knows of the uncertain regions during a mission.

Each region starts at its prior ``p_blocked``. What the rover sees itself settles a region
(``sensed``); a survey report moves its belief by Bayes' rule for the UAV's miss rate
(``reported``: a report of "blocked" settles it, "clear" may be a miss). The map as known has
the cells of the regions known blocked as obstacles.

>>> from filterplan.manager.regions import UncertainRegion
>>> from filterplan.manager.simulation import World
>>> from filterplan.maps.grid import CostGrid
>>> import numpy as np
>>> gate = UncertainRegion(name="gate", rect=(2, 0, 3, 1), p_blocked=0.5)
>>> k = Knowledge(World(CostGrid(np.ones((4, 6))), [gate], {"gate": True}))
>>> k.learn("gate", False, "survey", miss_rate=0.2)  # "clear", but one in five is a miss
>>> round(k.belief["gate"], 3), sorted(k.blocked())
(0.167, [])
>>> k.learn("gate", True, "sensed")
>>> sorted(k.blocked()), bool(np.isinf(k.grid().cost[0, 2])), k.unsettled()
(['gate'], True, [])
"""

from __future__ import annotations

from filterplan.manager.decisions import posterior_after_report
from filterplan.manager.regions import UncertainRegion
from filterplan.manager.repair import known_grid
from filterplan.manager.simulation import World
from filterplan.maps.grid import CostGrid

__all__ = ["Knowledge"]


class Knowledge:
    """The rover's belief about each uncertain region of ``world``, and the map as known."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.priors: dict[str, float] = {r.name: r.p_blocked for r in world.regions}
        self.belief: dict[str, float] = dict(self.priors)
        self.sensed: dict[str, bool] = {}  # what the rover saw itself
        self.reported: dict[str, bool] = {}  # what the surveys reported (True = blocked)
        self._grid: tuple[frozenset[str], CostGrid] | None = None

    def learn(self, region: str, blocked: bool, how: str, *, miss_rate: float = 0.0) -> None:
        """Take in one observation: ``how`` is ``"sensed"`` (the rover saw it: certain) or
        ``"survey"`` (a UAV's report; ignored once the rover has seen the region itself)."""
        if how == "sensed":
            self.sensed[region] = blocked
            self.belief[region] = 1.0 if blocked else 0.0
        elif region not in self.sensed:
            self.belief[region] = posterior_after_report(self.belief[region], blocked, miss_rate)
            self.reported[region] = blocked

    def known(self, region: str) -> bool:
        """Whether a result for ``region`` is in (seen, or reported by a survey)."""
        return region in self.sensed or region in self.reported

    def unsettled(self) -> list[UncertainRegion]:
        """The world's regions neither known blocked nor seen by the rover (what a new plan's
        uncertain regions are: a survey's "clear" may be a miss)."""
        blocked = self.blocked()
        return [
            r for r in self.world.regions if r.name not in blocked and r.name not in self.sensed
        ]

    def blocked(self) -> frozenset[str]:
        """The regions known to be blocked (belief 1)."""
        return frozenset(r for r, p in self.belief.items() if p >= 1.0)

    def grid(self) -> CostGrid:
        """The map as known: the cells of the regions known blocked are obstacles (cached for
        the set of known blockages)."""
        key = self.blocked()
        if self._grid is None or self._grid[0] != key:
            self._grid = (key, known_grid(self.world.grid, self.world.regions, key))
        return self._grid[1]

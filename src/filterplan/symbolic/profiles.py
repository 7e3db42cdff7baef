"""Export profiles: how a corridor plan is named and shaped for the system that will read it.

- ``ipc`` (default): the International Planning Competition's conventions; classical problems
  use action costs the way its optimal track does (Fast Downward, SymK), temporal problems are
  PDDL 2.1 durative actions with a makespan metric, hierarchical problems are HDDL.
- ``plansys2``: ROS 2 PlanSys2 executes durative actions only and checks its domains with
  POPF, which has no negative preconditions: durative ``cross``, negative conditions compiled
  away by unified-planning's compiler (``not_visited``).
- ``rosplan``: ROSPlan's navigation conventions (``waypoint``, ``robot_at``,
  ``goto_waypoint ?v ?from ?to``, the ``to`` parameter read by its move-base interface) plus the
  corridor as a fourth parameter; durative, no negative conditions.

Example::

    >>> from filterplan.symbolic.profiles import profile_for
    >>> p = profile_for("rosplan")
    >>> p.action, p.place_type, p.default_kind
    ('goto_waypoint', 'waypoint', 'temporal')
"""

from __future__ import annotations

from dataclasses import dataclass

from filterplan.errors import InputError

__all__ = ["PROFILES", "Profile", "profile_for", "resolve_kind"]


@dataclass(frozen=True)
class Profile:
    """Names and shape of one export profile (see the module docstring)."""

    name: str
    kinds: tuple[str, ...]
    default_kind: str
    place_type: str
    action: str
    #: parameter names of the crossing action in order, by role
    params: tuple[tuple[str, str], ...]
    #: name of the robot-position predicate in classical/hierarchical and temporal problems
    at_classical: str
    at_temporal: str
    #: negative conditions compiled away (POPF, hence PlanSys2 and ROSPlan, lacks them)
    positive_only: bool

    def param_index(self, role: str) -> int:
        """Position of the parameter playing ``role`` (robot, corridor, from, to)."""
        return [r for r, _ in self.params].index(role)

    def at_name(self, kind: str) -> str:
        return self.at_temporal if kind == "temporal" else self.at_classical


_IPC_PARAMS = (("robot", "r"), ("corridor", "c"), ("from", "from"), ("to", "to"))

PROFILES: dict[str, Profile] = {
    "ipc": Profile(
        name="ipc",
        kinds=("classical", "temporal", "hierarchical"),
        default_kind="classical",
        place_type="place",
        action="cross",
        params=_IPC_PARAMS,
        at_classical="at",
        # "at" is also the temporal keyword of (at start ...): unified-planning would rename it
        at_temporal="robot_at",
        positive_only=False,
    ),
    "plansys2": Profile(
        name="plansys2",
        kinds=("temporal",),
        default_kind="temporal",
        place_type="place",
        action="cross",
        params=_IPC_PARAMS,
        at_classical="robot_at",
        at_temporal="robot_at",
        positive_only=True,
    ),
    "rosplan": Profile(
        name="rosplan",
        kinds=("temporal",),
        default_kind="temporal",
        place_type="waypoint",
        action="goto_waypoint",
        params=(("robot", "v"), ("from", "from"), ("to", "to"), ("corridor", "c")),
        at_classical="robot_at",
        at_temporal="robot_at",
        positive_only=True,
    ),
}


def profile_for(name: str) -> Profile:
    """The profile called ``name``; InputError naming the choices otherwise."""
    if not isinstance(name, str) or name not in PROFILES:
        raise InputError(f"unknown export profile {name!r}; choose from {', '.join(PROFILES)}")
    return PROFILES[name]


def resolve_kind(profile: Profile, kind: str | None) -> str:
    """The problem kind to build: the profile's default, or ``kind`` if the profile has it."""
    if kind is None:
        return profile.default_kind
    if kind not in PROFILES["ipc"].kinds:
        raise InputError(
            f"unknown problem kind {kind!r}; choose from {', '.join(PROFILES['ipc'].kinds)}"
        )
    if kind not in profile.kinds:
        raise InputError(
            f"profile {profile.name!r} runs durative actions only ({kind!r} asked for): "
            f"use kind {' or '.join(profile.kinds)}"
        )
    return kind

"""The rover's side of the plan graph following execution.

The plan graph (:class:`~filterplan.manager.model.PlanGraph`) is the plan manager's record of
what is planned and what happened. As the rover drives, its tasks are taken: a crossing starts
(resolving the choice it is an outcome of) and succeeds on arrival; a turn-back fails the
crossing under way and runs a ``Rover::Return``; a replan fails it; the mission's end emits
``Rover::ReachGoal``'s success or failure. ``anchor`` is the rover's last event, from which the
plan graph's pending continuations hang; whenever the rover takes a crossing the plan graph does
not offer, they are regrafted from where it is (:func:`~filterplan.manager.repair.regraft`).

>>> from filterplan.manager.model import PlanGraph
>>> pg = PlanGraph()
>>> _ = pg.add_task(REACH_GOAL, REACH_GOAL, robot="rover")
>>> p = Progress(pg, "rover")
>>> p.anchor, p.task is None
('Rover::ReachGoal.start', True)
"""

from __future__ import annotations

from collections.abc import Sequence

from filterplan.errors import FilterplanError
from filterplan.manager.build import REACH_GOAL, CorridorContext
from filterplan.manager.model import PlanGraph
from filterplan.manager.repair import regraft

__all__ = ["Progress"]

Label = tuple[str, int]


class Progress:
    """Where the rover ``robot`` is in plan graph ``pg``: its last event and its task under
    way (a crossing or a return; None at a place)."""

    def __init__(self, pg: PlanGraph, robot: str) -> None:
        self.pg, self.robot = pg, robot
        self.anchor: str = pg.event_of(REACH_GOAL, "start")
        self.task: str | None = None

    def start(self) -> None:
        """The mission starts (time 0)."""
        self.pg.emit("mission.start", 0.0)
        self.pg.emit(self.anchor, 0.0)

    def start_crossing(
        self,
        label: Label,
        t: float,
        ctx: CorridorContext,
        place: str,
        exclude: Sequence[Label],
        priors: dict[str, float],
    ) -> None:
        """The rover sets off on crossing ``label`` at ``place``: take it in the plan graph
        (resolving the choice it is an outcome of), regrafting the continuations from here
        without the crossings of ``exclude`` when the plan graph did not offer it."""
        pg = self.pg
        task = self._offered(label, t)
        if task is None:
            regraft(
                pg,
                ctx,
                place,
                self.anchor,
                robot=self.robot,
                exclude=list(exclude),
                first=label,
                priors=priors,
            )
            task = self._offered(label, t)
            if task is None:  # pragma: no cover - regraft always offers the crossing
                raise FilterplanError(f"no plan graph task for crossing {label}")
        pg.emit(pg.event_of(task, "start"), t)
        self.task = task

    def _offered(self, label: Label, t: float) -> str | None:
        """The pending task for ``label`` right after the rover's last event (a choice's
        outcome is taken: the choice is resolved), or None."""
        pg = self.pg
        for e in pg.next_events(self.anchor):
            if pg.is_choice(e):
                for o in pg.options(e):
                    task = pg.task_of(o)
                    if task is not None and self._is(task, label):
                        pg.resolve_choice(e, o, t, "the rover took it")
                        return task
            else:
                task = pg.task_of(e)
                if task is not None and pg.node(e)["role"] == "start" and self._is(task, label):
                    return task
        return None

    def _is(self, task: str, label: Label) -> bool:
        d = self.pg.node(task)
        return d["status"] == "pending" and (d.get("corridor"), d.get("direction")) == label

    def sequences_through(self, label: Label, ahead: bool) -> int:
        """The near-optimal sequences the plan graph keeps open through crossing ``label``:
        through the crossing under way when ``ahead``, else through the one of that label among
        the rover's next tasks (0 when the plan graph offers none)."""
        pg = self.pg
        if ahead:
            return int(pg.node(self.task).get("sequences", 0)) if self.task else 0
        nxt = pg.next_events(self.anchor)
        starts = pg.options(nxt[0]) if len(nxt) == 1 and pg.is_choice(nxt[0]) else nxt
        for o in starts:
            task = pg.task_of(o)
            d = pg.node(task) if task is not None else {}
            if task is not None and (d.get("corridor"), d.get("direction")) == label:
                return int(d.get("sequences", 0))
        return 0

    def arrive(self, t: float) -> None:
        """The crossing under way succeeded."""
        if self.task is not None:
            self.pg.emit(self.pg.event_of(self.task, "success"), t)
            self.anchor = self.pg.event_of(self.task, "success")
            self.task = None

    def fail(self, t: float) -> None:
        """The task under way failed (corridors are planned again from where the rover is)."""
        if self.task is not None:
            self.pg.emit(self.pg.event_of(self.task, "failed"), t)
            self.anchor = self.pg.event_of(self.task, "failed")
            self.task = None

    def drop_pending(self) -> None:
        """Remove the rover's open choices and pending tasks."""
        pg = self.pg
        for ch in pg.choices():
            if pg.node(ch).get("robot") == self.robot:
                pg.g.remove_node(ch)
        pg.remove_pending(self.robot)

    def turn_back(self, label: Label, place: str, t: float) -> None:
        """The rover turns back inside crossing ``label`` to ``place``: the crossing fails,
        the rover's pending plan goes, and a ``Rover::Return`` runs from now."""
        pg = self.pg
        if self.task is not None:
            pg.emit(pg.event_of(self.task, "failed"), t)
            failed = pg.event_of(self.task, "failed")
            self.task = None
        else:
            failed = self.anchor
        self.drop_pending()
        cid, d = label
        ret = pg.unique_id(f"Rover::Return({place})")
        pg.add_task(
            ret,
            "Rover::Return",
            robot=self.robot,
            place_to=place,
            corridor=cid,
            direction=d,
            label=f"Return({place})",
        )
        pg.relate(REACH_GOAL, ret, "hierarchy")
        pg.relate(failed, pg.event_of(ret, "start"), "signal")
        pg.emit(pg.event_of(ret, "start"), t)
        self.anchor = pg.event_of(ret, "start")
        self.task = ret

    def finish(self, success: bool, t: float) -> None:
        """The mission is over: ``Rover::ReachGoal`` succeeds or fails (its pending plan goes)."""
        pg = self.pg
        goal_event = pg.event_of(REACH_GOAL, "success" if success else "failed")
        if pg.node(goal_event)["status"] == "emitted":
            return
        if success:
            pg.relate(self.anchor, goal_event, "signal")
        else:
            self.drop_pending()
        pg.emit(goal_event, t)

    def timeline(self, now: float) -> list[dict]:
        """The tasks executed (robot, task, label, start, end, status), in order of start."""
        pg = self.pg
        rows = []
        for t in pg.tasks():
            d = pg.node(t)
            if "started" not in d or d["action"] in (REACH_GOAL, "UAV::Surveys"):
                continue
            rows.append(
                {
                    "robot": d["robot"],
                    "task": t,
                    "label": d.get("label", t),
                    "start": d["started"],
                    "end": d.get("ended", now),
                    "status": d["status"],
                }
            )
        rows.sort(key=lambda r: (r["start"], r["task"]))
        return rows

"""The UAVs of a mission under way: their survey queues, flights, budgets and results.

Each UAV flies the surveys of its task plan in order, within its flight budget; a survey of a
region already known is skipped (its task fails, the chain goes on). When a result comes, the
rover hears it first (:meth:`Executor.interrupt`), and the task planner is then asked again what
the UAV looks at next, valued against the rover's new situation (``survey_planner``). The UAVs'
survey tasks are tasks of the plan graph: this module starts, ends and replaces them there.

``Fleet`` belongs to one :class:`~filterplan.manager.executor.Executor` and runs on its event
queue (events ``uav_next`` and ``uav_end``); the survey planners of
:mod:`filterplan.missions.surveys` read a UAV's :class:`UavState` through ``executor.fleet``.

>>> from filterplan.manager.simulation import UavSpec
>>> st = UavState.at_start(UavSpec(start=(0, 0), speed=5.0, flight_budget=60.0), queue=[])
>>> st.pos, st.budget, st.current is None
((0.0, 0.0), 60.0, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from filterplan.errors import InputError
from filterplan.manager.build import ScheduledSurvey, attach_influences, chain_surveys
from filterplan.manager.decisions import Pending
from filterplan.manager.simulation import UavSpec, flight_time

if TYPE_CHECKING:  # the executor owns its fleet; the fleet runs on the executor's events
    from filterplan.manager.executor import Executor

__all__ = ["Fleet", "UavState"]


@dataclass
class UavState:
    """Where one UAV is in its mission: position, when it is free, budget left, what it does."""

    pos: tuple[float, float]
    free_at: float
    budget: float
    #: its pending survey tasks of the plan graph, in the order it flies them
    queue: list[str] = field(default_factory=list)
    current: str | None = None  # the survey task under way
    last: str | None = None  # the last survey task done (its chain goes on from there)
    #: a survey task whose result just came: the task planner is asked once the rover reacted
    after_decision: str | None = None

    @classmethod
    def at_start(cls, spec: UavSpec, queue: list[str]) -> UavState:
        """A UAV on the ground at its start, with its whole budget and ``queue`` to fly."""
        start = (float(spec.start[0]), float(spec.start[1]))
        return cls(start, 0.0, float(spec.flight_budget), queue)


class Fleet:
    """The UAVs of one execution (``executor.fleet``), by name."""

    def __init__(self, ex: Executor) -> None:
        self.ex = ex
        pg = ex.pg
        self.states: dict[str, UavState] = {}
        for uav, spec in ex.uavs.items():
            queue = sorted(
                (t for t in pg.tasks(action="UAV::Survey") if pg.node(t)["robot"] == uav),
                key=lambda t: (pg.node(t)["scheduled_start"], t),
            )
            self.states[uav] = UavState.at_start(spec, queue)
            ex.out.trajectories[uav] = [(0.0, float(spec.start[0]), float(spec.start[1]))]
        for t in pg.tasks(action="UAV::Survey"):
            if pg.node(t)["robot"] not in ex.uavs:
                raise InputError(f"survey {t} is for {pg.node(t)['robot']!r}, not a UAV here")

    def take_off(self) -> None:
        """The mission starts: each UAV's survey list starts, and it sets off on its first."""
        pg = self.ex.pg
        for uav in self.states:
            parent = f"UAV::Surveys({uav})"
            if parent in pg.g:
                pg.emit(pg.event_of(parent, "start"), 0.0)
            self.ex.schedule(0.0, "uav_next", uav)

    def busy_regions(self) -> set[str]:
        """The regions a UAV is surveying right now."""
        pg = self.ex.pg
        return {pg.node(s.current)["region"] for s in self.states.values() if s.current}

    def pending(self) -> list[Pending]:
        """Survey results still to come, with when they are expected (the surveys under way,
        then each UAV's queue as far as its budget reaches)."""
        ex, out = self.ex, []
        know = ex.knowledge
        for uav, st in self.states.items():
            spec = ex.uavs[uav]
            t, pos = st.free_at, st.pos
            if st.current is not None:
                out.append(Pending(ex.pg.node(st.current)["region"], st.free_at, spec.miss_rate))
            budget = st.budget
            for task in st.queue:
                region = ex.pg.node(task)["region"]
                if know.known(region):
                    continue
                c = ex.world.region(region).centre
                dt = flight_time(pos, c, ex.world.grid.resolution, spec.speed) + spec.survey_time
                if dt > budget:
                    continue
                budget -= dt
                t, pos = max(t, ex.pg.node(task).get("scheduled_start", 0.0)) + dt, c
                out.append(Pending(region, t, spec.miss_rate))
        return [p for p in out if p.region not in know.sensed]

    def next(self, uav: str) -> None:
        """Event ``uav_next``: the UAV sets off on the next survey of its queue it can fly
        (skipping those known already or past its budget), or stays idle or lands."""
        ex, st, spec = self.ex, self.states[uav], self.ex.uavs[uav]
        pg = ex.pg
        while st.queue:
            task = st.queue.pop(0)
            region = pg.node(task)["region"]
            c = ex.world.region(region).centre
            dt = flight_time(st.pos, c, ex.world.grid.resolution, spec.speed)
            why = None
            if ex.knowledge.known(region):
                why = "already known"
            elif dt + spec.survey_time > st.budget + 1e-9:
                why = f"needs {dt + spec.survey_time:.1f} s of flight, {st.budget:.1f} s left"
            if why is not None:
                self._skip(task, f"{uav} skips the survey of {region}: {why}", region)
                continue
            begin = max(ex.t, float(pg.node(task).get("scheduled_start", 0.0)))
            if begin > ex.t + 1e-9:
                st.queue.insert(0, task)
                ex.schedule(begin, "uav_next", uav)
                return
            pg.emit(pg.event_of(task, "start"), ex.t)
            st.budget -= dt + spec.survey_time
            end = ex.t + dt + spec.survey_time
            traj = ex.out.trajectories[uav]
            traj.append((ex.t + dt, *c))
            traj.append((end, *c))
            st.pos, st.free_at, st.current = c, end, task
            pg.node(task)["expected_end"] = end
            ex.schedule(end, "uav_end", uav, task)
            return
        if ex.survey_planner is not None and st.budget > 0 and not ex.done:
            return  # idle, not done: the task planner may send it out again
        self.close(uav)

    def _skip(self, task: str, reason: str, region: str) -> None:
        pg, t = self.ex.pg, self.ex.t
        pg.emit(pg.event_of(task, "start"), t)
        pg.emit(pg.event_of(task, "failed"), t)
        for nxt in pg.successors(pg.event_of(task, "success")):
            pg.relate(pg.event_of(task, "failed"), nxt, "signal")
        self.ex.log("skip", reason, region=region)

    def close(self, uav: str) -> None:
        """The UAV is done: its survey list succeeds in the plan graph."""
        pg = self.ex.pg
        parent = f"UAV::Surveys({uav})"
        if parent in pg.g and pg.node(pg.event_of(parent, "success"))["status"] != "emitted":
            pg.emit(pg.event_of(parent, "success"), self.ex.t)

    def land_idle(self) -> None:
        """The mission is over: the UAVs not surveying land."""
        for uav, st in self.states.items():
            if st.current is None:
                self.close(uav)

    def end(self, uav: str, task: str) -> None:
        """Event ``uav_end``: a survey's result is in. The rover hears it (an interruption when
        it is news); the UAV goes on once the task planner was asked again."""
        ex, st, spec = self.ex, self.states[uav], self.ex.uavs[uav]
        pg = ex.pg
        region = pg.node(task)["region"]
        st.current = None
        reported = ex.world.survey_report(region, spec.miss_rate)
        pg.node(task)["result"] = "blocked" if reported else "clear"
        pg.emit(pg.event_of(task, "success"), ex.t)
        st.last = task
        ex.out.surveys += 1
        known_before = region in ex.knowledge.sensed
        ex.knowledge.learn(region, reported, "survey", miss_rate=spec.miss_rate)
        ex.log(
            "survey",
            f"{uav} surveyed {region}: reported {'blocked' if reported else 'clear'}",
            region=region,
            blocked=reported,
            task=task,
        )
        if ex.survey_planner is not None and not ex.done:
            if known_before:
                self.replan(uav, task)
            else:  # news: the rover decides first, then the task planner is asked again
                st.after_decision = task
        if st.after_decision is None:
            self.next(uav)
        if not known_before:
            ex.interrupt(f"survey of {region} reported {'blocked' if reported else 'clear'}")

    def after_decision(self) -> None:
        """UAVs whose survey result just came ask the task planner once the rover has reacted
        to it (its new route and situation are what the next surveys are valued against)."""
        for uav, st in self.states.items():
            task, st.after_decision = st.after_decision, None
            if task is None or self.ex.done:
                continue
            self.replan(uav, task)
            self.ex.schedule(self.ex.t, "uav_next", uav)

    def idle_think(self) -> None:
        """News from the rover (its sensing, a new route): idle UAVs ask the task planner again."""
        ex = self.ex
        if ex.survey_planner is None or ex.done:
            return
        for uav, st in self.states.items():
            idle = st.current is None and not st.queue and st.after_decision is None
            if idle and st.budget > 0:
                parent = f"UAV::Surveys({uav})"
                done = ex.pg.event_of(parent, "success")
                if parent in ex.pg.g and ex.pg.node(done)["status"] == "emitted":
                    continue  # its list is closed in the plan graph
                self.replan(uav, st.last)
                if st.queue:
                    ex.schedule(ex.t, "uav_next", uav)

    def replan(self, uav: str, after: str | None) -> None:
        """Ask the task planner again what this UAV looks at next, given what is known now; its
        pending surveys are replaced in the plan graph, chained after the one just done."""
        ex, st = self.ex, self.states[uav]
        pg = ex.pg
        assert ex.survey_planner is not None  # only asked when there is a task planner
        regions = list(ex.survey_planner(ex, uav))
        parent = f"UAV::Surveys({uav})"
        if parent not in pg.g:  # no survey at first: the UAV's list starts now
            pg.add_task(parent, "UAV::Surveys", robot=uav)
            pg.relate("mission.start", pg.event_of(parent, "start"), "signal")
            pg.emit(pg.event_of(parent, "start"), ex.t)
        elif pg.node(pg.event_of(parent, "success"))["status"] == "emitted":
            return  # the UAV's list was closed: it stays down
        if not regions and not st.queue:
            return
        if regions == [pg.node(t)["region"] for t in st.queue]:
            return
        for t in st.queue:
            pg._remove_task(t)
        todo = [ScheduledSurvey(r, uav, ex.t, ex.t) for r in regions]
        st.queue = chain_surveys(pg, uav, todo, after)
        attach_influences(pg, ex.ctx.blocks, ex.knowledge.priors, robot=ex.rover)
        ex.log(
            "surveys",
            f"{uav} next: {', '.join(regions) or 'nothing'} (task plan made again)",
            uav=uav,
            regions=regions,
        )

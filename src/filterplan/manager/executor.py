"""Discrete-event execution of a plan graph over a simulated world, with repair.

The world holds the truth: which uncertain regions are blocked (their cells are obstacles) and,
optionally, a per-cell multiplicative noise on travel times. The rover drives cell paths and
senses a region when it comes within its sensing range; the UAVs fly straight to the regions
they survey. At a choice the policy picks the outcome (or waits); a blocked corridor is first
worked around inside the corridor, then by switching to another sequence of the corridor plan
from the place the rover came from, and only when none is left by replanning corridors.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from filterplan.errors import FilterplanError, InputError, NoPathError
from filterplan.manager.build import (
    REACH_GOAL,
    CorridorContext,
    attach_influences,
    graft_sequences,
)
from filterplan.manager.model import PlanGraph, PlanInvariantError
from filterplan.manager.policies import (
    Chain,
    ChoiceView,
    OptionView,
    PendingInfo,
    Policy,
    expected_costs,
    get_policy,
    value_with_information,
)
from filterplan.manager.routing import corridor_route
from filterplan.manager.simulation import Drive, UavSpec, World, drive

__all__ = ["Executor", "Execution", "MAX_WAITS_PER_CHOICE"]

Cell = tuple[int, int]
#: a choice is re-examined at most this many times after waiting for information
MAX_WAITS_PER_CHOICE = 5


@dataclass
class Execution:
    """What happened: outcome, counters, decisions, trajectories and the task timeline."""

    success: bool
    mission_time: float
    distance: float
    replans: int = 0
    choices_made: int = 0
    choices_informed: int = 0
    path_switches: int = 0
    surveys: int = 0
    decisions: list[dict[str, Any]] = field(default_factory=list)
    #: robot -> list of (time, x, y)
    trajectories: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)
    #: executed tasks: robot, task, label, start, end, status
    timeline: list[dict[str, Any]] = field(default_factory=list)
    contexts: list[CorridorContext] = field(default_factory=list)
    graph: PlanGraph | None = None


# -- the executor -----------------------------------------------------------------------------
class Executor:
    """Runs a plan graph over a world: ``run()`` to the end, or ``step()`` one event at a time.

    The plan's invariants are checked after every step (PlanInvariantError on a violation).
    """

    def __init__(
        self,
        pg: PlanGraph,
        ctx: CorridorContext,
        world: World,
        *,
        policy: str | Policy = "informed",
        rover: str = "rover",
        goal: Cell | None = None,
        margin: str | float = "10%",
        sensing_range: float = 2.0,
        uavs: Mapping[str, UavSpec] | None = None,
        max_sequences: int = 256,
        check: bool = True,
        max_events: int = 200_000,
        max_replans: int = 25,
    ) -> None:
        self.pg = pg
        self.ctx = ctx
        self.contexts = [ctx]
        self.world = world
        self.policy = get_policy(policy)
        self.rover = rover
        self.goal = tuple(goal) if goal is not None else tuple(ctx.plan.goal)
        self.margin = margin
        if not (math.isfinite(sensing_range) and sensing_range >= 0):
            raise InputError(f"sensing_range must be >= 0 metres, got {sensing_range!r}")
        self.sensing_range = float(sensing_range)
        self.uavs = dict(uavs or {})
        self.max_sequences = max_sequences
        self.checking = check
        self.max_events = max_events
        self.max_replans = max_replans
        self.priors = {r.name: r.p_blocked for r in world.regions}
        self.t = 0.0
        self._heap: list[tuple[float, int, int, str, tuple]] = []
        self._seq = 0
        self.rover_cell: Cell = tuple(ctx.plan.start)
        self.uav_pos: dict[str, tuple[float, float]] = {
            n: (float(u.start[0]), float(u.start[1])) for n, u in self.uavs.items()
        }
        self.sensed: dict[str, bool] = {}
        self.surveyed: dict[str, bool] = {}
        self.out = Execution(success=False, mission_time=math.nan, distance=0.0)
        self.out.trajectories = {rover: [(0.0, *map(float, self.rover_cell))]}
        for n, p in self.uav_pos.items():
            self.out.trajectories[n] = [(0.0, *p)]
        self.done = False
        self._waiting: tuple[str, int] | None = None
        self._wait_token = 0
        self._waits: dict[str, int] = {}
        self._events = 0
        self._started = False
        self._cut_cache: dict[tuple, set[str]] = {}
        #: (plan generation, corridor) crossings that failed: never offered again
        self._failed: set[tuple[int, str]] = set()

    # -- driving the simulation -----------------------------------------------------------
    def _at(self, time: float, kind: str, *args: Any) -> None:
        self._seq += 1
        # at equal times the UAVs go first: a result due now is known before the rover decides
        rank = 0 if kind.startswith("uav") else 1
        heapq.heappush(self._heap, (float(time), rank, self._seq, kind, args))

    def log(self, kind: str, reason: str, *, at: float | None = None, **extra: Any) -> None:
        """Record a decision (every choice, wait, switch, replan, sensing, survey result)."""
        t = self.t if at is None else at
        entry = {"time": round(t, 3), "kind": kind, "reason": reason, **extra}
        self.out.decisions.append(entry)

    def start(self) -> None:
        """Emit the mission's start: the rover's and the UAVs' top tasks begin at t = 0."""
        if self._started:
            return
        self._started = True
        pg = self.pg
        pg.emit("mission.start", 0.0)
        for t in pg.related("mission.start", "signal"):
            pg.emit(t, 0.0)
            task = pg.task_of(t)
            robot = pg.node(task)["robot"] if task else None
            if robot == self.rover:
                self._at(0.0, "rover_at", t)
            else:
                self._at(0.0, "uav_at", robot, t)
        self.log("start", f"mission starts with policy {self.policy.name}", policy=self.policy.name)
        self._check()

    def step(self) -> bool:
        """Process the next event; False once the mission is over."""
        if not self._started:
            self.start()
            return True
        if self.done or not self._heap:
            if not self.done:
                self._finish(False, "nothing left to do before the goal was reached")
            return False
        self._events += 1
        if self._events > self.max_events:
            raise FilterplanError(f"execution did not end within {self.max_events} events")
        t, _, _, kind, args = heapq.heappop(self._heap)
        self.t = max(self.t, t)
        getattr(self, f"_on_{kind}")(*args)
        self._check()
        return not self.done

    def run(self) -> Execution:
        """Run to the end of the mission."""
        while self.step():
            pass
        return self.result()

    def result(self) -> Execution:
        """What happened so far (the whole mission once ``run`` returned)."""
        self.out.contexts = self.contexts
        self.out.graph = self.pg
        self.out.timeline = self._timeline()
        return self.out

    def _check(self) -> None:
        if self.checking:
            self.pg.check()

    def _finish(self, success: bool, reason: str) -> None:
        self.done = True
        self.out.success = success
        self.out.mission_time = self.t if success else math.nan
        self.log("goal" if success else "failed", reason, cell=list(self.rover_cell))

    # -- knowledge --------------------------------------------------------------------------
    def known(self) -> dict[str, bool]:
        """Region states the policy may use: the rover's own sensing, and the UAV survey
        results for a policy that uses influences."""
        out = dict(self.surveyed) if self.policy.uses_influences else {}
        out.update(self.sensed)
        return out

    def _known_mask(self) -> np.ndarray:
        return self.world.mask([n for n, b in self.known().items() if b])

    def _cut_corridors(self) -> set[str]:
        """Corridors of the current plan cut by the regions known to be blocked."""
        names = tuple(sorted(n for n, b in self.known().items() if b))
        key = (self.ctx.generation, names)
        if key not in self._cut_cache:
            mask = self.world.mask(list(names))
            plan, coc = self.ctx.plan, self.ctx.corridor_of_cell
            touched = set(np.unique(coc[mask]).tolist()) - {-1} if names else set()
            cut = set()
            for k in sorted(touched):
                c = plan.corridors[k]
                if corridor_route(self.ctx.grid, coc, k, c.median[0], c.median[-1], mask) is None:
                    cut.add(c.id)
            self._cut_cache[key] = cut
        return self._cut_cache[key]

    # -- the rover --------------------------------------------------------------------------
    def _on_rover_at(self, event: str) -> None:
        pg = self.pg
        nexts = pg.next_events(event)
        if len(nexts) != 1:
            raise PlanInvariantError(f"the rover's flow forks after {event!r}: {nexts}")
        s = nexts[0]
        if s == pg.event_of(REACH_GOAL, "success"):
            pg.emit(s, self.t)
            self._finish(True, f"goal {list(self.goal)} reached")
            return
        if pg.is_choice(s):
            self._decide(s, event)
            return
        self._start_task(pg.task_of(s))

    def _on_rover_wake(self, choice: str, token: int) -> None:
        if self._waiting is None or self._waiting != (choice, token) or choice not in self.pg.g:
            return
        self._waiting = None
        pred = self.pg.related(choice, "precedence", reverse=True)
        self._decide(choice, pred[0])

    def _chains(self, choice: str) -> dict[str, list[Chain]]:
        pg = self.pg
        out: dict[str, list[Chain]] = {o: [] for o in pg.options(choice)}
        for chain in pg.iter_paths(choice, robot=self.rover):
            if not chain:
                continue
            nodes = [pg.node(t) for t in chain]
            out.setdefault(pg.event_of(chain[0], "start"), []).append(
                Chain(
                    tuple(n.get("corridor", "") for n in nodes),
                    tuple(float(n.get("cost", 0.0)) for n in nodes),
                    tuple(float(n.get("min_width", math.inf)) for n in nodes),
                    tuple(int(n.get("direction", 1)) for n in nodes),
                )
            )
        return out

    def view(self, choice: str) -> ChoiceView:
        """The choice as the policy sees it (expected costs, widths, influences)."""
        pg = self.pg
        chains = self._chains(choice)
        known = self.known()
        cuts = {r: set(c) for r, c in self.ctx.blocks.items()}
        # what the rover knows is cut counts as a region of its own, known blocked
        cuts["__known_cut__"] = self._cut_corridors()
        known_all = {**known, "__known_cut__": True}
        exp = expected_costs(chains, cuts, known_all, self.priors, self.ctx.approach)
        infl = pg.influences(choice) if self.policy.uses_influences else []
        options = []
        for o, chs in chains.items():
            t = pg.task_of(o)
            d = pg.node(t)
            ov = OptionView(
                option=o,
                task=t,
                corridor=d["corridor"],
                direction=d["direction"],
                nominal_cost=min((c.cost for c in chs), default=math.inf),
                expected_cost=exp.get(o, math.inf),
                width=max((c.width for c in chs), default=0.0),
                sequences=len(chs),
            )
            if not math.isfinite(ov.expected_cost):
                ov.available = False
            for s, kind, opt in infl:
                if opt != o:
                    continue
                st = pg.node(s)["status"]
                ov.influences.append((s, kind, st))
                region = pg.node(s)["region"]
                found_blocked = st == "success" and self.surveyed.get(region)
                if found_blocked and kind in ("enables", "disables"):
                    ov.disabled_by.append(s)
                    ov.available = False
                elif st in ("pending", "running") and kind == "enables":
                    ov.held_by.append(s)
                    ov.available = False
            options.append(ov)
        informed_by = sorted({s for s, _, _ in infl if pg.node(s)["status"] == "success"})
        pending = []
        for s in sorted({s for s, _, _ in infl if pg.node(s)["status"] in ("pending", "running")}):
            region = pg.node(s)["region"]
            if region in known:
                continue
            pending.append(
                PendingInfo(
                    task=s,
                    region=region,
                    ready_at=float(pg.node(s).get("expected_end", pg.node(s)["scheduled_end"])),
                    expected_cost_with_info=value_with_information(
                        chains, cuts, known_all, self.priors, region, self.ctx.approach
                    ),
                )
            )
        return ChoiceView(
            choice=choice,
            place=pg.node(choice).get("place", ""),
            time=self.t,
            options=options,
            pending=pending,
            informed_by=informed_by,
        )

    def _decide(self, choice: str, pred: str) -> None:
        pg = self.pg
        view = self.view(choice)
        if not any(math.isfinite(o.expected_cost) for o in view.options):
            self._repair(
                pg.node(choice).get("place", ""),
                pred,
                f"every outcome of {choice} crosses a corridor known to be blocked",
                choice=choice,
            )
            return
        # held outcomes (enables) count only when nothing else is left
        if not any(o.available for o in view.options):
            for o in view.options:
                o.available = math.isfinite(o.expected_cost)
        if self._waits.get(choice, 0) >= MAX_WAITS_PER_CHOICE:
            view.pending = []
        dec = self.policy.choose(view)
        if dec.option is None:
            until = max(self.t, float(dec.wait_until or self.t))
            self._waits[choice] = self._waits.get(choice, 0) + 1
            self._wait_token += 1
            self._waiting = (choice, self._wait_token)
            self.log("wait", dec.reason, choice=choice, until=round(until, 3))
            if until > self.t:
                self._at(until, "rover_wake", choice, self._wait_token)
            # else the result is overdue: the survey's end wakes the rover
            return
        for o in view.options:
            if o.disabled_by:
                self.log(
                    "disabled",
                    f"{o.name} removed from {choice}: {', '.join(o.disabled_by)} found it blocked",
                    choice=choice,
                    option=o.option,
                )
        chosen = next(o for o in view.options if o.option == dec.option)
        pg.resolve_choice(choice, dec.option, self.t, dec.reason, policy=self.policy.name)
        self.out.choices_made += 1
        if dec.informed:
            self.out.choices_informed += 1
        self.log(
            "choice",
            dec.reason,
            choice=choice,
            place=view.place,
            option=chosen.name,
            options=[o.name for o in view.options],
            informed=dec.informed,
        )
        self._start_task(chosen.task)

    def _start_task(self, task: str) -> None:
        d = self.pg.node(task)
        if d["action"] == "Rover::Return":
            self.pg.emit(self.pg.event_of(task, "start"), self.t)
            dr = drive(self.world, d["cells"], self.t, self.sensing_range, self.sensed)
            self._at(dr.end_time, "rover_moved", task, dr, None)
            return
        plan = self.ctx.plan
        k = self.ctx.index[d["corridor"]]
        c = plan.corridors[k]
        target = self._arrival(c, d["direction"])
        d["target"] = target
        known = self._known_mask()
        route = self._planned_route(task, known)
        if route is None:
            # the rover may cross its end regions to reach the corridor: a region that took in
            # a contracted stub can be longer than the corridor's own margin (docs/corridors.md)
            via = np.concatenate([plan.zones[r] for r in c.ends(d["direction"])])
            route = corridor_route(
                self.ctx.grid, self.ctx.corridor_of_cell, k, self.rover_cell, target, known, via=via
            )
        self.pg.emit(self.pg.event_of(task, "start"), self.t)
        d["entry_cell"] = self.rover_cell
        d["driven"] = [self.rover_cell]
        if route is None:
            self.pg.emit(self.pg.event_of(task, "failed"), self.t)
            self._repair(
                d["place_from"],
                self.pg.event_of(task, "failed"),
                f"{d['label']} is blocked by what the rover knows: not started",
                task=task,
            )
            return
        dr = drive(self.world, route.cells, self.t, self.sensing_range, self.sensed)
        self._at(dr.end_time, "rover_moved", task, dr, target)

    def _planned_route(self, task: str, known: np.ndarray):
        """This crossing's part of one path through every crossing committed after it (up to
        the next choice): the rover does not have to pass the end regions' median ends."""
        from filterplan.navigation.paths import GridPath

        pg = self.pg
        seg = pg.node(task).pop("planned", None)
        if seg is not None and seg[0] == self.rover_cell:
            arr = np.asarray(seg)
            if not known[arr[:, 1], arr[:, 0]].any():
                return GridPath(cells=seg, cost=0.0)
        chain = [task]
        e = pg.event_of(task, "success")
        while True:
            nxt = pg.next_events(e)
            if len(nxt) != 1 or pg.node(nxt[0])["role"] != "start":
                break
            t = pg.task_of(nxt[0])
            if t is None or pg.node(t)["action"] != "Corr::Exec":
                break
            chain.append(t)
            e = pg.event_of(t, "success")
        if len(chain) == 1:
            return None
        plan, index = self.ctx.plan, self.ctx.index
        places = [pg.node(t)["place_to"] for t in chain[:-1]]  # where the path is cut
        ends = [pg.node(chain[0])["place_from"], pg.node(chain[-1])["place_to"]]
        via = np.concatenate([plan.zones[q] for q in [*places, *ends]])
        last = pg.node(chain[-1])
        route = corridor_route(
            self.ctx.grid,
            self.ctx.corridor_of_cell,
            [index[pg.node(t)["corridor"]] for t in chain],
            self.rover_cell,
            self._arrival(plan.corridor[last["corridor"]], last["direction"]),
            known,
            via=via,
        )
        if route is None:
            return None
        cells = np.asarray(route.cells)
        cuts, lo = [], 0
        for q in places:
            qc = np.asarray(plan.end_region[q].cells, dtype=float)
            dist = np.hypot(
                cells[lo:, None, 0] - qc[None, :, 0], cells[lo:, None, 1] - qc[None, :, 1]
            ).min(axis=1)
            lo += int(np.argmin(dist))
            cuts.append(lo)
        bounds = [0, *cuts, len(cells) - 1]
        parts = [route.cells[bounds[i] : bounds[i + 1] + 1] for i in range(len(chain))]
        for t, part in zip(chain[1:], parts[1:], strict=True):
            pg.node(t)["planned"] = [tuple(c) for c in part]
        return GridPath(cells=[tuple(c) for c in parts[0]], cost=0.0)

    def _arrival(self, c: Any, direction: int) -> np.ndarray:
        """Where a crossing ends: its median's end, or any cell of the zone of the end region it
        leads to, whichever is cheapest to reach (the goal itself for the goal region)."""
        plan = self.ctx.plan
        dst = c.ends(direction)[1]
        if dst == plan.goal_region:
            return np.asarray([plan.goal], dtype=np.int64)
        end = np.asarray([c.median[-1] if direction > 0 else c.median[0]], dtype=np.int64)
        # the first cell of the next junction's zone the rover reaches (the planner's costs
        # end there too): no detour to the skeleton's node cells
        return np.concatenate([end, plan.zones[dst]])

    def _record(self, dr: Drive) -> None:
        traj = self.out.trajectories[self.rover]
        for (x, y), t in zip(dr.cells[1:].tolist(), dr.times[1:].tolist(), strict=True):
            traj.append((float(t), float(x), float(y)))
        self.out.distance += dr.distance
        self.rover_cell = (int(dr.cells[-1, 0]), int(dr.cells[-1, 1]))
        for i, name, blocked in dr.sensed:
            if name in self.sensed:
                continue
            self.sensed[name] = blocked
            cell = dr.cells[i].tolist()
            self.log(
                "sensed",
                f"region {name} {'blocked' if blocked else 'clear'}, seen from {cell}",
                at=float(dr.times[i]),
                region=name,
                blocked=blocked,
                cell=cell,
            )

    def _on_rover_moved(self, task: str, dr: Drive, target: np.ndarray | None) -> None:
        pg = self.pg
        d = pg.node(task)
        self._record(dr)
        if d["action"] == "Rover::Return":
            pg.emit(pg.event_of(task, "success"), self.t)
            self._on_rover_at(pg.event_of(task, "success"))
            return
        d["driven"].extend(map(tuple, dr.cells[1:].tolist()))
        if dr.obstructed_by is None:
            pg.emit(pg.event_of(task, "success"), self.t)
            self._on_rover_at(pg.event_of(task, "success"))
            return
        k = self.ctx.index[d["corridor"]]
        route = corridor_route(
            self.ctx.grid, self.ctx.corridor_of_cell, k, self.rover_cell, target, self._known_mask()
        )
        if route is not None:
            self.log(
                "detour",
                f"{d['label']}: {dr.obstructed_by} blocked, a way round stays inside the corridor",
                task=task,
                region=dr.obstructed_by,
            )
            dr2 = drive(self.world, route.cells, self.t, self.sensing_range, self.sensed)
            self._at(dr2.end_time, "rover_moved", task, dr2, target)
            return
        pg.emit(pg.event_of(task, "failed"), self.t)
        back = list(reversed(d["driven"]))
        self._repair(
            d["place_from"],
            pg.event_of(task, "failed"),
            f"{d['label']} failed: region {dr.obstructed_by} blocks it",
            task=task,
            back=back if len(back) > 1 else None,
        )

    # -- repair -----------------------------------------------------------------------------
    def _alternatives(self, place: str) -> list[list[tuple[str, int]]]:
        """Suffixes from ``place`` of the corridor plan's sequences that avoid known cuts."""
        cut = self._cut_corridors() | {c for g, c in self._failed if g == self.ctx.generation}
        plan = self.ctx.plan
        out: list[list[tuple[str, int]]] = []
        seen: set[tuple] = set()
        for seq in self.ctx.sequences:
            places = [plan.start_region] + [plan.corridor[c].ends(d)[1] for c, d in seq]
            if place not in places:
                continue
            tail = seq[places.index(place) :]
            if not tail or any(c in cut for c, _ in tail):
                continue
            key = tuple(tail)
            if key not in seen:
                seen.add(key)
                out.append(list(tail))
        return out

    def _clear_rover_plan(self) -> None:
        pg = self.pg
        for ch in pg.choices():
            if pg.node(ch).get("robot") == self.rover:
                pg.g.remove_node(ch)
        pg.remove_pending(self.rover)

    def _repair(
        self,
        place: str,
        after: str,
        reason: str,
        *,
        task: str | None = None,
        choice: str | None = None,
        back: list[Cell] | None = None,
    ) -> None:
        pg = self.pg
        if task is not None:
            self._failed.add((self.ctx.generation, pg.node(task)["corridor"]))
        alts = self._alternatives(place) if place else []
        goal_event = pg.event_of(REACH_GOAL, "success")
        if alts:
            self._clear_rover_plan()
            anchor = after
            if back is not None:
                ret = pg.unique_id(f"Rover::Return({place})")
                pg.add_task(ret, "Rover::Return", robot=self.rover, cells=back, place_to=place)
                pg.relate(REACH_GOAL, ret, "hierarchy")
                pg.relate(after, pg.event_of(ret, "start"), "signal")
                anchor = pg.event_of(ret, "success")
            graft_sequences(pg, self.ctx, alts, anchor, goal_event, robot=self.rover)
            attach_influences(pg, self.ctx.blocks, self.priors, robot=self.rover)
            self.out.path_switches += 1
            firsts = sorted({"".join(("-" if d < 0 else "") + c) for (c, d), *_ in alts})
            self.log(
                "switch",
                f"{reason}; {len(alts)} alternative(s) left from {place}, starting with "
                f"{', '.join(firsts)}",
                place=place,
                task=task,
                choice=choice,
                alternatives=len(alts),
            )
            self._check()
            if back is not None:
                self._start_task(pg.task_of(pg.next_events(after)[0]))
            else:
                self._on_rover_at(anchor)
            return
        self._replan(after, reason, task=task, choice=choice)

    def _replan(self, after: str, reason: str, **extra: Any) -> None:
        from filterplan.corridors.plan import plan_corridors_full

        pg = self.pg
        if self.out.replans >= self.max_replans:
            self._clear_rover_plan()
            pg.emit(pg.event_of(REACH_GOAL, "failed"), self.t)
            self._finish(False, f"{reason}; gave up after {self.out.replans} replans")
            return
        known = self._known_mask()
        grid = self.world.grid.copy(cost=np.where(known, np.inf, self.world.grid.cost))
        try:
            result = plan_corridors_full(grid, self.rover_cell, self.goal, self.margin)
            ctx = CorridorContext.from_result(
                result,
                grid,
                [r for r in self.world.regions if r.name not in self.known()],
                generation=len(self.contexts),
                max_sequences=self.max_sequences,
            )
        except (NoPathError, InputError) as exc:
            self.log("replan", f"{reason}; no corridor plan from {list(self.rover_cell)}: {exc}")
            self._clear_rover_plan()
            pg.emit(pg.event_of(REACH_GOAL, "failed"), self.t)
            self._finish(False, f"goal unreachable from {list(self.rover_cell)}")
            return
        self.ctx = ctx
        self.contexts.append(ctx)
        self._clear_rover_plan()
        goal_event = pg.event_of(REACH_GOAL, "success")
        if ctx.sequences == [[]]:
            pg.relate(after, goal_event, "signal")
        else:
            graft_sequences(pg, ctx, ctx.sequences, after, goal_event, robot=self.rover)
        attach_influences(pg, ctx.blocks, self.priors, robot=self.rover)
        self.out.replans += 1
        self.log(
            "replan",
            f"{reason}; no alternative left: corridors replanned from {list(self.rover_cell)} "
            f"({ctx.plan.num_sequences} sequences, best {ctx.plan.best_cost:.1f} s)",
            generation=ctx.generation,
            **{k: v for k, v in extra.items() if v is not None},
        )
        self._check()
        self._on_rover_at(after)

    # -- the UAVs ---------------------------------------------------------------------------
    def _on_uav_at(self, uav: str, event: str) -> None:
        pg = self.pg
        for s in pg.next_events(event):
            t = pg.task_of(s)
            if t is None:
                continue
            if pg.node(s)["role"] == "start" and pg.node(t)["action"] == "UAV::Survey":
                self._on_uav_start(uav, t)
            elif pg.node(s)["role"] == "success" and pg.node(s)["status"] == "pending":
                pg.emit(s, self.t)  # the UAV's survey list is done

    def _on_uav_start(self, uav: str, task: str) -> None:
        pg = self.pg
        d = pg.node(task)
        if self.t + 1e-9 < d["scheduled_start"]:
            self._at(d["scheduled_start"], "uav_start", uav, task)
            return
        spec = self.uavs.get(uav)
        if spec is None:
            raise InputError(f"survey {task} is for {uav!r}, which is not a UAV of the mission")
        pg.emit(pg.event_of(task, "start"), self.t)
        region = self.world.region(d["region"])
        (px, py), (cx, cy) = self.uav_pos[uav], region.centre
        flight = math.hypot(cx - px, cy - py) * self.world.grid.resolution / spec.speed
        end = self.t + flight + spec.survey_time
        d["expected_end"] = end
        traj = self.out.trajectories[uav]
        traj.append((self.t + flight, cx, cy))
        traj.append((end, cx, cy))
        self.uav_pos[uav] = (cx, cy)
        self._at(end, "uav_end", uav, task)

    def _on_uav_end(self, uav: str, task: str) -> None:
        pg = self.pg
        d = pg.node(task)
        region = d["region"]
        blocked = bool(self.world.blocked[region])
        self.surveyed[region] = blocked
        d["result"] = "blocked" if blocked else "clear"
        pg.emit(pg.event_of(task, "success"), self.t)
        self.out.surveys += 1
        self.log(
            "survey",
            f"{uav} surveyed {region}: {d['result']}",
            region=region,
            blocked=blocked,
            task=task,
        )
        if self._waiting is not None:
            choice, token = self._waiting
            self._at(self.t, "rover_wake", choice, token)
        self._on_uav_at(uav, pg.event_of(task, "success"))

    # -- the timeline -----------------------------------------------------------------------
    def _timeline(self) -> list[dict[str, Any]]:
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
                    "end": d.get("ended", self.t),
                    "status": d["status"],
                }
            )
        rows.sort(key=lambda r: (r["start"], r["task"]))
        return rows

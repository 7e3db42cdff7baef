"""The ``filterplan mission`` command (added to the main app by :func:`register`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

__all__ = ["register"]


def register(app: typer.Typer) -> None:
    """Add the ``mission`` command to ``app``."""

    @app.command()
    def mission(
        scenario: Path = typer.Argument(..., help="Scenario YAML (domains/scenarios/*.yaml)"),
        strategy: str = typer.Option(
            "filter", "--strategy", help="filter, moveto, moveto-scout or oracle"
        ),
        seed: int = typer.Option(
            0, "--seed", help="Draws the world: blocked regions, survey misses, noise"
        ),
        policy: str = typer.Option(
            "informed", "--policy", help="Choice policy: cheapest, widest, redundant, informed"
        ),
        task_planner: str = typer.Option(
            "auto",
            "--task-planner",
            help="UAV surveys (filter): voi (value of information, Fast Downward), greedy, "
            "none, or auto (= voi)",
        ),
        noise: float = typer.Option(0.0, "--noise", help="Travel-time noise (lognormal sigma)"),
        as_json: bool = typer.Option(False, "--json", help="Print machine-readable JSON"),
        plot: Path | None = typer.Option(None, "--plot", help="Write the map + timeline PNG"),
        dot: Path | None = typer.Option(None, "--dot", help="Write the initial plan as DOT"),
        bt: Path | None = typer.Option(
            None, "--bt", help="Write the initial plan as BehaviorTree.CPP v4 XML"
        ),
    ) -> None:
        """Simulate a mission: the plan manager keeping choices open (filter), MoveTo(goal)
        alone or with scouting UAVs, or the oracle that knows the world."""
        from filterplan.files import Outputs
        from filterplan.manager.policies import get_policy
        from filterplan.missions.plot import plot_mission
        from filterplan.missions.run import STRATEGIES, TASK_PLANNERS, prepare_mission, run_mission

        if strategy not in STRATEGIES:
            from filterplan.errors import InputError

            raise InputError(f"unknown strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
        if task_planner not in TASK_PLANNERS:
            from filterplan.errors import InputError

            raise InputError(
                f"unknown task planner {task_planner!r}; valid: {', '.join(TASK_PLANNERS)}"
            )
        get_policy(policy)  # an unknown name fails before any planning
        # outputs checked first and written together at the end (none if the mission fails)
        outs = Outputs()
        for option, target in (("--dot", dot), ("--bt", bt)):
            if target is not None:
                outs.claim(target, option)
        if plot is not None:
            outs.claim_figure(plot, "--plot")
        prepared = None
        if strategy == "filter" or plot is not None or dot is not None or bt is not None:
            prepared = prepare_mission(scenario, task_planner=task_planner)
        result = run_mission(scenario, strategy, seed, policy, noise=noise, prepared=prepared)
        with outs:
            if prepared is not None and (dot is not None or bt is not None):
                from filterplan.manager.build import build_plan_graph
                from filterplan.manager.export import to_behavior_tree_xml, to_dot

                pg = build_plan_graph(
                    prepared.ctx,
                    surveys=prepared.surveys,
                    regions=prepared.regions,
                    rover=prepared.mission.rover,
                )
                if dot is not None:
                    outs.write(dot, to_dot(pg))
                if bt is not None:
                    outs.write(bt, to_behavior_tree_xml(pg))
            if plot is not None:
                plot_mission(result, outs.temp(plot), prepared=prepared)
        if as_json:
            sys.stdout.write(json.dumps(result.summary(), allow_nan=False) + "\n")
            return
        from rich.console import Console

        con = Console(highlight=False, soft_wrap=True)
        tag = strategy + (f" / {result.policy}" if result.policy else "")
        world = ", ".join(f"{k} {'blocked' if v else 'clear'}" for k, v in result.world.items())
        con.print(f"[bold]{result.scenario}[/bold] ({tag}, seed {seed}): {world or 'no regions'}")
        if result.success:
            con.print(
                f"goal reached in [bold]{result.mission_time:.1f} s[/bold], "
                f"{result.distance:.1f} m driven"
            )
        else:
            con.print("[red]goal not reached[/red]")
        con.print(
            f"{result.choices_made} choices ({result.choices_informed} informed), "
            f"{result.path_switches} path switches, {result.turn_backs} turn-backs, "
            f"{result.replans} replans, {result.surveys} surveys"
        )
        for d in result.decisions:
            con.print(f"  {d['time']:8.1f} s  {d['kind']:<8} {d['reason']}")

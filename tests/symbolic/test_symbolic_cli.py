"""``filterplan export`` profiles and formats, ``solve --plan-out`` checked by VAL, ``solve``
on a scenario, and the CLI's refusal to start with a broken command module."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from test_symbolic import TWO, staged

from filterplan.cli import main
from filterplan.symbolic.val import parse_pddl, validate_plan

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    plan = staged([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]], "20%", TWO)
    path = tmp_path_factory.mktemp("cli") / "plan.json"
    plan.save(path)
    return plan, path


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("profile", ["ipc", "plansys2", "rosplan"])
def test_export_profile_then_solve_and_validate(plan_file, profile, tmp_path, capsys):
    plan, path = plan_file
    out = tmp_path / profile
    code, text, _ = run(capsys, "export", path, "--profile", profile, "--out", out)
    assert code == 0 and "domain.pddl" in text
    dom, prob = out / "domain.pddl", out / "problem.pddl"
    assert parse_pddl(dom, prob).clean
    planner = "fast-downward-opt" if profile == "ipc" else "tamer"
    plan_out = tmp_path / "plans" / f"{profile}.plan"
    code, text, _ = run(
        capsys, "solve", out, "--planner", planner, "--plan-out", plan_out, "--json"
    )
    assert code == 0
    res = json.loads(text)
    temporal = profile != "ipc"
    report = validate_plan(dom, prob, plan_out, tolerance=0.001 if temporal else None)
    assert report.valid, report.messages
    if not temporal:
        assert report.value == res["cost"] == plan.best_cost_units


def test_export_anml_and_solve_it(plan_file, tmp_path, capsys):
    plan, path = plan_file
    code, _, _ = run(capsys, "export", path, "--format", "anml", "--out", tmp_path)
    assert code == 0 and (tmp_path / "problem.anml").is_file()
    code, text, _ = run(capsys, "solve", tmp_path / "problem.anml", "--planner", "symk", "--json")
    assert code == 0 and json.loads(text)["cost"] == plan.best_cost_units


def test_export_bad_options_are_one_line(plan_file, tmp_path, capsys):
    _, path = plan_file
    code, _, err = run(capsys, "export", path, "--profile", "popf", "--out", tmp_path)
    assert code == 2 and "unknown export profile 'popf'" in err and err.count("\n") == 1
    code, _, err = run(
        capsys, "export", path, "--profile", "plansys2", "--kind", "classical", "--out", tmp_path
    )
    assert code == 2 and "durative actions only" in err
    code, _, err = run(
        capsys, "export", path, "--format", "anml", "--kind", "hierarchical", "--out", tmp_path
    )
    assert code == 2 and "HDDL" in err
    code, _, err = run(capsys, "solve", path, "--kind", "mission")
    assert code == 2 and "scenario" in err


def test_solve_a_scenario(capsys, tmp_path):
    scen = ROOT / "domains" / "scenarios" / "crossroads.yaml"
    code, text, err = run(capsys, "solve", scen, "--json")
    assert code == 0, err
    res = json.loads(text)
    # the mission problem: the rover's crossings (UAV surveys allowed), names mapped back
    assert (
        res["valid"] is True
        and res["corridors"]
        and all(c.startswith("c") for c in res["corridors"])
    )
    assert all("cross r_rover" in a or "survey" in a for a in res["plan"])
    code, text, err = run(
        capsys, "solve", scen, "--kind", "classical", "--planner", "fast-downward-opt", "--json"
    )
    assert code == 0, err
    assert json.loads(text)["status"] == "solved_optimally"
    code, _, err = run(capsys, "solve", tmp_path / "none.yaml")
    assert code == 2 and "scenario file not found" in err


def test_a_broken_command_module_is_loud(monkeypatch):
    import importlib

    from filterplan import cli

    real = importlib.import_module

    def broken(name, *args):
        if name == "filterplan.bench.commands":
            raise ImportError("cannot import name 'run_bench'")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", broken)
    monkeypatch.setattr(cli, "app", typer.Typer())  # keep the real app's commands as they are
    with pytest.raises(RuntimeError, match="cannot load its commands from filterplan.bench"):
        cli._register_stages()

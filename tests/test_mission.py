"""Whole missions: both strategies on every shipped scenario and several seeds, the same world
for both, the figure, the ``mission`` command and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from filterplan.cli import main
from filterplan.errors import InputError, NoPathError
from filterplan.missions.plot import plot_mission
from filterplan.missions.run import (
    SUMMARY_FIELDS,
    MissionResult,
    prepare_mission,
    run_mission,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "domains" / "scenarios").glob("*.yaml"))
CROSSROADS = ROOT / "domains" / "scenarios" / "crossroads.yaml"
SEEDS = range(4)


def _needs_shared(path: Path) -> bool:
    return "shared/data" in path.read_text()


@pytest.fixture(scope="module")
def prepared():
    cache: dict = {}

    def get(path: Path, task_planner: str = "auto"):
        key = (path, task_planner)
        if key not in cache:
            cache[key] = prepare_mission(path, task_planner=task_planner)
        return cache[key]

    return get


def test_scenarios_are_shipped():
    assert {p.stem for p in SCENARIOS} >= {"crossroads"}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_both_strategies_reach_the_goal(path, prepared, request):
    if _needs_shared(path):
        request.getfixturevalue("shared_data")
    mp = prepared(path)
    goal = tuple(float(v) for v in mp.scenario.goal.at)
    rover = mp.scenario.rover_name
    for seed in SEEDS:
        f = run_mission(None, "filter", seed, prepared=mp)
        m = run_mission(None, "moveto", seed, prepared=mp)
        assert f.success and m.success, (seed, f.decisions[-1], m.decisions[-1])
        assert f.blocked == m.blocked  # the same seed, the same world
        for r in (f, m):
            assert r.trajectories[rover][-1] == goal
            assert r.mission_time >= r.times[rover][-1] - 1e-6
            assert r.distance > 0
        assert m.choices_made == 0 and m.surveys == 0
        assert f.choices_made >= 1 or mp.result.plan.num_sequences == 1


def test_crossroads_filter_against_moveto(prepared):
    mp = prepared(CROSSROADS)
    assert mp.task_planner == "tamer" and [s.region for s in mp.surveys] == ["north-channel"]
    blocked_seed = next(s for s in range(20) if run_mission(None, "moveto", s, prepared=mp).replans)
    f = run_mission(None, "filter", blocked_seed, prepared=mp)
    m = run_mission(None, "moveto", blocked_seed, prepared=mp)
    assert f.blocked == m.blocked == {"north-channel": True}
    # MoveTo drives into the blocked channel and back; the plan manager asks the UAV first
    assert m.replans == 1 and m.mission_time > f.mission_time + 50
    assert f.surveys == 1 and f.choices_informed == 1 and f.replans == 0
    assert f.path_switches == 0 and "wait" in [d["kind"] for d in f.decisions]
    clear = next(s for s in range(20) if not run_mission(None, "moveto", s, prepared=mp).replans)
    f2 = run_mission(None, "filter", clear, prepared=mp)
    m2 = run_mission(None, "moveto", clear, prepared=mp)
    # when the channel is clear the price of asking is the survey's wait
    wait = [d for d in f2.decisions if d["kind"] == "wait"][0]
    assert f2.mission_time == pytest.approx(
        m2.mission_time + (wait["until"] - wait["time"]), abs=1.5
    )
    # a blind policy takes the sure southern channel either way
    for seed in (blocked_seed, clear):
        c = run_mission(None, "filter", seed, "cheapest", prepared=mp)
        assert c.choices_informed == 0 and c.path_switches == 0
        assert c.mission_time == pytest.approx(113.4, abs=1.0)


def test_results_are_reproducible_and_summarised(prepared):
    mp = prepared(CROSSROADS)
    a = run_mission(None, "filter", 3, noise=0.1, prepared=mp)
    b = run_mission(None, "filter", 3, noise=0.1, prepared=mp)
    assert a.model_dump() == b.model_dump()
    s = a.summary()
    assert tuple(s) == SUMMARY_FIELDS
    assert json.loads(json.dumps(s))["decisions"] == a.model_dump(mode="json")["decisions"]
    for d in a.decisions:
        assert {"time", "kind", "reason"} <= set(d) and d["reason"]
    assert MissionResult.model_validate_json(a.model_dump_json()) == a


def test_mission_figure(prepared, tmp_path):
    mp = prepared(CROSSROADS)
    results = [run_mission(None, s, 2, prepared=mp) for s in ("moveto", "filter")]
    out = tmp_path / "mission.png"
    plot_mission(results, out, prepared=mp)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    with pytest.raises(InputError, match="scenario"):
        plot_mission(results, tmp_path / "x.png")


# -- bad input ----------------------------------------------------------------------------------
def _scenario_file(tmp_path: Path, **changes) -> Path:
    data = yaml.safe_load(CROSSROADS.read_text())
    data["map"] = str(CROSSROADS.parent / data["map"])
    data["classes"] = str(CROSSROADS.parent / data["classes"])
    for key, value in changes.items():
        target = data
        *path, last = key.split(".")
        for p in path:
            target = target[p]
        target[last] = value
    out = tmp_path / "scenario.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def test_invalid_scenario_names_the_field(tmp_path):
    bad = _scenario_file(tmp_path, **{"robots.uav.speed": -1.0})
    with pytest.raises(InputError, match=r"robots\.uav\.speed: must be > 0"):
        run_mission(bad, "moveto")
    bad = _scenario_file(tmp_path, **{"uncertain": [{"name": "x", "rect": [5, 5, 5, 9]}]})
    with pytest.raises(InputError, match=r"uncertain\.0\.rect"):
        run_mission(bad, "filter")


def test_robot_starting_in_an_obstacle(tmp_path):
    bad = _scenario_file(tmp_path, **{"robots.rover.start": [80, 50]})
    with pytest.raises(InputError, match=r"robots\.rover\.start: \(80, 50\) is inside an obstacle"):
        run_mission(bad, "filter")


def test_unreachable_goal(tmp_path):
    cost = np.ones((20, 40))
    cost[:, 19:21] = np.inf  # a wall from top to bottom
    np.save(tmp_path / "walled.npy", cost)
    sc = {
        "name": "walled",
        "map": "walled.npy",
        "robots": {"rover": {"kind": "rover", "start": [2, 10]}},
        "goal": {"robot": "rover", "at": [37, 10]},
    }
    path = tmp_path / "walled.yaml"
    path.write_text(yaml.safe_dump(sc))
    for strategy in ("filter", "moveto"):
        with pytest.raises(NoPathError):
            run_mission(path, strategy)
    assert main(["mission", str(path), "--strategy", "moveto"]) == 1


def test_bad_parameters(prepared):
    mp = prepared(CROSSROADS)
    with pytest.raises(InputError, match="valid policies: cheapest, informed, redundant, widest"):
        run_mission(None, "filter", 0, "bravest", prepared=mp)
    with pytest.raises(InputError, match="unknown strategy 'goto'; valid: filter, moveto"):
        run_mission(None, "goto", 0, prepared=mp)
    with pytest.raises(InputError, match="seed"):
        run_mission(None, "filter", -1, prepared=mp)
    with pytest.raises(InputError, match="noise"):
        run_mission(None, "filter", 0, noise=-0.5, prepared=mp)
    with pytest.raises(InputError, match="task planner"):
        prepare_mission(CROSSROADS, task_planner="europa")
    with pytest.raises(InputError, match="scenario"):
        run_mission(42, "moveto")


# -- the command ------------------------------------------------------------------------------
def test_mission_command_json(capsys):
    code = main(["mission", str(CROSSROADS), "--strategy", "moveto", "--seed", "2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert tuple(out) == SUMMARY_FIELDS
    assert out["strategy"] == "moveto" and out["seed"] == 2 and out["success"] is True
    assert out["replans"] == 1 and out["decisions"][-1]["kind"] == "goal"


def test_mission_command_files_and_text(tmp_path, capsys):
    args = ["mission", str(CROSSROADS), "--seed", "2", "--task-planner", "greedy"]
    files = ["--plot", str(tmp_path / "t.png"), "--dot", str(tmp_path / "p.dot")]
    files += ["--bt", str(tmp_path / "p.xml")]
    assert main(args + files) == 0
    text = capsys.readouterr().out
    assert "goal reached in" in text and "1 choices (1 informed)" in text
    assert (tmp_path / "t.png").stat().st_size > 10_000
    assert (tmp_path / "p.dot").read_text().startswith("digraph plan {")
    assert 'BTCPP_format="4"' in (tmp_path / "p.xml").read_text()


def test_mission_command_errors(tmp_path, capsys):
    assert main(["mission", str(CROSSROADS), "--policy", "bravest"]) == 2
    assert "valid policies" in capsys.readouterr().err
    bad = _scenario_file(tmp_path, **{"robots.uav.speed": -1.0})
    assert main(["mission", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "robots.uav.speed" in err and err.count("\n") == 1
    assert main(["mission", str(tmp_path / "missing.yaml")]) == 2
    assert "not found" in capsys.readouterr().err

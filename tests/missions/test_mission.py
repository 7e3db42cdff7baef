"""Whole missions: every strategy on every shipped scenario and several seeds, the same world for
all, no overhead without uncertainty, a survey turning the rover back, miss rates and budgets,
the figure, the ``mission`` command and bad input."""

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
    STRATEGIES,
    SUMMARY_FIELDS,
    MissionResult,
    prepare_mission,
    run_mission,
)

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "domains" / "scenarios").glob("*.yaml"))
CROSSROADS = ROOT / "domains" / "scenarios" / "crossroads.yaml"
SEEDS = range(4)


def _needs_shared(path: Path) -> bool:
    # files in the external data folder are written data:<path> (filterplan.files)
    return "data:" in path.read_text()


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
    assert {p.stem for p in SCENARIOS} >= {"crossroads", "outdoor", "dfki"}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_strategy_reaches_the_goal(path, prepared, request):
    if _needs_shared(path):
        request.getfixturevalue("shared_data")
    mp = prepared(path)
    goal = tuple(float(v) for v in mp.mission.goal)
    rover = mp.mission.rover
    for seed in SEEDS:
        runs = {st: run_mission(None, st, seed, prepared=mp) for st in STRATEGIES}
        assert all(r.success for r in runs.values()), {k: r.decisions[-1] for k, r in runs.items()}
        assert len({json.dumps(r.world, sort_keys=True) for r in runs.values()}) == 1
        for r in runs.values():
            assert r.trajectories[rover][-1] == goal
            assert r.mission_time >= r.times[rover][-1] - 1e-6 and r.distance > 0
        oracle = runs["oracle"].mission_time
        assert all(r.mission_time >= oracle - 1e-6 for r in runs.values())
        assert runs["moveto"].surveys == 0 and runs["moveto"].choices_made == 0


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_no_overhead_with_nothing_uncertain(path, request):
    if _needs_shared(path):
        request.getfixturevalue("shared_data")
    from filterplan.missions.scenario import load_scenario

    sc = load_scenario(path).derive(uncertain=[])
    f = run_mission(sc, "filter", 0)
    m = run_mission(sc, "moveto", 0)
    assert f.success and m.success
    assert f.mission_time == pytest.approx(m.mission_time, rel=0.005)
    assert f.turn_backs == 0 and f.replans == 0


def test_crossroads_survey_result_turns_the_rover_back(prepared):
    mp = prepared(CROSSROADS)
    assert mp.task_planner == "voi" and [s.region for s in mp.surveys] == ["north-channel"]
    assert mp.task_plan.engine == "fast-downward-opt" and mp.task_plan.utility > 0
    blocked = next(s for s in range(20) if run_mission(None, "moveto", s, prepared=mp).replans)
    f = run_mission(None, "filter", blocked, prepared=mp)
    m = run_mission(None, "moveto", blocked, prepared=mp)
    scout = run_mission(None, "moveto-scout", blocked, prepared=mp)
    assert f.world == m.world == {"north-channel": True}
    # MoveTo drives into the blocked channel and back; filter learns it from the UAV on the way
    kinds = [d["kind"] for d in f.decisions]
    assert "interrupt" in kinds and f.turn_backs == 1 and "sensed" not in kinds
    assert m.mission_time > f.mission_time + 50
    assert f.mission_time == pytest.approx(scout.mission_time, abs=1.0)
    clear = next(s for s in range(20) if not run_mission(None, "moveto", s, prepared=mp).replans)
    f2 = run_mission(None, "filter", clear, prepared=mp)
    m2 = run_mission(None, "moveto", clear, prepared=mp)
    assert f2.mission_time == pytest.approx(m2.mission_time, rel=0.005)  # it did not wait
    # a blind policy heads for the northern channel either way (the cheapest at map costs) and,
    # in the blocked world, turns back inside it once the survey has reported it blocked
    for seed in (blocked, clear):
        c = run_mission(None, "filter", seed, "cheapest", prepared=mp)
        assert c.choices_informed == 0
        assert c.mission_time == pytest.approx(98.4 if seed == clear else 123.4, abs=1.5)


def test_miss_rate_and_budget_in_scenarios():
    from filterplan.missions.run import sample_world
    from filterplan.missions.scenario import load_scenario

    sc = load_scenario(CROSSROADS)
    # a world where the channel is blocked and a UAV missing 35 % of blockages misses this one
    seed = next(
        s
        for s in range(50)
        if (w := sample_world(sc, s)).blocked["north-channel"]
        and w.miss_draw["north-channel"] < 0.35
    )
    sure = run_mission(sc, "filter", seed)
    unsure = sc.derive(robots={"uav": {"miss_rate": 0.35}})
    # the less a survey can be trusted, the less it is worth to the task planner
    worth = [
        prepare_mission(sc.derive(robots={"uav": {"miss_rate": m}})).task_plan.values
        for m in (0.0, 0.2, 0.5)
    ]
    first = [v["north-channel"][0][1] for v in worth]
    assert first[0] > first[1] > first[2] == 0.0
    # surveyed anyway (greedy), the miss is the world's: the same report for every strategy
    missed = run_mission(unsure, "filter", seed, task_planner="greedy")
    scout = run_mission(unsure, "moveto-scout", seed)
    for r in (missed, scout):
        assert [d["blocked"] for d in r.decisions if d["kind"] == "survey"] == [False]
    # MoveTo believes the report and drives into the blockage; the plan manager, knowing the
    # UAV misses a third of them, keeps to the sure channel
    assert "sensed" in [d["kind"] for d in scout.decisions] and scout.replans >= 1
    assert missed.mission_time < scout.mission_time
    assert sure.surveys == 1
    poor = sc.derive(robots={"uav": {"flight_budget": 1.0}})
    assert prepare_mission(poor).surveys == []  # the task planner knows it cannot get there
    for st in ("filter", "moveto-scout"):
        assert run_mission(poor, st, seed).surveys == 0


def test_results_are_reproducible_and_summarised(prepared):
    mp = prepared(CROSSROADS)
    a = run_mission(None, "filter", 3, noise=0.1, prepared=mp)
    b = run_mission(None, "filter", 3, noise=0.1, prepared=mp)
    assert a.model_dump() == b.model_dump()
    s = a.summary()
    assert tuple(s) == SUMMARY_FIELDS and s["world"] == a.world
    assert json.loads(json.dumps(s))["decisions"] == a.model_dump(mode="json")["decisions"]
    for d in a.decisions:
        assert {"time", "kind", "reason"} <= set(d) and d["reason"]
    assert MissionResult.model_validate_json(a.model_dump_json()) == a
    # the noise is the same for every strategy: the oracle is a lower bound in noisy worlds too
    for seed in range(3):
        o = run_mission(None, "oracle", seed, noise=0.1, prepared=mp).mission_time
        for st in ("filter", "moveto", "moveto-scout"):
            assert run_mission(None, st, seed, noise=0.1, prepared=mp).mission_time >= o - 1e-6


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
    with pytest.raises(InputError, match="unknown strategy 'goto'; valid: filter, moveto, moveto"):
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
    assert out["world"] == {"north-channel": True}
    for st in ("moveto-scout", "oracle", "filter"):
        assert main(["mission", str(CROSSROADS), "--strategy", st, "--seed", "2", "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["world"] == out["world"]


def test_mission_command_files_and_text(tmp_path, capsys):
    args = ["mission", str(CROSSROADS), "--seed", "2", "--task-planner", "greedy"]
    files = ["--plot", str(tmp_path / "t.png"), "--dot", str(tmp_path / "p.dot")]
    files += ["--bt", str(tmp_path / "p.xml")]
    assert main(args + files) == 0
    text = capsys.readouterr().out
    assert "goal reached in" in text and "north-channel blocked" in text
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

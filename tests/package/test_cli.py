"""The command line: JSON outputs, exit codes, one-line errors, light start-up."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from filterplan.cli import main
from filterplan.maps.generate import DEFAULT_GOAL, DEFAULT_START, default_map_path

MAP = str(default_map_path())
S = f"{DEFAULT_START[0]},{DEFAULT_START[1]}"
G = f"{DEFAULT_GOAL[0]},{DEFAULT_GOAL[1]}"


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_json(capsys):
    code, out, _ = run(capsys, "info", MAP, "--resolution", "0.5", "--json")
    assert code == 0
    d = json.loads(out)
    assert (d["width"], d["height"], d["resolution"]) == (400, 300, 0.5)
    assert {c["name"] for c in d["classes"]} >= {"grass", "water"}
    assert sum(c["cells"] for c in d["classes"]) == 400 * 300


def test_path_json_matches_library(capsys, tmp_path):
    from filterplan.maps.generate import load_default_map
    from filterplan.navigation import shortest_path

    png = tmp_path / "p.png"
    code, out, _ = run(
        capsys,
        "path",
        MAP,
        "--resolution",
        "0.5",
        "--start",
        S,
        "--goal",
        G,
        "--json",
        "--plot",
        str(png),
    )
    assert code == 0
    d = json.loads(out)
    ref = shortest_path(load_default_map(), DEFAULT_START, DEFAULT_GOAL)
    assert d["cost"] == pytest.approx(ref.cost)
    assert d["length_cells"] == len(d["path"]) == len(ref.cells)
    assert d["path"][0] == list(DEFAULT_START) and d["path"][-1] == list(DEFAULT_GOAL)
    assert png.stat().st_size > 10_000


def test_plan_json_and_files(capsys, tmp_path):
    from filterplan import CorridorPlan

    out_json, png, gj = tmp_path / "plan.json", tmp_path / "plan.png", tmp_path / "plan.geojson"
    code, out, _ = run(
        capsys,
        "plan",
        MAP,
        "--resolution",
        "0.5",
        "--start",
        S,
        "--goal",
        G,
        "--margin",
        "5%",
        "--json",
        "--out",
        str(out_json),
        "--plot",
        str(png),
        "--geojson",
        str(gj),
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {
        "optimal_cost",
        "bound",
        "corridors",
        "end_regions",
        "sequences",
        "best",
        "elapsed_s",
    }
    plan = CorridorPlan.load(out_json)
    assert isinstance(d["sequences"], int) and d["sequences"] == plan.num_sequences >= 1
    assert d["best"] == plan.best().corridors
    assert d["bound"] == pytest.approx(d["optimal_cost"] * 1.05)
    assert json.loads(gj.read_text())["type"] == "FeatureCollection"
    assert png.stat().st_size > 10_000


def test_no_path_exit_1(capsys, tmp_path):
    cost = np.ones((10, 10))
    cost[:, 5] = np.inf
    f = tmp_path / "wall.npy"
    np.save(f, cost)
    code, _, err = run(capsys, "path", str(f), "--start", "0,0", "--goal", "9,9")
    assert code == 1 and err.startswith("error:") and "no path" in err.lower()
    code, _, err = run(capsys, "plan", str(f), "--start", "0,0", "--goal", "9,9")
    assert code == 1 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["info", "/nonexistent/map.map"], "map.map"),
        (["path", MAP, "--resolution", "0.5", "--start", "999,0", "--goal", G], "outside"),
        (["path", MAP, "--resolution", "0.5", "--start", "1;2", "--goal", G], "X,Y"),
        (
            ["plan", MAP, "--resolution", "0.5", "--start", S, "--goal", G, "--margin", "-3"],
            "margin",
        ),
        (
            ["plan", MAP, "--resolution", "0.5", "--start", S, "--goal", G, "--margin", "lots"],
            "margin",
        ),
        (["info", MAP, "--resolution", "0"], "resolution"),
        (["info", MAP, "--resolution", "0.5", "--max-cells", "100"], "limit"),
    ],
)
def test_bad_input_exit_2_one_line(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert needle.lower() in err.lower()
    assert "Traceback" not in err


def test_usage_errors_exit_2(capsys):
    code, _, err = run(capsys, "path", MAP)  # missing --start/--goal
    assert code == 2 and "start" in err.lower()
    code, _, _ = run(capsys, "frobnicate")
    assert code == 2


def test_scen_json(capsys, shared_data):
    code, out, _ = run(capsys, "scen", str(shared_data / "movingai" / "rmtst01.map.scen"), "--json")
    assert code == 0
    d = json.loads(out)
    assert d["scenarios"] == 470 and d["failed"] == 0 and d["max_rel_error"] < 1e-4


def test_console_script_help_and_light_import():
    exe = [sys.executable, "-m", "filterplan.cli"]
    r = subprocess.run([*exe, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    for cmd in ("info", "path", "scen", "plan"):
        assert cmd in r.stdout
    code = (
        "import sys, filterplan.cli; "
        "heavy = [m for m in ('unified_planning', 'matplotlib', 'dask', 'numba', 'skimage') "
        "if m in sys.modules]; print(heavy)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "[]", r.stdout


def test_run_exits_with_main_code_and_ignores_a_late_ctrl_c(monkeypatch):
    import signal

    import filterplan.cli as cli_module

    old = signal.getsignal(signal.SIGINT)
    monkeypatch.setitem(cli_module._COMMAND, "run", False)  # run() sets it; undone after
    try:
        monkeypatch.setattr(cli_module, "main", lambda: 130)
        with pytest.raises(SystemExit) as info:
            cli_module.run()
        assert info.value.code == 130
        # a second Ctrl-C while libraries shut down must not end the process by the signal
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        signal.signal(signal.SIGINT, old)
        monkeypatch.setattr(cli_module, "main", lambda: 0)
        with pytest.raises(SystemExit) as info:
            cli_module.run()
        assert info.value.code == 0 and signal.getsignal(signal.SIGINT) is old
    finally:
        signal.signal(signal.SIGINT, old)


def test_run_reports_an_interrupt_that_escapes_main_once(monkeypatch, capsys):
    """A SIGINT whose Python handler runs only after the command's handlers are gone (it was
    sent while the main thread sat in C code) raises out of main: still exit code 130 and one
    line, not death by the signal (CI saw exit -2 after "interrupted")."""
    import filterplan.cli as cli_module

    def interrupted_late():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_module, "main", interrupted_late)
    monkeypatch.setitem(cli_module._COMMAND, "interrupted", False)
    monkeypatch.setitem(cli_module._COMMAND, "run", False)  # run() sets it; undone after
    with pytest.raises(SystemExit) as info:
        cli_module.run()
    assert info.value.code == 130 and capsys.readouterr().err == "interrupted\n"

"""The wheel works away from the checkout: built, installed into a fresh venv, demo run elsewhere.

The wheel is built without build isolation (setuptools from the dev extra, no download); the
fresh venv gets filterplan from the wheel only, its dependencies from the running environment
through a ``.pth`` line (plain paths: the running environment's editable install of filterplan
is not activated there). Everything runs from a folder that is neither the checkout nor beside
it, so nothing can be found through the repository layout.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from filterplan.resources import DATA_ENV, data_dir

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
# what the build reads; src/filterplan/_domains is a link into domains/
SOURCES = ("src", "domains", "pyproject.toml", "README.md")
# read at run time, so they must be in the wheel
NEEDED = (
    "filterplan/py.typed",
    "filterplan/__init__.pyi",
    "filterplan/maps/__init__.pyi",
    "filterplan/corridors/__init__.pyi",
    "filterplan/navigation/__init__.pyi",
    "filterplan/symbolic/__init__.pyi",
    "filterplan/_domains/outdoor/outdoor.png",
    "filterplan/_domains/outdoor/outdoor_classes.txt",
    "filterplan/_domains/scenarios/outdoor.yaml",
    "filterplan/_domains/scenarios/crossroads.yaml",
    "filterplan/_domains/scenarios/crossroads.png",
    "filterplan/_domains/scenarios/dfki.yaml",
    "filterplan/_domains/scenarios/families/default.yaml",
)


def _run(cmd: list[str], *, cwd: Path, env: dict[str, str] | None = None, timeout: int = 600):
    return subprocess.run(
        cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from a copy of the checkout's sources."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "source"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc")
    for name in SOURCES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, symlinks=True, ignore=ignore)
        else:
            shutil.copy2(p, src / name)
    dist = tmp / "dist"
    r = _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
        + ["-w", str(dist), str(src)],
        cwd=tmp,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    (whl,) = dist.glob("filterplan-*.whl")
    return whl


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed and the running environment's dependencies."""
    root = tmp_path_factory.mktemp("venv") / "venv"
    r = _run([sys.executable, "-m", "venv", "--without-pip", str(root)], cwd=root.parent)
    assert r.returncode == 0, r.stderr
    python = root / "bin" / "python"
    purelib = _run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        cwd=root,
    ).stdout.strip()
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(purelib) / "zz_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")
    r = _run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q"]
        + ["--no-deps", "--no-index", str(wheel)],
        cwd=root.parent,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return root


def _clean_env(**extra: str) -> dict[str, str]:
    drop = {"PYTHONPATH", DATA_ENV, "NUMBA_CACHE_DIR", "FILTERPLAN_SCENARIOS", "VIRTUAL_ENV"}
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(MPLBACKEND="Agg", **extra)
    return env


def test_wheel_holds_the_data_the_code_reads(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    stubs = [p.relative_to(ROOT / "src").as_posix() for p in (ROOT / "src").rglob("*.pyi")]
    missing = [n for n in [*NEEDED, *stubs] if n not in names]
    assert not missing, f"not in {wheel.name}: {missing}"
    # the tests, the browsable domains beyond the shipped ones and integrations stay out
    assert not [n for n in names if n.startswith(("tests/", "integrations/", "domains/"))]
    assert not [n for n in names if "/_domains/generated/" in n]


def test_installed_copy_is_used_and_finds_its_data(venv, tmp_path):
    code = (
        "import json, filterplan\n"
        "from filterplan.resources import domain_path, source_checkout\n"
        "from filterplan.maps.generate import load_default_map\n"
        "g = load_default_map()\n"
        "print(json.dumps({'file': filterplan.__file__, 'checkout': str(source_checkout()),"
        " 'scenarios': str(domain_path('scenarios')), 'shape': list(g.shape)}))\n"
    )
    r = _run([str(venv / "bin" / "python"), "-c", code], cwd=tmp_path, env=_clean_env())
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads(r.stdout.strip().splitlines()[-1])
    assert Path(info["file"]).is_relative_to(venv), info
    assert info["checkout"] == "None"
    assert Path(info["scenarios"]).is_relative_to(venv)
    assert info["shape"] == [300, 400]
    # the console script of the wheel, on the packaged map
    png = Path(info["scenarios"]).parent / "outdoor" / "outdoor.png"
    cli = [str(venv / "bin" / "filterplan"), "plan", str(png), "--resolution", "0.5"]
    r = _run(
        [*cli, "--start", "20,279", "--goal", "379,20", "--json"], cwd=tmp_path, env=_clean_env()
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads(r.stdout.strip().splitlines()[-1])["sequences"] >= 2


def test_wrong_data_folder_is_one_line_exit_2(venv, tmp_path):
    env = _clean_env(**{DATA_ENV: str(tmp_path / "nowhere")})
    cmd = [str(venv / "bin" / "python"), "-m", "filterplan.demo", "--out", "out"]
    r = _run(cmd, cwd=tmp_path, env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {DATA_ENV}={tmp_path / 'nowhere'} is not a folder"
    assert not (tmp_path / "out").exists()


_DFKI = (
    "import sys\n"
    "from filterplan.errors import InputError\n"
    "from filterplan.missions import load_scenario\n"
    "from filterplan.resources import domain_path\n"
    "try:\n"
    "    sc = load_scenario(domain_path('scenarios', 'dfki.yaml'))\n"
    "except InputError as e:\n"
    "    sys.exit(f'error: {e}')\n"
    "print(sc.load_grid().shape)\n"
)


def test_packaged_scenario_finds_the_external_data(venv, tmp_path):
    # dfki.yaml names its map data:dfki_test_track/terrain.tif: the external data folder, not
    # a path beside the checkout, so the installed copy finds it through FILTERPLAN_DATA
    python = str(venv / "bin" / "python")
    empty = tmp_path / "empty"
    empty.mkdir()
    r = _run([python, "-c", _DFKI], cwd=tmp_path, env=_clean_env(**{DATA_ENV: str(empty)}))
    assert r.returncode == 1
    assert r.stderr.strip().startswith("error: dfki.yaml: map: 'data:dfki_test_track/terrain.tif'")
    assert r.stderr.strip().endswith(f"{DATA_ENV} names that folder)"), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    shared = data_dir()
    if shared is None or not (shared / "dfki_test_track" / "terrain.tif").is_file():
        pytest.skip("no external data here")
    r = _run([python, "-c", _DFKI], cwd=tmp_path, env=_clean_env(**{DATA_ENV: str(shared)}))
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip() == "(341, 1000)"


def test_default_family_is_found_from_the_wheel(venv, tmp_path):
    code = (
        "from filterplan.missions.family import DEFAULT_FAMILY, load_family\n"
        "print(load_family(DEFAULT_FAMILY).name)\n"
    )
    r = _run([str(venv / "bin" / "python"), "-c", code], cwd=tmp_path, env=_clean_env())
    assert r.returncode == 0, r.stderr[-3000:]


def test_demo_runs_from_another_folder(venv, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shared = data_dir()
    # with the external data when there is some: then the DFKI step runs too
    env = _clean_env(**({DATA_ENV: str(shared)} if shared else {}))
    cmd = [str(venv / "bin" / "python"), "-m", "filterplan.demo", "--out", "out"]
    r = _run(cmd, cwd=elsewhere, env=env, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    out = elsewhere / "out"
    for name in ("navigation.png", "plan.json", "plan.geojson", "plan.png", "pddl"):
        assert (out / name).exists(), name
    assert sorted(p.name for p in out.glob("mission_*.png")) == [
        "mission_crossroads_filter.png",
        "mission_crossroads_moveto.png",
        "mission_outdoor_filter.png",
        "mission_outdoor_moveto.png",
    ]
    assert json.loads((out / "plan.json").read_text())["num_sequences"] >= 2
    if shared and (shared / "dfki_test_track" / "terrain.tif").is_file():
        assert (out / "dfki_plan.json").is_file()
    else:
        assert "skipping the DFKI test track" in r.stdout
    assert "demo finished" in r.stdout
    # nothing was written beside the run folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere"]


@pytest.mark.parametrize("name", ["up", "ros2", "bt"])
def test_integration_is_its_own_distribution(name, tmp_path):
    # folder name = import suffix; what `make` installs with `-e integrations/NAME`
    src = tmp_path / name
    shutil.copytree(ROOT / "integrations" / name, src, ignore=shutil.ignore_patterns("*.egg-info"))
    r = _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
        + ["-w", str(tmp_path / "dist"), str(src)],
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    (whl,) = (tmp_path / "dist").glob(f"filterplan_{name}-*.whl")
    tops = {n.split("/")[0] for n in zipfile.ZipFile(whl).namelist()}
    assert tops == {f"filterplan_{name}", f"filterplan_{name}-0.1.0.dist-info"}


def test_no_top_level_integrations_package(wheel):
    assert not (ROOT / "integrations" / "__init__.py").exists()
    tops = {n.split("/")[0] for n in zipfile.ZipFile(wheel).namelist()}
    assert tops == {"filterplan", "filterplan-0.1.0.dist-info"}

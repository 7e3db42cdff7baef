"""Mission families: the spec is validated in one line, worlds are drawn deterministically within
the spec's ranges, and the bench runs every strategy on each world, paired, with a control."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from filterplan.errors import InputError
from filterplan.missions.family import DEFAULT_FAMILY, load_family, sample_world_of

SMALL = {
    "name": "small",
    "worlds": 3,
    "seed": 5,
    "maps": [{"map": "generated"}],
    "min_distance": 0.5,
    "margin": [0.15, 0.2],
    "patches": {"count": [2, 4], "on_route": 0.7, "size": [0.5, 1.2], "p_blocked": [0.3, 0.7]},
    "uavs": {
        "speed": [1.0, 3.0],
        "survey_time": [2.0, 4.0],
        "budget": [0.3, 1.0],
        "unlimited": 0.5,
        "miss_rate": [0.0, 0.2],
    },
    "noise": [0.0, 0.02],
}


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "family.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_the_default_family_is_valid():
    spec = load_family(DEFAULT_FAMILY)
    assert spec.worlds >= 300 and spec.patches.count == (1, 10)
    assert {m.map for m in spec.maps} >= {"dfki", "generated"}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("worlds", 0), "family.yaml: worlds: must be >= 1, got 0"),
        (("margin", [0.3, 0.1]), "family.yaml: margin: must be a range [low, high]"),
        (("noise", "lots"), "family.yaml: noise: must be a range"),
        (("colour", "red"), "family.yaml: colour: is not a known field"),
        (("maps", []), "family.yaml: maps: "),
    ],
)
def test_bad_family_specs_say_what_is_wrong_in_one_line(tmp_path, change, message):
    data = dict(SMALL)
    key, value = change
    data[key] = value
    with pytest.raises(InputError) as exc:
        load_family(_write(tmp_path, data))
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_bad_nested_fields(tmp_path):
    data = {**SMALL, "patches": {**SMALL["patches"], "count": [0, 3]}}
    with pytest.raises(InputError, match=r"patches\.count: .*whole numbers >= 1"):
        load_family(_write(tmp_path, data))
    data = {**SMALL, "uavs": {**SMALL["uavs"], "miss_rate": [0.0, 1.5]}}
    with pytest.raises(InputError, match=r"uavs\.miss_rate: must lie in \[0, 1\]"):
        load_family(_write(tmp_path, data))
    with pytest.raises(InputError, match="not found"):
        load_family(tmp_path / "nowhere.yaml")


def _laughs(levels: int = 9, fan: int = 9) -> str:
    """'Billion laughs': each level aliases the previous one ``fan`` times (about 600 bytes)."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * fan)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * fan)}]" for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (_laughs(), "expands to more than 100000 nodes"),
        ("a: " + "[" * 5000 + "]" * 5000 + "\n", "not valid YAML"),
        ("a: " + "x" * (2 << 20) + "\n", "larger than the limit of 1 MiB"),
    ],
    ids=["billion-laughs", "deep-nesting", "huge"],
)
def test_hostile_family_specs_are_refused_in_one_line(tmp_path, text, message):
    # read with the limited YAML loader of filterplan.files, as scenarios are
    p = tmp_path / "family.yaml"
    p.write_text(text + yaml.safe_dump(SMALL))
    t0 = time.perf_counter()
    with pytest.raises(InputError) as exc:
        load_family(p)
    assert time.perf_counter() - t0 < 5.0
    said = str(exc.value)
    assert said.startswith("family.yaml") and message in said and "\n" not in said


def test_worlds_are_drawn_deterministically_within_the_ranges(tmp_path):
    spec = load_family(_write(tmp_path, SMALL))
    a, b = sample_world_of(spec, 1), sample_world_of(spec, 1)
    assert a.mission.regions == b.mission.regions and a.world_seed == b.world_seed
    assert (a.mission.start, a.mission.goal) == (b.mission.start, b.mission.goal)
    c = sample_world_of(spec, 2)
    assert (c.mission.start, c.mission.regions) != (a.mission.start, a.mission.regions)
    for w in (a, c):
        m = w.mission
        assert 2 <= len(m.regions) <= 4
        assert all(0.3 <= r.p_blocked <= 0.7 for r in m.regions)
        assert not any(r.contains([m.start, m.goal]).any() for r in m.regions)
        uav = m.uavs["uav"]
        assert uav.start == m.start and 0.0 <= uav.miss_rate <= 0.2
        assert math.isinf(uav.flight_budget) or uav.flight_budget > 0
        diag = math.hypot(m.grid.width, m.grid.height)
        assert math.dist(m.start, m.goal) >= 0.5 * diag
        region = w.plan.plan.region_mask()
        centres = [(int(np.mean(r.rect[0::2])), int(np.mean(r.rect[1::2]))) for r in m.regions]
        assert all(region[y, x] for x, y in centres)  # patches over the near-optimal region
        assert m.grid.unknown_mask[m.regions[0].rect[1], m.regions[0].rect[0]]


@pytest.mark.slow
def test_bench_runs_every_strategy_paired_with_a_control(tmp_path):
    from filterplan.bench.runner import run_experiment

    spec = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    df = run_experiment("missions", out, family=spec, seeds=2, workers=1, progress=False)
    ok = df[df["status"] == "ok"]
    assert set(ok["world"]) == {0, 1}
    unc = ok[ok["arm"] == "uncertain"]
    assert set(unc["strategy"]) == {"filter", "moveto", "moveto-scout", "oracle"}
    ctl = ok[ok["arm"] == "control"]
    assert set(ctl["strategy"]) == {"filter", "moveto"}
    # regret is against the oracle of the same world: never negative
    assert (unc["regret"].dropna() >= -1e-6).all()
    for f in (
        "results.csv",
        "paired.csv",
        "paired.md",
        "summary.md",
        "figures/family_regret.png",
        "figures/family_where.png",
    ):
        assert (out / f).is_file(), f
    text = (out / "paired.md").read_text()
    assert "filter - moveto-scout" in text and "control: filter vs moveto" in text
    # the results page: generated tables and figures, a person's reading after the header
    from filterplan.bench.report import write_results

    page = write_results(
        {"family": out}, tmp_path / "docs" / "results.md", commit="abc", reading="## Reading\n\nx"
    ).read_text()
    assert page.index("## Reading") < page.index("## Missions on a family")
    assert "### Targets" in page and "filter faster than moveto-scout" in page
    assert (tmp_path / "docs" / "figures" / "results-family-family_regret.png").is_file()
    with pytest.raises(InputError, match="--family goes with the missions experiment"):
        run_experiment("stability", tmp_path / "x", family=spec)


def test_filter_finishes_where_a_replan_starts_inside_a_short_corridor(shared_data):
    """World 215 of the default family (DFKI): after a replan the rover stands in a 2.5 s
    corridor whose cross-cut lies between it and the junction; its routes on must be allowed
    that corridor's cells (it gave up after 25 replans there), and it then drives the optimum."""
    from filterplan.missions.run import prepare_mission, run_mission

    w = sample_world_of(load_family(DEFAULT_FAMILY), 215)
    world = w.mission.world(w.world_seed, w.noise)
    mp = prepare_mission(w.mission, plan=w.plan)
    r = run_mission(w.mission, "filter", 215, prepared=mp, world=world, check=False)
    oracle = run_mission(w.mission, "oracle", 215, world=world)
    assert r.success and r.mission_time == pytest.approx(oracle.mission_time, rel=0.01)


def test_without_uncertainty_filter_drives_the_optimum_where_crossing_costs_mislead():
    """World 299 of the default family with nothing uncertain: the cheapest way on by crossing
    costs has a dearer route than the second (191.6 / 197.5 s against 193.0 / 188.5 s), and
    filter drove it (+2.9 % on moveto). Options are now measured by the routes of their few
    cheapest ways on: filter's time is moveto's."""
    from dataclasses import replace

    from filterplan.manager.simulation import World
    from filterplan.missions.run import prepare_mission, run_mission

    w = sample_world_of(load_family(DEFAULT_FAMILY), 299)
    grid = w.mission.grid.copy(unknown=np.zeros(w.mission.grid.shape, dtype=bool))
    clear = replace(w.mission, regions=[], grid=grid)
    quiet = World(clear.grid, [], {})
    cp = prepare_mission(clear, plan=w.plan)
    f = run_mission(clear, "filter", 299, prepared=cp, world=quiet, check=False)
    m = run_mission(clear, "moveto", 299, world=quiet, check=False)
    assert f.success and f.mission_time == pytest.approx(m.mission_time, rel=0.005)


@pytest.mark.parametrize("world", [205, 241])
def test_without_uncertainty_filter_drives_the_optimum_across_an_open_link(shared_data, world):
    """Worlds 205 and 241 of the default family (AcrosstheCape) with nothing uncertain: the
    optimum runs through the cells of a short link across an open junction that the cheapest
    sequence does not use, across its cross-cut, so the tube route of that sequence is dearer
    (+0.6 and +1.7 %: filter lost as much to moveto). The rover drives routes by homotopy class
    (``manager.routing.ROUTES``): filter's time is moveto's."""
    from dataclasses import replace

    from filterplan.manager.simulation import World
    from filterplan.missions.run import prepare_mission, run_mission

    w = sample_world_of(load_family(DEFAULT_FAMILY), world)
    grid = w.mission.grid.copy(unknown=np.zeros(w.mission.grid.shape, dtype=bool))
    clear = replace(w.mission, regions=[], grid=grid)
    quiet = World(clear.grid, [], {})
    cp = prepare_mission(clear, plan=w.plan)
    f = run_mission(clear, "filter", world, prepared=cp, world=quiet, check=False)
    m = run_mission(clear, "moveto", world, world=quiet, check=False)
    assert f.success and f.mission_time == pytest.approx(m.mission_time, rel=0.005)

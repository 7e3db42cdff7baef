"""Export profiles against the tools that read them: VAL, unified-planning's reader, Fast
Downward and SymK run on the files themselves, the ``pddl`` and tarski parsers, aries-val.

Plans come from real planners and are checked by VAL's Validate on the written files.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from test_symbolic import TWO, staged

from filterplan.errors import InputError
from filterplan.symbolic.engines import read_problem, solve, validate_htn
from filterplan.symbolic.pddl import pddl_texts, requirements, write_pddl
from filterplan.symbolic.problems import to_problem
from filterplan.symbolic.val import parse_pddl, plan_text, validate_plan, write_plan

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SITE = Path(__import__("up_fast_downward").__file__).parents[1]
CASES = [("ipc", "classical"), ("ipc", "temporal"), ("plansys2", None), ("rosplan", None)]


@pytest.fixture(scope="module")
def small():
    return staged([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]], "20%", TWO)


@pytest.fixture(scope="module")
def files(small, tmp_path_factory):
    """Every profile written once: (profile, kind) -> (exported, domain, problem)."""
    out = {}
    root = tmp_path_factory.mktemp("profiles")
    for profile, kind in CASES:
        ex = to_problem(small, kind, profile=profile)
        dom, prob = write_pddl(ex, root / f"{profile}-{ex.kind}")
        out[(profile, ex.kind)] = (ex, dom, prob)
    return out


def _key(profile, kind):
    return (profile, kind or "temporal")


# -- VAL's parser ----------------------------------------------------------------------------
@pytest.mark.parametrize("profile,kind", CASES)
def test_every_profile_is_val_clean(files, profile, kind):
    _, dom, prob = files[_key(profile, kind)]
    report = parse_pddl(dom, prob)
    assert (report.errors, report.warnings) == (0, 0), report.messages


def test_val_counts_warnings_it_finds(files, tmp_path):
    # the same temporal domain without :numeric-fluents: VAL warns once per function value
    _, dom, prob = files[("ipc", "temporal")]
    bad = tmp_path / "domain.pddl"
    bad.write_text(dom.read_text().replace(" :numeric-fluents", ""))
    report = parse_pddl(bad, prob)
    values = prob.read_text().count("(= (crossing_time")
    # one warning per value and one for the function's declaration
    assert report.errors == 0 and report.warnings == values + 1 > 1
    assert "number-fluents" in report.messages[0]


def test_requirements_are_exact(files, small):
    reqs = {k: requirements(ex.problem) for k, (ex, _, _) in files.items()}
    # IPC's optimal track: static cost functions under :action-costs alone
    assert reqs[("ipc", "classical")] == [
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":action-costs",
    ]
    assert reqs[("ipc", "temporal")] == [
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":numeric-fluents",
        ":durative-actions",
    ]
    for p in ("plansys2", "rosplan"):
        assert reqs[(p, "temporal")] == [
            ":strips",
            ":typing",
            ":numeric-fluents",
            ":durative-actions",
        ]
    htn = to_problem(small, "hierarchical", methods="sequences")
    assert requirements(htn.problem) == [
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":equality",
        ":hierarchy",
        ":method-preconditions",
    ]
    dom, _ = pddl_texts(htn)
    assert f"(:requirements {' '.join(requirements(htn.problem))})" in dom


def test_plansys2_and_rosplan_have_durative_actions_without_negations(files, small):
    for profile in ("plansys2", "rosplan"):
        ex, dom, _ = files[(profile, "temporal")]
        text = dom.read_text()
        assert ":durative-action" in text and "(:action" not in text
        conditions = text.split(":condition", 1)[1].split(":effect", 1)[0]
        assert not re.search(r"\(not\s", conditions) and "(not_visited ?to)" in conditions
    ros = files[("rosplan", "temporal")][1].read_text()
    # ROSPlan's conventions: waypoints, robot_at, goto_waypoint ?v ?from ?to (then the corridor)
    assert "(:types robot waypoint corridor)" in ros
    assert "(robot_at ?r - robot ?p - waypoint)" in ros
    assert "?v - robot ?from - waypoint ?to - waypoint ?c - corridor" in ros
    with pytest.raises(InputError, match="runs durative actions only"):
        to_problem(small, "classical", profile="plansys2")
    with pytest.raises(InputError, match="unknown export profile 'popf'"):
        to_problem(small, profile="popf")


def test_cost_functions_are_defined_where_crossings_use_them(files, small):
    for (_, kind), (_, _, prob) in files.items():
        name = "crossing_cost" if kind == "classical" else "crossing_time"
        assert prob.read_text().count(f"(= ({name} ") == len(small.crossings)


# -- unified-planning's reader ---------------------------------------------------------------
def _canonical(problem, numeric=None):
    """Objects, initial state, goals and actions in a form that ignores order and nesting.

    ``numeric``: the numeric groundings to compare (default: those defined explicitly).
    """
    explicit = set(map(str, problem.explicit_initial_values))  # before initial_values adds to it

    def conjuncts(e):
        return [str(x) for x in (e.args if e.is_and() else [e])]

    init = {}
    for k, v in problem.initial_values.items():
        if v.is_bool_constant():
            if v.bool_constant_value():
                init[str(k)] = True
        elif str(k) in (explicit if numeric is None else numeric):
            init[str(k)] = float(v.constant_value())
    actions = {}
    for a in problem.actions:
        conds = set()
        for e in getattr(a, "preconditions", []):
            conds |= set(conjuncts(e))
        for t, es in getattr(a, "conditions", {}).items():
            conds |= {f"{t}: {c}" for e in es for c in conjuncts(e)}
        effs = a.effects
        if isinstance(effs, dict):
            effs = [f"{t}: {e}" for t, es in effs.items() for e in es]
        dur = str(a.duration) if hasattr(a, "duration") else None
        params = [(p.name, p.type.name) for p in a.parameters]
        actions[a.name] = (params, conds, {str(e) for e in effs}, dur)
    return {
        "objects": {(o.name, o.type.name) for o in problem.all_objects},
        "init": init,
        "goals": {c for g in problem.goals for c in conjuncts(g)},
        "actions": actions,
        "metrics": [type(m).__name__ for m in problem.quality_metrics],
    }


@pytest.mark.parametrize("profile,kind", CASES)
def test_read_back_is_the_same_problem(files, profile, kind):
    ex, dom, prob = files[_key(profile, kind)]
    back = read_problem(dom.parent)
    name = "crossing_cost" if ex.kind == "classical" else "crossing_time"
    names = {v: k for k, v in ex.corridor_of.items()}, {v: k for k, v in ex.place_of.items()}
    defined = {
        f"{name}({names[0][c]}, {names[1][src]})" for c, by in ex.cost_units.items() for src in by
    }
    # the file defines the cost or duration functions exactly where crossings use them
    assert {str(k) for k in back.explicit_initial_values if k.fluent().name == name} == defined
    assert _canonical(back) == _canonical(ex.problem, defined)


def test_read_back_has_the_same_optimum(files, small):
    ex, dom, _ = files[("ipc", "classical")]
    for problem in (ex, read_problem(dom.parent)):
        res = solve(problem, "fast-downward-opt")
        assert res.status == "solved_optimally" and res.valid is True
        assert res.cost == small.best_cost_units


def test_read_back_temporal_plans_are_as_good(files):
    # no optimal temporal planner is installed: tamer's answers on both problems agree
    for profile in ("ipc", "plansys2", "rosplan"):
        ex, dom, _ = files[(profile, "temporal")]
        a, b = solve(ex, "tamer"), solve(read_problem(dom.parent), "tamer")
        assert a.valid is True and b.valid is True and a.cost == pytest.approx(b.cost)


# -- Fast Downward and SymK on the files themselves -----------------------------------------
def _driver(kind: str, dom: Path, prob: Path, tmp: Path) -> str:
    if kind == "fd":
        script = SITE / "up_fast_downward" / "downward" / "fast-downward.py"
        args = ["--alias", "seq-opt-lmcut", str(dom), str(prob)]
    else:
        script = SITE / "up_symk" / "symk" / "fast-downward.py"
        args = [str(dom), str(prob), "--search-options", "--search", "sym_bd()"]
    plan = tmp / f"{kind}.plan"
    proc = subprocess.run(
        [sys.executable, str(script), "--plan-file", str(plan), *args],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-2000:]
    return plan.read_text()


@pytest.mark.parametrize("engine", ["fd", "symk"])
def test_fast_downward_and_symk_read_the_ipc_files(files, small, engine, tmp_path):
    _, dom, prob = files[("ipc", "classical")]
    text = _driver(engine, dom, prob, tmp_path)
    assert f"; cost = {small.best_cost_units} (general cost)" in text
    assert validate_plan(dom, prob, tmp_path / f"{engine}.plan").value == small.best_cost_units


def test_fast_downward_refuses_numeric_fluents(files, tmp_path):
    # why the classical files keep IPC's :action-costs idiom (and the pddl parser objects)
    _, dom, prob = files[("ipc", "classical")]
    bad = tmp_path / "domain.pddl"
    bad.write_text(dom.read_text().replace(":action-costs", ":action-costs :numeric-fluents"))
    script = SITE / "up_fast_downward" / "downward" / "fast-downward.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--alias", "seq-opt-lmcut", str(bad), str(prob)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0 and "Invalid requirement. Got: :numeric-fluents" in proc.stdout


# -- the strict parsers ----------------------------------------------------------------------
def test_tarski_reads_the_classical_files(files):
    from tarski.io import PDDLReader

    _, dom, prob = files[("ipc", "classical")]
    reader = PDDLReader(raise_on_error=True)
    reader.parse_domain(str(dom))
    task = reader.parse_instance(str(prob))
    assert {a for a in task.actions} == {"cross"}
    _, tdom, _ = files[("ipc", "temporal")]
    with pytest.raises(Exception, match="durative-action"):  # tarski has no durative actions
        PDDLReader(raise_on_error=True).parse_domain(str(tdom))


def test_pddl_parser_rejects_only_the_ipc_cost_idiom(files, tmp_path):
    from pddl import parse_domain, parse_problem

    _, dom, prob = files[("ipc", "classical")]
    # the pddl package wants :numeric-fluents for any function, cost functions included,
    # which Fast Downward refuses (above): the files keep the IPC idiom
    with pytest.raises(Exception, match="numeric-fluents requirement is not specified"):
        parse_domain(str(dom))
    patched = tmp_path / "domain.pddl"
    patched.write_text(dom.read_text().replace(":action-costs", ":action-costs :numeric-fluents"))
    domain = parse_domain(str(patched))
    problem = parse_problem(str(prob))
    assert {a.name for a in domain.actions} == {"cross"}
    assert len(problem.objects) == len(
        {o.name for o in files[("ipc", "classical")][0].problem.all_objects}
    )


# -- plans out, checked by VAL ---------------------------------------------------------------
@pytest.mark.parametrize(
    "planner", ["fast-downward", "fast-downward-opt", "enhsp", "pyperplan", "tamer"]
)
def test_val_validates_classical_plans(files, planner, tmp_path):
    _, dom, prob = files[("ipc", "classical")]
    res = solve(read_problem(dom.parent), planner, timeout=120)
    plan = write_plan(res, tmp_path / "plan.txt")
    report = validate_plan(dom, prob, plan)
    assert report.valid, report.messages
    assert report.value == res.cost


@pytest.mark.parametrize("profile", ["ipc", "plansys2", "rosplan"])
def test_val_validates_temporal_plans(files, profile, tmp_path):
    ex, dom, prob = files[(profile, "temporal")]
    res = solve(ex, "tamer")
    plan = write_plan(res, tmp_path / "plan.txt")
    assert plan.read_text().startswith("0: (")
    report = validate_plan(dom, prob, plan, tolerance=0.001)
    assert report.valid, report.messages
    assert report.value == pytest.approx(res.cost, abs=1e-3)
    # a plan missing its last crossing does not reach the goal
    lines = plan.read_text().splitlines()
    cut = tmp_path / "cut.txt"
    cut.write_text("\n".join(lines[:-2]) + "\n")
    assert not validate_plan(dom, prob, cut, tolerance=0.001).valid


def test_val_validates_aries_integer_durations(small, tmp_path):
    ex = to_problem(small, "temporal", durations="units")
    dom, prob = write_pddl(ex, tmp_path)
    assert parse_pddl(dom, prob).clean
    res = solve(ex, "aries", timeout=120)
    assert res.solved
    report = validate_plan(dom, prob, write_plan(res, tmp_path / "plan.txt"), tolerance=0.001)
    assert report.valid, report.messages


def test_plan_text_refuses_no_plan(small):
    cut = [c for c in small.corridors if small.goal_region not in (c.entry, c.exit)]
    res = solve(to_problem(small.model_copy(update={"corridors": cut})), "fast-downward-opt")
    with pytest.raises(InputError, match="no plan to write"):
        plan_text(res)


# -- HTN plans: aries-val --------------------------------------------------------------------
@pytest.mark.parametrize("methods", ["sequences", "recursive"])
def test_htn_plans_are_validated_by_aries_val(small, methods):
    from unified_planning.plans import HierarchicalPlan, SequentialPlan
    from unified_planning.shortcuts import OneshotPlanner

    ex = to_problem(small, "hierarchical", methods=methods)
    res = solve(ex, "aries", timeout=120)
    assert res.solved and res.valid is True
    with OneshotPlanner(name="aries") as pl:
        plan = pl.solve(ex.problem, timeout=120).plan
    assert validate_htn(ex.problem, plan) is True
    truncated = HierarchicalPlan(SequentialPlan(plan.action_plan.actions[:-1]), plan.decomposition)
    assert validate_htn(ex.problem, truncated) is False


# -- ANML ------------------------------------------------------------------------------------
def test_anml_keeps_costs_and_durations(small, tmp_path):
    from filterplan.symbolic.anml import read_anml, write_anml

    path = write_anml(to_problem(small), tmp_path / "c")
    text = path.read_text()
    assert "// metric: minimize total_cost" in text
    assert "total_cost :increase crossing_cost(c, from)" in text
    back = read_anml(path)
    res = solve(back, "fast-downward-opt")
    assert res.status == "solved_optimally" and res.cost == small.best_cost_units
    assert _canonical(back)["objects"] == _canonical(to_problem(small).problem)["objects"]

    tex = to_problem(small, "temporal")
    tback = read_anml(write_anml(tex, tmp_path / "t"))
    assert _canonical(tback)["metrics"] == ["MinimizeMakespan"]
    a, b = solve(tex, "tamer"), solve(tback, "tamer")
    assert b.valid is True and b.cost == pytest.approx(a.cost)
    with pytest.raises(InputError, match="no ANML writer for hierarchical"):
        write_anml(to_problem(small, "hierarchical"), tmp_path / "h")
    bad = tmp_path / "bad.anml"
    bad.write_text("action x(;\n")
    with pytest.raises(InputError, match="cannot parse bad.anml"):
        read_anml(bad)

"""PDDL/HDDL text of a problem: unified-planning's writer, requirements declared exactly.

unified-planning's writer declares no ``:numeric-fluents`` for functions read in durations
(VAL then warns once per function value) and writes a value for every grounding of every
numeric fluent. Here the requirements are derived from what the problem uses, the IPC
action-costs idiom (static cost functions under ``:action-costs`` alone, which Fast Downward
insists on) is kept, and the cost/duration functions of an exported corridor plan are written
only where a crossing uses them, as IPC problem files do.

Example::

    >>> dom, prob = write_pddl(to_problem(plan), "out/")    # doctest: +SKIP
    >>> texts = pddl_texts(to_problem(plan, profile="plansys2"))  # doctest: +SKIP
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from filterplan.errors import InputError
from filterplan.symbolic.problems import ExportedProblem

__all__ = ["pddl_texts", "requirements", "used_fluents", "write_pddl"]


def used_fluents(problem: Any) -> set[Any]:
    """Fluents read or written by goals, actions (durations too) and method preconditions."""
    fx = problem.environment.free_vars_extractor
    exprs: list[Any] = list(problem.goals)
    for a in problem.actions:
        if hasattr(a, "preconditions"):
            exprs += a.preconditions
        if hasattr(a, "conditions"):
            for cs in a.conditions.values():
                exprs += cs
        if hasattr(a, "duration"):
            exprs += [a.duration.lower, a.duration.upper]
        effs = a.effects
        if isinstance(effs, dict):  # durative: timing -> effects
            effs = [e for es in effs.values() for e in es]
        for e in effs:
            exprs += [e.fluent, e.value, e.condition]
    for m in getattr(problem, "methods", []):
        exprs += m.preconditions
    used = set()
    for x in exprs:
        for fe in fx.get(x):
            used.add(fe.fluent())
    return used


# (kind test, requirement) in the order PDDL 3.1 lists them
_FLAGS = (
    ("has_flat_typing", ":typing"),
    ("has_hierarchical_typing", ":typing"),
    ("has_negative_conditions", ":negative-preconditions"),
    ("has_disjunctive_conditions", ":disjunctive-preconditions"),
    ("has_equalities", ":equality"),
    ("has_existential_conditions", ":existential-preconditions"),
    ("has_universal_conditions", ":universal-preconditions"),
    ("has_conditional_effects", ":conditional-effects"),
)


def requirements(problem: Any) -> list[str]:
    """The ``:requirements`` the problem needs, no more: e.g. ``[':strips', ':typing']``.

    Numeric functions need ``:numeric-fluents`` when a condition, an effect or a duration reads
    them; static functions read only by action costs are IPC's ``:action-costs`` idiom.
    """
    kind = problem.kind
    reqs = [":strips"]
    for test, flag in _FLAGS:
        if getattr(kind, test)() and flag not in reqs:
            reqs.append(flag)
    used = used_fluents(problem)
    if any(not f.type.is_bool_type() for f in used) or kind.has_fluents_in_actions_cost():
        reqs.append(":numeric-fluents")
    if kind.has_continuous_time() or kind.has_discrete_time():
        reqs.append(":durative-actions")
    if kind.has_duration_inequalities():
        reqs.append(":duration-inequalities")
    if kind.has_actions_cost() or kind.has_plan_length():
        reqs.append(":action-costs")
    if kind.has_timed_effects():
        reqs.append(":timed-initial-literals")
    if kind.has_hierarchical():
        reqs.append(":hierarchy")
    if kind.has_method_preconditions():
        reqs.append(":method-preconditions")
    return reqs


_REQ_LINE = re.compile(r"^ \(:requirements [^)]*\)$", re.MULTILINE)
_VALUE_LINE = re.compile(r"^\s*\(= \((?P<atom>[^()]*)\) [^()]*\)\s*$")


def pddl_texts(exported: ExportedProblem | Any) -> tuple[str, str]:
    """The (domain, problem) PDDL texts of an export, with exact requirements.

    Raises
    ------
    InputError
        When the problem cannot be written as PDDL.

    Examples
    --------
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.symbolic import pddl_texts, to_problem
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> domain, problem = pddl_texts(to_problem(plan, kind="classical"))
    >>> "(:action cross" in domain, "(:goal" in problem
    (True, True)
    """
    from unified_planning.exceptions import UPException
    from unified_planning.io import PDDLWriter

    problem = exported.problem if isinstance(exported, ExportedProblem) else exported
    try:
        writer = PDDLWriter(problem)
        dom, prob = writer.get_domain(), writer.get_problem()
    except UPException as exc:
        raise InputError(f"cannot write the problem as PDDL: {exc}") from None
    line = f" (:requirements {' '.join(requirements(problem))})"
    dom, n = _REQ_LINE.subn(lambda _: line, dom, count=1)
    if n != 1:  # pragma: no cover - the writer always writes one
        raise InputError("cannot write the problem as PDDL: no requirements line")
    if isinstance(exported, ExportedProblem) and exported.partial_fluents:
        prob = _defined_only(prob, exported)
    return _stable(dom), _stable(prob)


def _defined_only(text: str, exported: ExportedProblem) -> str:
    """Drop the writer's values of the crossing functions where no crossing uses them."""
    names = set(exported.partial_fluents)
    corridor = {v: k for k, v in exported.corridor_of.items()}
    place = {v: k for k, v in exported.place_of.items()}
    # every partial function is keyed (?c - corridor, ?from - place), like the crossings
    keep = {
        f"{name} {corridor[cid]} {place[src]}"
        for name in names
        for cid, by_place in exported.cost_units.items()
        for src in by_place
    }
    out = []
    for line in text.splitlines():
        m = _VALUE_LINE.match(line)
        if m and m["atom"].split()[0] in names and " ".join(m["atom"].split()) not in keep:
            continue
        out.append(line)
    return "\n".join(out) + "\n"


def write_pddl(exported: ExportedProblem | Any, out_dir: str | Path) -> tuple[Path, Path]:
    """Write domain + problem (``.pddl``, or ``.hddl`` for hierarchical) into ``out_dir``.

    Also writes ``names.json`` (PDDL name -> id) when some id had to be renamed.

    Returns
    -------
    (Path, Path)
        The domain and problem files.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from filterplan.corridors import plan_corridors
    >>> from filterplan.maps import CostGrid
    >>> from filterplan.symbolic import to_problem, write_pddl
    >>> plan = plan_corridors(CostGrid(np.ones((30, 60))), (2, 15), (57, 15))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     dom, prob = write_pddl(to_problem(plan, kind="hierarchical"), d)
    ...     dom.name, prob.name
    ('domain.hddl', 'problem.hddl')
    """
    import unified_planning.model.htn as htn

    problem = exported.problem if isinstance(exported, ExportedProblem) else exported
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    ext = "hddl" if isinstance(problem, htn.HierarchicalProblem) else "pddl"
    dom, prob = out / f"domain.{ext}", out / f"problem.{ext}"
    dom_text, prob_text = pddl_texts(exported)
    from filterplan.files import Outputs

    other = "pddl" if ext == "hddl" else "hddl"
    if (out / f"domain.{other}").exists() or (out / f"problem.{other}").exists():
        # names.json belongs to the export already there: do not mix two exports in a folder
        raise InputError(f"{out} holds a {other.upper()} export; write this one to another folder")
    names = out / "names.json"
    renamed = isinstance(exported, ExportedProblem) and exported.renamed
    # all files at the end or none: never a new domain beside an old problem
    with Outputs() as outs:
        outs.write(dom, dom_text)
        outs.write(prob, prob_text)
        if renamed:
            data = {"corridors": exported.corridor_of, "places": exported.place_of}
            outs.write(names, json.dumps(data, indent=1, sort_keys=True) + "\n")
    if not renamed and names.exists():
        try:
            names.unlink()  # the old export's renames do not apply to the new one
        except OSError as exc:
            raise InputError(f"cannot remove {names}: {exc.strerror or exc}") from None
    return dom, prob


def _stable(text: str) -> str:
    """Sort the names of every ``:constants``/``:objects`` line: the writer's order is a set's."""
    lines = text.splitlines()
    out, inside = [], False
    for line in lines:
        s = line.strip()
        if s.startswith("(:constants") or s.startswith("(:objects"):
            inside = True
            out.append(line)
            continue
        if inside and s == ")":
            inside = False
        if inside and " - " in s:
            names, typ = s.rsplit(" - ", 1)
            indent = line[: len(line) - len(line.lstrip())]
            line = f"{indent}{' '.join(sorted(names.split(), key=_natural))} - {typ}"
        out.append(line)
    return "\n".join(out) + "\n"


def _natural(name: str) -> tuple:
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in re.split(r"(\d+)", name))

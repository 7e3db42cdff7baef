"""Planner comparison: every engine on every problem, each run in its own process group with a
hard timeout, plans checked by unified-planning's validators and by VAL on the files.

Problems are directories: ``domain.pddl`` + ``problem.pddl`` (or ``.hddl``), ``problem.anml``,
or an IPC-style benchmark set (``domain.pddl`` and ``p01.pddl``, ``p02.pddl``, ... as written by
``filterplan generate``), where each problem file is one problem.

Example::

    >>> rows = compare(["domains/generated/outdoor-margin"], ["fast-downward-opt", "tamer"],
    ...                timeout=60)                            # doctest: +SKIP
    >>> rows[0].status, rows[0].cost                          # doctest: +SKIP
    ('solved_optimally', 2680.0)
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field

from filterplan.errors import InputError

__all__ = ["CompareRow", "compare", "find_problems", "plot_rows", "write_rows"]

_PROBLEM = re.compile(r"^(problem|p\d+)\.(pddl|hddl)$")


class CompareRow(BaseModel):
    """One planner on one problem."""

    planner: str
    problem: str = Field(description="problem name: directory, or directory/file of a set")
    status: str = Field(
        description="solve status; 'timeout' when killed, 'unsupported' when the planner cannot "
        "take the problem, 'error' when it crashed"
    )
    time_s: float | None = Field(None, description="the planner call (None when killed)")
    wall_s: float = Field(description="the whole worker process, start-up included")
    cost: float | None = Field(None, description="action costs, or makespan for temporal")
    length: int | None = Field(None, description="number of actions in the plan")
    valid: bool | None = Field(None, description="unified-planning's (aries-val's for HTN)")
    val: bool | None = Field(None, description="VAL's Validate on the PDDL files (None: HDDL/ANML)")
    notes: list[str] = Field(default_factory=list)


def find_problems(paths: Sequence[str | Path]) -> list[tuple[str, Path, Path | None]]:
    """(name, domain or anml file, problem file or None) for every problem under ``paths``."""
    out: list[tuple[str, Path, Path | None]] = []
    for raw in paths:
        d = Path(raw)
        if not d.is_dir():
            raise InputError(f"{d} is not a problem directory")
        for ext in ("pddl", "hddl"):
            dom = d / f"domain.{ext}"
            if not dom.is_file():
                continue
            probs = sorted(p for p in d.glob(f"*.{ext}") if _PROBLEM.match(p.name))
            for p in probs:
                name = d.name if p.stem == "problem" else f"{d.name}/{p.stem}"
                out.append((name, dom, p))
        for p in sorted(d.glob("p*-domain.pddl")):  # sets whose problems have own domains
            prob = d / p.name.replace("-domain", "")
            if prob.is_file():
                out.append((f"{d.name}/{prob.stem}", p, prob))
        if (d / "problem.anml").is_file() and not any(o[1].parent == d for o in out):
            out.append((d.name, d / "problem.anml", None))
        if not any(o[1].parent == d for o in out):
            raise InputError(
                f"{d} holds no domain.pddl/domain.hddl with problem files, nor a problem.anml"
            )
    names = [o[0] for o in out]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})[0]
        raise InputError(f"two problems are both called {dup!r}: give directories of other names")
    return out


def _worker_cmd(dom: Path, prob: Path | None, planner: str, timeout: float) -> list[str]:
    cmd = [sys.executable, "-m", "filterplan.symbolic.compare", str(dom)]
    return [*cmd, str(prob) if prob else "-", planner, repr(float(timeout))]


def _run_one(
    name: str, dom: Path, prob: Path | None, planner: str, timeout: float, grace: float = 5.0
) -> CompareRow:
    t0 = time.perf_counter()
    # its own session: the planner's own children (Fast Downward's search, ENHSP's java,
    # Aries' server) are killed with it
    proc = subprocess.Popen(
        _worker_cmd(dom, prob, planner, timeout),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        # the planner stops itself at timeout; the kill comes after a start-up allowance
        out, err = proc.communicate(timeout=timeout + grace)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return CompareRow(
            planner=planner, problem=name, status="timeout", wall_s=time.perf_counter() - t0
        )
    finally:
        if proc.poll() is None:  # pragma: no cover - killed above
            os.killpg(proc.pid, signal.SIGKILL)
    wall = time.perf_counter() - t0
    try:
        data = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        last = (err.strip().splitlines() or [f"exit code {proc.returncode}"])[-1]
        return CompareRow(planner=planner, problem=name, status="error", wall_s=wall, notes=[last])
    for status in ("error", "unsupported"):
        if status in data:
            return CompareRow(
                planner=planner, problem=name, status=status, wall_s=wall, notes=[data[status]]
            )
    return _row(name, dom, prob, planner, data, wall)


def _row(name: str, dom: Path, prob: Path | None, planner: str, res: dict, wall: float):
    val = None
    plan = res.get("plan") or []
    solved = str(res["status"]).startswith("solved")
    if solved and prob is not None and prob.suffix == ".pddl":
        from filterplan.symbolic.val import validate_plan

        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "plan.txt"
            f.write_text("\n".join(plan) + "\n")
            temporal = any(": (" in line for line in plan)
            val = validate_plan(dom, prob, f, tolerance=0.001 if temporal else None).valid
    return CompareRow(
        planner=planner,
        problem=name,
        status=res["status"],
        time_s=res["time_s"],
        wall_s=wall,
        cost=res.get("cost"),
        length=len(plan) if solved else None,
        valid=res.get("valid"),
        val=val,
        notes=res.get("notes", []),
    )


def compare(
    problems: Sequence[str | Path],
    planners: Sequence[str],
    *,
    timeout: float = 60.0,
    grace: float = 5.0,
    progress: Any = None,
) -> list[CompareRow]:
    """Run every planner on every problem, one process group each.

    The planner is told to stop at ``timeout`` s; its process group is killed ``grace`` s
    later (imports and start-up of the worker), whatever it is doing.
    """
    from filterplan.symbolic.engines import PLANNERS, _check_planner, _check_timeout

    _check_timeout(timeout)
    if not planners:
        raise InputError("no planner to compare: give --planners a,b,...")
    for p in planners:
        if p not in PLANNERS:
            raise InputError(f"unknown planner {p!r}; choose from {', '.join(PLANNERS)}")
        _check_planner(p)
    found = find_problems(problems)
    rows = []
    for name, dom, prob in found:
        for planner in planners:
            rows.append(_run_one(name, dom, prob, planner, timeout, grace))
            if progress is not None:
                progress(rows[-1])
    return rows


def write_rows(rows: list[CompareRow], out_dir: str | Path) -> dict[str, Path]:
    """``compare.json``, ``compare.csv`` and the figure ``compare.png`` into ``out_dir``."""
    import csv

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        js = out / "compare.json"
        js.write_text(json.dumps([r.model_dump() for r in rows], indent=1) + "\n")
        cs = out / "compare.csv"
        fields = [f for f in CompareRow.model_fields if f != "notes"]
        with cs.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow(r.model_dump())
    except OSError as exc:
        raise InputError(f"cannot write into {out}: {exc.strerror or exc}") from None
    png = plot_rows(rows, out / "compare.png")
    return {"json": js, "csv": cs, "figure": png}


def plot_rows(rows: list[CompareRow], path: str | Path) -> Path:
    """Planner time per problem (log scale); unsolved runs marked at their wall time."""
    # a Figure without pyplot: no backend switch in the caller's process (a notebook's plots)
    from matplotlib.figure import Figure

    planners = list(dict.fromkeys(r.planner for r in rows))
    problems = list(dict.fromkeys(r.problem for r in rows))
    fig = Figure(figsize=(max(6.0, 0.9 * len(problems) + 3), 4.2))
    ax = fig.subplots()
    width = 0.8 / max(1, len(planners))
    for i, pl in enumerate(planners):
        xs, ys, bad_x, bad_y = [], [], [], []
        for j, pb in enumerate(problems):
            r = next((r for r in rows if r.planner == pl and r.problem == pb), None)
            if r is None:
                continue
            x = j + (i - (len(planners) - 1) / 2) * width
            if r.status.startswith("solved") and r.time_s is not None:
                xs.append(x)
                ys.append(max(r.time_s, 1e-3))
            else:
                bad_x.append(x)
                bad_y.append(max(r.wall_s, 1e-3))
        bars = ax.bar(xs, ys, width=width, label=pl)
        ax.scatter(bad_x, bad_y, marker="x", color=bars.patches[0].get_facecolor() if xs else "k")
    ax.set_yscale("log")
    ax.set_xticks(range(len(problems)), problems, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("planner time (s); x: not solved")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=110)
    return p


def _worker(argv: list[str]) -> int:  # pragma: no cover - runs in the child process
    """``python -m filterplan.symbolic.compare DOMAIN PROBLEM|- PLANNER TIMEOUT``: one JSON line."""
    from filterplan.errors import FilterplanError
    from filterplan.symbolic.engines import read_problem, solve

    dom, prob, planner, timeout = argv
    try:
        problem = read_problem(dom) if prob == "-" else read_problem(dom, prob)
    except FilterplanError as exc:
        sys.stdout.write(json.dumps({"error": str(exc)}) + "\n")
        return 0
    try:
        res = solve(problem, planner, timeout=float(timeout))
        sys.stdout.write(json.dumps(res.model_dump(mode="json")) + "\n")
    except FilterplanError as exc:  # the planner cannot take this kind of problem
        sys.stdout.write(json.dumps({"unsupported": str(exc)}) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_worker(sys.argv[1:]))

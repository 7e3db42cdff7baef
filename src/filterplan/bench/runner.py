"""Run an experiment on Dask and write its outputs.

``run_experiment`` submits the experiment's tasks to a ``dask.distributed`` cluster (a
LocalCluster of ``workers`` single-threaded processes by default, or an existing scheduler),
gathers the results in task order and writes into ``out_dir``:

* ``results.csv``: the tidy table, one row per task (no timings, so that it is identical, byte
  for byte, for the same seeds whatever the number of workers);
* ``timings.csv``: wall-clock seconds per task;
* ``summary.md``: per group and metric, n, median, mean, worst and a 95 % confidence interval
  of the mean (Student t; Wilson for rates);
* ``figures/*.png`` and experiment-specific tables (``paths.csv`` for alternatives);
* ``meta.json``: settings, seeds, package versions.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from filterplan.errors import InputError

__all__ = [
    "DEFAULT_WORKERS",
    "NOTEBOOK_FULL_ENV",
    "run_experiment",
    "run_notebooks",
    "summarize",
    "summary_markdown",
]

#: Workers of the default LocalCluster (this project's machines have 2 cores).
DEFAULT_WORKERS = 2


def _ci(values: Any, rate: bool) -> tuple[float, float]:
    """95 % interval of the mean: Wilson for 0/1 rates, Student t otherwise."""
    import numpy as np
    from scipy import stats

    n = len(values)
    if n == 0:
        return math.nan, math.nan
    if rate:
        p = float(np.mean(values))
        z = 1.959963984540054
        den = 1 + z * z / n
        mid = (p + z * z / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
        return mid - half, mid + half
    if n < 2:
        return math.nan, math.nan
    m = float(np.mean(values))
    half = float(stats.t.ppf(0.975, n - 1) * np.std(values, ddof=1) / math.sqrt(n))
    return m - half, m + half


def summarize(
    df: Any,
    group_by: list[str],
    metrics: dict[str, tuple[str, str]],
    rates: frozenset[str] | set[str] = frozenset(),
) -> Any:
    """Long table: one row per group and metric with n, median, mean, worst, ci_low, ci_high.

    ``metrics`` maps a column to (``"higher"`` or ``"lower"`` is better, label); "worst" is
    the minimum or the maximum accordingly. Columns in ``rates`` are 0/1 outcomes and get a
    Wilson interval. Missing values (NaN) are left out.
    """
    import numpy as np
    import pandas as pd

    out = []
    if df.empty:
        return pd.DataFrame(
            columns=[*group_by, "metric", "n", "median", "mean", "worst", "ci_low", "ci_high"]
        )
    for keys, sub in df.groupby(list(group_by), sort=False, dropna=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        for col, (better, _label) in metrics.items():
            if col not in sub:
                continue
            vals = pd.to_numeric(sub[col], errors="coerce").dropna().to_numpy(dtype=float)
            lo, hi = _ci(vals, col in rates)
            out.append(
                {
                    **dict(zip(group_by, keys, strict=True)),
                    "metric": col,
                    "n": int(vals.size),
                    "median": float(np.median(vals)) if vals.size else math.nan,
                    "mean": float(vals.mean()) if vals.size else math.nan,
                    "worst": (
                        float(vals.min() if better == "higher" else vals.max())
                        if vals.size
                        else math.nan
                    ),
                    "ci_low": lo,
                    "ci_high": hi,
                }
            )
    return pd.DataFrame(out)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def summary_markdown(
    summary: Any, group_by: list[str], metrics: dict[str, tuple[str, str]], title: str
) -> str:
    """The summary as markdown: one table per metric, one row per group."""
    lines = [f"# {title}", ""]
    for col, (better, label) in metrics.items():
        sub = summary[summary["metric"] == col] if not summary.empty else summary
        if sub.empty:
            continue
        lines += [f"## {label} (`{col}`, {better} is better)", ""]
        head = [*group_by, "n", "median", "mean", "worst", "95 % CI"]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for _, r in sub.iterrows():
            ci = "–" if math.isnan(r["ci_low"]) else f"{_fmt(r['ci_low'])} – {_fmt(r['ci_high'])}"
            cells = [_fmt(r[g]) for g in group_by]
            cells += [str(r["n"]), _fmt(r["median"]), _fmt(r["mean"]), _fmt(r["worst"]), ci]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _client(scheduler: Any, workers: int | None, processes: bool):
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise InputError("give --workers only without --scheduler (the cluster has its own)")
        try:
            return Client(scheduler, timeout="20s"), None
        except OSError as exc:
            raise InputError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from None
    n = DEFAULT_WORKERS if workers is None else workers
    if n < 1:
        raise InputError(f"workers must be >= 1, got {n}")
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=processes,
        dashboard_address=":0",  # any free port: 8787 may be taken by another cluster
        silence_logs=40,  # logging.ERROR: worker chatter would bury the progress bar
    )
    return Client(cluster), cluster


def _gather(client: Any, futures: list[Any], label: str, show: bool) -> list[Any]:
    from dask.distributed import as_completed

    if show and futures:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        with Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            transient=False,
        ) as bar:
            t = bar.add_task(label, total=len(futures))
            for f in as_completed(futures):
                if f.status == "error":
                    break  # re-raised by gather below
                bar.advance(t)
    # In submission order: the output never depends on completion order.
    return client.gather(futures)


def run_experiment(
    name: str,
    out_dir: Any,
    *,
    quick: bool = False,
    seeds: int | None = None,
    scheduler: Any = None,
    workers: int | None = None,
    processes: bool = True,
    progress: bool | None = None,
    family: Any = None,
) -> Any:
    """Run experiment ``name`` on Dask; write its CSV, summary and figures into ``out_dir``.

    ``seeds``: number of seeds (0..seeds-1) for the stochastic experiments (default: the
    experiment's, smaller with ``quick``). ``scheduler``: address (or Client/Cluster) of an
    existing Dask cluster, whose workers must have filterplan installed; otherwise a
    LocalCluster of ``workers`` (default 2) single-threaded workers, processes unless
    ``processes=False`` (ignored by experiments whose tasks cannot share a process).
    ``progress``: show a progress bar (default: when stderr is a tty). ``family``: a mission
    family spec (YAML) for the ``missions`` experiment: its sampled worlds instead of the
    shipped scenarios (``seeds`` then counts worlds). Returns the tidy results as a pandas
    DataFrame.
    """
    import pandas as pd

    from filterplan.bench.experiments import Experiment, get_experiment

    exp: Experiment
    if family is not None:
        if name != "missions":
            raise InputError("--family goes with the missions experiment only")
        from filterplan.bench.family import FamilyMissions

        exp = FamilyMissions(family)
    else:
        exp = get_experiment(name)
    if seeds is None:
        seeds = exp.default_seeds[0 if quick else 1]
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise InputError(f"seeds must be an integer >= 1, got {seeds!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    plan = exp.plan(quick=quick, seeds=seeds)
    if not plan.tasks:
        raise InputError(f"experiment {name!r} has no tasks here (is the shared data missing?)")
    out.mkdir(parents=True, exist_ok=True)
    show = sys.stderr.isatty() if progress is None else progress
    t0 = time.perf_counter()
    client, cluster = _client(scheduler, workers, processes or not exp.thread_safe)
    try:
        nworkers = len(client.scheduler_info().get("workers", {}))
        base_f = {
            k: client.submit(t.fn, **t.kwargs, key=f"{t.key}", pure=False)
            for k, t in plan.bases.items()
        }
        futures = [
            client.submit(
                t.fn, *([base_f[t.base]] if t.base else []), **t.kwargs, key=t.key, pure=False
            )
            for t in plan.tasks
        ]
        results = _gather(client, futures, f"{name} ({nworkers} workers)", show)
        bases = dict(zip(base_f, client.gather(list(base_f.values())), strict=True))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    elapsed = time.perf_counter() - t0
    df = exp.finish(plan, results, bases, out)
    df.to_csv(out / "results.csv", index=False, float_format="%.10g")
    timings = pd.DataFrame(
        [{"task": t.key, **r.get("timing", {})} for t, r in zip(plan.tasks, results, strict=True)]
    )
    timings.to_csv(out / "timings.csv", index=False, float_format="%.4g")
    group_by = list(exp.group_by)
    ok = df[df["status"] == "ok"] if "status" in df.columns else df
    summary = summarize(ok, group_by, exp.metrics, exp.rates)
    summary.to_csv(out / "summary.csv", index=False, float_format="%.10g")
    title = f"{name}: {exp.description}"
    text = ""
    if exp.overall_by:
        overall = summarize(ok, list(exp.overall_by), exp.metrics, exp.rates)
        overall.to_csv(out / "summary_overall.csv", index=False, float_format="%.10g")
        text = summary_markdown(overall, list(exp.overall_by), exp.metrics, f"{title} (overall)")
        text += "\n"
    text += summary_markdown(summary, group_by, exp.metrics, f"{title} (per group)")
    if "status" in df.columns and (df["status"] != "ok").any():
        bad = df[df["status"] != "ok"]
        text += (
            "\n## Not run\n\n"
            + "\n".join(
                "- "
                + " ".join(str(r[k]) for k in ("map", "query", "method", "world") if k in r)
                + f": {r.get('detail', '')}"
                for _, r in bad.iterrows()
            )
            + "\n"
        )
    mode = "quick" if quick else "full"
    text += (
        f"\n{len(plan.tasks)} tasks, {mode} settings, seeds 0..{seeds - 1}, {nworkers} workers, "
        f"{elapsed:.0f} s.\n"
    )
    (out / "summary.md").write_text(text)
    (out / "meta.json").write_text(json.dumps(_meta(name, quick, seeds, plan), indent=1) + "\n")
    return df


def _meta(name: str, quick: bool, seeds: int, plan: Any) -> dict[str, Any]:
    import platform
    from importlib.metadata import PackageNotFoundError, version

    vers: dict[str, str | None] = {}
    for pkg in ("filterplan", "numpy", "scipy", "networkx", "dask", "distributed", "pandas"):
        try:
            vers[pkg] = version(pkg)
        except PackageNotFoundError:
            vers[pkg] = None
    import shlex

    argv = sys.argv
    cli = bool(argv) and (argv[0].endswith("filterplan") or argv[0].endswith("cli.py"))
    return {
        "command": shlex.join(["filterplan", *argv[1:]]) if cli else None,
        "experiment": name,
        "quick": quick,
        "seeds": seeds,
        "tasks": len(plan.tasks),
        "settings": plan.settings,
        "python": platform.python_version(),
        "versions": vers,
    }


#: Set to 1 to run the notebooks at full size (their parameter cell reads it).
NOTEBOOK_FULL_ENV = "FILTERPLAN_NOTEBOOK_FULL"


def run_notebooks(
    src_dir: Any,
    out_dir: Any,
    *,
    full: bool = False,
    names: list[str] | None = None,
    timeout: int = 3600,
    kernel_name: str = "python3",
) -> list[Path]:
    """Execute the notebooks of ``src_dir`` top to bottom; write executed copies to ``out_dir``.

    ``full`` sets ``FILTERPLAN_NOTEBOOK_FULL=1`` for the kernel (QUICK = False in the parameter
    cell); the experiments' outputs go under ``out_dir`` (``FILTERPLAN_NOTEBOOK_OUT``). The
    kernel is ``kernel_name`` as installed for this Python (jupyter_client starts a kernelspec
    whose command is ``python`` with this interpreter). A failing cell raises
    ``nbclient.exceptions.CellExecutionError``.
    """
    import os

    import nbformat
    from nbclient import NotebookClient

    src = Path(src_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = sorted(src.glob("*.ipynb"))
    if names is not None:
        files = [f for f in files if f.stem in names or f.name in names]
    if not files:
        raise InputError(f"no notebooks to run in {src}")
    env = {NOTEBOOK_FULL_ENV: "1" if full else "0", "FILTERPLAN_NOTEBOOK_OUT": str(out.resolve())}
    written = []
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernel inherits this process's environment
    try:
        for f in files:
            nb = nbformat.read(f, as_version=4)
            client = NotebookClient(
                nb,
                timeout=timeout,
                kernel_name=kernel_name,
                resources={"metadata": {"path": str(src.resolve())}},
            )
            client.execute()
            target = out / f.name
            nbformat.write(nb, target)
            written.append(target)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return written

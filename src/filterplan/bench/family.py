"""The missions bench on a family of sampled worlds (``filterplan bench missions --family``).

One task per world: the world is sampled (:mod:`filterplan.missions.family`), the corridor plan
and the survey plan are made once, and every strategy runs on the same world (the same blocked
patches, survey misses and noise) — paired by construction. With ``control`` the world is run
again without its patches and without noise by ``filter`` and ``moveto`` (the overhead check).

Outputs (besides the runner's ``results.csv``, ``summary.md``): ``paired.csv`` / ``paired.md``
(mean, worst, regret against the oracle, paired differences with bootstrap 95 % intervals
resampled over worlds) and ``figures/family_regret.png``, ``figures/family_where.png``
(where in the family each strategy wins).

>>> from filterplan.bench.family import paired_bootstrap
>>> lo, hi = paired_bootstrap([1.0, 2.0, 3.0, 4.0], reps=200)
>>> lo <= 2.5 <= hi
True
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from filterplan.bench.experiments import Experiment, Plan, Task, _pyplot, _save
from filterplan.errors import FilterplanError, InputError

__all__ = ["FamilyMissions", "world_task", "paired_bootstrap", "paired_table", "STRATEGIES"]

STRATEGIES = ("filter", "moveto", "moveto-scout", "oracle")
#: bootstrap resamples of the worlds
BOOTSTRAP = 4000
_QUICK_WORLDS = 6


def paired_bootstrap(
    diffs: Any, *, reps: int = BOOTSTRAP, seed: int = 0, stat: str = "mean"
) -> tuple[float, float]:
    """95 % percentile interval of the mean of per-world differences, worlds resampled."""
    d = np.asarray(diffs, dtype=float)
    d = d[np.isfinite(d)]
    if d.size < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, d.size, size=(reps, d.size))
    means = d[idx].mean(axis=1)
    return float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def _ratio_bootstrap(num: Any, den: Any, reps: int = BOOTSTRAP, seed: int = 1):
    """Interval of mean(num) / mean(den), the same worlds resampled for both."""
    a, b = np.asarray(num, float), np.asarray(den, float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if a.size < 2 or b.mean() <= 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(reps, a.size))
    r = a[idx].mean(axis=1) / np.maximum(b[idx].mean(axis=1), 1e-12)
    return float(a.mean() / b.mean()), float(np.quantile(r, 0.025)), float(np.quantile(r, 0.975))


def _row(feats: dict[str, Any], arm: str, r: Any, extra: dict[str, Any]) -> dict[str, Any]:
    return {
        **feats,
        "arm": arm,
        "strategy": r.strategy,
        "status": "ok",
        "success": bool(r.success),
        "mission_time": math.nan if r.mission_time is None else float(r.mission_time),
        "distance": float(r.distance),
        "replans": int(r.replans),
        "turn_backs": int(r.turn_backs),
        "surveys": int(r.surveys),
        "blocked": int(sum(r.world.values())),
        **extra,
    }


def _error(feats: dict[str, Any], arm: str, strategy: str, exc: Exception) -> dict[str, Any]:
    return {
        **feats,
        "arm": arm,
        "strategy": strategy,
        "status": "error",
        "detail": f"{type(exc).__name__}: {exc}",
    }


def world_task(spec: str, index: int) -> dict[str, Any]:
    """Every strategy on world ``index`` of the family in ``spec``; rows and timings."""
    from dataclasses import replace

    from filterplan.manager.simulation import World
    from filterplan.missions.family import load_family, sample_world_of
    from filterplan.missions.run import prepare_mission, run_mission

    t0 = time.perf_counter()
    fam = load_family(spec)
    try:
        w = sample_world_of(fam, index)
    except FilterplanError as exc:
        row = {
            "world": index,
            "map": "?",
            "arm": "uncertain",
            "strategy": "all",
            "status": "error",
            "detail": str(exc),
        }
        return {"rows": [row], "timing": {"world_s": time.perf_counter() - t0}}
    t_sample = time.perf_counter()
    prep_error: Exception | None
    try:
        mp = prepare_mission(w.mission, plan=w.plan)
    except Exception as exc:  # the survey planner failed: filter cannot run, the others can
        mp, prep_error = None, exc
    else:
        prep_error = None
    t_prep = time.perf_counter()
    world = w.mission.world(w.world_seed, w.noise)
    planned = [s.region for s in mp.surveys] if mp is not None else []
    value = getattr(mp.task_plan, "utility", 0.0) if mp is not None else math.nan
    extra = {"planned_surveys": len(planned), "survey_value": value}
    rows, times = [], {}
    for st in STRATEGIES:
        t = time.perf_counter()
        if st == "filter" and prep_error is not None:
            rows.append(_error(w.features, "uncertain", st, prep_error))
            continue
        try:
            r = run_mission(
                w.mission,
                st,
                index,
                prepared=mp if st == "filter" else None,
                world=world,
                check=False,
            )
        except Exception as exc:  # a failed run is reported with the others, not hidden
            rows.append(_error(w.features, "uncertain", st, exc))
            continue
        times[f"{st}_s"] = time.perf_counter() - t
        rows.append(_row(w.features, "uncertain", r, extra))
    if fam.control:
        clear = replace(
            w.mission,
            regions=[],
            grid=w.mission.grid.copy(unknown=np.zeros(w.mission.grid.shape, dtype=bool)),
        )
        cp = prepare_mission(clear, plan=w.plan)
        quiet = World(clear.grid, [], {})
        for st in ("filter", "moveto"):
            try:
                r = run_mission(
                    clear,
                    st,
                    index,
                    prepared=cp if st == "filter" else None,
                    world=quiet,
                    check=False,
                )
            except Exception as exc:
                rows.append(_error(w.features, "control", st, exc))
                continue
            rows.append(_row(w.features, "control", r, {"planned_surveys": 0, "survey_value": 0}))
    times.update(
        sample_s=t_sample - t0, prepare_s=t_prep - t_sample, world_s=time.perf_counter() - t0
    )
    return {"rows": rows, "timing": times}


class FamilyMissions(Experiment):
    """Every strategy on every world of a family (paired), regret against the oracle."""

    name = "missions"
    description = "every strategy on a family of sampled worlds, paired by world"
    thread_safe = False  # unified-planning's environment is per process
    group_by = ("map", "strategy")
    overall_by = ("strategy",)
    rates = frozenset({"success"})
    metrics = {
        "mission_time": ("lower", "mission time (s)"),
        "regret": ("lower", "regret: mission time minus the oracle's, same world (s)"),
        "success": ("higher", "success rate"),
        "surveys": ("lower", "surveys flown"),
        "turn_backs": ("lower", "turn-backs inside a corridor"),
    }

    def __init__(self, spec: str | Path) -> None:
        from filterplan.missions.family import load_family

        self.spec_path = str(Path(spec).resolve())
        self.spec = load_family(spec)
        #: worlds run: quick, full (the spec's count)
        self.default_seeds = (min(_QUICK_WORLDS, self.spec.worlds), self.spec.worlds)

    def plan(self, *, quick: bool, seeds: int) -> Plan:
        """One task per world (``seeds`` worlds when given, else the spec's count)."""
        from filterplan.missions.family import available_maps

        n = min(seeds, self.spec.worlds)
        maps = [m.map for m in available_maps(self.spec)]
        if not maps:
            raise InputError("none of the family's maps is available here (shared data?)")
        p = Plan(
            settings={
                "family": self.spec.model_dump(mode="json"),
                "worlds": n,
                "maps_available": maps,
                "strategies": list(STRATEGIES),
            }
        )
        for i in range(n):
            p.tasks.append(Task(f"world-{i}", world_task, {"spec": self.spec_path, "index": i}))
        return p

    def finish(
        self, plan: Plan, results: list[dict[str, Any]], bases: dict[str, Any], out_dir: Path
    ) -> Any:
        """Rows per (world, arm, strategy) with regret; paired tables; figures."""
        import pandas as pd

        df = pd.DataFrame([row for r in results for row in r["rows"]])
        for col in ("mission_time", "success"):
            if col not in df:
                df[col] = math.nan
        unc = df[df["arm"] == "uncertain"]
        oracle = unc[unc["strategy"] == "oracle"].set_index("world")["mission_time"]
        df["regret"] = [
            t - oracle.get(w, math.nan) if a == "uncertain" else math.nan
            for t, w, a in zip(df["mission_time"], df["world"], df["arm"], strict=True)
        ]
        table = paired_table(df)
        table.to_csv(out_dir / "paired.csv", index=False, float_format="%.6g")
        (out_dir / "paired.md").write_text(paired_markdown(table, df))
        family_figures(df, out_dir / "figures")
        return df


def _wide(df: Any, arm: str = "uncertain") -> Any:
    sub = df[(df["arm"] == arm) & (df["status"] == "ok")]
    return sub.pivot_table(index="world", columns="strategy", values="mission_time")


def paired_table(df: Any) -> Any:
    """Per strategy: worlds, success, mean, worst, mean regret (with bootstrap intervals), and
    the paired differences that the targets are about."""
    import pandas as pd

    wide = _wide(df)
    rows: list[dict[str, Any]] = []
    if wide.empty:
        return pd.DataFrame(rows)
    oracle = wide.get("oracle")
    for st in STRATEGIES:
        if st not in wide:
            continue
        t = wide[st]
        reg = t - oracle if oracle is not None else t * math.nan
        lo, hi = paired_bootstrap(reg)
        rows.append(
            {
                "what": f"{st}: mean time",
                "value": t.mean(),
                "ci_low": math.nan,
                "ci_high": math.nan,
                "n": int(t.notna().sum()),
                "worst": t.max(),
            }
        )
        rows.append(
            {
                "what": f"{st}: mean regret",
                "value": reg.mean(),
                "ci_low": lo,
                "ci_high": hi,
                "n": int(reg.notna().sum()),
                "worst": reg.max(),
            }
        )
    for other in ("moveto", "moveto-scout"):
        if "filter" in wide and other in wide:
            d = wide["filter"] - wide[other]
            lo, hi = paired_bootstrap(d)
            rows.append(
                {
                    "what": f"filter - {other} (s)",
                    "value": d.mean(),
                    "ci_low": lo,
                    "ci_high": hi,
                    "n": int(d.notna().sum()),
                    "worst": d.max(),
                }
            )
    if {"filter", "moveto-scout", "oracle"} <= set(wide):
        r, lo, hi = _ratio_bootstrap(wide["filter"] - oracle, wide["moveto-scout"] - oracle)
        rows.append(
            {
                "what": "filter regret / moveto-scout regret",
                "value": r,
                "ci_low": lo,
                "ci_high": hi,
                "n": int(wide["filter"].notna().sum()),
                "worst": math.nan,
            }
        )
    ctrl = _wide(df, "control")
    if {"filter", "moveto"} <= set(ctrl):
        rel = (ctrl["filter"] - ctrl["moveto"]) / ctrl["moveto"] * 100
        lo, hi = paired_bootstrap(rel)
        rows.append(
            {
                "what": "control: filter vs moveto (%)",
                "value": rel.mean(),
                "ci_low": lo,
                "ci_high": hi,
                "n": int(rel.notna().sum()),
                "worst": rel.max(),
            }
        )
    return pd.DataFrame(rows)


def _f(v: Any, nd: int = 2) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{nd}f}"


def paired_markdown(table: Any, df: Any) -> str:
    """The paired table as markdown, with the runs that did not happen."""
    lines = [
        "| quantity | value | 95 % interval (paired bootstrap over worlds) | worlds | worst |",
        "|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        ci = "–" if not math.isfinite(r["ci_low"]) else f"{_f(r['ci_low'])} – {_f(r['ci_high'])}"
        lines.append(f"| {r['what']} | {_f(r['value'])} | {ci} | {r['n']} | {_f(r['worst'])} |")
    bad = df[df["status"] != "ok"] if "status" in df else df.iloc[0:0]
    if len(bad):
        lines += ["", "Worlds not run:", ""]
        lines += [f"- world {r['world']}: {r.get('detail', '')}" for _, r in bad.iterrows()]
    failed = df[(df["status"] == "ok") & (~df["success"].astype(bool))]
    if len(failed):
        lines += ["", "Missions that did not reach the goal (left out of the times):", ""]
        for (world, arm), sub in failed.groupby(["world", "arm"], sort=True):
            who = sorted(sub["strategy"])
            what = (
                "every strategy, the oracle too: the goal is cut off in this world"
                if "oracle" in who
                else ", ".join(who)
            )
            lines.append(f"- world {world} ({sub['map'].iloc[0]}, {arm}): {what}")
    return "\n".join(lines) + "\n"


def _binned(ax, x, d, bins, label, colour, name) -> None:
    centres, means, los, his = [], [], [], []
    for lo, hi in zip(bins[:-1], bins[1:], strict=True):
        sel = (x >= lo) & (x < hi) if hi != bins[-1] else (x >= lo) & (x <= hi)
        vals = d[sel]
        vals = vals[np.isfinite(vals)]
        if vals.size < 3:
            continue
        a, b = paired_bootstrap(vals, reps=1000)
        centres.append((lo + hi) / 2 if math.isfinite(hi) else lo)
        means.append(vals.mean())
        los.append(vals.mean() - a)
        his.append(b - vals.mean())
    ax.axhline(0, color="k", lw=0.7)
    if centres:
        ax.errorbar(
            centres, means, yerr=[los, his], fmt="o-", ms=4, capsize=3, color=colour, label=name
        )
    ax.set_xlabel(label, fontsize=8)
    ax.tick_params(labelsize=7)


def family_figures(df: Any, fig_dir: Path) -> None:
    """Regret by strategy; filter's paired difference against each baseline across the family."""
    plt = _pyplot()
    wide = _wide(df)
    if wide.empty or "oracle" not in wide:
        return
    feats = df[(df["arm"] == "uncertain") & (df["strategy"] == "oracle")].set_index("world")
    fig, ax = plt.subplots(figsize=(6, 3.2))
    sts = [s for s in STRATEGIES if s in wide and s != "oracle"]
    data = [(wide[s] - wide["oracle"]).dropna().to_numpy() for s in sts]
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(sts) + 1), sts)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("regret vs oracle (s)")
    ax.set_title(f"regret on {len(wide)} worlds (lower is better)", fontsize=9)
    _save(fig, fig_dir / "family_regret.png")
    panels = [
        ("patches", "uncertain patches", np.arange(0.5, 11.5, 2.0)),
        ("p_mean", "mean p_blocked", np.linspace(0.1, 0.9, 5)),
        ("uav_speed", "UAV speed / rover speed", np.linspace(0.5, 4.0, 5)),
        ("budget", "budget / optimal time (9.9: unlimited)", np.array([0.2, 0.6, 1.0, 1.5, 9.9])),
        ("miss_rate", "miss rate", np.linspace(0.0, 0.3, 4)),
        ("on_route", "patches on the optimal route", np.arange(-0.5, 11.5, 2.0)),
    ]
    fig, axs = plt.subplots(2, 3, figsize=(11, 5.5), sharey=True)
    for ax, (col, label, bins) in zip(axs.flat, panels, strict=True):
        x = feats[col].reindex(wide.index).to_numpy(dtype=float)
        x = np.where(np.isinf(x), 9.9, x)
        for other, colour in (("moveto", "tab:orange"), ("moveto-scout", "tab:green")):
            if other in wide:
                d = (wide["filter"] - wide[other]).to_numpy(dtype=float)
                _binned(ax, x, d, bins, label, colour, f"filter - {other}")
    axs[0, 0].set_ylabel("mean paired difference (s)\nbelow 0: filter wins", fontsize=8)
    axs[1, 0].set_ylabel("mean paired difference (s)\nbelow 0: filter wins", fontsize=8)
    if axs[0, 0].get_legend_handles_labels()[0]:
        axs[0, 0].legend(fontsize=7)
    fig.suptitle("where in the family filter wins (95 % bootstrap intervals)", fontsize=10)
    _save(fig, fig_dir / "family_where.png")
    plt.close("all")

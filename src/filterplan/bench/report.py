"""The results page, generated from the bench outputs (``filterplan results``).

``results_page`` reads the output folders of ``filterplan bench`` (the missions family, the
shipped scenarios, and alternatives / stability when given), copies their figures into the
documentation's figure folder and writes one markdown report: the command and commit of each
run, its tables, figures, and for the missions family the verdict on the issue's targets and
where in the family each strategy wins or loses — computed from the results, not written by
hand, so the page says what the last run says.

>>> text = results_page({}, commit="abc")  # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

from filterplan.errors import InputError

__all__ = ["results_page", "write_results", "EXPERIMENTS"]

#: the sections of the page, in order: key -> title
EXPERIMENTS = {
    "family": "Missions on a family of sampled worlds",
    "scenarios": "Missions on the shipped scenarios",
    "alternatives": "Alternatives: does the planner offer different near-optimal routes?",
    "stability": "Stability under perturbations",
}


def _meta(d: Path) -> dict[str, Any]:
    f = d / "meta.json"
    return json.loads(f.read_text()) if f.is_file() else {}


def _f(v: Any, nd: int = 1) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "–" if not math.isfinite(x) else f"{x:.{nd}f}"


def _figures(d: Path, fig_dir: Path, prefix: str) -> list[str]:
    out: list[str] = []
    src = d / "figures"
    if not src.is_dir():
        return out
    fig_dir.mkdir(parents=True, exist_ok=True)
    for p in sorted(src.glob("*.png")):
        target = fig_dir / f"results-{prefix}-{p.name}"
        shutil.copyfile(p, target)
        out.append(target.name)
    return out


def _verdict(paired: Any) -> list[str]:
    """The issue's targets, checked on the paired table."""
    rows = {r["what"]: r for _, r in paired.iterrows()}
    lines = []

    def diff(name: str, label: str) -> None:
        r = rows.get(name)
        if r is None:
            return
        ok = r["ci_high"] < 0
        lines.append(
            f"- {label}: mean paired difference {_f(r['value'], 2)} s, 95 % interval "
            f"[{_f(r['ci_low'], 2)}, {_f(r['ci_high'], 2)}] — "
            + ("**met** (the interval excludes zero)" if ok else "**not met**")
        )

    diff("filter - moveto (s)", "filter faster than moveto")
    diff("filter - moveto-scout (s)", "filter faster than moveto-scout")
    r = rows.get("filter regret / moveto-scout regret")
    if r is not None:
        ok = r["ci_high"] <= 0.5
        lines.append(
            f"- filter's mean regret at most half of moveto-scout's: ratio {_f(r['value'], 2)}, "
            f"95 % interval [{_f(r['ci_low'], 2)}, {_f(r['ci_high'], 2)}] — "
            + ("**met**" if ok else "**not met**")
        )
    r = rows.get("control: filter vs moveto (%)")
    if r is not None:
        worst = float(r["worst"])
        ok = abs(float(r["value"])) <= 0.5 and worst <= 0.5
        lines.append(
            f"- no overhead without uncertainty (within 0.5 % of moveto): mean "
            f"{_f(r['value'], 3)} %, worst world {_f(worst, 3)} % over {int(r['n'])} worlds — "
            + ("**met**" if ok else "**not met**")
        )
    return lines


def _where(df: Any) -> list[str]:
    """Mean paired difference of filter against each baseline by part of the family."""
    import numpy as np

    unc = df[(df["arm"] == "uncertain") & (df["status"] == "ok")]
    wide = unc.pivot_table(index="world", columns="strategy", values="mission_time")
    if "filter" not in wide:
        return []
    feats = unc[unc["strategy"] == "oracle"].set_index("world")
    if "map" not in feats:
        return []
    parts = {
        "map": feats["map"],
        "patches": feats["patches"].map(lambda n: "1-3" if n <= 3 else "4-6" if n <= 6 else "7-10"),
        "UAV budget": feats["budget"].map(
            lambda b: "unlimited" if not math.isfinite(b) else "< 0.6 x" if b < 0.6 else ">= 0.6 x"
        ),
        "UAV speed": feats["uav_speed"].map(lambda v: "< 1.5 x rover" if v < 1.5 else ">= 1.5 x"),
        "miss rate": feats["miss_rate"].map(lambda m: "< 0.15" if m < 0.15 else ">= 0.15"),
        "plan's sequences": feats["sequences"].map(
            lambda n: "1" if n <= 1 else "2-9" if n < 10 else ">= 10"
        ),
    }
    lines = [
        "| part of the family | worlds | filter − moveto (s) | filter − moveto-scout (s) "
        "| filter best of the three |",
        "|---|---|---|---|---|",
    ]
    for name, col in parts.items():
        for value in sorted(col.dropna().unique(), key=str):
            idx = col.index[col == value].intersection(wide.index)
            w = wide.loc[idx]
            if not len(w):
                continue
            dm = (w["filter"] - w.get("moveto", np.nan)).mean()
            ds = (w["filter"] - w.get("moveto-scout", np.nan)).mean()
            best = (w["filter"] <= w[["moveto", "moveto-scout"]].min(axis=1) + 1e-6).mean()
            lines.append(f"| {name}: {value} | {len(w)} | {_f(dm, 2)} | {_f(ds, 2)} | {best:.0%} |")
    return lines


def _family_section(d: Path, fig_dir: Path) -> list[str]:
    import pandas as pd

    meta = _meta(d)
    fam = meta.get("settings", {}).get("family", {})
    paired = pd.read_csv(d / "paired.csv")
    df = pd.read_csv(d / "results.csv")
    figs = _figures(d, fig_dir, "family")
    out = [
        f"Family `{fam.get('name', '?')}` ({meta.get('settings', {}).get('worlds', '?')} worlds, "
        f"maps available: {', '.join(meta.get('settings', {}).get('maps_available', []))}); "
        "every world run by every strategy (the same blocked patches, survey misses and "
        "noise), and again without its patches by filter and moveto (the control). Intervals: "
        "paired bootstrap over worlds (4000 resamples).",
        "",
        "### Targets",
        "",
        *_verdict(paired),
        "",
        "### Mission time and regret against the oracle",
        "",
        *(d / "paired.md").read_text().splitlines(),
        "",
    ]
    unc = df[(df["arm"] == "uncertain") & (df["status"] == "ok")]
    solved = unc.pivot_table(index="world", columns="strategy", values="success")
    if "oracle" in solved:
        n_none = int((solved["oracle"] == 0).sum())
        out += [f"Worlds where even the oracle cannot reach the goal (left out): {n_none}.", ""]
    out += ["### Where in the family filter wins and loses", "", *_where(df), ""]
    out += [f"![{f}](figures/{f})" for f in figs] + [""]
    return out


def _summary_section(d: Path, fig_dir: Path, prefix: str) -> list[str]:
    text = (d / "summary.md").read_text().splitlines() if (d / "summary.md").is_file() else []
    # the summary's own headings become sub-sections of this one
    body = [
        ("###" + line[1:])
        if line.startswith("# ")
        else ("####" + line[2:])
        if line.startswith("## ")
        else line
        for line in text
    ]
    figs = _figures(d, fig_dir, prefix)
    return [*body, "", *[f"![{f}](figures/{f})" for f in figs], ""]


def results_page(
    dirs: dict[str, Path],
    *,
    commit: str,
    fig_dir: Path | None = None,
    commands: dict | None = None,
    reading: str | None = None,
) -> str:
    """The markdown page from the given output folders (keys of :data:`EXPERIMENTS`), with a
    person's ``reading`` of the runs (markdown) after the header when given."""
    unknown = set(dirs) - set(EXPERIMENTS)
    if unknown:
        raise InputError(f"unknown results {sorted(unknown)}; valid: {', '.join(EXPERIMENTS)}")
    fig_dir = fig_dir or Path("docs/figures")
    lines = [
        "# Results",
        "",
        "Generated by `filterplan results` from the bench outputs listed below (do not edit by "
        "hand: run the benches again and regenerate). Code at commit "
        f"`{commit}`. The machine is a shared 2-core one: times of runs are wall-clock there.",
        "",
    ]
    if reading:
        lines += [reading.strip(), ""]
    for key, title in EXPERIMENTS.items():
        d = dirs.get(key)
        lines += [f"## {title}", ""]
        if d is None or not Path(d).is_dir():
            lines += ["Not part of this report (no output folder given).", ""]
            continue
        d = Path(d)
        meta = _meta(d)
        cmd = (commands or {}).get(key)
        if cmd:
            lines += [f"Command: `{cmd}`", ""]
        if meta:
            lines += [
                f"{meta.get('tasks', '?')} tasks, {'quick' if meta.get('quick') else 'full'} "
                f"settings; python {meta.get('python', '?')}, "
                + ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items() if v),
                "",
            ]
        if key == "family" and (d / "paired.csv").is_file():
            lines += _family_section(d, fig_dir)
        else:
            lines += _summary_section(d, fig_dir, key)
    return "\n".join(lines).rstrip() + "\n"


def write_results(
    dirs: dict[str, Path],
    out: Path,
    *,
    commit: str,
    commands: dict | None = None,
    reading: str | None = None,
) -> Path:
    """Write the page to ``out`` (figures beside it, in ``figures/``)."""
    out = Path(out)
    text = results_page(
        dirs, commit=commit, fig_dir=out.parent / "figures", commands=commands, reading=reading
    )
    out.write_text(text)
    return out

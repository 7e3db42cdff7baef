"""The ``filterplan bench`` command; ``register(app)`` adds it to the main typer app."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

__all__ = ["register", "bench"]


def bench(
    experiment: str = typer.Argument(..., help="alternatives, stability or missions"),
    out: Path = typer.Option(..., "--out", help="Folder for results.csv, summary.md, figures"),
    quick: bool = typer.Option(False, "--quick", help="Small maps and few seeds (a smoke run)"),
    seeds: int | None = typer.Option(None, "--seeds", help="Number of seeds (0..N-1)"),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786)"
    ),
    workers: int | None = typer.Option(
        None, "--workers", help="Workers of the local Dask cluster (default 2)"
    ),
    family: Path | None = typer.Option(
        None,
        "--family",
        help="missions: a family spec YAML (domains/scenarios/families/default.yaml); "
        "--seeds then counts worlds",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print machine-readable JSON on stdout"),
) -> None:
    """Planner-comparison experiments on Dask: tidy CSV, markdown summary and figures."""
    from filterplan.bench.runner import run_experiment
    from filterplan.files import staged_folder

    if scheduler is not None:
        _check_address(scheduler)
    # results land in --out only once the whole experiment has succeeded
    with staged_folder(out, "--out") as staging:
        df = run_experiment(
            experiment,
            staging,
            quick=quick,
            seeds=seeds,
            scheduler=scheduler,
            workers=workers,
            progress=None if not as_json else False,
            family=family,
        )
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    if as_json:
        data = {"experiment": experiment, "out": str(out), "rows": len(df), "files": files}
        sys.stdout.write(json.dumps(data) + "\n")
        return
    from rich.console import Console

    con = Console(highlight=False)
    con.print(f"[bold]{experiment}[/bold]: {len(df)} rows -> {out}/results.csv")
    con.print(f"summary: {out}/summary.md; figures: {out}/figures/")


def _check_address(address: str) -> None:
    """Refuse a malformed scheduler address in one line (dask raises a bare ValueError)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import get_address_host_port

    from filterplan.errors import InputError

    try:
        scheme, _ = parse_address(address)
        # inproc:// (one process) and ucx:// addresses have no host:port to check
        port = get_address_host_port(address)[1] if scheme in ("tcp", "tls", "ws", "wss") else 1
    except (ValueError, TypeError) as exc:
        raise InputError(f"--scheduler: {address!r} is not a Dask address ({exc})") from None
    if not 0 < port < 65536:
        raise InputError(f"--scheduler: port {port} of {address!r} is not in 1..65535")


def results(
    family: Path | None = typer.Option(None, "--family", help="bench missions --family output"),
    scenarios: Path | None = typer.Option(None, "--scenarios", help="bench missions output"),
    alternatives: Path | None = typer.Option(None, "--alternatives", help="bench output"),
    stability: Path | None = typer.Option(None, "--stability", help="bench output"),
    out: Path = typer.Option(Path("docs/results.md"), "--out", help="The page to write"),
    commit: str | None = typer.Option(None, "--commit", help="Commit the runs were made on"),
    reading: Path | None = typer.Option(
        None,
        "--reading",
        help="Markdown with the reading of these runs (written by a person), put after the "
        "header; the tables and figures stay generated",
    ),
) -> None:
    """Write the results page (docs/results.md) from bench output folders."""
    import subprocess

    from filterplan.bench.report import write_results
    from filterplan.errors import InputError

    dirs = {
        k: v
        for k, v in {
            "family": family,
            "scenarios": scenarios,
            "alternatives": alternatives,
            "stability": stability,
        }.items()
        if v
    }
    for k, v in dirs.items():
        if not v.is_dir():
            raise InputError(f"--{k}: {v} is not a bench output folder")
    text = None
    if reading is not None:
        try:
            text = reading.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            why = exc.__class__.__name__
            raise InputError(f"--reading: cannot read {reading} ({why})") from None
    if commit is None:
        try:
            commit = subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
            ).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            commit = "unknown"
    commands = {}
    for k, v in dirs.items():
        meta = v / "meta.json"
        if meta.is_file():
            data = json.loads(meta.read_text())
            commands[k] = data.get("command") or ""
    write_results(
        dirs, out, commit=commit, commands={k: c for k, c in commands.items() if c}, reading=text
    )
    sys.stdout.write(f"{out}\n")


def register(app: typer.Typer) -> None:
    """Add the ``bench`` and ``results`` commands to ``app``."""
    app.command("bench")(bench)
    app.command("results")(results)

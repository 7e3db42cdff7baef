"""Figures: navigation functions, corridor plans (map + topological plan), like the paper's.

matplotlib is imported here only, with the non-interactive Agg backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_navigation", "plot_plan", "draw_map", "draw_plan", "draw_topology"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _extent(grid) -> list[float]:
    # cell edges in cell coordinates, y down: imshow with origin upper
    return [-0.5, grid.width - 0.5, grid.height - 0.5, -0.5]


def draw_map(ax, grid, *, alpha: float = 1.0) -> None:
    """Terrain costs in greys (darker = slower), obstacles black, unknown cells hatched blue."""
    cost = grid.cost.copy()
    finite = np.isfinite(cost)
    shown = np.where(finite, cost, np.nan)
    import matplotlib.colors as mcolors

    cmap = _plt().get_cmap("Greys").with_extremes(bad="black")
    vmax = np.nanmax(shown) if finite.any() else 1.0
    vmin = np.nanmin(shown) if finite.any() else 0.0
    ax.imshow(
        shown,
        cmap=cmap,
        norm=mcolors.Normalize(vmin=vmin * 0.5, vmax=vmax * 1.2),
        extent=_extent(grid),
        interpolation="nearest",
        alpha=alpha,
    )
    if grid.unknown is not None and grid.unknown.any():
        ov = np.zeros((*grid.shape, 4))
        ov[grid.unknown] = (0.2, 0.4, 1.0, 0.35)
        ax.imshow(ov, extent=_extent(grid), interpolation="nearest")
    ax.set_xlim(-0.5, grid.width - 0.5)
    ax.set_ylim(grid.height - 0.5, -0.5)
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")


def plot_navigation(grid, nav: np.ndarray, path, out: Path | str) -> None:
    """The navigation function (contours) with one optimal path, to a PNG."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 8 * grid.height / max(grid.width, 1) + 0.8))
    draw_map(ax, grid, alpha=0.6)
    finite = np.isfinite(nav)
    if finite.any():
        shown = np.where(finite, nav, np.nan)
        im = ax.imshow(
            shown, cmap="viridis", alpha=0.55, extent=_extent(grid), interpolation="nearest"
        )
        ax.contour(
            np.arange(grid.width),
            np.arange(grid.height),
            shown,
            levels=15,
            colors="white",
            linewidths=0.5,
        )
        fig.colorbar(im, ax=ax, fraction=0.035, label="cost from source (s)")
    cells = np.asarray(path.cells)
    ax.plot(cells[:, 0], cells[:, 1], color="red", lw=2, label=f"optimal path, {path.cost:.1f} s")
    ax.plot(*cells[0], "o", color="lime", ms=8, mec="k", label="start")
    ax.plot(*cells[-1], "*", color="gold", ms=14, mec="k", label="goal")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"Navigation function on {grid.name or 'map'}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def draw_plan(ax, grid, result: Any, *, label: bool = True, highlight: list[str] | None = None):
    """Region, corridors (median, boundaries, ids), end regions, start and goal on a map axis."""
    plan = result.plan
    draw_map(ax, grid, alpha=0.7)
    mask = plan.region_mask()
    ov = np.zeros((*grid.shape, 4))
    ov[mask] = (1.0, 0.85, 0.2, 0.35)
    ax.imshow(ov, extent=_extent(grid), interpolation="nearest")
    plt = _plt()
    colors = plt.get_cmap("tab20")
    hl = set(highlight or [])
    for n, c in enumerate(plan.corridors):
        col = colors(n % 20)
        med = np.asarray(c.median, dtype=float)
        left = _world_to_cells(grid, np.asarray(c.left))
        right = _world_to_cells(grid, np.asarray(c.right))
        lw = 3.0 if c.id in hl else 1.6
        ax.plot(med[:, 0], med[:, 1], color="red" if c.id in hl else "white", lw=lw)
        ax.plot(left[:, 0], left[:, 1], color=col, lw=0.8)
        ax.plot(right[:, 0], right[:, 1], color=col, lw=0.8)
        if label:
            mid = med[len(med) // 2]
            tag = c.id + ("*" if c.bidirectional else "")
            ax.annotate(
                tag,
                mid,
                fontsize=7,
                color="k",
                ha="center",
                va="center",
                bbox=dict(boxstyle="round,pad=0.15", fc=col, ec="none", alpha=0.85),
            )
    for r in plan.end_regions:
        ax.plot(*r.cell, "s", color="k", ms=3)
    ax.plot(*plan.start, "o", color="lime", ms=9, mec="k", label="start")
    ax.plot(*plan.goal, "*", color="gold", ms=15, mec="k", label="goal")


def _world_to_cells(grid, pts: np.ndarray) -> np.ndarray:
    if pts.size == 0:
        return pts.reshape(0, 2)
    return grid.world_to_cell_coords(pts)  # honours the map's yaw


def draw_topology(ax, plan) -> None:
    """The topological plan as a graph: corridor ends, intra (solid) and inter (dashed) edges."""
    import networkx as nx

    g = plan.graph
    pos = {}
    for n, data in g.nodes(data=True):
        if n == "start":
            pos[n] = plan.start
        elif n == "goal":
            pos[n] = plan.goal
        else:
            c = plan.corridor[data["corridor"]]
            med = np.asarray(c.median, dtype=float)
            k = max(
                0,
                min(len(med) - 1, len(med) // 5 if data["end"] == "entry" else -len(med) // 5 - 1),
            )
            pos[n] = tuple(med[k])
    pos = {k: (float(v[0]), -float(v[1])) for k, v in pos.items()}
    intra = [(u, v) for u, v, d in g.edges(data=True) if d["kind"] == "intra"]
    inter = [(u, v) for u, v, d in g.edges(data=True) if d["kind"] == "inter"]
    nx.draw_networkx_nodes(g, pos, ax=ax, node_size=18, node_color="tab:blue")
    nx.draw_networkx_nodes(
        g, pos, nodelist=["start", "goal"], ax=ax, node_size=60, node_color=["lime", "gold"]
    )
    nx.draw_networkx_edges(
        g,
        pos,
        edgelist=intra,
        ax=ax,
        width=1.6,
        edge_color="tab:red",
        arrowsize=8,
        connectionstyle="arc3,rad=0.08",
    )
    nx.draw_networkx_edges(
        g, pos, edgelist=inter, ax=ax, width=0.8, edge_color="0.4", style="dashed", arrowsize=6
    )
    for u, v, d in g.edges(data=True):
        if d["kind"] == "intra":
            (x0, y0), (x1, y1) = pos[u], pos[v]
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, d["corridor"], fontsize=6, ha="center")
    ax.set_title(
        f"Topological plan: {plan.num_sequences} sequences (red: crossings, dashed: connections)"
    )
    ax.set_axis_off()


def plot_plan(grid, result: Any, out: Path | str) -> None:
    """Map with the corridor plan and, beside it, the topological plan; to a PNG."""
    plt = _plt()
    plan = result.plan
    aspect = grid.height / max(grid.width, 1)
    wide = aspect < 0.8
    if wide:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(12, 2 * 12 * aspect + 1.5))
    else:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(16, 8 * aspect + 1))
    best = plan.best()
    draw_plan(a1, grid, result, highlight=best.corridors if best else None)
    a1.set_title(
        f"{grid.name or 'map'}: margin {plan.margin}, optimum {plan.optimal_cost:.1f} s, "
        f"{len(plan.corridors)} corridors, best in red (* = bidirectional)"
    )
    a1.legend(loc="lower right", fontsize=8)
    draw_topology(a2, plan)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)

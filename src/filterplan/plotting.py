"""Figures: navigation functions, corridor plans (map + topological plan), like the paper's.

matplotlib is imported here only, with the non-interactive Agg backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "plot_navigation",
    "plot_plan",
    "draw_map",
    "draw_plan",
    "draw_topology",
    "place_labels",
]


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


#: colours of the routes drawn on a plan figure, best first
ROUTE_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")


def draw_plan(ax, grid, result: Any, *, label: bool = True, routes: int = 5) -> list[Any]:
    """Region, corridors (their cells tinted, medians, ids) and the routes of the best sequences.

    ``result`` is a PlanningResult or a CorridorPlan. Each of the ``routes`` cheapest sequences
    is drawn as the grid path it stands for (``CorridorPlan.route``), one colour each, its cost
    in the legend. Returns the corridor labels (matplotlib texts).

    >>> draw_plan(ax, grid, plan_corridors_full(grid, s, g))  # doctest: +SKIP
    """
    plan = getattr(result, "plan", result)
    draw_map(ax, grid, alpha=0.7)
    part = plan.corridor_partition()
    tint = np.zeros((*grid.shape, 4))
    colors = _plt().get_cmap("tab20")
    for n in range(len(plan.corridors)):
        tint[part == n] = (*colors(n % 20)[:3], 0.28)
    tint[~plan.region_mask()] = 0.0
    ax.imshow(tint, extent=_extent(grid), interpolation="nearest")
    for c in plan.corridors:
        med = np.asarray(c.median, dtype=float)
        ax.plot(med[:, 0], med[:, 1], color="white", lw=0.9, alpha=0.9)
    for k, seq in enumerate(plan.sequences(limit=routes)):
        route = plan.route(seq, grid)
        cells = np.asarray(route.cells, dtype=float)
        ax.plot(
            cells[:, 0], cells[:, 1], color=ROUTE_COLOURS[k % len(ROUTE_COLOURS)],
            lw=2.6 if k == 0 else 1.8, alpha=0.95, label=f"{k + 1}: {route.cost:.1f} s",
        )  # fmt: skip
    ax.plot(*plan.start, "o", color="lime", ms=9, mec="k", label="start")
    ax.plot(*plan.goal, "*", color="gold", ms=15, mec="k", label="goal")
    texts = []
    if label:
        items = []
        for n, c in enumerate(plan.corridors):
            mid = np.asarray(c.median[len(c.median) // 2], dtype=float)
            tag = c.id + ("*" if c.bidirectional else "")
            items.append((mid, tag, colors(n % 20)))
        texts = place_labels(ax, items, fontsize=7)
    return texts


_LEADER = {"arrowstyle": "-", "lw": 0.5, "color": "0.3"}


def place_labels(ax, items, *, fontsize: float = 7) -> list[Any]:
    """Write labels at anchors (data coordinates), each moved to the nearest spot where its box
    overlaps no label placed before it (a leader line joins a moved label to its anchor).

    ``items``: (anchor (x, y), text, face colour). Returns the matplotlib texts.

    >>> place_labels(ax, [((10, 10), "c1", "w"), ((10, 10), "c2", "w")])  # doctest: +SKIP
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    boxes: list[Any] = []
    texts = []
    rings = [(0, 0)] + [
        (r * np.cos(a), r * np.sin(a))
        for r in range(10, 400, 10)
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)  # noqa: E501
    ]
    for anchor, text, face in items:
        for dx, dy in rings:
            t = ax.annotate(
                text, xy=anchor, xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                ha="center", va="center", zorder=5,
                bbox=dict(boxstyle="round,pad=0.15", fc=face, ec="none", alpha=0.9),
                arrowprops=None if (dx, dy) == (0, 0) else _LEADER,
            )  # fmt: skip
            box = t.get_window_extent(renderer).expanded(1.05, 1.1)
            if not any(box.overlaps(b) for b in boxes):
                boxes.append(box)
                texts.append(t)
                break
            t.remove()
    return texts


def _world_to_cells(grid, pts: np.ndarray) -> np.ndarray:
    if pts.size == 0:
        return pts.reshape(0, 2)
    return grid.world_to_cell_coords(pts)  # honours the map's yaw


def draw_topology(ax, plan) -> list[Any]:
    """The topological plan: end regions (nodes at their place on the map) joined by corridor
    crossings (arrows in every direction a sequence uses, bidirectional ones both ways), each
    labelled with its corridor id and crossing cost; labels never overlap. Returns the labels.

    >>> draw_topology(ax, plan)  # doctest: +SKIP
    """
    regions = {r.id: (float(r.cell[0]), -float(r.cell[1])) for r in plan.end_regions}
    for c in plan.corridors:
        a, b = regions[c.entry], regions[c.exit]
        for d in c.directions:
            src, dst = (a, b) if d == 1 else (b, a)
            ax.annotate(
                "", xy=dst, xytext=src, zorder=2,
                arrowprops=dict(arrowstyle="-|>", color="tab:red", lw=1.3, shrinkA=6, shrinkB=6,
                                connectionstyle="arc3,rad=0.12"),
            )  # fmt: skip
    xs = [p[0] for p in regions.values()]
    ys = [p[1] for p in regions.values()]
    ax.scatter(xs, ys, s=40, color="tab:blue", zorder=3)
    for rid, colour in ((plan.start_region, "lime"), (plan.goal_region, "gold")):
        ax.scatter(*regions[rid], s=120, color=colour, edgecolor="k", zorder=4)
    pad = 0.05 * max(np.ptp(xs) if xs else 1.0, np.ptp(ys) if ys else 1.0, 1.0)
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal")
    items: list[tuple[Any, str, str]] = [(regions[r.id], r.id, "#dde6f5") for r in plan.end_regions]
    for c in plan.corridors:
        pa, pb = np.asarray(regions[c.entry]), np.asarray(regions[c.exit])
        cost = c.cost if 1 in c.directions else c.backward_cost
        items.append(((pa + pb) / 2, f"{c.id} {cost:.0f}s", "#fbe3d6"))
    labels = place_labels(ax, items, fontsize=6.5)
    ax.set_title(
        f"Topological plan: {plan.num_sequences} sequences over {len(plan.corridors)} corridors"
    )
    ax.set_axis_off()
    return labels


def plot_plan(grid, result: Any, out: Path | str, *, routes: int = 5) -> None:
    """Map with the corridor plan and the routes of its best sequences, and beside it the
    topological plan; to a PNG (``result``: a PlanningResult or a CorridorPlan).

    >>> plot_plan(grid, result, "plan.png")  # doctest: +SKIP
    """
    plt = _plt()
    plan = getattr(result, "plan", result)
    aspect = grid.height / max(grid.width, 1)
    if aspect < 0.8:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(12, 2 * 12 * aspect + 2.5))
    else:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(16, 8 * aspect + 1))
    draw_plan(a1, grid, plan, routes=routes)
    a1.set_title(
        f"{grid.name or 'map'}: margin {plan.margin}, optimum {plan.optimal_cost:.1f} s, "
        f"{len(plan.corridors)} corridors, routes of the best {min(routes, plan.num_sequences)} "
        "sequences (* = bidirectional)"
    )
    a1.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    draw_topology(a2, plan)  # after the layout: labels are placed in final display coordinates
    fig.savefig(out, dpi=110)
    plt.close(fig)

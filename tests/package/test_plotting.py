"""Plan figures: the routes of the best sequences are drawn, and no two labels overlap."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from filterplan import CostGrid, plan_corridors  # noqa: E402
from filterplan.plotting import draw_plan, draw_topology, plot_plan  # noqa: E402
from tests.corridors.test_corridors import H, staged_map  # noqa: E402


def _overlaps(texts) -> list[tuple[str, str]]:
    fig = texts[0].figure
    r = fig.canvas.get_renderer()
    boxes = [(t.get_text(), t.get_window_extent(r)) for t in texts]
    return [
        (a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1 :] if ba.overlaps(bb)
    ]


def test_labels_do_not_overlap_and_routes_are_drawn(tmp_path):
    cost, _ = staged_map([[1.0, 1.2], [1.0, 1.1], [1.0, 1.3]])
    grid = CostGrid(cost)
    plan = plan_corridors(grid, (2, H // 2), (cost.shape[1] - 3, H // 2), "40%")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 8))
    labels = draw_plan(a1, grid, plan, routes=5)
    assert len(labels) == len(plan.corridors) and not _overlaps(labels)
    route_lines = [
        ln for ln in a1.get_lines() if ln.get_label()[:2] in {f"{k}:" for k in range(1, 6)}
    ]
    assert len(route_lines) == min(5, plan.num_sequences)
    best = plan.route(plan.best(), grid)
    assert np.array_equal(route_lines[0].get_xydata()[:, 0], [x for x, _ in best.cells])
    topo = draw_topology(a2, plan)
    assert len(topo) == len(plan.end_regions) + len(plan.corridors) and not _overlaps(topo)
    plt.close(fig)
    out = tmp_path / "plan.png"
    plot_plan(grid, plan, out)
    assert out.stat().st_size > 10_000

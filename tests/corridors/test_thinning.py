"""zhang_thinning is scikit-image's 2-D skeletonize, bit for bit (compared against it directly)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage
from skimage.morphology import skeletonize

from filterplan.corridors._thinning import zhang_thinning
from filterplan.corridors.skeleton import medial_skeleton


def assert_same(mask: np.ndarray) -> None:
    want = skeletonize(mask)
    got = zhang_thinning(mask)
    assert got.dtype == bool and got.shape == mask.shape
    diff = np.argwhere(got != want)
    assert not len(diff), f"{len(diff)} cells differ, first (row, col) {diff[:5].tolist()}"


def tiles(h: int, w: int) -> np.ndarray:
    """Every h x w binary image, side by side with one background cell between neighbours.

    A cell's verdict depends on its 3 x 3 neighbourhood only, so the tiles thin independently:
    one call checks all 2**(h*w) images.
    """
    n = 1 << (h * w)
    k = int(np.ceil(np.sqrt(n)))
    bits = (np.arange(n)[:, None] >> np.arange(h * w)) & 1
    cells = np.zeros((k * k, h + 1, w + 1), dtype=bool)
    cells[:n, :h, :w] = bits.reshape(n, h, w).astype(bool)
    return cells.reshape(k, k, h + 1, w + 1).transpose(0, 2, 1, 3).reshape(k * (h + 1), -1)


@pytest.mark.parametrize("shape", [(4, 4), (3, 5), (5, 3), (2, 8)])
def test_every_small_image(shape: tuple[int, int]) -> None:
    assert_same(tiles(*shape))


def _disc(n: int, r: float, cy: float, cx: float) -> np.ndarray:
    y, x = np.ogrid[:n, :n]
    return (y - cy) ** 2 + (x - cx) ** 2 <= r * r


def _designed() -> dict[str, np.ndarray]:
    shapes: dict[str, np.ndarray] = {}
    for n in (1, 2, 3, 5, 16):
        shapes[f"empty{n}"] = np.zeros((n, n), dtype=bool)
        shapes[f"full{n}"] = np.ones((n, n), dtype=bool)
    shapes["full_3x40"] = np.ones((3, 40), dtype=bool)
    shapes["full_40x2"] = np.ones((40, 2), dtype=bool)
    shapes["row"] = np.ones((1, 30), dtype=bool)
    shapes["column"] = np.ones((30, 1), dtype=bool)
    shapes["zero_rows"] = np.zeros((0, 7), dtype=bool)
    for y, x in [(0, 0), (0, 6), (6, 0), (6, 6), (3, 3), (0, 3)]:
        one = np.zeros((7, 7), dtype=bool)
        one[y, x] = True
        shapes[f"pixel_{y}_{x}"] = one
    for r in (1.5, 4, 9.3, 20):
        shapes[f"disc{r}"] = _disc(48, r, 23.5, 22)
    shapes["disc_edge"] = _disc(40, 18, 0, 25)  # cut by the array's edge
    shapes["ring"] = _disc(50, 20, 24, 25) & ~_disc(50, 12, 24, 25)
    shapes["thin_ring"] = _disc(50, 20, 24, 25) & ~_disc(50, 18.6, 24, 25)
    for h, w in [(1, 9), (2, 9), (3, 9), (4, 9), (7, 31), (20, 21), (2, 2)]:
        rect = np.zeros((h + 6, w + 6), dtype=bool)
        rect[3 : 3 + h, 3 : 3 + w] = True
        shapes[f"rect{h}x{w}"] = rect
    for t in (1, 2, 3, 6):
        ell = np.zeros((40, 40), dtype=bool)
        ell[5:35, 5 : 5 + t] = True
        ell[35 - t : 35, 5:35] = True
        shapes[f"L{t}"] = ell
        cross = np.zeros((41, 41), dtype=bool)
        cross[:, 20 - t // 2 : 20 - t // 2 + t] = True
        cross[20 - t // 2 : 20 - t // 2 + t, :] = True
        shapes[f"cross{t}"] = cross  # touches all four edges
    yy, xx = np.indices((24, 30))
    shapes["checkerboard"] = (yy + xx) % 2 == 0
    shapes["checker_blocks"] = (yy // 2 + xx // 3) % 2 == 0
    shapes["stripes"] = xx % 3 != 0
    shapes["diagonal"] = np.eye(20, dtype=bool) | np.eye(20, k=1, dtype=bool)
    shapes["anti_diagonal"] = np.fliplr(np.eye(20, k=2, dtype=bool))
    shapes["frame"] = ~np.pad(np.zeros((10, 14), dtype=bool), 2, constant_values=True)
    return shapes


DESIGNED = _designed()


@pytest.mark.parametrize("name", sorted(DESIGNED))
def test_designed_shapes(name: str) -> None:
    assert_same(DESIGNED[name])
    for k in (1, 2, 3):  # every orientation: the table is not symmetric
        assert_same(np.rot90(DESIGNED[name], k).copy())
    assert_same(DESIGNED[name][:, ::-1].copy())


@st.composite
def masks(draw: st.DrawFn) -> np.ndarray:
    h = draw(st.integers(1, 80))
    w = draw(st.integers(1, 80))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["noise", "gauss", "box", "open"]))
    if kind == "noise":
        mask = rng.random((h, w)) < draw(st.floats(0.02, 1.0))
    elif kind == "gauss":
        field = ndimage.gaussian_filter(rng.random((h, w)), draw(st.floats(0.5, 6.0)))
        mask = field > np.quantile(field, draw(st.floats(0.05, 0.95)))
    elif kind == "box":
        field = ndimage.uniform_filter(rng.random((h, w)), draw(st.integers(2, 9)))
        mask = field > np.quantile(field, draw(st.floats(0.05, 0.95)))
    else:  # blobs with holes: an opened noise field
        mask = ndimage.binary_opening(rng.random((h, w)) < draw(st.floats(0.3, 0.9)))
    if draw(st.booleans()):  # away from the edges too, not only touching them
        mask = np.pad(mask, draw(st.integers(1, 3)))
    return mask


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(masks())
def test_random_masks(mask: np.ndarray) -> None:
    assert_same(mask)


@settings(max_examples=150, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_arbitrary_small_arrays(mask: np.ndarray) -> None:
    assert_same(mask)


def test_large_realistic_mask() -> None:
    rng = np.random.default_rng(7)
    field = ndimage.gaussian_filter(rng.random((600, 600)), 8)
    mask = field > np.quantile(field, 0.4)
    mask &= ~(ndimage.gaussian_filter(rng.random((600, 600)), 3) > 0.53)  # small holes
    assert 0.3 < mask.mean() < 0.7
    assert_same(mask)


def test_non_bool_input() -> None:
    rng = np.random.default_rng(3)
    values = (rng.random((30, 30)) < 0.7) * rng.integers(1, 5, (30, 30))
    assert_same(values.astype(np.uint8))
    assert_same(values.astype(np.float64))
    assert (zhang_thinning(values.astype(np.float32)) == skeletonize(values > 0)).all()


def test_rejects_other_dimensions() -> None:
    with pytest.raises(ValueError):
        zhang_thinning(np.ones((3, 3, 3), dtype=bool))
    with pytest.raises(ValueError):
        zhang_thinning(np.ones(5, dtype=bool))


def test_medial_skeleton_unchanged() -> None:
    rng = np.random.default_rng(11)
    mask = ndimage.gaussian_filter(rng.random((120, 90)), 4) > 0.5
    skel, _ = medial_skeleton(mask)
    assert (skel == (skeletonize(np.pad(mask, 1))[1:-1, 1:-1] & mask)).all()

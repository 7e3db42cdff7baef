"""Run-length codes of the plan file (filterplan.corridors.parts)."""

from __future__ import annotations

import numpy as np
import pytest

from filterplan.corridors.parts import labels_decode, labels_encode, rle_decode, rle_encode
from filterplan.errors import InputError


@pytest.mark.parametrize("seed", range(6))
def test_codes_give_back_the_raster(seed):
    """Random rasters, sparse and dense, with runs across row ends: decode(encode(x)) == x,
    and the codes are as short as the runs (no two neighbouring runs of one value)."""
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(1, 40)), int(rng.integers(1, 40)))
    labels = np.where(rng.random(shape) < 0.3, rng.integers(0, 4, shape), -1).astype(np.int32)
    labels[: shape[0] // 2] = rng.integers(-1, 2)  # long runs too
    code = labels_encode(labels)
    assert np.array_equal(labels_decode(code, shape), labels)
    values = code[0::2]
    assert all(a != b for a, b in zip(values, values[1:], strict=False))
    mask = labels >= 0
    runs = rle_encode(mask)
    assert np.array_equal(rle_decode(runs, shape), mask)
    assert all(r > 0 for r in runs[1:])


def test_a_code_for_another_size_is_refused():
    code = labels_encode(np.zeros((3, 4), dtype=np.int32))
    with pytest.raises(InputError, match="12 cells, expected 20"):
        labels_decode(code, (4, 5))
    with pytest.raises(InputError, match="expected 20"):
        rle_decode(rle_encode(np.ones((3, 4), bool)), (4, 5))

"""NumPy cost grids: round trip and every bad array."""

from __future__ import annotations

import numpy as np
import pytest

from filterplan.errors import InputError
from filterplan.maps.grid import CostGrid
from filterplan.maps.npy import load_npy, save_npy


def _save(tmp_path, arr, name="c.npy", **kw):
    p = tmp_path / name
    np.save(p, arr, **kw)
    return p


def test_round_trip(tmp_path):
    cost = np.array([[1.0, np.inf, 0.25], [3.0, 2.0, np.inf]])
    p = save_npy(CostGrid(cost, resolution=0.2), tmp_path / "g.npy")
    g = load_npy(p, resolution=0.2)
    np.testing.assert_array_equal(g.cost, cost)
    assert g.obstacles.tolist() == [[False, True, False], [False, False, True]]
    assert g.resolution == 0.2 and g.name == "g"
    assert load_npy(p).resolution == 1.0


def test_integer_and_float32_arrays(tmp_path):
    assert load_npy(_save(tmp_path, np.array([[1, 2], [3, 4]], np.int16))).cost.tolist() == [
        [1.0, 2.0],
        [3.0, 4.0],
    ]
    g = load_npy(_save(tmp_path, np.array([[0.5, np.inf]], np.float32), "f.npy"))
    assert g.cost.dtype == np.float64 and g.cost.tolist() == [[0.5, np.inf]]


def test_fortran_order(tmp_path):
    arr = np.asfortranarray(np.arange(1.0, 7.0).reshape(2, 3))
    np.testing.assert_array_equal(load_npy(_save(tmp_path, arr)).cost, arr)


@pytest.mark.parametrize(
    ("arr", "expected"),
    [
        (np.array([[1.0, np.nan]]), "c.npy: cost grid has 1 NaN cost(s)"),
        (np.array([[1.0, -2.0]]), "non-positive cost -2.0 at cell (1, 0)"),
        (np.array([[1.0], [0.0]]), "non-positive cost 0.0 at cell (0, 1)"),
        (np.ones((2, 2, 2)), "c.npy: expected a 2-D array, got shape (2, 2, 2)"),
        (np.ones(4), "c.npy: expected a 2-D array, got shape (4,)"),
        (np.ones((0, 3)), "c.npy: cost grid must be a non-empty 2-D array"),
        (np.ones((2, 2), bool), "c.npy: array dtype bool is not a plain number type"),
        (np.ones((2, 2), complex), "c.npy: array dtype complex128 is not a plain number type"),
        (np.array([["a", "b"]]), "c.npy: array dtype <U1 is not a plain number type"),
        (np.zeros((2, 2), [("a", "f8"), ("b", "f8")]), "is not a plain number type"),
    ],
)
def test_bad_arrays(tmp_path, arr, expected):
    with pytest.raises(InputError) as err:
        load_npy(_save(tmp_path, arr))
    assert expected in str(err.value)
    assert str(err.value).startswith("c.npy: ")


def test_object_array_is_refused_without_unpickling(tmp_path):
    p = _save(tmp_path, np.array([[1.0, None]], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="c.npy: array dtype object is not a plain number type"):
        load_npy(p)


def test_not_npy_files(tmp_path):
    (tmp_path / "text.npy").write_text("1 2 3\n")
    with pytest.raises(InputError, match="text.npy: not a valid .npy file"):
        load_npy(tmp_path / "text.npy")
    full = _save(tmp_path, np.ones((100, 100)), "cut.npy")
    full.write_bytes(full.read_bytes()[:2000])
    with pytest.raises(InputError, match="cut.npy: cannot read .npy array"):
        load_npy(full)
    np.savez(tmp_path / "z.npz", a=np.ones((2, 2)))
    with pytest.raises(InputError, match="z.npz: not a valid .npy file"):
        load_npy(tmp_path / "z.npz")
    with pytest.raises(InputError, match="map file not found"):
        load_npy(tmp_path / "none.npy")
    with pytest.raises(InputError, match="is a directory"):
        load_npy(tmp_path)


def test_max_cells_checked_before_loading(tmp_path):
    p = _save(tmp_path, np.ones((30, 40)))
    with pytest.raises(InputError, match="c.npy: map has 1200 cells, over the limit of 1000"):
        load_npy(p, max_cells=1000)


def test_bad_resolution(tmp_path):
    with pytest.raises(InputError, match="c.npy: resolution must be >= 1e-06 m/cell"):
        load_npy(_save(tmp_path, np.ones((2, 2))), resolution=-1)


def test_save_suffix(tmp_path):
    with pytest.raises(InputError, match="written as .npy"):
        save_npy(CostGrid([[1.0]]), tmp_path / "x.npz")

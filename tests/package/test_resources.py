"""filterplan.resources: packaged domains through importlib.resources, the external data folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from filterplan.errors import InputError
from filterplan.resources import DATA_ENV, data_dir, data_path, domain_path, source_checkout

ROOT = Path(__file__).resolve().parents[2]


def test_packaged_domains_are_the_browsable_ones():
    # in a checkout the packaged folder is domains/ itself: one copy of every file
    for sub in ("outdoor", "scenarios"):
        assert domain_path(sub).resolve() == (ROOT / "domains" / sub).resolve()
    assert (
        domain_path("outdoor", "outdoor.png").read_bytes()
        == (ROOT / "domains" / "outdoor" / "outdoor.png").read_bytes()
    )


def test_missing_packaged_file_is_named():
    with pytest.raises(InputError, match="'scenarios/nope.yaml' not found"):
        domain_path("scenarios", "nope.yaml")


def test_source_checkout_is_this_repository():
    assert source_checkout() == ROOT


def test_environment_variable_wins(monkeypatch, tmp_path):
    (tmp_path / "dfki_test_track").mkdir()
    monkeypatch.setenv(DATA_ENV, str(tmp_path))
    assert data_dir() == tmp_path
    assert data_path("dfki_test_track") == tmp_path / "dfki_test_track"
    assert data_path("movingai") is None


def test_wrong_environment_variable_is_an_error(monkeypatch, tmp_path):
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "missing"))
    with pytest.raises(InputError, match=f"^{DATA_ENV}=.*missing is not a folder$"):
        data_dir()
    (tmp_path / "file").write_text("x")
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "file"))
    with pytest.raises(InputError, match="is not a folder"):
        data_path("dfki_test_track")


def test_default_is_shared_data_beside_the_checkout(monkeypatch):
    monkeypatch.delenv(DATA_ENV, raising=False)
    expected = ROOT.parent / "shared" / "data"
    if expected.is_dir():
        assert data_dir() == expected
    else:
        assert data_dir() is None
        with pytest.raises(InputError, match=f"set {DATA_ENV}"):
            data_dir(required=True)


def test_installed_copy_looks_beside_the_current_folder(monkeypatch, tmp_path):
    # outside a checkout ../shared/data is taken relative to the current folder
    import filterplan.resources as resources

    monkeypatch.delenv(DATA_ENV, raising=False)
    monkeypatch.setattr(resources, "source_checkout", lambda: None)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert data_dir() is None
    (tmp_path / "shared" / "data").mkdir(parents=True)
    assert data_dir() == tmp_path / "shared" / "data"

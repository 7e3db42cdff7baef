"""Shared fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from filterplan.resources import DATA_ENV, data_dir

# $FILTERPLAN_DATA, else ../shared/data beside the checkout: the resolver the demo and bench use
SHARED_DATA = data_dir() or Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The external data folder (filterplan.resources.data_dir); skips when absent, fails
    instead when CI=true."""
    if not SHARED_DATA.is_dir():
        message = f"shared data folder {SHARED_DATA} not found (set {DATA_ENV})"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return SHARED_DATA

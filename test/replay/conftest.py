"""Fixtures of the replay tests (helpers in replay_helpers.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from replay_helpers import write_float64_bag


@pytest.fixture(scope="session")
def flight_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """60 s of entry at 50 Hz per input, with /clock (read-only for the tests)."""
    return write_float64_bag(tmp_path_factory.mktemp("flight") / "entry")

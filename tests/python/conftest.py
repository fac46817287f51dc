"""Shared fixtures: the repository root and a built navigation core."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session", autouse=True)
def core_library() -> Path:
    """Builds build/librins.so if this checkout lacks it (make is idempotent)."""
    subprocess.run(["make", "-s", "-C", str(REPO), "lib"], check=True, capture_output=True)
    return REPO / "build" / "librins.so"

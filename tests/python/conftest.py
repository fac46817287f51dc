"""Shared fixtures: the repository root, a built navigation core, the 10-minute SIL reference."""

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


@pytest.fixture(scope="session")
def ten_minute_sil():
    """Scheme 3 for 10 simulated minutes and its SIL telemetry (sil_support.py),
    computed once per session (once per worker under pytest-xdist) for every
    10-minute HIL run that is compared with it bit for bit."""
    from sil_support import paper, sil_reference

    return sil_reference(paper(600.0))


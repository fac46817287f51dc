"""Shared fixtures: the repository root, a built navigation core, the 10-minute SIL reference."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from rins.build_lock import run_make

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session", autouse=True)
def core_library() -> Path:
    """Builds build/librins.so if this checkout lacks it (make is idempotent)."""
    run_make(REPO, "lib", check=True, capture_output=True)
    return REPO / "build" / "librins.so"


@pytest.fixture(scope="session")
def ten_minute_sil():
    """Scheme 3 for 10 simulated minutes and its SIL telemetry (sil_support.py),
    computed once per session (once per worker under pytest-xdist) for every
    10-minute HIL run that is compared with it bit for bit."""
    from sil_support import paper, sil_reference

    return sil_reference(paper(600.0))


# ------------------------------------------------- two workers (make test-py)
#
# make test-py runs the tests on two pytest-xdist workers (--dist loadgroup).
# The longest go first, each on a worker of its own, while the rest fill the
# other worker: the SocketCAN VM (10 simulated minutes in each of two parts
# under software emulation), then the 10 minutes on the emulated board.
LONGEST_FIRST = (
    "test_socketcan_vcan.py::test_ten_minutes_over_socketcan_vcan0_lose_nothing_and_equal_sil",
    "test_mcu.py::test_ten_minutes_on_the_mcu_lose_nothing_and_equal_sil_to_the_bit",
)
# Modules whose tests share an expensive module-scoped fixture (a Monte Carlo
# campaign, an experiment, a SIL run, a Dask cluster or scheduler) stay on one
# worker, which computes it once.
ONE_WORKER_MODULES = ("test_calibration.py", "test_experiment.py", "test_outputs.py", "test_sweep.py")


def _rank(item: pytest.Item) -> int:
    name = f"{item.path.name}::{item.name}"
    return next((i for i, first in enumerate(LONGEST_FIRST) if name == first), len(LONGEST_FIRST))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
    items.sort(key=_rank)  # stable: otherwise in the order collected


@pytest.fixture(autouse=True)
def _exclusive_runs_alone(request: pytest.FixtureRequest) -> None:
    """A test marked `exclusive` changes the checkout's build (it edits a core
    source): no other test may run meanwhile.  make test-py runs them first,
    alone (pytest -m exclusive), and the rest after on two workers."""
    if request.node.get_closest_marker("exclusive") and os.environ.get("PYTEST_XDIST_WORKER"):
        pytest.fail("an exclusive test runs alone, not on a pytest-xdist worker: pytest -m exclusive "
                    "(make test-py does)")

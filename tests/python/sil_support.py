"""The SIL reference the HIL tests compare with, bit for bit: the same
scenario and seed run through the shared library (build/librins.so) and
converted by the core's own telemetry function.  The 10-minute reference of
scheme 3 is a session fixture (conftest.py: ten_minute_sil), computed once
for the HIL runs over UDP, through the CAN proxy, on the board and over
SocketCAN (the VM test hands it to the guest as a file)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rins import core
from rins.sil import nav_config
from rins.sim import scenario as sc
from rins.sim.simulation import Simulation

REPO = Path(__file__).resolve().parents[2]
TELEMETRY_EVERY = 10  # 10 Hz telemetry at 100 Hz


def paper(duration_s: float, scheme: str = "scheme3") -> sc.Scenario:
    return replace(sc.load(REPO / "scenarios" / "paper" / f"{scheme}.toml"), duration_s=duration_s)


def sil_telemetry_rows(s: sc.Scenario, every: int = TELEMETRY_EVERY) -> np.ndarray:
    """The SIL run's telemetry records (rins_telemetry_t), one per `every` steps."""
    sim = Simulation(s, chunk_steps=50_000)
    nav = core.Navigator(nav_config(s, sim.initial_encoder_rad))
    sols = np.concatenate([nav.run(c.gyro_counts, c.accel_counts, c.encoder_rad, every).solutions for c in sim])
    return core.telemetry(sols, (s.initial.latitude_rad, s.initial.longitude_rad, s.initial.height_m))


def by_time_boot_ms(rows: np.ndarray) -> dict[int, np.void]:
    return {int(t["time_boot_ms"]): t for t in rows}


def sil_telemetry(s: sc.Scenario, every: int = TELEMETRY_EVERY) -> dict[int, np.void]:
    """The SIL run's telemetry keyed by time_boot_ms (what a MAVLink message carries)."""
    return by_time_boot_ms(sil_telemetry_rows(s, every))


class SilReference(NamedTuple):
    scenario: sc.Scenario
    rows: np.ndarray  # sil_telemetry_rows(scenario)
    by_time: dict[int, np.void]  # the same keyed by time_boot_ms


def sil_reference(s: sc.Scenario) -> SilReference:
    rows = sil_telemetry_rows(s)
    return SilReference(s, rows, by_time_boot_ms(rows))

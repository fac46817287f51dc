"""A recorded IMU log through the firmware (`rins replay LOG --firmware`):
the HIL run (run.py, lock-step, exactly as `rins hil`) with the log's
samples (sources.LoggedSamples) instead of the simulator's, its rows
compared with the log's truth, the scenario's or none (truth.py), in a run
folder of kind "replay".  The scenario describes the unit and the
firmware's configuration, as for the replay through the SIL core
(host/replay.py, whose initial encoder and truth rules these are).

The log's turntable readings are what the firmware gets; the TT_COMMANDs
it issues cannot move a recorded table: they are acknowledged as in any
run, counted (run.json host.tt_commands) and not applied (commands: [],
turntable: "recorded")."""

from __future__ import annotations

from dataclasses import replace

from ...io.imu_log import ImuLog, runs_past_truth
from ...replay import check_truth, initial_encoder_rad
from ...sim import scenario as sc
from .options import HilOptions, HilResult
from .run import HilRun
from .sources import LoggedSamples
from .truth import TruthSource


def replay_run(scenario: sc.Scenario, log: ImuLog, truth: str, options: HilOptions) -> tuple[HilRun, LoggedSamples]:
    """The HIL run of the log (not started: run() it), and its samples (their counts)."""
    check_truth(log, truth)
    if truth == "scenario" and log.samples is not None and log.samples * scenario.step_s > scenario.duration_s + 1e-9:
        raise ValueError(runs_past_truth(log.path, scenario.duration_s))  # known before the firmware starts
    source = LoggedSamples(log, scenario, initial_encoder_rad(scenario, log, truth),
                           end_s=scenario.duration_s if truth == "scenario" else None)
    truth_source = TruthSource("log", log.path) if truth == "log" else TruthSource(truth)
    options = replace(options, kind="replay", name=options.name or log.path.stem, truth=truth_source)
    return HilRun(scenario, options, source), source


def replay_through_firmware(scenario: sc.Scenario, log: ImuLog, truth: str, options: HilOptions) -> HilResult:
    """The whole run of the log through the firmware (see replay_run)."""
    run, _ = replay_run(scenario, log, truth, options)
    return run.run()

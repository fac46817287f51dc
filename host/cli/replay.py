"""`rins replay LOG --scenario S.toml`: a recorded IMU log through the
navigation core (SIL), errors against the log's truth when it has one
(log schema: docs/outputs.md; the library: host/replay.py)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .arguments import TABLE_FORMATS, add_command, add_format_option, load_scenario
from .errors import EXIT_OK, CliError
from .outputs import prepare_outputs
from .progress import progress_bar


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "replay", run, help="a recorded IMU log (CSV/Parquet table or CAN log) through the core")
    p.add_argument("log", type=Path, help="a table of samples (.csv, .parquet) or a CAN log (.log, .asc, .blf, ...)")
    p.add_argument("--scenario", type=Path, required=True,
                   help="the unit: installation, lsb, rate, initial state, what the navigation is told")
    p.add_argument("--truth", choices=("auto", "log", "scenario", "none"), default="auto",
                   help="errors against the log's truth columns (auto: when it has them); 'scenario': the log "
                        "was recorded from this simulator and scenario (e.g. rins hil's can.log), so the truth and "
                        "the turntable's reading at t = 0 are the scenario's; or none")
    p.add_argument("--duration", help="the scenario's duration (the end of its trajectory, for --truth scenario)")
    p.add_argument("--out", type=Path, help="run folder: navigation (and error, truth) tables and run.json")
    add_format_option(p)
    p.add_argument("--json", type=Path, help="write the summary as JSON here")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--firmware", action="store_true",
                   help="through the firmware over the HIL link (not available yet)")


def run(args: argparse.Namespace) -> int:
    if args.firmware:
        raise CliError("--firmware is not available yet (the HIL run object is being reworked)",
                       "replay through the core without --firmware")
    s = load_scenario(args.scenario, args.duration)

    from ..io.imu_log import open_imu_log
    from ..io.table import TableError

    try:
        log = open_imu_log(args.log, s)
    except TableError as exc:
        raise CliError(str(exc), "see docs/outputs.md for the log schema") from None
    truth = args.truth if args.truth != "auto" else ("log" if log.has_truth else "none")
    if truth == "log" and not log.has_truth:
        raise CliError(f"--truth log: {args.log} has no truth columns",
                       "add lat_deg ... yaw_deg, or use --truth scenario / none")
    prepare_outputs(folders={"--out": args.out}, files={"--json": args.json})

    from ..io.navigation import format_summary
    from ..io.runs import RunRecorder
    from ..io.vocabulary import SIL_RESOLUTION
    from ..replay import replay

    metadata = {"log": str(args.log), "log_kind": log.kind, "scenario": str(args.scenario), "truth": truth}
    tables = ("errors", "navigation", "truth") if truth != "none" else ("navigation",)
    with RunRecorder(args.out, "replay", args.log.stem, SIL_RESOLUTION, TABLE_FORMATS[args.table_format], metadata,
                     tables) as rec, progress_bar(log.samples, f"replay {args.log.name}", "sample",
                                                  args.no_progress) as bar:
        try:
            result = replay(s, log, rec, truth, progress=bar.update)
        except (TableError, ValueError) as exc:  # a bad row further down the log
            raise CliError(str(exc)) from None
        counts = {"samples": result.steps, "samples_rejected": result.samples_rejected,
                  "encoder_rejected": result.encoder_rejected, **log.counts}
        info = rec.finish(extra={"counts": counts, "notes": log.notes})
    for note in log.notes:
        print(f"note: {note}")
    figures = (format_summary(info["summary"], SIL_RESOLUTION) if info["summary"] else
               "no truth: navigation only")
    print(f"{args.log.name}: {result.steps} samples, {result.outputs} outputs; {figures}")
    if result.samples_rejected or result.encoder_rejected:
        print(f"note: the core rejected {result.samples_rejected} samples and {result.encoder_rejected} encoder readings")
    if args.out:
        print(f"run folder: {args.out} ({', '.join(tables)} as {args.table_format}; run.json)")
    if args.json:
        args.json.write_text(json.dumps({"log": str(args.log), **(info["summary"] or {}), **counts}, indent=2) + "\n")
    return EXIT_OK

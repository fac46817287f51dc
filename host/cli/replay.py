"""`rins replay LOG --scenario S.toml`: a recorded IMU log through the
navigation core (SIL), or with --firmware through build/rins-fw over the
HIL link (lock-step, as `rins hil`), errors against the log's truth when
it has one (log schema: docs/outputs.md; the libraries: host/replay.py,
host/link/hil/replay.py)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .arguments import TABLE_FORMATS, add_command, add_format_option, load_scenario, number
from .errors import EXIT_CHECK_FAILED, EXIT_ENVIRONMENT, EXIT_OK, CliError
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
                   help="through build/rins-fw over the HIL link, lock-step as rins hil (the navigation at "
                        "MAVLink's resolution; the firmware's turntable commands are counted, not applied: a "
                        "recorded table does not move)")
    p.add_argument("--can", help="with --firmware: 'udp' (cannelloni on 127.0.0.1, default) or socketcan:IFNAME")
    p.add_argument("--speed", type=number(0.0, 1000.0, "0 (as fast as possible) .. 1000"),
                   help="with --firmware: 1 = the log's own pace (real time), 0 = as fast as possible (default)")


def run(args: argparse.Namespace) -> int:
    for option, value in (("--can", args.can), ("--speed", args.speed)):
        if value is not None and not args.firmware:
            raise CliError(f"{option} {value}: only with --firmware (the HIL link's)",
                           f"add --firmware, or leave {option} out")
    s = load_scenario(args.scenario, args.duration)
    if args.firmware:
        _check_transport(args.can or "udp")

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
    if args.firmware:
        return _through_firmware(args, s, log, truth)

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
        print(f"note: the core rejected {result.samples_rejected} samples and {result.encoder_rejected} "
              "encoder readings")
    if args.out:
        print(f"run folder: {args.out} ({', '.join(tables)} as {args.table_format}; run.json)")
    if args.json:
        args.json.write_text(json.dumps({"log": str(args.log), **(info["summary"] or {}), **counts}, indent=2) + "\n")
    return EXIT_OK


def _check_transport(spec: str) -> None:
    from ..link.hil import BusUnavailable, check_can_transport

    try:
        check_can_transport(spec)
    except BusUnavailable as exc:
        raise CliError(exc.what, exc.how_to_fix, EXIT_ENVIRONMENT) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _through_firmware(args: argparse.Namespace, s, log, truth: str) -> int:
    """--firmware: the log through build/rins-fw over the HIL link (host/link/hil/replay.py)."""
    from ..io.navigation import format_summary
    from ..io.table import TableError
    from ..io.vocabulary import MAVLINK_RESOLUTION
    from ..link.hil import HilError, HilInterrupted, HilOptions
    from ..link.hil.replay import replay_run
    from ..link.hil.run import kept_rows
    from ..link.mavlink_monitor import PortInUse

    metadata = {"log": str(args.log), "log_kind": log.kind, "scenario": str(args.scenario), "truth": truth,
                "through": "firmware"}
    options = HilOptions(can=args.can or "udp", speed=args.speed or 0.0, out=args.out,
                         formats=TABLE_FORMATS[args.table_format], metadata=metadata, can_log="off")
    try:
        hil_run, samples = replay_run(s, log, truth, options)
    except FileNotFoundError:
        raise CliError(f"no firmware at {options.firmware}", "build it: make all", EXIT_ENVIRONMENT) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    with progress_bar(log.samples, f"replay {args.log.name} through {hil_run.device.label}", "sample",
                      args.no_progress) as bar:
        try:
            result = hil_run.run(progress=bar.update)
        except (TableError, ValueError) as exc:  # a bad row further down the log: the rows so far kept
            raise CliError(str(exc), _kept(exc)) from None
        except HilError as exc:
            raise CliError(str(exc), _kept(exc) or "see docs/hil.md", EXIT_ENVIRONMENT) from None
        except PortInUse as exc:
            raise CliError(f"MAVLink port {exc.port} is in use", "run again (an ephemeral port is chosen)",
                           EXIT_ENVIRONMENT) from None
        except HilInterrupted as exc:  # one line, as rins replay's without --firmware
            interrupted = KeyboardInterrupt()
            if args.out is not None and exc.result.rows:
                interrupted.add_note(f"{kept_rows({'summary': exc.result.navigation}, exc.result.rows)} kept in "
                                     f"{args.out}, marked incomplete")
            raise interrupted from None
    for note in log.notes:
        print(f"note: {note}")
    figures = (format_summary(result.navigation, MAVLINK_RESOLUTION) if result.navigation else
               "no truth: navigation only" if truth == "none" else "no GLOBAL_POSITION_INT with its ATTITUDE came")
    print(f"{args.log.name}: {result.samples_sent} samples through {result.transport}, lost {result.lost}; {figures}")
    print(f"note: turntable commands from the firmware: {result.host['tt_commands']}, counted, not applied "
          "(the log's encoder readings are the table)")
    if samples.counts["samples_rounded"] or samples.counts["samples_clipped"]:
        print(f"note: {samples.counts['samples_rounded']} samples rounded to whole counts, "
              f"{samples.counts['samples_clipped']} clipped to IMU_SAMPLE's 32 bits")
    if args.out:
        print(f"run folder: {args.out} (navigation{', truth, errors' if truth != 'none' else ''} as "
              f"{args.table_format}; run.json; telemetry.tlog)")
    if args.json:
        args.json.write_text(json.dumps({"log": str(args.log), "samples": result.samples_sent,
                                         **(result.navigation or {}), "lost": result.lost, **result.counts},
                                        indent=2) + "\n")
    if result.lost != 0:
        print(f"rins replay: {result.lost} samples lost", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _kept(exc: BaseException) -> str | None:
    """Where a failed run's rows were kept (its exception's notes), if anywhere."""
    return "; ".join(getattr(exc, "__notes__", [])) or None

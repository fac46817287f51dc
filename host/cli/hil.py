"""`rins hil SCENARIO`: the firmware as a virtual target on CAN, lock-step
with the simulator (docs/hil.md); its run folder as `rins sil`'s
(docs/outputs.md), with the MAVLink tlog and the candump log beside."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .arguments import TABLE_FORMATS, add_command, add_format_option, load_scenario, number
from .errors import EXIT_CHECK_FAILED, EXIT_ENVIRONMENT, EXIT_INTERRUPTED, EXIT_OK, CliError
from .outputs import prepare_outputs
from .progress import progress_bar

DEFAULT_GCS = "udp:127.0.0.1:14550"  # where MAVProxy (udpin) and QGroundControl (UDP autoconnect) listen


def add_parser(sub: argparse._SubParsersAction) -> None:
    from ..link.hil.injections import INJECTION_KINDS

    p = add_command(sub, "hil", run, help="the firmware as a virtual target on CAN, lock-step with the simulator")
    p.add_argument("scenario", type=Path)
    p.add_argument("--duration", help="override the scenario's duration, e.g. '10 min'")
    p.add_argument("--can", default="udp", help="'udp' (cannelloni on 127.0.0.1, default) or socketcan:IFNAME")
    p.add_argument("--target", choices=("linux", "mcu"), default="linux",
                   help="linux: build/rins-fw (default); mcu: the image on QEMU's Cortex-M7 board, SLCAN over its "
                        "UART (make mcu; docs/mcu.md)")
    p.add_argument("--attach", metavar="DEVICE",
                   help="drive a device under test the host does not start: udp:HOST:PORT[:LOCALPORT] (the device "
                        "at HOST:PORT sends to LOCALPORT, default PORT+1) or socketcan:IFNAME; start it with the "
                        "configuration of --write-config (docs/hil.md)")
    p.add_argument("--hello-timeout", type=number(0.1, 3600.0, "a time in [0.1, 3600] s"), default=None,
                   help="seconds to wait for the device's hello (default 10; 60 with --attach)")
    p.add_argument("--write-config", type=Path, metavar="FILE",
                   help="write the firmware configuration for the scenario to FILE and exit (for --attach)")
    p.add_argument("--window", type=number(1, 1000, "an integer in [1, 1000]", integer=True), default=None,
                   help="samples in flight before waiting for acks (default 128 over UDP, 32 over SocketCAN, "
                        "what the board's receive buffer holds for --target mcu)")
    p.add_argument("--speed", type=number(0.0, 1000.0, "0 (as fast as possible) .. 1000"), default=0.0,
                   help="1 = real time, 0 = as fast as possible (default)")
    p.add_argument("--mavlink", default="udpin:127.0.0.1:0",
                   help="where the MAVLink monitor listens (udpin:HOST:PORT; default an ephemeral port)")
    p.add_argument("--gcs", metavar="udp:HOST:PORT", default=None,
                   help="forward the firmware's MAVLink to a ground station listening there and its messages back "
                        f"(default {DEFAULT_GCS} with --speed 1, off otherwise)")
    p.add_argument("--no-gcs", action="store_true", help="no ground station forwarding, even with --speed 1")
    p.add_argument("--mavlink-key", type=Path, metavar="FILE",
                   help="MAVLink 2 signing on both sides with the key in FILE (64 hex digits, or a MAVProxy "
                        "passphrase; docs/hil.md)")
    p.add_argument("--inject", action="append", default=[], metavar="FAULT",
                   help="inject a fault: " + "; ".join(f"{k} ({v})" for k, v in INJECTION_KINDS.items()))
    p.add_argument("--out", type=Path, default=Path("out/hil"),
                   help="run folder (default out/hil): navigation, truth and error tables and run.json as rins sil "
                        "writes them, telemetry.tlog, the candump log, rins-fw.conf")
    add_format_option(p)
    p.add_argument("--can-log", choices=("auto", "plain", "gz", "off"), default="auto",
                   help="the candump log: can.log (plain), can.log.gz (gz), none (off); auto (default): plain for "
                        "runs up to an hour, none beyond")
    p.add_argument("--no-can-log", action="store_true", help="do not write the candump log (--can-log off)")
    p.add_argument("--json", type=Path, help="write the run's record (run.json) here too")
    p.add_argument("--no-progress", action="store_true")


def _options(args: argparse.Namespace, samples: int):
    """HilOptions from the command line, every value checked."""
    from ..link.hil import (
        AttachedDevice,
        BusUnavailable,
        HilOptions,
        check_can_transport,
        check_injections,
        parse_attach_spec,
        parse_injection,
    )
    from ..link.mavlink_monitor import parse_address, parse_gcs_address
    from ..link.signing import KeyFileError, read_key_file

    try:
        parse_address(args.mavlink)
    except ValueError:
        raise CliError(f"--mavlink {args.mavlink!r}: expected udpin:HOST:PORT, e.g. udpin:127.0.0.1:14551") from None
    gcs = args.gcs if args.gcs is not None else (DEFAULT_GCS if args.speed == 1 else None)
    if args.no_gcs:
        gcs = None
    if gcs is not None:
        try:
            parse_gcs_address(gcs)
        except ValueError as exc:
            raise CliError(f"--gcs: {exc}") from None
    if args.mavlink_key is not None:
        try:
            read_key_file(args.mavlink_key)
        except KeyFileError as exc:
            raise CliError(f"--mavlink-key {exc}", "see docs/hil.md, MAVLink signing") from None
        except OSError as exc:
            raise CliError(f"--mavlink-key {args.mavlink_key}: {exc.strerror}", "name a readable key file") from None
    device = None
    try:
        injections = [parse_injection(x) for x in args.inject]
        check_injections(injections, samples)
        if args.attach:
            device = AttachedDevice(parse_attach_spec(args.attach))
        else:
            check_can_transport(args.can)
    except BusUnavailable as exc:
        raise CliError(exc.what, exc.how_to_fix, EXIT_ENVIRONMENT) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.target == "mcu" and args.window is not None:
        from ..link.slcan import max_window

        if args.window > max_window():
            raise CliError(f"--window {args.window}: the board's SLCAN receive buffer holds {max_window()} samples",
                           f"use --window {max_window()} or less")
    if args.target == "mcu" and device is not None:
        raise CliError("--target mcu and --attach: the board is started by the run", "use one of them")
    return HilOptions(can=args.can, window=args.window, speed=args.speed, mavlink=args.mavlink, gcs=gcs,
                      mavlink_key=args.mavlink_key, injections=injections, out=args.out,
                      formats=TABLE_FORMATS[args.table_format], metadata={"scenario": str(args.scenario)},
                      can_log="off" if args.no_can_log else args.can_log, on_start=_print_addresses,
                      target=args.target, device=device,
                      hello_timeout_s=args.hello_timeout or (60.0 if device is not None else 10.0))


def _addresses_line(addresses: dict) -> str:
    line = (f"MAVLink: firmware {addresses.get('firmware', '(not heard)')} (GCS commands there), "
            f"monitor {addresses['monitor']}")
    if "gcs" in addresses:
        line += f", ground station {addresses['gcs']} (forwarded from {addresses['gcs_route']})"
    return line


def _print_addresses(addresses: dict) -> None:
    print(f"rins hil: {_addresses_line(addresses)}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from ..link.hil import HilError, HilInterrupted, HilRun
    from ..link.mavlink_monitor import PortInUse

    s = load_scenario(args.scenario, args.duration)
    if args.write_config is not None:
        return _write_config(s, args.write_config)
    opts = _options(args, s.n_steps)  # the telemetry streamed to disk, never kept (flat memory)
    try:
        hil_run = HilRun(s, opts)
    except FileNotFoundError as exc:
        if opts.target == "mcu":
            what, _, how = str(exc).partition(" (")
            raise CliError(what, how.rstrip(")") or "make mcu", EXIT_ENVIRONMENT) from None
        raise CliError(f"no firmware at {opts.firmware}", "build it: make all", EXIT_ENVIRONMENT) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    prepare_outputs(folders={"--out": args.out}, files={"--json": args.json})
    interrupted = False
    with progress_bar(s.n_steps, f"HIL {s.name}", "sample", args.no_progress) as bar:
        try:
            result = hil_run.run(progress=bar.update)
        except HilError as exc:
            kept = "; ".join(getattr(exc, "__notes__", []))  # a failed run's rows kept, marked incomplete
            raise CliError(str(exc), f"{kept}; see docs/hil.md" if kept else "see docs/hil.md",
                           EXIT_ENVIRONMENT) from None
        except PortInUse as exc:
            raise CliError(f"--mavlink {exc.address}: port {exc.port} is in use",
                           "choose a free one with --mavlink udpin:127.0.0.1:PORT, or leave --mavlink out for an "
                           "ephemeral port", EXIT_ENVIRONMENT) from None
        except HilInterrupted as exc:
            result, interrupted = exc.result, True
    _print_summary(result)
    print(f"run folder: {args.out} (navigation, truth, errors as {args.table_format}; run.json; telemetry.tlog)")
    if args.json:
        args.json.write_text((args.out / "run.json").read_text())
    if interrupted:
        kept = f"the first {result.navigation['duration_s']:g} s" if result.navigation else "no output row"
        print(f"rins hil: interrupted at sample {result.samples_sent} of {result.samples}: {result.transport} stopped, "
              f"{kept} kept in {args.out}" + (f" and {args.json}" if args.json else "") + ", marked incomplete",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.lost != 0:
        print(f"rins hil: {result.lost} samples lost", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _write_config(s, path: Path) -> int:
    """--write-config: the configuration an attached firmware must run."""
    from ..link.hil import HilRun

    prepare_outputs(files={"--write-config": path})
    path.write_text(HilRun.config_text_for(s))
    print(f"rins hil: firmware configuration for '{s.name}' written to {path}")
    return EXIT_OK


def _faults(result) -> str:
    from ..io.faults import describe_faults

    return describe_faults(int(result.firmware.get("faults_seen", 0)))


def _print_summary(result) -> None:
    from ..io.navigation import format_summary
    from ..io.vocabulary import MAVLINK_RESOLUTION

    fw = result.firmware
    print(f"{result.scenario}: {result.samples} samples over {result.transport} in {result.wall_s:.2f} s "
          f"({result.realtime_factor:.0f}x real time); MAVLink: {result.telemetry_messages} messages, "
          f"{result.telemetry_lost} lost")
    print(f"  frames: host sent {result.host['frames_sent']}, received {result.host['frames_received']}; "
          f"lost {result.lost}; firmware: IMU received {fw.get('imu_received')}, missing {fw.get('imu_missing')}, "
          f"duplicate {fw.get('imu_duplicate')}, out of order {fw.get('imu_out_of_order')}, "
          f"reordered {fw.get('imu_reordered')}, timeouts {fw.get('imu_timeouts')}, encoder stale "
          f"{fw.get('encoder_stale')}, jumps {fw.get('encoder_jump')}, unknown {fw.get('unknown_frames')}, "
          f"malformed {fw.get('malformed_frames')}; host: acks {result.host['acks']}, asked again "
          f"{result.host['ack_requests']}, unknown {result.host['unknown_frames']}")
    print(f"  faults seen: {_faults(result)}")
    log = result.files.get("can_log")
    print(f"  candump log: {log}" if log else
          "  candump log: none (--can-log auto writes it for runs up to an hour; --can-log gz for can.log.gz)")
    if result.navigation:
        print(f"  navigation vs truth (MAVLink, ENU): {format_summary(result.navigation, MAVLINK_RESOLUTION)}")
    else:
        print("  navigation vs truth: no GLOBAL_POSITION_INT with its ATTITUDE came")
    if result.telemetry_positions_without_attitude:
        print(f"  {result.telemetry_positions_without_attitude} GLOBAL_POSITION_INT without the ATTITUDE of their "
              "instant: not in the tables")
    mav = result.mavlink
    if mav:
        print(f"  {_addresses_line(mav['addresses'])}")
        if "gcs" in mav["addresses"]:
            fw = mav["forwarded"]
            print(f"  ground station: {fw['to_gcs']} datagrams forwarded to it, {fw['from_gcs']} from it")
        if "signatures" in mav:
            s, r = mav["signatures"], mav["firmware_rejected"]
            print(f"  signing: firmware's messages {s['good']} correctly signed, {s['bad']} wrongly, "
                  f"{s['unsigned']} unsigned; the firmware rejected {r['unsigned']} unsigned and "
                  f"{r['bad_signature']} wrongly signed")
    if result.alignment:
        from ..link.hil import format_alignment_from_telemetry

        print(format_alignment_from_telemetry(result.scenario, result.alignment))
    for text in result.statustext:
        print(f"  STATUSTEXT: {text}")
    board = fw.get("board")
    if board:
        cpu, uart = board.get("cpu", {}), board.get("uart", {})
        if "instructions_per_step" in cpu:
            print(f"  board: {cpu['instructions_per_step']:.0f} instructions per step (QEMU -icount), "
                  f"UART0 receive high water {uart.get('can_rx_high_water')} of {uart.get('can_rx_capacity')} bytes, "
                  f"{uart.get('can_rx_dropped', 0)} dropped")

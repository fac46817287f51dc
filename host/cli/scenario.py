"""`rins scenario check FILE...`: validate scenario files and say what they mean."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .arguments import add_command, load_scenario
from .errors import EXIT_OK, EXIT_USAGE, CliError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenario", help="scenario files")
    s = p.add_subparsers(dest="what", required=True)
    c = add_command(s, "check", run_check, help="validate scenario files and print what they mean")
    c.add_argument("files", nargs="+", type=Path)


def run_check(args: argparse.Namespace) -> int:
    """One line per file: what it means, or (on stderr) its first problem."""
    status = EXIT_OK
    for f in args.files:
        try:
            s = load_scenario(f)
        except CliError as exc:
            print(exc.line("rins scenario check"), file=sys.stderr)
            status = EXIT_USAGE
            continue
        kind = s.trajectory.kind
        if kind == "motion":
            kind += f" ({s.trajectory.motion_file}, {len(s.trajectory.segments)} segments)"
        print(f"{f}: ok — '{s.name}', {s.duration_s / 3600:g} h at {s.rate_hz:g} Hz, {kind}, "
              f"turntable {s.turntable.scheme}, gyro {'orthogonal' if s.gyro.orthogonal else 'non-orthogonal'} "
              f"({s.gyro.model}), accel {'orthogonal' if s.accel.orthogonal else 'non-orthogonal'} ({s.accel.model})")
    return status

"""The command line's parts every command shares: the parser (a usage error
in one line), subcommands, argument types, the scenario with --duration,
and the tables' --format option."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from .errors import CliError, UsageError


class Parser(argparse.ArgumentParser):
    """argparse, with a usage error as one line instead of usage + message, and
    the name of the (sub)command a command line is for."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(message.removeprefix("argument "))

    def add_subparsers(self, **kwargs):
        self._commands = super().add_subparsers(**kwargs)
        return self._commands

    def command_prog(self, argv: list[str]) -> str:
        """'rins sil' for ['sil', 'x.toml', '--bogus']: the deepest command argv names."""
        parser, rest = self, list(argv)
        while getattr(parser, "_commands", None) is not None:
            words = [a for a in rest if not a.startswith("-")]
            if not words or words[0] not in parser._commands.choices:
                break
            parser, rest = parser._commands.choices[words[0]], rest[rest.index(words[0]) + 1:]
        return parser.prog


def add_command(sub: argparse._SubParsersAction, name: str, run: Callable[[argparse.Namespace], int],
                **kwargs) -> argparse.ArgumentParser:
    """A (sub)command whose `run(args)` main() calls, under its own name `rins <name>`."""
    parser = sub.add_parser(name, **kwargs)
    parser.set_defaults(run=run)
    return parser


# ----------------------------------------------------------- argument types


def number(lo: float, hi: float, allowed: str, integer: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in [lo, hi]; `allowed` says so in words."""

    def convert(text: str):
        try:
            x = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if integer else 'a number'}; "
                                             f"allowed: {allowed}") from None
        if not (math.isfinite(x) and lo <= x <= hi):
            raise argparse.ArgumentTypeError(f"{text!r}: allowed: {allowed}")
        return x

    convert.__name__ = "integer" if integer else "number"
    return convert


# ------------------------------------------------------ scenario, duration


def parse_duration(text: str, rate_hz: float) -> float:
    """--duration in SI seconds: a time with a unit, in (0, 30] d, at least one IMU step."""
    from ..sim import scenario as sc
    from ..sim import units

    try:
        seconds = units.parse(text, "time")
    except units.UnitError as exc:
        raise CliError(f"--duration: {exc}") from None
    problem = sc.duration_problem(seconds, rate_hz, unit="d")
    if problem:
        raise CliError(f"--duration: {text!r} is {problem}")
    return seconds


def load_scenario(path: Path, duration: str | None = None):
    """A validated scenario, its duration replaced by --duration when given."""
    from ..sim import scenario as sc

    try:
        s = sc.load(path)
    except sc.ScenarioError as exc:
        raise CliError(str(exc)) from None
    if duration is not None:
        s = replace(s, duration_s=parse_duration(duration, s.rate_hz))
        try:
            sc.check_duration(s, f"--duration {duration}")
        except sc.ScenarioError as exc:
            raise CliError(str(exc)) from None
    return s


TABLE_FORMATS = {"csv": ("csv",), "parquet": ("parquet",), "both": ("csv", "parquet")}


def add_format_option(parser: argparse.ArgumentParser) -> None:
    """--format of the tables a run writes (docs/outputs.md)."""
    parser.add_argument("--format", choices=tuple(TABLE_FORMATS), default="csv", dest="table_format",
                        help="tables as CSV (default), Parquet, or both; a sidecar JSON beside each says what "
                             "the columns are")

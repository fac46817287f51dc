"""What every `rins` command shares: the error type, the exit codes, the
argument parser, scenario and --duration loading, output folders, progress
bars, and the wrapper main() runs every command in.

A failure the user can act on is ONE line on stderr, never a traceback:

    rins <command>: <what> (<how to fix>)

Exit codes:

    code  meaning
    0     ok
    1     the run completed but failed its check (rins hil: samples lost)
    2     usage or bad input: an argument, a scenario file, an output path
    3     environment: a missing build (make all), no SocketCAN or no such CAN
          interface, a port in use, the firmware process failing, other OS errors
    130   interrupted (Ctrl-C); a run's outputs so far are kept, marked incomplete
    141   stdout closed early (e.g. `rins analyze oa | head -1`): output cut short, quietly

An unexpected exception still shows its traceback: it is a bug.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TextIO

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
EXIT_ENVIRONMENT = 3
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a program a closed pipe stopped


class CliError(Exception):
    """A failure told in one line: `rins <command>: <what> (<how to fix>)`."""

    def __init__(self, what: str, how_to_fix: str | None = None, exit_code: int = EXIT_USAGE):
        super().__init__(what)
        self.what = what
        self.how_to_fix = how_to_fix
        self.exit_code = exit_code

    def line(self, prog: str) -> str:
        return f"{prog}: {self.what}" + (f" ({self.how_to_fix})" if self.how_to_fix else "")


class UsageError(CliError):
    """What argparse found wrong; the fix is the command's --help."""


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


# ---------------------------------------------------------------- outputs


def _nothing_in_the_way(option: str, folder: Path) -> None:
    """No file stands where the folder, or one of its parents, belongs."""
    for where in (folder, *folder.parents):
        if where.exists():
            if not where.is_dir():
                what = "is a file, not a folder" if where == folder else f"{where} is a file, not a folder"
                raise CliError(f"{option} {folder}: {what}", "name a folder, or move the file away")
            return


def _make_writable_folder(option: str, folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"{option} {folder}: cannot create the folder: {exc.strerror}",
                       "choose a folder you can write to") from None
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise CliError(f"{option} {folder}: cannot write there: {exc.strerror}",
                       "choose a folder you can write to") from None


# The locks this process holds on its output folders: open files whose flock
# the kernel releases when the process ends, however it ends (SIGKILL too).
_FOLDER_LOCKS: dict[Path, TextIO] = {}
LOCK_NAME = ".rins.lock"


def lock_output_folder(option: str, folder: Path) -> None:
    """One run at a time per output folder: an exclusive flock on
    FOLDER/.rins.lock (holding the pid, for the message), kept until this
    process exits, when the file is removed (a SIGKILLed run leaves it behind
    unlocked: harmless).  A second run on the folder is refused at once,
    before it writes anything, instead of interleaving its files with the
    first's.  A lock taken on a file another run removed meanwhile is taken
    again on the new one (the inode check)."""
    import atexit
    import fcntl

    folder = folder.resolve()
    if folder in _FOLDER_LOCKS:
        return
    path = folder / LOCK_NAME
    while True:
        handle = open(path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise CliError(f"{option} {folder}: in use by another rins run (pid {holder})",
                           "wait for it to finish, or choose another folder") from None
        try:
            same = os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        handle.close()
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    _FOLDER_LOCKS[folder] = handle
    if len(_FOLDER_LOCKS) == 1:
        atexit.register(release_output_folders)


def release_output_folders() -> None:
    """Removes this process's lock files, then lets the locks go."""
    for folder, handle in list(_FOLDER_LOCKS.items()):
        try:
            os.unlink(folder / LOCK_NAME)
        except OSError:
            pass
        handle.close()
        del _FOLDER_LOCKS[folder]


def prepare_outputs(folders: dict[str, Path | None] | None = None, files: dict[str, Path | None] | None = None) -> None:
    """Output folders and files ({option: path}; None: not asked for), checked
    all first and then created (folders, and the folders of the files) and
    tried for writing -- before any computation, so a bad path costs nothing.
    Each output folder is locked for this run (lock_output_folder)."""
    wanted_folders: dict[str, Path] = {o: p for o, p in (folders or {}).items() if p is not None}
    wanted_files: dict[str, Path] = {o: p for o, p in (files or {}).items() if p is not None}
    for option, path in wanted_files.items():
        if path.is_dir():
            raise CliError(f"{option} {path}: is a folder, not a file", "name a file")
        if path.exists() and not os.access(path, os.W_OK):
            raise CliError(f"{option} {path}: the file is not writable", "choose another name")
    wanted = [*wanted_folders.items(), *((option, path.parent) for option, path in wanted_files.items())]
    for option, folder in wanted:
        _nothing_in_the_way(option, folder)
    for option, folder in wanted:
        _make_writable_folder(option, folder)
    for option, folder in wanted_folders.items():
        lock_output_folder(option, folder)


TABLE_FORMATS = {"csv": ("csv",), "parquet": ("parquet",), "both": ("csv", "parquet")}


def json_text(obj) -> str:
    """Strict JSON (what jq and JSON.parse accept): a NaN or infinity -- a
    singular installation's response, a level without runs -- becomes null."""
    def clean(x):
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(obj), indent=2, allow_nan=False, default=float)


def add_format_option(parser: argparse.ArgumentParser) -> None:
    """--format of the tables a run writes (docs/outputs.md)."""
    parser.add_argument("--format", choices=tuple(TABLE_FORMATS), default="csv", dest="table_format",
                        help="tables as CSV (default), Parquet, or both; a sidecar JSON beside each says what "
                             "the columns are")


# ---------------------------------------------------------------- progress


def progress_bar(total: int | None, description: str, unit: str = "step", disable: bool = False):
    """The one progress bar (tqdm, on stderr): off with --no-progress and when
    stderr is not a terminal (logs, pipes, tests); gone when done.  total
    None: a count without an end (a log of unknown length)."""
    from tqdm import tqdm

    class Bar(tqdm):
        def update(self, n=1):
            raise_if_interrupted()  # each step of a run is a point where a lost Ctrl-C takes effect
            return super().update(n)

    return Bar(total=total, desc=description, unit=unit, unit_scale=total is None or total >= 10_000, leave=False,
                disable=True if disable else None, dynamic_ncols=True, mininterval=0.5)


# ------------------------------------------------------------- main's wrap


def _os_error_text(exc: OSError) -> str:
    if exc.filename is not None:
        where = f"{exc.filename}" + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
        return f"{where}: {exc.strerror or exc}"
    return str(exc.strerror or exc) if exc.errno is not None else str(exc)


_SIGINT_SEEN: list[int] = []  # one entry per Ctrl-C during the command


def _on_sigint(signum, frame) -> None:
    """Python's own SIGINT handler, and a note of it: a KeyboardInterrupt
    raised inside a ctypes callback (llvmlite's, while numba compiles) is
    printed and dropped by ctypes, and the run would go on as if there had
    been no Ctrl-C."""
    _SIGINT_SEEN.append(signum)
    raise KeyboardInterrupt


def _unraisable(info) -> None:
    """sys.unraisablehook: the KeyboardInterrupt a callback dropped is not
    printed (it is noted, and raised again by raise_if_interrupted)."""
    if not isinstance(info.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(info)


def raise_if_interrupted() -> None:
    """Raises the KeyboardInterrupt of a Ctrl-C that was lost on its way."""
    if _SIGINT_SEEN:
        raise KeyboardInterrupt


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run_guarded(build_parser: Callable[[], Parser], argv: list[str] | None) -> int:
    """Parses argv and runs the command; every failure a user can act on
    becomes one line and an exit code (table above)."""
    import signal
    import threading

    argv = sys.argv[1:] if argv is None else list(argv)
    # Ctrl-C as Python has it, noted (_on_sigint); left alone where it is ignored (a background job) or taken over
    noting = threading.current_thread() is threading.main_thread() and \
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if noting:
        signal.signal(signal.SIGINT, _on_sigint)
        sys.unraisablehook = _unraisable
    try:
        return _run_command(build_parser, argv)
    finally:
        if noting:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            sys.unraisablehook = sys.__unraisablehook__
        _SIGINT_SEEN.clear()


def _run_command(build_parser: Callable[[], Parser], argv: list[str]) -> int:
    prog = "rins"
    try:
        try:
            parser = build_parser()
            prog = parser.command_prog(argv)
            args = parser.parse_args(argv)
            return args.run(args)
        finally:
            release_output_folders()  # the run is over, however it ended
            sys.stdout.flush()  # inside the try: a closed pipe shows up here, not at exit
    except UsageError as exc:
        exc.how_to_fix = exc.how_to_fix or f"see {prog} --help"
        _say(exc.line(prog))
        return exc.exit_code
    except CliError as exc:
        _say(exc.line(prog))
        return exc.exit_code
    except KeyboardInterrupt as exc:
        kept = getattr(exc, "__notes__", None)  # what was kept (host/io/runs.RunRecorder)
        _say(f"{prog}: interrupted" + (f" ({'; '.join(kept)})" if kept else ""))
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`| head`): what is left to write goes nowhere
        # (the Python documentation's recipe for SIGPIPE).
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        _say(f"{prog}: {_os_error_text(exc)}")
        return EXIT_ENVIRONMENT

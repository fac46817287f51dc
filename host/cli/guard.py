"""The wrapper main() runs every command in: each failure a user can act on
becomes one line and an exit code (errors.py), Ctrl-C exits 130 with what
the run kept, a closed stdout exits 141 quietly, output folders are
released however the run ends."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from .arguments import Parser
from .errors import EXIT_BROKEN_PIPE, EXIT_ENVIRONMENT, EXIT_INTERRUPTED, CliError, UsageError
from .outputs import release_output_folders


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

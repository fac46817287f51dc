"""The CLI's error type and exit codes: a failure the user can act on is ONE
line on stderr, never a traceback:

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

An unexpected exception still shows its traceback: it is a bug (guard.py).
"""

from __future__ import annotations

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

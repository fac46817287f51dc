"""The run's candump log (can.log or can.log.gz): python-can's Logger, fed
whole batches of messages at a time that a Ctrl-C cannot cut.

A KeyboardInterrupt is raised between any two Python statements of the
main thread.  python-can's gzip log is Python's GzipFile, whose write
compresses the data, writes it, then updates the CRC and the length of
the stream: a Ctrl-C between those left a log whose trailer did not match
its data ("CRC check failed" on reading it back; seen once in the test of
Ctrl-C).  So the messages are kept in a list (an append is whole or not at
all), and written, and the log closed, with SIGINT's handler held off: a
Ctrl-C meanwhile is raised again as soon as the write is done.
"""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import can

# messages kept before they are written (a batch of a few hundred frames
# costs one pair of signal.signal calls)
FLUSH_EVERY = 512


class _SigintHeldOff:
    """A with-block during which SIGINT's Python handler is not run; a
    SIGINT that came meanwhile is sent again at its end (so the handler the
    command had runs then).  Outside the main thread: nothing to hold off
    (Python runs signal handlers in the main thread only)."""

    def __enter__(self) -> _SigintHeldOff:
        self.came: list[int] = []
        self.previous = None
        # (a handler not installed from Python, None here, could not be put back: left alone)
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is not None:
            self.previous = signal.signal(signal.SIGINT, lambda signum, frame: self.came.append(signum))
        return self

    def __exit__(self, *exc) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
            if self.came:
                os.kill(os.getpid(), signal.SIGINT)


class CanLog(can.Listener):
    """A python-can Listener writing `path` (can.Logger: candump -L text, or
    gzip-compressed for a .gz name) in batches of FLUSH_EVERY messages."""

    def __init__(self, path: Path, flush_every: int = FLUSH_EVERY):
        self.path = path
        self.flush_every = flush_every
        self._logger = can.Logger(str(path))
        self._pending: list[can.Message] = []
        self._stopped = False

    def on_message_received(self, msg: can.Message) -> None:
        self._pending.append(msg)
        if len(self._pending) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Writes the messages kept so far (those a write error left are
        kept, in order, for the next try)."""
        with _SigintHeldOff():
            self._write_pending()

    def _write_pending(self) -> None:
        pending, self._pending = self._pending, []
        written = 0
        try:
            for msg in pending:
                self._logger(msg)
                written += 1
        finally:
            if written < len(pending):
                self._pending = pending[written:] + self._pending

    def stop(self) -> None:
        """Writes what is left and closes the log (once; closed even if a
        write fails, whose error is raised then)."""
        if self._stopped:
            return
        self._stopped = True
        with _SigintHeldOff():
            try:
                self._write_pending()
            finally:
                self._logger.stop()

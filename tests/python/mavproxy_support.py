"""MAVProxy itself (requirements.txt) as the ground station of a test: its
console through pipes, commands typed in, everything it prints collected.
Used by the Linux firmware's tests (test_mavlink_gcs.py) and the board's
(test_mcu.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


class Console:
    """`mavproxy.py ARGS` with HOME and the working directory `home` (no
    ~/.mavproxy of the user's), its output unbuffered (lines as printed)."""

    def __init__(self, args: list[str], home: Path, timeout_s: float = 20.0):
        env = dict(os.environ, HOME=str(home), PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen([str(MAVPROXY), *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, cwd=home, env=env)
        self.timeout_s = timeout_s
        self.out = ""
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.out += line

    def type(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def wait_for(self, text: str, timeout: float | None = None, start: int = 0) -> int:
        """Where `text` ends in the output after `start`, once MAVProxy has printed it."""
        deadline = time.monotonic() + (self.timeout_s if timeout is None else timeout)
        while time.monotonic() < deadline:
            at = self.out.find(text, start)
            if at >= 0:
                return at + len(text)
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy did not print {text!r}; it printed:\n{self.out}")

    def close(self) -> None:
        """`exit` typed on the console; killed if it has not gone 10 s later."""
        if self.proc.poll() is None:
            try:
                self.type("exit")
                self.proc.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()

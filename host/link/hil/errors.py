"""What can stop a HIL run, as exception types a caller can tell apart."""

from __future__ import annotations


class HilError(RuntimeError):
    """The run could not go on: the firmware exited, stopped acknowledging,
    never announced itself, or a turntable command came too late."""


class BusUnavailable(OSError):
    """The CAN transport asked for does not exist on this machine (no
    SocketCAN in the kernel, no such interface)."""

    def __init__(self, what: str, how_to_fix: str):
        super().__init__(what)
        self.what = what
        self.how_to_fix = how_to_fix


class HilInterrupted(KeyboardInterrupt):
    """The run was interrupted (Ctrl-C): the device is stopped, and `result`
    holds what the run had (partial outputs written, counters so far)."""

    def __init__(self, result):
        super().__init__("interrupted")
        self.result = result

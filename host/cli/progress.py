"""The one progress bar of every command."""

from __future__ import annotations

from .guard import raise_if_interrupted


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

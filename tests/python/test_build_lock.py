"""The build lock (rins.build_lock): two makes of one checkout follow one
another, whichever thread or process starts them; the lock's file is in
build/."""

from __future__ import annotations

import threading
from pathlib import Path

from rins.build_lock import LOCK_NAME, run_make


def test_two_makes_of_one_checkout_do_not_overlap(tmp_path: Path) -> None:
    # a Makefile whose recipe notes its start and end, 0.3 s apart
    (tmp_path / "Makefile").write_text(
        "all:\n\t@echo start $$(date +%s.%N) >> times\n\t@sleep 0.3\n\t@echo end $$(date +%s.%N) >> times\n")
    done = []
    threads = [threading.Thread(target=lambda: done.append(run_make(tmp_path, "all", check=True))) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(done) == 3 and (tmp_path / "build" / LOCK_NAME).exists()
    marks = [line.split() for line in (tmp_path / "times").read_text().splitlines()]
    assert [m[0] for m in marks] == ["start", "end"] * 3  # never two starts in a row
    times = [float(m[1]) for m in marks]
    assert times == sorted(times)

"""The memory of a HIL run as a user starts it (`rins hil SCENARIO --duration
H h --speed 0 --out DIR`), measured from outside: the resident set of the
whole process tree (the CLI, its telemetry recorder, the firmware) sampled
as the run goes, against the simulated time its navigation table has reached, and
each process's own peak (VmHWM).  Used by the 6 h test (tests/python/test_hil_runs.py) and `make bench`."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from ..sim import paper_schemes

REPO = Path(__file__).resolve().parents[2]


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for task in Path(f"/proc/{p}/task").iterdir():
                todo.extend(int(c) for c in (task / "children").read_text().split())
        except OSError:  # gone meanwhile
            pass
    return out


def _status_mb(pid: int) -> dict[str, float]:
    """VmRSS and VmHWM (the peak) of one process, MB; {} once it is gone."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return {}
    return {k: int(v.split()[0]) / 1024 for k, _, v in (line.partition(":") for line in lines)
            if k in ("VmRSS", "VmHWM")}


def _telemetry_time_s(out: Path) -> float | None:
    """time_s of the navigation table's last complete row (the run's
    simulated time): navigation.csv.partial while the run goes."""
    path = out / "navigation.csv.partial"
    try:
        with open(path, "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 400))
            rows = f.read().split(b"\n")[:-1]  # a row being written has no newline yet
        return float(rows[-1].split(b",")[0]) if rows else None
    except (OSError, ValueError):
        return None


def hil_memory(hours: float, out: Path, scenario: Path | None = None, poll_s: float = 0.5) -> dict:
    """Runs the scenario (default: the paper's scheme 3) for `hours` through
    the CLI and returns its exit code, stdout, stderr and the samples
    [(simulated h, tree RSS MB)], the tree's peak and the largest single
    process's peak.  The tree's peak is the largest, over the samples, of
    the sum of the live processes' own peaks (VmHWM): an upper bound of what
    the processes alive together held at the sampled instants (one that
    lived only between two samples is not seen).  (Summed over every process ever
    seen, it would count a short-lived child -- seen more often the slower
    the machine -- as if it lived beside the rest all run long.)"""
    scenario = scenario or paper_schemes.scenario_path("scheme3")
    cmd = [sys.executable, "-m", "rins", "hil", str(scenario), "--duration", f"{hours:g} h", "--speed", "0",
           "--out", str(out), "--no-progress", "--mavlink", "udpin:127.0.0.1:0"]
    with open(out.parent / f"{out.name}.stdout", "w+") as stdout, open(out.parent / f"{out.name}.stderr", "w+") as err:
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=err, cwd=REPO)
        samples: list[tuple[float, float]] = []
        peaks: dict[int, float] = {}
        tree_peak = 0.0
        try:
            while proc.poll() is None:
                total = live_peaks = 0.0
                for pid in _descendants(proc.pid):
                    st = _status_mb(pid)
                    total += st.get("VmRSS", 0.0)
                    live_peaks += st.get("VmHWM", 0.0)
                    peaks[pid] = max(peaks.get(pid, 0.0), st.get("VmHWM", 0.0))
                tree_peak = max(tree_peak, live_peaks)
                t = _telemetry_time_s(out)
                if t is not None:
                    samples.append((t / 3600.0, total))
                time.sleep(poll_s)
        finally:  # a failed or interrupted measurement leaves no run behind (SIGINT: the CLI's own clean stop)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        stdout.seek(0)
        err.seek(0)
        return {"exit_code": proc.returncode, "stdout": stdout.read(), "stderr": err.read(), "samples": samples,
                "peak_mb": tree_peak, "largest_process_peak_mb": max(peaks.values(), default=0.0)}


def growth_mb_per_h(samples: list[tuple[float, float]], from_h: float = 1.0) -> tuple[float, float]:
    """Least-squares slope of tree RSS over simulated hours past from_h, and
    the RSS fitted at from_h."""
    import numpy as np

    pts = np.array([p for p in samples if p[0] >= from_h])
    slope, intercept = np.polyfit(pts[:, 0], pts[:, 1], 1)
    return float(slope), float(intercept + slope * from_h)

"""Batch runs on Dask and `rins sweep` (issue 14): the same bits whatever
the cluster (two local workers, a single process, a remote scheduler with
its own worker process), a sweep killed half way resumes to the same table,
failures are reported, a worker with another library is refused, and the
designs are what they claim (a grid's product, a Latin hypercube's strata)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from rins.analysis import sweep
from rins.batch.execute import Task, run_specs, run_tasks
from rins.batch.runs import RunSpec, execute_run
from rins.sil import run_sil
from rins.sim import scenario as sc
from rins.sim.units import NMI

REPO = Path(__file__).resolve().parents[2]
S3 = REPO / "scenarios" / "paper" / "scheme3.toml"
RINS = [sys.executable, "-m", "rins"]
DASK = str(Path(sys.executable).parent / "dask")
# What a run's numbers are (the table's columns that do not depend on when,
# where or how fast it ran).
RESULT_COLUMNS = ("point", "status", "key", "alpha1_deg", "beta2_deg", "rotation", "errors", "seed", "dVe_max_mps",
                  "dVn_max_mps", "dPe_max_nmi", "dPn_max_nmi", "dP_h_max_nmi", "dP_h_end_nmi",
                  "heading_error_max_arcmin", "samples_rejected")


def _design(folder: Path, name: str, body: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\nbase = "{S3}"\n' + body)
    return path


# Eight points: two beta2 levels x two rotation schemes x two error sets.
GRID = """
[design]
kind = "grid"
[angles]
beta2 = ["15 deg", "25 deg"]
[rotation.continuous]
scheme = "continuous"
rate = "6 deg/s"
[rotation.reversing]
scheme = "reversing"
rate = "10 deg/s"
[errors.paper]
[errors.noisy]
gyro.noise = "0.05 deg/h"
"""


def _table(path: Path) -> dict[str, list]:
    t = pq.read_table(path)
    return {c: t.column(c).to_pylist() for c in RESULT_COLUMNS}


def _sweep(design: Path, out: Path, *extra: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(RINS + ["sweep", str(design), "--out", str(out), "--no-progress", *extra],
                          capture_output=True, text=True, cwd=REPO, timeout=timeout)


@pytest.fixture(scope="module")
def client():
    from rins.batch.cluster import open_client

    with open_client(workers=2) as c:
        yield c


# --------------------------------------------------------------- the same bits


def test_two_local_workers_give_the_bits_of_a_single_process(client):
    base = replace(sc.load(S3), duration_s=900.0)
    other = sc.load(REPO / "scenarios" / "examples" / "ship-reversing.toml")
    specs = [RunSpec(base, "mc", seed=base.seed + k, series_every_s=60.0) for k in range(3)]
    specs.append(RunSpec(replace(other, duration_s=600.0), "ship", series_every_s=60.0))
    assert client.nthreads() and len(client.nthreads()) == 2
    outcomes = run_specs(client, specs)
    workers = {outcomes[s.key].worker for s in specs}
    for spec in specs:
        remote = outcomes[spec.key]
        alone = execute_run(spec)  # this process, one thread
        assert remote.metrics == alone.metrics
        for column, values in alone.series.items():
            assert np.array_equal(remote.series[column], values), column
        # the overlapped pipeline of `rins sil` (simulator and core in two threads) computes the same
        threaded = run_sil(spec.scenario, threads=2)
        assert alone.metrics["dPn_max_nmi"] == threaded.max_abs()["dPn_max_m"] / NMI
    # computed in the workers' processes, not this one
    here = f"{socket.gethostname()}:{os.getpid()}"
    assert workers and here not in workers
    # different seeds are different runs: the key and the numbers differ
    assert len({s.key for s in specs}) == len(specs)
    assert outcomes[specs[0].key].metrics != outcomes[specs[1].key].metrics


def test_a_run_that_raises_is_reported_and_the_others_finish(client):
    results = {}

    def done(task, result, error):
        results[task.key] = (result, error)

    tasks = [Task(f"rins-test-square-{k}", _square_or_fail, (k,)) for k in range(6)]
    run_tasks(client, tasks, done, window=2)
    finished = {k: r for k, (r, e) in results.items() if e is None}
    assert finished == {f"rins-test-square-{k}": k * k for k in (0, 1, 2, 4, 5)}
    error = results["rins-test-square-3"][1]
    assert isinstance(error, ValueError) and "three" in str(error)


def _square_or_fail(k: int) -> int:
    if k == 3:
        raise ValueError("three is not allowed")
    return k * k


# ------------------------------------------------------------------ designs


def test_a_grid_is_the_product_of_its_levels_rotations_errors_and_seeds(tmp_path):
    design = sweep.load_design(_design(tmp_path, "grid", GRID))
    points = sweep.build_points(replace(design, seeds=2))
    assert len(points) == 2 * 2 * 2 * 2
    combos = {(p.angles_deg["beta2"], p.rotation, p.errors, p.seed) for p in points}
    assert len(combos) == 16
    assert {p.angles_deg["beta2"] for p in points} == {15.0, 25.0}
    # the angles the design leaves alone are the base scenario's (scheme 3: alpha 45/60/75, beta 60/15/30)
    assert {(p.angles_deg["alpha1"], p.angles_deg["beta1"], p.angles_deg["beta3"])
            for p in points} == {(45.0, 60.0, 30.0)}
    p = points[0]
    assert p.spec.scenario.gyro.beta_rad[1] == pytest.approx(np.radians(15.0), rel=1e-15)
    assert p.spec.scenario.accel.beta_rad[1] == p.spec.scenario.gyro.beta_rad[1]
    assert p.spec.scenario.turntable.scheme == "continuous"
    noisy = next(q for q in points if q.errors == "noisy")
    assert noisy.spec.scenario.gyro.noise == pytest.approx((np.radians(0.05) / 3600,) * 3)
    # common random numbers: replicate r has the base seed + r at every point
    assert {p.seed for p in points} == {sc.load(S3).seed, sc.load(S3).seed + 1}


@pytest.mark.parametrize("path", sorted((REPO / "scenarios" / "sweeps").glob("*.toml")), ids=lambda p: p.name)
def test_shipped_designs_load_and_every_point_is_valid(path):
    design = sweep.load_design(path)
    points = sweep.build_points(design)
    assert points and all(p.spec is not None for p in points)
    expected = (len(sweep.angle_sets(design, sc.load(design.base))) * len(design.rotations) * len(design.errors)
                * design.seeds)
    assert len(points) == expected


def test_a_latin_hypercube_has_one_point_in_each_stratum_of_each_range(tmp_path):
    n = 17
    path = _design(tmp_path, "lhs", f"""
[design]
kind = "lhs"
points = {n}
seed = 5
[angles]
alpha1 = {{ min = "20 deg", max = "70 deg" }}
beta3 = {{ min = "-30 deg", max = "90 deg" }}
""")
    sets = [{k: a.deg for k, a in s.items()} for s in sweep.angle_sets(sweep.load_design(path), sc.load(S3))]
    for name, lo, hi in (("alpha1", 20.0, 70.0), ("beta3", -30.0, 90.0)):
        strata = sorted(int((s[name] - lo) / (hi - lo) * n) for s in sets)
        assert strata == list(range(n)), name
    assert len({s["alpha2"] for s in sets}) == 1  # not in the design: fixed at the base's
    again = [{k: a.deg for k, a in s.items()} for s in sweep.angle_sets(sweep.load_design(path), sc.load(S3))]
    assert sets == again  # the design's seed fixes its points


def test_a_near_singular_point_is_invalid_and_reported_not_run(tmp_path):
    # alpha2 = alpha3 and, at the second level, beta2 = beta3: sensor axes 2 and 3 coincide
    path = _design(tmp_path, "singular", """
[angles]
alpha2 = "60 deg"
alpha3 = "60 deg"
beta3 = "30 deg"
beta2 = ["15 deg", "30 deg"]
""")
    proc = _sweep(path, tmp_path / "out", "--duration", "5 min", "--workers", "1")
    assert proc.returncode == 1, proc.stderr
    rows = pq.read_table(tmp_path / "out" / "sweep.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "invalid"]
    assert "near-singular" in rows[1]["error"] and rows[1]["dP_h_max_nmi"] is None
    assert "1 invalid" in proc.stdout and "near-singular" in proc.stdout
    assert len(list((tmp_path / "out" / "runs").glob("*.parquet"))) == 1


def test_dry_run_lists_the_points_and_runs_nothing(tmp_path):
    path = _design(tmp_path, "grid", GRID)
    proc = _sweep(path, tmp_path / "out", "--dry-run")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.strip().endswith("to run")]
    assert len(lines) == 8  # 2 beta2 levels x 2 rotation schemes x 2 error sets
    assert "8 runs to do" in proc.stdout
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------- resume


def _start(design: Path, out: Path, *extra: str) -> subprocess.Popen:
    # a session of its own: whatever it leaves behind can be ended with it
    return subprocess.Popen(RINS + ["sweep", str(design), "--out", str(out), "--no-progress", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _end_session(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


# Long enough that one worker takes seconds over the eight runs: the kill
# half way must land while runs are left (with 40 min a run, all eight had
# finished before the SIGKILL on a fast machine).
RESUME_DURATION = "4 h"


@pytest.fixture(scope="module")
def resume_design(tmp_path_factory):
    """Eight runs of RESUME_DURATION and the table of one uninterrupted sweep."""
    folder = tmp_path_factory.mktemp("resume")
    path = _design(folder, "resume", "seeds = 4\n[angles]\nbeta2 = [\"15 deg\", \"20 deg\"]\n")
    proc = _sweep(path, folder / "reference", "--duration", RESUME_DURATION, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    return path, _table(folder / "reference" / "sweep.parquet")


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_a_sweep_killed_half_way_resumes_and_finishes_with_the_same_table(tmp_path, resume_design, how):
    design, reference = resume_design
    out = tmp_path / "out"
    proc = _start(design, out, "--duration", RESUME_DURATION, "--workers", "1")
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list((out / "runs").glob("*.parquet"))) < 2:
            time.sleep(0.02)
        proc.send_signal(how)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _end_session(proc)
    finished = {p.stem for p in (out / "runs").glob("*.parquet")}
    assert 2 <= len(finished) < 8, "not killed half way"
    assert not (out / "sweep.parquet").exists()
    if how == signal.SIGINT:
        assert proc.returncode == 130
        assert "the same command again goes on from there" in stderr and stderr.rstrip().endswith("interrupted")
    else:
        assert proc.returncode == -signal.SIGKILL
    mtimes = {p.stem: p.stat().st_mtime_ns for p in (out / "runs").glob("*.parquet")}
    again = _sweep(design, out, "--duration", RESUME_DURATION, "--workers", "2")
    assert again.returncode == 0, again.stderr
    assert f"{8 - len(finished)} runs now, {len(finished)} from" in again.stdout
    assert _table(out / "sweep.parquet") == reference
    # the runs done before were not run again
    assert all((out / "runs" / f"{k}.parquet").stat().st_mtime_ns == t for k, t in mtimes.items())


# ----------------------------------------------------------- remote cluster


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """`dask scheduler` on 127.0.0.1 (ephemeral ports, dashboard on an
    ephemeral port) with one `dask worker` process of one thread."""
    folder = tmp_path_factory.mktemp("cluster")
    scheduler_file = folder / "scheduler.json"
    procs = []

    def start(*argv: str, env: dict | None = None) -> subprocess.Popen:
        p = subprocess.Popen([DASK, *argv], stdout=subprocess.DEVNULL, stderr=open(folder / f"log{len(procs)}", "w"),
                             cwd=folder, start_new_session=True, env={**os.environ, **(env or {})})
        procs.append(p)
        return p

    start("scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0",
          "--scheduler-file", str(scheduler_file))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not scheduler_file.exists():
        time.sleep(0.1)
    import json

    time.sleep(0.2)
    address = json.loads(scheduler_file.read_text())["address"]

    def worker(env: dict | None = None) -> subprocess.Popen:
        return start("worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1", "--nworkers", "1",
                     "--host", "127.0.0.1", "--no-dashboard", "--local-directory", str(folder / f"w{len(procs)}"),
                     env=env)

    worker()
    yield address, worker, folder
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def test_a_remote_scheduler_gives_the_table_of_the_local_cluster(tmp_path, scheduler, resume_design):
    address, _, _ = scheduler
    design, reference = resume_design
    proc = _sweep(design, tmp_path / "out", "--duration", RESUME_DURATION, "--scheduler", address)
    assert proc.returncode == 0, proc.stderr
    assert "1 workers" in proc.stdout
    assert _table(tmp_path / "out" / "sweep.parquet") == reference


def test_a_worker_with_another_library_is_refused_unless_the_library_is_uploaded(tmp_path, scheduler):
    address, worker, folder = scheduler
    other = folder / "other-librins.so"
    shutil.copy(REPO / "build" / "librins.so", other)
    with open(other, "ab") as f:
        f.write(b"another build")  # loads the same, but is not the same file
    worker(env={"RINS_LIB": str(other)})
    from distributed import Client

    with Client(address, timeout=30) as c:
        c.wait_for_workers(2, timeout=60)
    design = _design(tmp_path, "one", "")
    proc = _sweep(design, tmp_path / "out", "--duration", "2 min", "--scheduler", address)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    line = proc.stderr.strip()
    assert line.startswith("rins sweep: worker tcp://127.0.0.1:") and "librins.so sha256" in line
    assert "--upload-library" in line and len(proc.stderr.splitlines()) == 1
    assert not (tmp_path / "out" / "sweep.parquet").exists()
    uploaded = _sweep(design, tmp_path / "out", "--duration", "2 min", "--scheduler", address, "--upload-library")
    assert uploaded.returncode == 0, uploaded.stderr
    assert "2 workers" in uploaded.stdout


def test_no_scheduler_there_is_one_line_and_exit_3(tmp_path):
    import socket

    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _sweep(_design(tmp_path, "one", ""), tmp_path / "out", "--duration", "1 min", "--scheduler",
                  f"tcp://127.0.0.1:{port}", timeout=120)
    assert proc.returncode == 3
    assert proc.stderr.startswith(f"rins sweep: cannot reach the scheduler tcp://127.0.0.1:{port}")
    assert len(proc.stderr.splitlines()) == 1


@pytest.mark.parametrize("text, address", [
    ("tcp://[::1]:8786", "tcp://[::1]:8786"), ("[::1]:8786", "tcp://[::1]:8786"),
    ("127.0.0.1:8786", "tcp://127.0.0.1:8786"), ("tls://head:8786", "tls://head:8786"),
])
def test_scheduler_addresses_ipv6_included(text, address):
    from rins.cli.cluster_options import scheduler_address

    assert scheduler_address(text) == address


@pytest.mark.parametrize("text", ["http://head:8786", "tcp://::1:8786", "tcp://a b:1", "head"])
def test_scheduler_addresses_refused(text):
    import argparse

    from rins.cli.cluster_options import scheduler_address

    with pytest.raises(argparse.ArgumentTypeError, match="not a scheduler address"):
        scheduler_address(text)


def test_a_self_alignment_that_never_reaches_nav_is_a_failed_run_not_a_perfect_one():
    # 3 min: past the 2 min coarse phase, inside the fine one; no free navigation to measure
    s = replace(sc.load(REPO / "scenarios" / "alignment" / "paper-rotating.toml"), duration_s=180.0)
    with pytest.raises(RuntimeError, match="never reached NAV in the run's 180 s"):
        execute_run(RunSpec(s, "short"))

"""Benchmarks (`make bench`): one name=value per line on stdout.

    core_ns_per_step          navigation core, median of 3 runs of 8.64 M steps (24 h at 100 Hz)
    core_steps_per_s
    core_cpu_ns_per_step      the same in CPU time of the calling thread (less sensitive to a loaded machine)
    core_instructions_per_step  the same core under valgrind's callgrind (if valgrind is installed): instructions
                              of rins_sil_run per step over the first 100000 steps, repeatable where ns are noisy
    sim_imu_ns_per_sample     simulator: 24 h at 100 Hz of non-orthogonal IMU counts, every error on
    sim_imu_speedup_vs_numpy  its numpy implementation (rins.sim.reference) over the compiled one, each on its own, on
                              the first 24 chunks (3 h 20 min), their counts checked equal
    sil_24h_100hz_s           the whole SIL pipeline, one 24 h 100 Hz scenario (IMU with all errors -> core -> errors),
                              the simulator's chunk k+1 in one thread while the core runs chunk k in another
    pyins_24h_100hz_s         the same IMU data integrated by pyins (PyPI python-ins), in the same run
    pyins_over_sil_ratio      goal >= 25
    sweep_runs_per_s_1worker  sweep throughput: 8 runs of 6 h (paper scheme 3, one seed each) as Dask tasks on a
                              LocalCluster of 1 worker (one thread), after a warm-up round; CPU time beside
    sweep_runs_per_s_2workers the same on 2 workers
    sweep_2_over_1_worker_ratio  goal >= 1.8 on 2 cores
    align_step_ns_per_step    the INS step in FINE alignment (navigation + filter accumulation, predict and
                              updates at 1 s), paper scheme 3 triads, median of 3 runs of 1 h at 100 Hz
    align_kf_ns_per_step      its filter share: align_step_ns_per_step - core_ns_per_step of the same run
    align_step_over_core_ratio  goal <= 2
    align_10min_sil_s         the SIL pipeline of a self-aligned start-up: 2 min coarse + 10 min fine (paper set)
    mcu_nav_instructions_per_step  the same core loop and samples as core_instructions_per_step (100000 steps of
                              rins_sil_run), on the Cortex-M7 board in QEMU (-icount shift=0: one instruction a
                              nanosecond, counted by the board's 25 MHz timer); its last solution is checked equal
                              to the SIL library's, bit for bit
    mcu_app_instructions_per_step  the whole application step on the board in a 10 min HIL run over SLCAN: every
                              instruction the CPU ran (UART interrupts, SLCAN lines, the app, the navigation,
                              MAVLink) over the steps; goal <= 20000
    mcu_cpu_load_100hz_400mhz  that at 100 Hz on a 400 MHz Cortex-M7 at CPI 1 (docs/mcu.md)
    hil_mcu_realtime_factor   simulated seconds per wall second of that run (QEMU's UART moves a byte per main-loop
                              pass: the limit is the emulator, not the firmware)
    mcu_nav_over_x86_instructions_ratio  mcu_nav_instructions_per_step / core_instructions_per_step (peer: x86-64)
    hil_mcu_over_udp_realtime_ratio  hil_mcu_realtime_factor / hil_udp_realtime_factor (peer: the Linux target)
    hil_udp_realtime_factor   simulated seconds per wall second, HIL over UDP, 100 Hz, 10 simulated minutes
    hil_udp_proxy_realtime_factor  the same through the CAN proxy in its cannelloni mode (-t 100000 us,
                              the firmware behind it on UDP, window 1000: cannelloni holds each FW_ACK 100 ms)
    hil_rss_mb_per_h          the RSS growth per simulated hour of `rins hil`'s process tree over a 3 h run at
                              --speed 0 (least squares past the first hour, outputs streamed); its peak beside it
    hil_vcan_realtime_factor  the same over SocketCAN vcan0 (natively, or in a VM under software emulation)
    calibrate_19pos_s         one calibration end to end: the 19-position plan simulated on the lab table,
                              both triads estimated, the calibration file written (as `rins calibrate`)
    fuzz_execs_total_<target> libFuzzer executions of each fuzz target (tests/fuzz) in a short run of
                              RINS_BENCH_FUZZ_SECONDS (default 10) from its seeds, ASan + UBSan; the run fails
                              on a crash, hang or leak (then the figure is "failed")
    fuzz_execs_total          their sum

Figures only: nothing here asserts a speed (tests assert truths, not timings).
Set RINS_BENCH_SKIP to a comma-separated list of names to leave out
(e.g. pyins,hil_vcan; mcu leaves out the board's core figure, hil_mcu its HIL run).
"""

from __future__ import annotations

import gc
import hashlib
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SKIP = set(filter(None, os.environ.get("RINS_BENCH_SKIP", "").split(",")))


# The figures printed so far, for ratios to a peer measured in the same run.
FIGURES: dict[str, object] = {}


def emit(name: str, value, note: str = "") -> None:
    FIGURES[name] = value
    text = f"{value:.6g}" if isinstance(value, float) else str(value)
    print(f"{name}={text}" + (f"  # {note}" if note else ""), flush=True)


def emit_ratio(name: str, numerator: str, denominator: str, note: str = "") -> None:
    """numerator / denominator of two figures of this run, or n/a if one is missing."""
    a, b = FIGURES.get(numerator), FIGURES.get(denominator)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b:
        emit(name, float(a) / float(b), note or f"{numerator} / {denominator}, same run")
    else:
        emit(name, "n/a", f"needs {numerator} and {denominator} in the same run")


def paper_scenario(duration_s: float = 86400.0, all_errors: bool = True):
    from .sim import paper_schemes, units
    from .sim import scenario as sc

    s = sc.load(paper_schemes.scenario_path("scheme3"))
    s = replace(s, duration_s=duration_s)
    if all_errors:
        # every error of the model on, on top of the paper's set
        misalignment_rad = ((0.0, 5e-6, -5e-6), (5e-6, 0.0, 5e-6), (-5e-6, 5e-6, 0.0))
        s = replace(s, gyro=replace(s.gyro, random_walk=(1e-6,) * 3, bias_instability=(0.003 * units.DEG / 3600,) * 3,
                                    misalignment_rad=misalignment_rad, correlation_time_s=3600.0),
                    accel=replace(s.accel, random_walk=(1e-6,) * 3, bias_instability=(1e-6,) * 3,
                                  misalignment_rad=misalignment_rad, correlation_time_s=3600.0),
                    turntable=replace(s.turntable, encoder_noise_rad=units.ARCSEC))
    return s


def whole_run(s, simulation_class):
    """The simulation and all of its counts and encoder readings, in memory."""
    sim = simulation_class(s, chunk_steps=1_000_000)
    parts = list(sim)
    gyro = np.concatenate([p.gyro_counts for p in parts])
    accel = np.concatenate([p.accel_counts for p in parts])
    enc = np.concatenate([p.encoder_rad for p in parts])
    return sim, gyro, accel, enc


def bench_core() -> None:
    from . import core
    from .sil import nav_config
    from .sim.simulation import Simulation

    s = paper_scenario(86400.0)
    sim, gyro, accel, enc = whole_run(s, Simulation)
    times = []
    cpu_times = []
    for _ in range(3):
        nav = core.Navigator(nav_config(s, sim.initial_encoder_rad))
        gc.collect()
        t0 = time.perf_counter()
        c0 = time.thread_time()
        nav.run(gyro, accel, enc, output_every=100)
        cpu_times.append(time.thread_time() - c0)
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    ns = median / gyro.shape[0] * 1e9
    emit("core_ns_per_step", ns, f"median of 3 x {gyro.shape[0]} steps, wall clock; goal <= 100")
    emit("core_steps_per_s", 1e9 / ns)
    emit("core_cpu_ns_per_step", statistics.median(cpu_times) / gyro.shape[0] * 1e9,
         "the same runs in this thread's CPU time (what other processes' load does not inflate)")
    bench_core_instructions(nav_config(s, sim.initial_encoder_rad), gyro[:100_000], accel[:100_000], enc[:100_000])
    if "mcu" not in SKIP:
        bench_mcu_core(s, sim.initial_encoder_rad, gyro[:100_000], accel[:100_000], enc[:100_000])


def bench_mcu_core(s, initial_encoder_rad: float, gyro, accel, enc) -> None:
    """The core's instructions per step on the Cortex-M7 board, and its last
    solution against the SIL library's (bit for bit)."""
    from . import core
    from .link.hil.config import firmware_config_text
    from .link.targets import mcu
    from .sil import nav_config

    missing = mcu.qemu_available()
    if missing is not None:
        emit("mcu_nav_instructions_per_step", "n/a", missing)
        return
    r = mcu.core_on_board(firmware_config_text(s, initial_encoder_rad, 0.3), gyro, accel, enc, output_every=100)
    last = core.Navigator(nav_config(s, initial_encoder_rad)).run(gyro, accel, enc, 100).solutions[-1]
    names = list(last.dtype.names)
    sil = np.concatenate([np.atleast_1d(last[k]).astype(np.float64) for k in names[:names.index("health")]])
    same = sil.view(np.uint64).tolist() == r.solution.view(np.uint64).tolist()
    emit("mcu_nav_instructions_per_step", r.instructions_per_step,
         f"QEMU mps2-an500 -icount shift=0, rins_sil_run over {r.steps} steps; last solution "
         + ("equal to SIL bit for bit" if same else "DIFFERS from SIL"))
    emit_ratio("mcu_nav_over_x86_instructions_ratio", "mcu_nav_instructions_per_step", "core_instructions_per_step",
               "the same 100000 steps: Cortex-M7 (arm-none-eabi-gcc -Os) over x86-64 (gcc -O2, callgrind)")


def bench_core_instructions(config, gyro: np.ndarray, accel: np.ndarray, enc: np.ndarray) -> None:
    """Instructions per step of rins_sil_run in build/librins.so, counted by
    callgrind on tools/core_instructions.c (a figure that repeats to the
    instruction, beside the noisy nanoseconds)."""
    import shutil

    driver = REPO / "build" / "core-instructions"
    if shutil.which("valgrind") is None or not driver.exists():
        emit("core_instructions_per_step", "n/a", "needs valgrind and build/core-instructions (make bench builds it)")
        return
    n = enc.shape[0]
    with tempfile.TemporaryDirectory() as tmp:
        samples = Path(tmp) / "samples.bin"
        with samples.open("wb") as f:
            f.write(bytes(config))
            f.write(np.uint64(n).tobytes())
            for a in (gyro, accel, enc):
                f.write(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        out = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=rins_sil_run", f"--callgrind-out-file={out}",
                        str(driver), str(samples)], check=True, capture_output=True)
        totals = [line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:"))]
    instructions = int(totals[-1].split()[1])
    emit("core_instructions_per_step", instructions / n, f"callgrind, rins_sil_run over {n} steps")


def bench_align() -> None:
    from . import core
    from .analysis.alignment import with_self_alignment
    from .sil import ins_config, nav_config, run_sil
    from .sim import scenario as sc
    from .sim.simulation import Simulation

    # the filter runs from 10 s on (a 10 s coarse window) to the end
    s = with_self_alignment(paper_scenario(3600.0, all_errors=False), coarse_time_s=10.0, fine_time_s=3600.0,
                            fine_min_time_s=0.0, velocity_sigma_mps=1e-6)
    sim, gyro, accel, enc = whole_run(s, Simulation)
    nav_times: list[float] = []
    ins_times: list[float] = []
    for _ in range(3):
        for times, make in ((nav_times, lambda: core.Navigator(nav_config(s, sim.initial_encoder_rad))),
                            (ins_times, lambda: core.Ins(ins_config(s, sim.initial_encoder_rad)))):
            instance = make()
            gc.collect()
            t0 = time.perf_counter()
            instance.run(gyro, accel, enc, output_every=100)
            times.append(time.perf_counter() - t0)
    n = gyro.shape[0]
    nav_ns = statistics.median(nav_times) / n * 1e9
    ins_ns = statistics.median(ins_times) / n * 1e9
    emit("align_step_ns_per_step", ins_ns,
         f"median of 3 x {n} steps, filter period 1 s; the core alone {nav_ns:.0f} in the same run")
    emit("align_kf_ns_per_step", ins_ns - nav_ns, "accumulation per step + predict and 3 updates per second, amortised")
    emit("align_step_over_core_ratio", ins_ns / nav_ns, "goal <= 2")

    a = sc.load(REPO / "scenarios" / "alignment" / "paper-rotating.toml")
    t0 = time.perf_counter()
    run_sil(a)
    emit("align_10min_sil_s", time.perf_counter() - t0,
         f"{a.duration_s / 60:.0f} simulated minutes at {a.rate_hz:g} Hz")


def bench_sim() -> None:
    from .sim import reference
    from .sim.simulation import Simulation

    s = paper_scenario(86400.0)
    t0 = time.perf_counter()
    Simulation(replace(s, duration_s=1.0)).chunk(1, 100)  # numba: load the kernels (or compile them, once)
    warm_s = time.perf_counter() - t0
    # Each implementation on its own (taking chunks of the other in turn
    # between its own put the numpy one's fresh arrays and threads in the
    # compiled one's caches and page tables: it read up to 1.7x slower):
    # the compiled one over the whole 24 h, recycling its arrays as the SIL
    # pipeline has it; then the numpy reference over the first chunks, whose
    # counts are checked equal to the compiled one's.  Process CPU time too
    # (all threads), which a loaded machine disturbs less than the wall clock.
    compared_chunks = 24

    def timed(sim, chunks: float) -> tuple[list[float], list[float], list[str], float]:
        wall: list[float] = []
        cpu: list[float] = []
        digests: list[str] = []
        total = 0.0
        k = 1
        while k <= s.n_steps and len(wall) < chunks:
            n = min(50_000, s.n_steps - k + 1)
            t0, c0 = time.perf_counter(), time.process_time()
            c = sim.chunk(k, n)
            elapsed = time.perf_counter() - t0
            total += elapsed
            wall.append(elapsed / n)
            cpu.append((time.process_time() - c0) / n)
            if len(digests) < compared_chunks:
                digests.append(hashlib.sha256(c.gyro_counts.tobytes() + c.accel_counts.tobytes()
                                              + c.encoder_rad.tobytes()).hexdigest())
            k += n
        return wall, cpu, digests, total

    compiled = Simulation(s, chunk_steps=50_000, recycle=1)
    wall, cpu, digests, total = timed(compiled, math.inf)  # every chunk
    wall_numpy, cpu_numpy, digests_numpy, _ = timed(reference.Simulation(s, chunk_steps=50_000), compared_chunks)
    if digests_numpy != digests[:compared_chunks]:
        raise RuntimeError("the compiled simulator's counts differ from the numpy reference's")
    ns, cpu_ns = statistics.median(wall) * 1e9, statistics.median(cpu) * 1e9
    ns_first = statistics.median(wall[:compared_chunks]) * 1e9
    cpu_ns_first = statistics.median(cpu[:compared_chunks]) * 1e9
    ns_numpy, cpu_ns_numpy = statistics.median(wall_numpy) * 1e9, statistics.median(cpu_numpy) * 1e9
    emit("sim_imu_ns_per_sample", ns, f"median over {len(wall)} chunks of 50000 (24 h); mean "
         f"{total / s.n_steps * 1e9:.0f}; {compiled.thread_choice.chunks[True]} chunks in two threads, "
         f"{compiled.thread_choice.chunks[False]} in one (the faster measured); CPU {cpu_ns:.0f} ns/sample over "
         f"its threads; kernels ready "
         f"in {warm_s:.1f} s; goal <= 60")
    emit("sim_imu_speedup_vs_numpy", ns_numpy / ns_first,
         f"numpy reference {ns_numpy:.0f} ns/sample (median, CPU {cpu_ns_numpy:.0f}) over the first "
         f"{compared_chunks} chunks, the compiled one {ns_first:.0f} over the same; counts equal (sha256); "
         f"CPU ratio {cpu_ns_numpy / cpu_ns_first:.1f}")


def bench_sil_and_pyins() -> None:
    from .sil import run_sil
    from .sim.simulation import Simulation

    s = paper_scenario(86400.0)
    run_sil(replace(s, duration_s=10.0))  # numba: load the kernels (or compile them, once)
    gc.collect()
    t0, c0 = time.perf_counter(), time.process_time()
    result = run_sil(s)
    sil_s = time.perf_counter() - t0
    cpu_s = time.process_time() - c0
    m = result.max_abs()
    emit("sil_24h_100hz_s", sil_s, f"CPU {cpu_s:.2f} s over its two threads; max |dPn| {m['dPn_max_m'] / 1852:.2f} "
         "n mile; goal <= 1.5")
    if "pyins" in SKIP:
        return
    pyins_s, note = run_pyins(s, Simulation)
    emit("pyins_24h_100hz_s", pyins_s, note)
    emit("pyins_over_sil_ratio", pyins_s / sil_s, "goal >= 25")


def bench_sweep() -> None:
    """Runs per second of a LocalCluster of 1 and of 2 workers on the same
    runs (8 keys differing by seed), after a short run on each worker that
    loads its kernels and library.  Two rounds, 1 and 2 workers in turn, the better of
    each (what other processes' load leaves least disturbed); the workers'
    CPU time beside the wall clock."""
    from .batch.cluster import open_client
    from .batch.execute import RunFailure, run_specs
    from .batch.runs import RunOutcome, RunSpec, execute_run

    base = paper_scenario(6 * 3600.0, all_errors=False)
    n_runs = 8
    best: dict[int, tuple[float, float]] = {}
    for _ in range(2):
        for workers in (1, 2):
            with open_client(workers=workers) as client:
                # a short run on every worker (client.run: each of them, where
                # tasks could all land on one), so none loads its kernels and
                # library inside the timing
                client.run(execute_run, RunSpec(replace(base, duration_s=60.0), "warm-up", seed=base.seed + 1000))
                specs = [RunSpec(base, "bench", seed=base.seed + k) for k in range(n_runs)]
                t0 = time.perf_counter()
                outcomes = run_specs(client, specs)
                wall = time.perf_counter() - t0
            failed = [o for o in outcomes.values() if isinstance(o, RunFailure)]
            if failed:
                emit("sweep_runs_per_s_1worker", "n/a", failed[0].error)
                return
            cpu = sum(o.cpu_s for o in outcomes.values() if isinstance(o, RunOutcome))  # (all of them, by now)
            if workers not in best or wall < best[workers][0]:
                best[workers] = (wall, cpu)
    for workers, name in ((1, "sweep_runs_per_s_1worker"), (2, "sweep_runs_per_s_2workers")):
        wall, cpu = best[workers]
        emit(name, n_runs / wall, f"{n_runs} runs of {base.duration_s / 3600:g} h in {wall:.2f} s wall (better of 2); "
             f"workers' CPU {cpu:.2f} s ({cpu / n_runs:.2f} s a run, {cpu / wall / workers:.0%} of their cores)")
    emit("sweep_2_over_1_worker_ratio", best[1][0] / best[2][0], "goal >= 1.8 on 2 cores")


def run_pyins(s, simulation_class) -> tuple[float, str]:
    """The same IMU data through pyins' strapdown Integrator (NED / FRD,
    degrees), timed from the compensated increments to its trajectory.  The
    counts are compensated with M^-1 first (pyins knows no non-orthogonal
    triad), in the IMU's own frame s, whose initial attitude it is given."""
    import pandas as pd
    from pyins.strapdown import Integrator, compute_increments_from_imu

    from .sim.installation import measurement_matrix
    from .sim.rotations import dcm_b_n_from_euler, dcm_b_s, euler_from_dcm_b_n

    sim = simulation_class(s, chunk_steps=1_000_000)
    parts = list(sim)
    gyro = np.concatenate([p.gyro_counts for p in parts]) * s.gyro.lsb
    accel = np.concatenate([p.accel_counts for p in parts]) * s.accel.lsb
    del parts
    dtheta_s = np.linalg.solve(measurement_matrix(s.gyro.alpha_rad, s.gyro.beta_rad, s.gyro.model), gyro.T).T
    dv_s = np.linalg.solve(measurement_matrix(s.accel.alpha_rad, s.accel.beta_rad, s.accel.model), accel.T).T
    del gyro, accel
    # s (RFU-like: x right, y forward, z up) -> FRD: (y, x, -z)
    frd = lambda v: np.stack([v[:, 1], v[:, 0], -v[:, 2]], axis=1)  # noqa: E731
    data = np.hstack([frd(dtheta_s), frd(dv_s)])
    del dtheta_s, dv_s
    data = np.vstack([data[:1], data])  # pyins wants one sample before the first increment
    i = s.initial
    c_s_n = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad) @ dcm_b_s(sim.initial_encoder_rad).T
    roll, pitch, yaw = euler_from_dcm_b_n(c_s_n)
    pva = pd.Series({"lat": math.degrees(i.latitude_rad), "lon": math.degrees(i.longitude_rad), "alt": i.height_m,
                     "VN": 0.0, "VE": 0.0, "VD": 0.0, "roll": math.degrees(float(roll)),
                     "pitch": math.degrees(float(pitch)), "heading": math.degrees(float(yaw))}, name=0.0)
    times = np.arange(data.shape[0]) * s.step_s
    # numba compiles on first use: warm it up outside the timing
    warm = pd.DataFrame(data[:3], index=times[:3],
                        columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    Integrator(pva, with_altitude=False).integrate(compute_increments_from_imu(warm, "increment"))
    gc.collect()
    t0 = time.perf_counter()
    imu = pd.DataFrame(data, index=times, columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    increments = compute_increments_from_imu(imu, "increment")
    trajectory = Integrator(pva, with_altitude=False).integrate(increments)
    elapsed = time.perf_counter() - t0
    lat_err = (trajectory["lat"].iloc[-1] - math.degrees(i.latitude_rad)) * math.pi / 180 * 6.37e6 / 1852
    return elapsed, f"with_altitude=False, numba warmed up; its final north error {lat_err:.2f} n mile"


def bench_hil_udp() -> None:
    from .link.hil import HilOptions, run_hil

    s = paper_scenario(600.0, all_errors=False)
    r = run_hil(s, HilOptions(can_log=False))
    emit("hil_udp_realtime_factor", r.realtime_factor,
         f"{r.samples} samples in {r.wall_s:.2f} s, lost {r.lost}; goal >= 500")


def bench_hil_mcu() -> None:
    from .link.hil import HilOptions, run_hil
    from .link.targets import mcu

    missing = mcu.qemu_available()
    if missing is not None:
        emit("hil_mcu_realtime_factor", "n/a", missing)
        return
    s = paper_scenario(600.0, all_errors=False)
    r = run_hil(s, HilOptions(can_log=False, target="mcu"))
    cpu = r.firmware["board"]["cpu"]
    instructions = cpu["instructions_per_step"]
    emit("mcu_app_instructions_per_step", instructions,
         f"{r.samples} steps over SLCAN, CPU busy {100 * cpu['load']:.1f} % of the run; goal <= 20000")
    emit("mcu_cpu_load_100hz_400mhz", instructions * 100.0 / 400e6,
         "fraction of a 400 MHz Cortex-M7 at 100 steps/s, CPI 1 (docs/mcu.md)")
    emit("hil_mcu_realtime_factor", r.realtime_factor, f"{r.samples} samples in {r.wall_s:.1f} s, lost {r.lost}")
    emit_ratio("hil_mcu_over_udp_realtime_ratio", "hil_mcu_realtime_factor", "hil_udp_realtime_factor",
               "the board over SLCAN against the Linux target over UDP, same scenario length, same run")


def bench_hil_proxy() -> None:
    from .link.hil import HilOptions, run_hil
    from .link.proxied_firmware import firmware_behind_proxy

    s = paper_scenario(600.0, all_errors=False)
    with tempfile.TemporaryDirectory() as tmp, \
            firmware_behind_proxy(s, "cannelloni", Path(tmp), window=1000) as (device, port, proxy):
        r = run_hil(s, HilOptions(device=device, mavlink=f"udpin:127.0.0.1:{port}", window=1000, can_log=False))
    wire = proxy.stop()["wire to device"]
    emit("hil_udp_proxy_realtime_factor", r.realtime_factor,
         f"{r.samples} samples in {r.wall_s:.2f} s, lost {r.lost}, {r.firmware.get('imu_reordered')} re-sequenced, "
         f"{wire['imu_before_encoder']} IMU frames before their encoder on the wire")


def bench_hil_rss() -> None:
    from .analysis.hil_memory import growth_mb_per_h, hil_memory

    with tempfile.TemporaryDirectory() as tmp:
        v = hil_memory(3.0, Path(tmp) / "out")
    if v["exit_code"] != 0 or not v["samples"]:
        emit("hil_rss_mb_per_h", "n/a", v["stderr"].strip().splitlines()[-1] if v["stderr"].strip() else "failed")
        return
    growth, at_1h = growth_mb_per_h(v["samples"])
    emit("hil_rss_mb_per_h", growth,
         f"process tree (CLI, recorder, firmware): {at_1h:.0f} MB at 1 h, peak {v['peak_mb']:.0f} MB over 3 h; "
         f"24 h at that growth (if any): {at_1h + 23 * max(growth, 0.0):.0f} MB (goal: under 300 MB)")


def bench_hil_vcan() -> None:
    native = subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0
    with tempfile.TemporaryDirectory() as tmp:
        script = REPO / "tests" / "vm" / "vcan_hil.py"
        if native:
            subprocess.run([sys.executable, str(script), tmp, "--minutes", "10"], check=True)
            where = "native vcan0"
        else:
            import glob

            kernels = sorted(glob.glob("/boot/vmlinuz-*"))
            vng = Path(sys.executable).parent / "vng"
            if not kernels or not vng.exists():
                emit("hil_vcan_realtime_factor", "n/a", "no vcan0, and no kernel or vng for a VM")
                return
            env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}")
            subprocess.run([str(vng), "--disable-kvm", "--memory", "2G", "--cpus", "2", "--rwdir", tmp,
                            "--run", kernels[-1], "--", f"{sys.executable} {script} {tmp} --minutes 10"],
                           env=env, capture_output=True, cwd=REPO,
                           timeout=1500)
            where = "VM, software emulation (no KVM): far slower than native"
        path = Path(tmp) / "vcan_result.json"
        if not path.exists():
            emit("hil_vcan_realtime_factor", "n/a", "the VM gave no result")
            return
        v = json.loads(path.read_text())
        if "error" in v:
            emit("hil_vcan_realtime_factor", "n/a", v["error"])
            return
        emit("hil_vcan_realtime_factor", float(v["realtime_factor"]), f"{where}; lost {v['lost']}")


def bench_calibrate() -> None:
    from .calib import calfile, lab
    from .sim import calplan

    plan_path = REPO / "scenarios" / "calibration" / "19-position.toml"
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        plan = calplan.load(plan_path)
        result, record = lab.run_simulated(plan)
        calfile.write(Path(tmp) / "calib.toml", lab.calibration_file_from(result, plan.seed))
        wall = time.perf_counter() - t0
    emit("calibrate_19pos_s", wall, f"{record.gyro_counts.shape[0]} samples, {len(record.windows)} windows")


def bench_fuzz() -> None:
    seconds = os.environ.get("RINS_BENCH_FUZZ_SECONDS", "10")
    build = REPO / "build" / "fuzz"
    targets = sorted(p.stem.removeprefix("fuzz_") for p in (REPO / "tests" / "fuzz").glob("fuzz_*.c"))
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for target in targets:
            # a fresh corpus directory: the figure is the seeds' run, not the one of what make fuzz found
            r = subprocess.run([str(REPO / "tests" / "fuzz" / "run.sh"), str(build), seconds, target],
                               capture_output=True, text=True, env=dict(os.environ, FUZZ_WORK=tmp))
            line = next((x for x in r.stdout.splitlines() if x.startswith("fuzz_execs_total=")), "")
            if r.returncode != 0 or not line:
                emit(f"fuzz_execs_total_{target}", "failed", (r.stderr.strip().splitlines() or ["no output"])[0])
                continue
            n = int(line.split("=", 1)[1])
            total += n
            emit(f"fuzz_execs_total_{target}", n, f"{seconds} s, {n / float(seconds):.0f} execs/s, 0 crashes")
    emit("fuzz_execs_total", total, f"{len(targets)} targets")


def main() -> int:
    print(f"# rins benchmarks, {time.strftime('%Y-%m-%d %H:%M:%S')}, {os.cpu_count()} cores", flush=True)
    for name, fn in (("core", bench_core), ("align", bench_align), ("sim", bench_sim), ("sil", bench_sil_and_pyins),
                     ("sweep", bench_sweep), ("hil_udp", bench_hil_udp), ("hil_proxy", bench_hil_proxy),
                     ("hil_rss", bench_hil_rss), ("hil_mcu", bench_hil_mcu), ("hil_vcan", bench_hil_vcan),
                     ("calibrate", bench_calibrate), ("fuzz", bench_fuzz)):
        if name in SKIP:
            continue
        fn()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`rins sweep DESIGN.toml`: a design study on Dask (installation angles x
rotation schemes x error sets, each point a full SIL run), resumable; the
results in one Parquet table and a summary plot (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
import time
from pathlib import Path

from .arguments import add_command, parse_duration
from .cluster_options import add_cluster_options, check_cluster_options, open_cluster
from .errors import EXIT_CHECK_FAILED, EXIT_OK, CliError
from .outputs import prepare_outputs
from .progress import progress_bar

NS_PER_STEP_CORE = 170.0  # simulator + core per step on one core of the reference machine (make bench)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "sweep", run, help="a design study on Dask: angles x rotation schemes x error sets")
    p.add_argument("design", type=Path, help="the design file (TOML; docs/sweeps.md)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: out/sweeps/DESIGN); a sweep run again into it does only "
                        "the points not yet done")
    p.add_argument("--duration", help="override every point's duration, e.g. '2 h'")
    p.add_argument("--dry-run", action="store_true", help="list the points and what is left to run; run nothing")
    add_cluster_options(p)
    p.add_argument("--no-progress", action="store_true")


@contextlib.contextmanager
def _ticking(bar, every_s: float = 1.0):
    """Redraws the bar every second, so that its clock and ETA move while a
    long run is in flight (tqdm redraws only on an update)."""
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(every_s):
            bar.refresh()

    thread = threading.Thread(target=tick, name="rins-progress", daemon=True)
    if not bar.disable:
        thread.start()
    try:
        yield bar
    finally:
        stop.set()
        if thread.is_alive():
            thread.join()


def _load(args: argparse.Namespace):
    from ..analysis import sweep
    from ..sim import scenario as sc

    try:
        design = sweep.load_design(args.design)
        if args.duration is not None:
            parse_duration(args.duration, sc.load(design.base).rate_hz)
        return design, sweep.build_points(design, args.duration)
    except sc.ScenarioError as exc:
        raise CliError(str(exc)) from None


def _dry_run(design, points, out: Path) -> int:
    from ..analysis import sweep
    from ..analysis.sweep_run import finished_runs
    from ..batch.fingerprint import local

    done, stale = finished_runs(points, out, local()) if out.is_dir() else ({}, 0)
    names = sweep.ANGLE_NAMES
    print(f"{'point':>6} " + " ".join(f"{n + ' deg':>11}" for n in names) + f" {'rotation':>12} {'errors':>12} "
          f"{'seed':>10}  status")
    for p in points:
        status = f"invalid: {p.invalid}" if p.spec is None else ("done" if p.key in done else "to run")
        print(f"{p.index:6d} " + " ".join(f"{p.angles_deg[n]:11.6g}" for n in names) +
              f" {p.rotation:>12} {p.errors:>12} {p.seed:10d}  {status}")
    todo = {p.key: p for p in points if p.spec is not None and p.key not in done}
    invalid = sum(p.spec is None for p in points)
    steps = sweep.steps_of(list(todo.values()))
    print(f"\n{len(points)} points of '{design.name}' ({design.kind}): {len(todo)} runs to do, "
          f"{sum(p.key in done for p in points)} points done in {out}, {invalid} invalid"
          + (f", {stale} stale runs there (another library or sources: run again)" if stale else ""))
    print(f"to do: {steps / 1e6:.4g} M steps, about {steps * NS_PER_STEP_CORE * 1e-9 / 3600:.2g} core-hours "
          f"(~{NS_PER_STEP_CORE:g} ns per step and core)")
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    from ..analysis import sweep, sweep_plot, sweep_run
    from ..batch.execute import RunFailure
    from ..batch.fingerprint import local

    check_cluster_options(args)
    design, points = _load(args)
    out = args.out if args.out is not None else Path("out") / "sweeps" / args.design.stem
    if args.dry_run:
        return _dry_run(design, points, out)
    prepare_outputs(folders={"--out": out})
    t0 = time.perf_counter()
    fingerprint = local()
    done_before, _ = sweep_run.finished_runs(points, out, fingerprint)
    n_todo = len([s for s in sweep_run.unique_specs(points) if s.key not in done_before])
    with (open_cluster(args) if n_todo else contextlib.nullcontext()) as client:
        cores = sum(client.nthreads().values()) if client is not None else 0
        counts = {"ok": 0, "failed": 0}
        before = f" ({len(done_before)} done before)" if done_before else ""
        with progress_bar(n_todo, f"runs{before}", "run", args.no_progress) as bar, _ticking(bar):
            bar.set_postfix_str("ok=0 failed=0")
            def tick(spec, item) -> None:
                counts["failed" if isinstance(item, RunFailure) else "ok"] += 1
                bar.set_postfix_str(f"ok={counts['ok']} failed={counts['failed']}")
                bar.update(1)

            try:
                result = sweep_run.run_sweep(points, out, client, tick)
            except KeyboardInterrupt:
                print(f"rins sweep: {counts['ok']} runs of this session saved in {out / 'runs'}; "
                      "the same command again goes on from there", file=sys.stderr)
                raise
        rows = sweep_run.table_rows(points, result)
        table = out / sweep_run.TABLE_NAME
        sweep_run.write_table(table, design, rows, fingerprint)
    plot = out / "sweep_summary.png"
    sweep_plot.plot_summary(rows, sweep.varied_angles(points), plot, design.name)
    wall = time.perf_counter() - t0
    status = {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "invalid")}
    print(f"sweep '{design.name}': {len(rows)} points: {status['ok']} ok, {status['failed']} failed, "
          f"{status['invalid']} invalid; {result.ran} runs now, {result.reused} from {out / 'runs'}"
          + (f" ({result.stale} stale ones run again)" if result.stale else "") + f"; {cores} workers, {wall:.1f} s")
    ok = [r for r in rows if r["status"] == "ok"]
    if ok:
        best = min(ok, key=lambda r: r["dP_h_max_nmi"])
        angles = ", ".join(f"{n} {best[n + '_deg']:.4g}" for n in sweep.ANGLE_NAMES)
        print(f"best: point {best['point']}, max horizontal position error {best['dP_h_max_nmi']:.3g} n mile "
              f"({angles} deg; {best['rotation']}, {best['errors']})")
    print(f"table: {table}  plot: {plot}")
    lines = sweep_run.failure_summary(rows)
    if lines:
        print("not ok:\n" + "\n".join(lines))
        return EXIT_CHECK_FAILED
    return EXIT_OK

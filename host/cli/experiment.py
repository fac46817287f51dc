"""`rins experiment`: the paper's 24 h experiment (what `make run` runs):
Table 2, Fig. 2, the error budget, the Eq. 9 check."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..sim.units import ARCSEC
from .arguments import add_command, load_scenario, number
from .cluster_options import add_cluster_options, check_cluster_options, open_cluster
from .errors import EXIT_CHECK_FAILED, EXIT_OK, CliError
from .outputs import prepare_outputs
from .progress import progress_bar

STDOUT = Path("-")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "experiment", run,
                    help="the paper's 24 h experiment: Table 2, Fig. 2, error budget, Eq. 9 check")
    p.add_argument("--out", type=Path, default=Path("out"), help="output directory (default: out)")
    p.add_argument("--json", nargs="?", type=Path, const=STDOUT, default=None,
                   help="also write the table as JSON to this file (or stdout with no file)")
    p.add_argument("--runs", type=number(1, 1000, "an integer in [1, 1000]", integer=True), default=3,
                   help="Monte Carlo noise runs per scheme (default 3)")
    p.add_argument("--duration", help="override the 24 h duration, e.g. '2 h'")
    p.add_argument("--no-budget", action="store_true", help="skip the error budget runs")
    add_cluster_options(p)
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from ..analysis import experiment

    check_cluster_options(args)
    # every scheme's scenario loads, with the duration asked for, before anything runs
    schemes = [load_scenario(experiment.scenario_path(s), args.duration) for s in experiment.SCHEMES]
    duration_s = schemes[0].duration_s if args.duration else None
    json_file = None if args.json in (None, STDOUT) else args.json
    prepare_outputs(folders={"--out": args.out}, files={"--json": json_file})

    n_cases = len(experiment.build_cases(duration_s, args.runs, not args.no_budget))
    with progress_bar(n_cases, "runs", "run", args.no_progress) as bar:
        def tick(key: str) -> None:
            bar.set_postfix_str(key[-40:])
            bar.update(1)

        with open_cluster(args) as client:
            try:
                exp = experiment.run_experiment(client, duration_s, args.runs, not args.no_budget, progress=tick)
            except experiment.RunsFailed as exc:
                for f in exc.failures:
                    print(f"rins experiment: run {f.variant} failed: {f.error}", file=sys.stderr)
                raise CliError(f"{len(exc.failures)} runs failed (listed above); no report written",
                               "fix what they say, or run with fewer workers if they ran out of memory",
                               EXIT_CHECK_FAILED) from None
    path = experiment.write_outputs(exp, args.out, json_file)
    summary = experiment.summary_json(exp)
    # the JSON alone on stdout (for a pipe), the table then to stderr
    table = sys.stdout
    if args.json == STDOUT:
        print(json.dumps(summary, indent=2))
        table = sys.stderr
    keys = experiment.TABLE_KEYS
    caveat = experiment.comparability_note(exp)
    if caveat:
        print(f"\nnote: {caveat}", file=table)
    print(f"\n{'scheme':26s} {'dVe m/s':>8} {'dVn m/s':>8} {'dPe nmi':>8} {'dPn nmi':>8} {'heading':>8}"
          "   paper (24 h): dVe  dVn  dPe  dPn", file=table)
    for e in summary:
        p = e["paper"]
        print(f"{e['scheme']:26s} " + " ".join(f"{e[k]:8.2f}" for k in keys) + f" {e['heading_error_max_arcmin']:7.2f}'"
              + "   " + "  ".join(f"{p[k]:.2f}" for k in keys), file=table)
    if all("self_aligned" in e for e in summary):
        print(f"{'self-aligned start-up':26s} " + " ".join(f"{'':8s}" for _ in keys)
              + f" {'':8s}   heading error at NAV", file=table)
        for e in summary:
            a = e["self_aligned"]
            print(f"{e['scheme']:26s} " + " ".join(f"{a[k]:8.2f}" for k in keys)
                  + f" {a['heading_error_max_arcmin']:7.2f}'"
                  f"   {a['alignment']['heading_error_rad'] / ARCSEC:+.1f} arcsec "
                  f"(sigma {a['alignment']['heading_sigma_rad'] / ARCSEC:.1f}), "
                  f"NAV at {a['alignment']['time_to_nav_s'] / 60:.0f} min", file=table)
    print(f"(heading: max |heading error|, arcmin; {summary[0]['variant']}; every reading, "
          f"the budget and Eq. 9 in {path})", file=table)
    print(f"report: {path}  ({exp.wall_s:.0f} s)", file=table)
    return EXIT_OK

"""`rins sil SCENARIO`: one software-in-the-loop run, navigation errors
against the truth."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import EXIT_OK, add_command, load_scenario, prepare_outputs, progress_bar


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "sil", run, help="one software-in-the-loop run of a scenario")
    p.add_argument("scenario", type=Path)
    p.add_argument("--duration", help="override the scenario's duration, e.g. '2 h'")
    p.add_argument("--out", type=Path, help="write the error time series (CSV) here")
    p.add_argument("--json", type=Path, help="write the summary as JSON here")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    s = load_scenario(args.scenario, args.duration)
    prepare_outputs(folders={"--out": args.out}, files={"--json": args.json})

    from ..analysis.report import write_series_csv
    from ..sil import run_sil
    from ..sim import units

    with progress_bar(s.n_steps, s.name, "step", args.no_progress) as bar:
        result = run_sil(s, progress=bar.update)
    m = result.max_abs()
    summary = {
        "scenario": s.name,
        "duration_h": s.duration_s / 3600,
        "dVe_max_mps": m["dVe_max_mps"],
        "dVn_max_mps": m["dVn_max_mps"],
        "dPe_max_nmi": m["dPe_max_m"] / units.NMI,
        "dPn_max_nmi": m["dPn_max_m"] / units.NMI,
        "samples_rejected": result.samples_rejected,
        "saturated_samples": result.saturated_samples,
    }
    print(f"{s.name}: max |dVe| {summary['dVe_max_mps']:.3f} m/s, max |dVn| {summary['dVn_max_mps']:.3f} m/s, "
          f"max |dPe| {summary['dPe_max_nmi']:.3f} n mile, max |dPn| {summary['dPn_max_nmi']:.3f} n mile")
    if s.alignment is not None:
        from ..analysis.alignment import alignment_json, format_alignment, summarise_alignment

        aligned = summarise_alignment(result)
        print(format_alignment(aligned))
        summary["alignment"] = alignment_json(aligned)
    if args.out:
        path = args.out / f"{Path(args.scenario).stem}.csv"
        write_series_csv(path, result)
        print(f"error series: {path}")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return EXIT_OK

"""`rins sil SCENARIO`: one software-in-the-loop run, navigation errors
against the truth (the run folder's layout: docs/outputs.md)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .arguments import TABLE_FORMATS, add_command, add_format_option, load_scenario
from .errors import EXIT_OK
from .outputs import prepare_outputs
from .progress import progress_bar


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "sil", run, help="one software-in-the-loop run of a scenario")
    p.add_argument("scenario", type=Path)
    p.add_argument("--duration", help="override the scenario's duration, e.g. '2 h'")
    p.add_argument("--out", type=Path, help="run folder: error, navigation and truth tables and run.json")
    add_format_option(p)
    p.add_argument("--json", type=Path, help="write the summary as JSON here")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    s = load_scenario(args.scenario, args.duration)
    prepare_outputs(folders={"--out": args.out}, files={"--json": args.json})

    from ..io.navigation import NavStates, format_summary
    from ..io.runs import RunRecorder
    from ..io.vocabulary import SIL_RESOLUTION
    from ..sil import run_sil

    metadata = {"scenario": str(args.scenario), "duration_s": s.duration_s, "rate_hz": s.rate_hz}
    with RunRecorder(args.out, "sil", s.name, SIL_RESOLUTION, TABLE_FORMATS[args.table_format], metadata) as rec, \
            progress_bar(s.n_steps, s.name, "step", args.no_progress) as bar:
        def record(chunk, solutions) -> None:
            rec.add(chunk.output_steps * s.step_s, NavStates.from_solutions(solutions),
                    NavStates.from_truth(chunk.truth))

        result = run_sil(s, progress=bar.update, on_chunk=record)
        counts = {"samples_rejected": result.samples_rejected, "encoder_rejected": result.encoder_rejected,
                  "saturated_samples": result.saturated_samples}
        info = rec.finish(extra=counts)
    print(f"{s.name}: {format_summary(info['summary'], SIL_RESOLUTION)}")
    summary = {"scenario": s.name, **info["summary"], **counts}
    if s.alignment is not None:
        from ..analysis.alignment import alignment_json, format_alignment, summarise_alignment

        aligned = summarise_alignment(result)
        print(format_alignment(aligned))
        summary["alignment"] = alignment_json(aligned)
    if args.out:
        print(f"run folder: {args.out} (errors, navigation, truth as {args.table_format}; run.json)")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return EXIT_OK

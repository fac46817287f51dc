"""`rins plot RUN_DIR [RUN_DIR...]`: the position, velocity, tilt and heading
errors of sil, replay or hil runs, overlaid (host/analysis/run_plots.py)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .arguments import add_command
from .errors import EXIT_OK, CliError
from .outputs import prepare_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "plot", run, help="error plots of run folders (sil, replay, hil), overlaid")
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="a run folder (rins sil/replay/hil --out) or an error table (errors.csv/.parquet)")
    p.add_argument("--out", type=Path, help="the figure (.png, .svg or .pdf); default RUN_DIR/errors.png for one "
                                            "run, errors.png here for several")
    p.add_argument("--title", help="the figure's title")


def run(args: argparse.Namespace) -> int:
    from ..analysis.run_plots import FORMATS
    from ..io.runs import load_run
    from ..io.table import TableError

    out = args.out or (args.runs[0] / "errors.png" if len(args.runs) == 1 and args.runs[0].is_dir()
                       else Path("errors.png"))
    if out.suffix.lower() not in FORMATS:
        raise CliError(f"--out {out}: unknown figure format {out.suffix or '(none)'!r}",
                       f"name a {', '.join(FORMATS)} file")
    runs = []
    for path in args.runs:
        try:
            runs.append(load_run(path))
        except TableError as exc:
            raise CliError(str(exc), "give a folder written by rins sil, replay or hil --out") from None
    prepare_outputs(files={"--out": out})

    from ..analysis.run_plots import plot_runs

    plot_runs(runs, out, args.title)
    print(f"{', '.join(r.name for r in runs)}: {out}")
    return EXIT_OK

"""The `rins` command.

    rins analyze table1 [--format text|json]       Table 1: paper vs Eq. 8 vs the physical model
    rins analyze angles --alpha A A A --beta B B B  equivalent errors of any installation
    rins analyze oa [--model eq8|physical]         the paper's L25(5^6) orthogonal experiment
    rins analyze optimise [--objective ...]        best angles by differential evolution
    rins scenario check FILE...                    validate scenario files
    rins sil SCENARIO [--out DIR] [--json FILE]    one SIL run: navigation errors vs truth
    rins replay LOG --scenario FILE [--out DIR]    a recorded IMU log (table or CAN log) through the core
    rins experiment [--out DIR] [--json]           the paper's 24 h experiment (make run)
    rins sweep DESIGN.toml [--out DIR] [--dry-run] a design study on Dask: angles x rotations x errors
    rins hil SCENARIO [...]                        the firmware as a virtual target on CAN
    rins calibrate PLAN --out calib.toml [...]     simulated lab calibration; --compare, --end-to-end
    rins plot RUN_DIR [RUN_DIR...]                 error plots of sil/replay/hil runs, overlaid

Units at this edge: degrees, deg/h, mGal, n mile; SI inside.
Exit codes: 0 ok, 1 run done but its check failed (HIL: samples lost),
2 usage or bad input, 3 environment (missing build, no SocketCAN, port in
use), 130 interrupted, 141 stdout closed early.  Errors are one line:
`rins <command>: <what> (<how to fix>)`.
"""

from __future__ import annotations

from . import analyze, calibrate, experiment, hil, plot, replay, scenario, sil, sweep
from .arguments import Parser
from .guard import run_guarded


def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed_version

    try:
        return installed_version("rins")
    except PackageNotFoundError:
        from .. import __version__

        return __version__


def build_parser() -> Parser:
    import argparse

    title, _, rest = __doc__.partition("\n\n")
    parser = Parser(prog="rins", description=title, epilog=rest,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"rins {version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (analyze, scenario, sil, replay, experiment, sweep, hil, calibrate, plot):
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_guarded(build_parser, argv)

"""The `rins` command.

    rins analyze table1 [--format text|json]       Table 1: paper vs Eq. 8 vs the physical model
    rins analyze angles --alpha A A A --beta B B B  equivalent errors of any installation
    rins analyze oa [--model eq8|physical]         the paper's L25(5^6) orthogonal experiment
    rins analyze optimise [--objective ...]        best angles by differential evolution
    rins scenario check FILE...                    validate scenario files
    rins sil SCENARIO [--out DIR] [--json FILE]    one SIL run: navigation errors vs truth
    rins experiment [--out DIR] [--json]           the paper's 24 h experiment (make run)
    rins hil SCENARIO [...]                        the firmware as a virtual target on CAN

Units at this edge: degrees, deg/h, mGal, n mile; SI inside.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .sim import units


def _add_analyze(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help="installation analysis (Table 1, Eq. 8, orthogonal experiment, optimiser)")
    s = p.add_subparsers(dest="what", required=True)
    t = s.add_parser("table1", help="the paper's Table 1 beside Eq. 8 and the physical model")
    t.add_argument("--format", choices=("text", "json"), default="text")
    t.add_argument("--bias", default="2 mGal", help="bias on each accelerometer axis (default: 2 mGal, the paper's)")
    a = s.add_parser("angles", help="equivalent errors of one installation")
    a.add_argument("--alpha", nargs=3, type=float, required=True, metavar="DEG", help="elevations alpha1..3 (deg)")
    a.add_argument("--beta", nargs=3, type=float, required=True, metavar="DEG", help="azimuths beta1..3 (deg)")
    a.add_argument("--bias", default="2 mGal", help="bias per axis, e.g. '2 mGal' or '0.01 deg/h'")
    a.add_argument("--format", choices=("text", "json"), default="text")
    o = s.add_parser("oa", help="L25(5^6) orthogonal experiment over the six angles (levels 15..75 deg)")
    o.add_argument("--model", choices=("eq8", "physical"), default="eq8")
    o.add_argument("--format", choices=("text", "json"), default="text")
    o.add_argument("--bias", default="2 mGal")
    z = s.add_parser("optimise", aliases=["optimize"], help="angles minimising an objective (scipy differential evolution)")
    z.add_argument("--objective", choices=("vertical", "horizontal", "noise", "combined"), default="combined")
    z.add_argument("--model", choices=("eq8", "physical"), default="physical")
    z.add_argument("--cond-max", type=float, default=20.0, help="condition-number bound on the installation (default 20)")
    z.add_argument("--top", type=int, default=5)
    z.add_argument("--seed", type=int, default=1)
    z.add_argument("--bias", default="2 mGal")
    z.add_argument("--format", choices=("text", "json"), default="text")


def _bias_value(text: str) -> tuple[float, str]:
    """A bias in the unit the user gave: (value in that unit, unit)."""
    for dimension, unit in (("acceleration", "mGal"), ("rate", "deg/h")):
        try:
            si = units.parse(text, dimension)
        except units.UnitError:
            continue
        return units.to_unit(si, dimension, unit), unit
    raise SystemExit(f"rins: --bias {text!r}: expected an acceleration (e.g. '2 mGal') or a rate (e.g. '0.01 deg/h')")


def _run_analyze(args: argparse.Namespace) -> int:
    from .analysis import design, installation

    bias, unit = _bias_value(args.bias)
    if args.what == "table1":
        rows = installation.table1_rows(bias)
        print(json.dumps(rows, indent=2) if args.format == "json" else installation.format_table1(rows))
        return 0
    if args.what == "angles":
        eq8 = installation.eq8_equivalent(args.alpha, args.beta, bias)
        try:
            phys = installation.physical_equivalent(args.alpha, args.beta, bias)
        except Exception as exc:  # singular installation
            raise SystemExit(f"rins: installation alpha={args.alpha} beta={args.beta} is singular: {exc}")
        result = {
            "alpha_deg": args.alpha,
            "beta_deg": args.beta,
            "bias": bias,
            "unit": unit,
            "eq8": {"N": eq8.north, "E": eq8.east, "U": eq8.up},
            "physical": {
                "N": phys.north, "E": phys.east, "U": phys.up, "det": phys.det,
                "condition_number": phys.condition_number,
                "noise_horizontal": phys.noise_horizontal, "noise_vertical": phys.noise_vertical,
            },
        }
        if args.format == "json":
            print(json.dumps(result, indent=2))
        else:
            print(f"installation alpha = {args.alpha} deg, beta = {args.beta} deg, {bias:g} {unit} per axis")
            print(f"  Eq. 8 (paper model): N/E amplitude {eq8.north:.4f} {unit}, U {eq8.up:.4f} {unit}")
            print(f"  physical (M^-1):     N/E amplitude {phys.north:.4f} {unit}, U {phys.up:.4f} {unit}")
            print(f"  det M = {phys.det:.4f}, condition number {phys.condition_number:.3f}, "
                  f"noise amplification {phys.noise_horizontal:.3f} (horizontal) / {phys.noise_vertical:.3f} (vertical)")
        return 0
    if args.what == "oa":
        result = design.orthogonal_experiment(bias, args.model)
        if args.format == "json":
            print(json.dumps({"runs": result.runs, "k_means": result.k_means, "ranges": result.ranges,
                              "best_levels_deg": result.best_levels_deg}, indent=2, default=float))
        else:
            print(design.format_orthogonal_experiment(result, args.model))
        return 0
    if args.what in ("optimise", "optimize"):
        found = design.optimise(args.objective, bias, args.model, args.cond_max, args.top, args.seed)
        if args.format == "json":
            print(json.dumps([o.__dict__ for o in found], indent=2))
        else:
            print(f"best installations for objective '{args.objective}' ({args.model} model, {bias:g} {unit} per axis, "
                  f"condition number <= {args.cond_max:g}):")
            for i, o in enumerate(found, start=1):
                r = o.responses
                print(f"  {i}. alpha = {', '.join(f'{x:8.3f}' for x in o.alpha_deg)} deg  "
                      f"beta = {', '.join(f'{x:8.3f}' for x in o.beta_deg)} deg  "
                      f"N/E {r['N']:.4f}  U {r['U']:+.4f} {unit}  cond {r['cond']:.2f}")
        return 0
    raise AssertionError(args.what)


def _add_scenario(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenario", help="scenario files")
    s = p.add_subparsers(dest="what", required=True)
    c = s.add_parser("check", help="validate scenario files and print what they mean")
    c.add_argument("files", nargs="+", type=Path)


def _run_scenario(args: argparse.Namespace) -> int:
    from .sim import scenario as sc

    status = 0
    for f in args.files:
        try:
            s = sc.load(f)
        except sc.ScenarioError as exc:
            print(f"rins: {exc}", file=sys.stderr)
            status = 2
            continue
        print(f"{f}: ok — '{s.name}', {s.duration_s / 3600:g} h at {s.rate_hz:g} Hz, {s.trajectory.kind}, "
              f"turntable {s.turntable.scheme}, gyro {'orthogonal' if s.gyro.orthogonal else 'non-orthogonal'} "
              f"({s.gyro.model}), accel {'orthogonal' if s.accel.orthogonal else 'non-orthogonal'} ({s.accel.model})")
    return status


def _add_sil(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sil", help="one software-in-the-loop run of a scenario")
    p.add_argument("scenario", type=Path)
    p.add_argument("--duration", help="override the scenario's duration, e.g. '2 h'")
    p.add_argument("--out", type=Path, help="write the error time series (CSV) here")
    p.add_argument("--json", type=Path, help="write the summary as JSON here")
    p.add_argument("--no-progress", action="store_true")


def load_scenario_or_exit(path: Path, duration: str | None = None):
    from dataclasses import replace

    from .sim import scenario as sc

    try:
        s = sc.load(path)
    except sc.ScenarioError as exc:
        raise SystemExit(f"rins: {exc}")
    if duration:
        try:
            seconds = units.parse(duration, "time")
        except units.UnitError as exc:
            raise SystemExit(f"rins: --duration: {exc}")
        if not 0 < seconds <= 30 * 86400:
            raise SystemExit("rins: --duration: allowed (0, 30] d")
        s = replace(s, duration_s=seconds)
    return s


def progress_bar(total: int, description: str, disable: bool = False):
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="step", unit_scale=True, disable=disable, leave=False,
                dynamic_ncols=True, mininterval=0.5)


def _run_sil(args: argparse.Namespace) -> int:
    from .analysis.report import write_series_csv
    from .sil import run_sil

    s = load_scenario_or_exit(args.scenario, args.duration)
    with progress_bar(s.n_steps, s.name, args.no_progress) as bar:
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
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / f"{Path(args.scenario).stem}.csv"
        write_series_csv(path, result)
        print(f"error series: {path}")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rins", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_analyze(sub)
    _add_scenario(sub)
    _add_sil(sub)
    from .analysis import experiment

    experiment.add_parser(sub)
    from .link import hil

    hil.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "analyze":
        return _run_analyze(args)
    if args.command == "scenario":
        return _run_scenario(args)
    if args.command == "sil":
        return _run_sil(args)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

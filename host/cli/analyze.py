"""`rins analyze table1|angles|oa|optimise`: the installation analysis
(Table 1, Eq. 8 against the physical model, the orthogonal experiment, the
optimiser)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .arguments import add_command, load_scenario, number
from .errors import EXIT_OK, CliError
from .outputs import json_text
from .progress import progress_bar


def _degrees_in(spec_name: str, what: str):
    """An argparse type: an angle in degrees within the range of a scenario
    key's spec (host/sim/scenario/schema.py, imported when an angle is given)."""

    def convert(text: str) -> float:
        from ..sim import scenario as sc
        from ..sim.units import DEG

        spec = getattr(sc, spec_name)
        lo, hi = spec.lo / DEG, spec.hi / DEG
        return number(lo, hi, f"{what} in [{lo:g}, {hi:g}] deg")(text)

    return convert


ELEVATION = _degrees_in("ANGLE3", "an elevation")  # [triad] alpha's range
AZIMUTH = _degrees_in("AZIMUTH3", "an azimuth")  # [triad] beta's range
MODELS = ("eq8", "physical")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help="installation analysis (Table 1, Eq. 8, orthogonal experiment, optimiser)")
    analyses = p.add_subparsers(dest="what", required=True)
    table1 = add_command(analyses, "table1", run_table1,
                         help="the paper's Table 1 beside Eq. 8 and the physical model")
    table1.add_argument("--format", choices=("text", "json"), default="text")
    table1.add_argument("--bias", default="2 mGal",
                        help="bias on each accelerometer axis (default: 2 mGal, the paper's)")
    angles = add_command(analyses, "angles", run_angles, help="equivalent errors of one installation")
    angles.add_argument("--alpha", nargs=3, type=ELEVATION, required=True, metavar="DEG",
                        help="elevations alpha1..3 (deg)")
    angles.add_argument("--beta", nargs=3, type=AZIMUTH, required=True, metavar="DEG", help="azimuths beta1..3 (deg)")
    angles.add_argument("--bias", default="2 mGal", help="bias per axis, e.g. '2 mGal' or '0.01 deg/h'")
    angles.add_argument("--format", choices=("text", "json"), default="text")
    oa = add_command(analyses, "oa", run_oa,
                     help="L25(5^6) orthogonal experiment over the six angles (levels 15..75 deg)")
    oa.add_argument("--model", choices=MODELS, default="eq8")
    oa.add_argument("--format", choices=("text", "json"), default="text")
    oa.add_argument("--bias", default="2 mGal")
    optimise = add_command(analyses, "optimise", run_optimise, aliases=["optimize"],
                           help="angles minimising an objective (scipy differential evolution)")
    optimise.add_argument("--objective", choices=("vertical", "horizontal", "noise", "combined"), default="combined")
    optimise.add_argument("--model", choices=MODELS, default="physical")
    optimise.add_argument("--cond-max", type=number(1.0, 1e6, "a condition number in [1, 1e6]"), default=20.0,
                          help="condition-number bound on the installation (default 20; a condition number is >= 1)")
    optimise.add_argument("--top", type=number(1, 1000, "an integer in [1, 1000]", integer=True), default=5)
    optimise.add_argument("--seed", type=number(0, 2**32 - 1, "an integer in [0, 2^32 - 1]", integer=True),
                          default=1)
    optimise.add_argument("--bias", default="2 mGal")
    optimise.add_argument("--format", choices=("text", "json"), default="text")
    optimise.add_argument("--no-progress", action="store_true")
    alignment = add_command(analyses, "alignment", run_alignment,
                            help="a self-aligned start-up of a scenario against the theoretical limits "
                                 "(docs/alignment.md)")
    alignment.add_argument("scenario", type=Path,
                           help="scenario file (the default [alignment] plan is added if it has none)")


def bias_value(text: str) -> tuple[float, str]:
    """A bias in the unit the user gave: (value in that unit, unit)."""
    from ..sim import units

    for dimension, unit in (("acceleration", "mGal"), ("rate", "deg/h")):
        try:
            si = units.parse(text, dimension)
        except units.UnitError:
            continue
        return units.to_unit(si, dimension, unit), unit
    raise CliError(f"--bias: {text!r} is neither an acceleration (e.g. '2 mGal') nor a rate (e.g. '0.01 deg/h')")


def run_table1(args: argparse.Namespace) -> int:
    bias, unit = bias_value(args.bias)

    from ..analysis import installation

    rows = installation.table1_rows(bias, unit)
    print(json_text(rows) if args.format == "json" else installation.format_table1(rows))
    return EXIT_OK


def run_angles(args: argparse.Namespace) -> int:
    bias, unit = bias_value(args.bias)

    from ..analysis import installation

    eq8 = installation.eq8_equivalent(args.alpha, args.beta, bias)
    try:
        phys = installation.physical_equivalent(args.alpha, args.beta, bias)
    except (ValueError, ArithmeticError) as exc:  # singular installation
        raise CliError(f"installation alpha={args.alpha} beta={args.beta} is singular: {exc}",
                       "choose axes that are not coplanar") from None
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
        print(json_text(result))
        return EXIT_OK
    print(f"installation alpha = {args.alpha} deg, beta = {args.beta} deg, {bias:g} {unit} per axis")
    print(f"  Eq. 8 (paper model): N/E amplitude {eq8.north:.4f} {unit}, U {eq8.up:.4f} {unit}")
    print(f"  physical (M^-1):     N/E amplitude {phys.north:.4f} {unit}, U {phys.up:.4f} {unit}")
    print(f"  det M = {phys.det:.4f}, condition number {phys.condition_number:.3f}, "
          f"noise amplification {phys.noise_horizontal:.3f} (horizontal) / {phys.noise_vertical:.3f} (vertical)")
    return EXIT_OK


def run_oa(args: argparse.Namespace) -> int:
    bias, unit = bias_value(args.bias)

    from ..analysis import design

    result = design.orthogonal_experiment(bias, args.model)
    if args.format == "json":
        print(json_text({"unit": unit, "runs": result.runs, "k_means": result.k_means, "level_runs": result.level_runs,
                         "ranges": result.ranges, "best_levels_deg": result.best_levels_deg, "ties": result.ties,
                         "singular_runs": result.singular_runs}))
    else:
        print(design.format_orthogonal_experiment(result, args.model, unit))
    return EXIT_OK


def run_optimise(args: argparse.Namespace) -> int:
    bias, unit = bias_value(args.bias)

    from ..analysis import design

    runs = args.top + 2
    with progress_bar(runs, f"optimise {args.objective}", "run", args.no_progress) as bar:
        found = design.optimise(args.objective, bias, args.model, args.cond_max, args.top, args.seed, runs,
                                progress=lambda k: bar.update(1))
    if args.format == "json":
        print(json_text([o.__dict__ for o in found]))
        return EXIT_OK
    print(f"best installations for objective '{args.objective}' ({args.model} model, {bias:g} {unit} per axis, "
          f"condition number <= {args.cond_max:g}); {len(found)} distinct design(s) from {runs} runs "
          "(designs equal up to axis order, a common azimuth, mirror images are one; docs/installation-analysis.md):")
    for i, o in enumerate(found, start=1):
        r = o.responses
        bounds = [b for b, on in (("on the condition bound", o.on_condition_bound),
                                  ("an axis along the rotation axis", o.on_alpha_bound)) if on]
        print(f"  {i}. alpha = {', '.join(f'{x:8.3f}' for x in o.alpha_deg)} deg  "
              f"beta = {', '.join(f'{x:8.3f}' for x in o.beta_deg)} deg")
        print(f"     N/E {r['N']:.4f}  U {r['U']:+.4f} {unit}  cond {r['cond']:.2f}  noise amplification "
              f"{r['noise']:.2f} horizontal / {r['noise_vertical']:.2f} vertical; found by {o.copies} of {runs} runs"
              + (f"; {', '.join(bounds)}" if bounds else ""))
    if any(o.on_condition_bound for o in found):
        print("  (on the bound: the objective would improve past --cond-max; the noise amplification is the price)")
    return EXIT_OK


def run_alignment(args: argparse.Namespace) -> int:
    s = load_scenario(args.scenario)

    from ..analysis.alignment import alignment_only_scenario, format_alignment, format_limits, summarise_alignment
    from ..sil import run_sil

    s = alignment_only_scenario(s)
    print(format_alignment(summarise_alignment(run_sil(s))))
    print(format_limits(s))
    return EXIT_OK

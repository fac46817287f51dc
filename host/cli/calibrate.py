"""`rins calibrate`: a lab calibration of the IMU, simulated from a plan.

    rins calibrate PLAN.toml --out calib.toml [--seed N] [--scenario-out field.toml]
    rins calibrate --compare PLAN.toml... [--schemes orthogonal scheme1 ...] [--format markdown|json]
    rins calibrate --end-to-end PLAN.toml [--schemes ...] [--duration 24h]

The first simulates the plan on the two-axis lab table (the unit's truth
drawn from the plan's spreads), estimates each triad's measurement matrix,
bias and asymmetry by least squares and writes the calibration file
(docs/calibration.md); --scenario-out also writes a scenario of that unit in
the field of the plan's IMU scenario, told the calibration, for `rins sil`
and `rins hil`.  The second prints the Cramér-Rao sigma each plan can reach
for each installation; the third calibrates the unit installed as each
scheme and compares SIL runs told the calibration, the truth and the
drawing.  Units at this edge: ppm, deg/h, mGal, arcmin.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from ..sim import paper_schemes
from .arguments import add_command, load_scenario, number
from .errors import EXIT_OK, CliError
from .outputs import prepare_outputs
from .progress import progress_bar

SEED = number(0, 2**63 - 1, "an integer in [0, 2^63 - 1]", integer=True)


def add_parser(sub: argparse._SubParsersAction) -> None:
    title, _, _ = __doc__.partition("\n\n")
    p = add_command(sub, "calibrate", run, help="simulated lab calibration from a plan; plan comparison (Cramér-Rao)",
                    description=title, epilog=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("plans", nargs="+", type=Path, metavar="PLAN.toml")
    p.add_argument("--out", type=Path, help="calibration file to write (NAME.toml)")
    p.add_argument("--seed", type=SEED, help="seed of the simulated run (default: the plan's)")
    p.add_argument("--scenario-out", type=Path, help="also write a field scenario of the calibrated unit (NAME.toml)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--compare", action="store_true", help="compare the plans' achievable sigmas instead")
    what.add_argument("--end-to-end", action="store_true",
                      help="SIL runs of each scheme told the calibration, the truth and the drawing (markdown table)")
    p.add_argument("--duration", help="SIL duration for --end-to-end, e.g. '2 h' (default: the scheme's, 24 h)")
    p.add_argument("--schemes", nargs="+", default=None, metavar="NAME",
                   help="installations (scenarios/paper/NAME.toml; default: all four)")
    p.add_argument("--format", choices=("markdown", "json"), default="markdown")
    p.add_argument("--no-progress", action="store_true")


def _plan(path: Path):
    from ..sim import calplan
    from ..sim.scenario import ScenarioError

    try:
        return calplan.load(path)
    except ScenarioError as exc:
        raise CliError(str(exc)) from None


def _schemes(names: list[str] | None) -> tuple[str, ...]:
    if names is None:
        return paper_schemes.SCHEMES
    for name in names:
        if name not in paper_schemes.SCHEMES:
            raise CliError(f"--schemes: {name!r} is not an installation; allowed: {', '.join(paper_schemes.SCHEMES)}")
    return tuple(names)


def _toml_name(option: str, path: Path | None) -> None:
    if path is not None and path.suffix != ".toml":
        raise CliError(f"{option} {path}: a calibration or scenario file is named NAME.toml",
                       f"e.g. {option} {path.with_suffix('.toml').name}")


def run(args: argparse.Namespace) -> int:
    schemes = _schemes(args.schemes)
    plans = [_plan(p) for p in args.plans]  # every plan loads before anything runs
    if args.compare:
        return _compare(args, schemes)
    if len(plans) != 1:
        raise CliError(f"{len(plans)} plans given: calibrate takes one (several only with --compare)")
    if args.end_to_end:
        return _end_to_end(args, plans[0], schemes)
    if args.out is None:
        raise CliError("no calibration file to write", "name it: --out calib.toml")
    _toml_name("--out", args.out)
    _toml_name("--scenario-out", args.scenario_out)
    prepare_outputs(files={"--out": args.out, "--scenario-out": args.scenario_out})
    return _calibrate(args, plans[0])


def _compare(args: argparse.Namespace, schemes: tuple[str, ...]) -> int:
    from ..calib import compare

    rows = compare.compare_plans(args.plans, schemes)
    if args.format == "json":
        print(json.dumps([r.__dict__ for r in rows], indent=2, default=float))
    else:
        print(compare.format_plan_rows(rows))
    return EXIT_OK


def _end_to_end(args: argparse.Namespace, plan, schemes: tuple[str, ...]) -> int:
    from ..calib import compare

    durations = {name: load_scenario(paper_schemes.scenario_path(name), args.duration).duration_s
                 for name in schemes}  # --duration checked at each scheme's rate
    rows = []
    with progress_bar(len(schemes), "end to end", "scheme", args.no_progress) as bar:
        for name in schemes:
            rows += compare.end_to_end(plan, (name,), durations[name] if args.duration else None, args.seed)
            bar.update(1)
    if args.format == "json":
        print(json.dumps([r.__dict__ for r in rows], indent=2))
    else:
        print(compare.format_end_to_end(rows))
    return EXIT_OK


def _calibrate(args: argparse.Namespace, plan) -> int:
    from ..calib import calfile, lab
    from ..calib.estimate import derived_axes, truth_vector
    from ..sim import units

    seed = plan.seed if args.seed is None else args.seed
    with progress_bar(1, f"calibrating on {plan.name}", "run", args.no_progress) as bar:
        result, record = lab.run_simulated(plan, seed)
        bar.update(1)
    calfile.write(args.out, lab.calibration_file_from(result, seed))
    summary = {"plan": plan.name, "seed": seed, "out": str(args.out)}
    for name, (dim, unit) in (("gyro", ("rate", "deg/h")), ("accel", ("acceleration", "mGal"))):
        e = getattr(result, name)
        z = (e.theta - truth_vector(getattr(record.truth, name), e.names)) / e.sigma
        (_alpha, _s_alpha), (_beta, _s_beta), (scale, _s_scale) = derived_axes(e, None)
        summary[name] = {
            "chi2_per_dof": e.chi2 / max(e.dof, 1),
            "max_abs_error_over_sigma": float(abs(z).max()),
            "bias": [units.to_unit(float(b), dim, unit) for b in e.bias],
            "bias_sigma": [units.to_unit(float(s), dim, unit) for s in e.sigma[9:12]],
            "matrix_sigma_ppm_max": float(e.sigma[:9].max() / units.PPM),
            "unit": unit,
        }
        if e.model == "physical":
            summary[name]["scale_factor_ppm"] = [float(x / units.PPM) for x in scale]
    if args.scenario_out:
        if any(abs(t.asymmetry).max() > 0 for t in (record.truth.gyro, record.truth.accel)):
            print("rins calibrate: note: the field scenario leaves out the truth's asymmetry (the navigation "
                  "simulator has none)", file=sys.stderr)
        lab.write_field_scenario(args.scenario_out, Path(plan.imu_scenario_path), _without_asymmetry(record.truth),
                                 args.out)
        summary["scenario_out"] = str(args.scenario_out)
    if args.format == "json":
        print(json.dumps(summary, indent=2))
        return EXIT_OK
    print(f"{plan.name} (seed {seed}) -> {args.out}")
    for name in ("gyro", "accel"):
        s = summary[name]
        print(f"  {name}: chi2/dof {s['chi2_per_dof']:.2f}, max |estimate - truth| / sigma "
              f"{s['max_abs_error_over_sigma']:.2f}, K sigma <= {s['matrix_sigma_ppm_max']:.3g} ppm, bias "
              + ", ".join(f"{b:.5g}" for b in s["bias"]) + f" {s['unit']} (sigma "
              + ", ".join(f"{x:.2g}" for x in s["bias_sigma"]) + ")")
    return EXIT_OK


def _without_asymmetry(truth):
    import numpy as np

    return replace(truth, gyro=replace(truth.gyro, asymmetry=np.zeros(3), g_sensitivity=np.zeros((3, 3))),
                   accel=replace(truth.accel, asymmetry=np.zeros(3)))

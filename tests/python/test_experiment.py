"""The 24 h experiment (issue 4): the pipeline against the error equations,
closure, the unmodulated drift, and the outputs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rins.analysis import experiment
from rins.sil import run_sil
from rins.sim import scenario as sc
from rins.sim import units

REPO = Path(__file__).resolve().parents[2]
TOLERANCE = 0.05  # the stated agreement of the nonlinear runs with Eq. 9


@pytest.fixture(scope="module")
def short_experiment(tmp_path_factory):
    """`rins experiment` on every scheme for 2 h, as a user would run it,
    the JSON table on stdout (alone there, for a pipe: json.loads reads all
    of it), the text table then on stderr."""
    out = tmp_path_factory.mktemp("experiment")
    proc = subprocess.run(
        [sys.executable, "-m", "rins", "experiment", "--duration", "2 h", "--runs", "2", "--out", str(out),
         "--json", "-", "--no-progress"],
        capture_output=True, text=True, cwd=REPO, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    json_path = out / "table.json"
    json_path.write_text(json.dumps(json.loads(proc.stdout)))
    return out, json_path, proc.stderr


def test_short_runs_match_the_error_equations(short_experiment):
    out, _, _ = short_experiment
    rows = json.loads((out / "error_model.json").read_text())
    assert len(rows) == 14  # 4 schemes x model x gyro variant, the orthogonal scheme twice
    for row in rows:
        for key in ("dPe_max_nmi", "dPn_max_nmi", "dVe_max_mps", "dVn_max_mps"):
            assert abs(row[f"rel_{key}"]) <= TOLERANCE, (row["case"], key, row[f"rel_{key}"])


def test_json_table_has_every_key_for_every_scheme(short_experiment):
    _, json_path, stdout = short_experiment
    table = json.loads(json_path.read_text())
    assert [e["scheme"] for e in table] == [experiment.SCHEME_TITLES[s] for s in experiment.SCHEMES]
    for entry in table:
        for key in ("scheme", "dVe_max_mps", "dVn_max_mps", "dPe_max_nmi", "dPn_max_nmi", "paper",
                    *experiment.ATTITUDE_KEYS):
            assert key in entry
        assert set(entry["paper"]) == {"dVe_max_mps", "dVn_max_mps", "dPe_max_nmi", "dPn_max_nmi"}
        assert entry["monte_carlo"]["runs"] == 2
        assert len(entry["variants"]) in (2, 4)
        assert all(np.isfinite(entry[k]) and entry[k] >= 0 for k in experiment.TABLE_KEYS)
    # the paper's Table 2, typed in from the paper
    orth = table[0]["paper"]
    paper_values = (1.95, 1.91, 5.06, 7.32)
    assert (orth["dVe_max_mps"], orth["dVn_max_mps"], orth["dPe_max_nmi"], orth["dPn_max_nmi"]) == paper_values
    assert "Orthogonal scheme" in stdout


def test_self_aligned_variant_beside_the_given_attitude(short_experiment):
    """Every scheme also starts by self-alignment (2 min coarse + 10 min fine,
    the documented plan), then navigates free as long as the given-attitude
    run.  The filter, with the table turning, estimates the residual biases
    (the drift along the rotation axis too, which rotation leaves and which
    dominates the budget) and puts them into the compensation: the free run
    after it must beat the same run told its attitude but not its biases."""
    out, json_path, stdout = short_experiment
    table = json.loads(json_path.read_text())
    for entry in table:
        a = entry["self_aligned"]
        assert a["alignment"]["time_to_nav_s"] == 720.0
        assert all(np.isfinite(a[k]) and a[k] >= 0 for k in experiment.TABLE_KEYS)
        given = math.hypot(entry["dPe_max_nmi"], entry["dPn_max_nmi"])
        assert math.hypot(a["dPe_max_nmi"], a["dPn_max_nmi"]) < given, entry["scheme"]
        # the heading found is far inside the given run's 1 arcmin encoder error
        assert abs(a["alignment"]["heading_error_rad"]) < 60.0 * units.ARCSEC
    report = (out / "report.md").read_text()
    assert "## Self-aligned start-up" in report
    assert "self-aligned start-up" in stdout
    assert list((out / "series").glob("*self-aligned.csv"))


def test_plots_exist_and_are_non_empty_pngs(short_experiment):
    import matplotlib.image

    out, _, _ = short_experiment
    for name in ("fig2_velocity.png", "fig2_position.png", "physical_position.png", "budget.png", "error_model.png"):
        path = out / name
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 200 and image.shape[1] > 200
        assert np.std(image[..., :3]) > 0.01  # something is drawn
    report = (out / "report.md").read_text()
    assert "Table 2" in report and "Error budget" in report and "fig2_position.png" in report
    assert list((out / "series").glob("*.csv"))


def test_with_every_error_off_24h_closes_within_1m():
    s = sc.load(REPO / "scenarios" / "paper" / "scheme3.toml").with_errors_off()
    r = run_sil(s)
    assert np.max(np.hypot(r.position_error_enu_m[:, 0], r.position_error_enu_m[:, 1])) < 1.0


def test_drift_along_the_rotation_axis_turns_the_heading_at_the_drift_rate():
    # Orthogonal triad: gyro axis 2 is the up axis, the rotation axis.  Its
    # drift is not modulated: the heading error grows as drift x t.
    base = sc.load(REPO / "scenarios" / "paper" / "orthogonal.toml").with_errors_off()
    drift = 0.01 * units.DEG / 3600
    s = replace(base, duration_s=2 * 3600, gyro=replace(base.gyro, bias=(0.0, drift, 0.0)))
    r = run_sil(s)
    slope = np.polyfit(r.time_s, r.attitude_error_n_rad[:, 2], 1)[0]
    assert slope == pytest.approx(-drift, rel=0.02)  # a positive drift turns the computed frame anticlockwise
    # the same drift on a horizontal gyro is modulated: no steady heading growth
    s_h = replace(base, duration_s=2 * 3600, gyro=replace(base.gyro, bias=(drift, 0.0, 0.0)))
    slope_h = np.polyfit(r.time_s, run_sil(s_h).attitude_error_n_rad[:, 2], 1)[0]
    assert abs(slope_h) < 0.05 * drift


def test_report_set_up_text_reads_the_scenario():
    from rins.analysis import report

    base = sc.load(REPO / "scenarios" / "paper" / "orthogonal.toml")
    s = replace(base, duration_s=2 * 3600, initial=replace(base.initial, latitude_rad=-45 * units.DEG),
                turntable=replace(base.turntable, rate_rad_s=10 * units.DEG, encoder_bias_rad=2 * units.ARCMIN))
    text = report._setup_paragraph(s, 1.0, 1)[0] + " " + report._budget_why(s)
    assert text.startswith("2 h, stationary at 45 deg S 110 deg E, continuous rotation at 10 deg/s")
    assert "gyro drift 0.01 deg/h, accelerometer bias 2 mGal" in text  # the paper's values, from common.toml
    assert "reads 1 ppm as 0.036 deg/h" in text  # 1e-6 x 10 deg/s x 3600 s/h
    assert "The 2 arcmin encoder error" in text


def test_the_experiment_reports_the_heading_error_a_rotation_axis_drift_makes():
    """Drift along the rotation axis is not modulated: heading error = -drift x t
    (the computed frame turns anticlockwise, the yaw decreases), here
    0.01 deg/h for 2 h = 1.2 arcmin, in the summary beside Table 2's keys."""
    base = sc.load(REPO / "scenarios" / "paper" / "orthogonal.toml").with_errors_off()
    drift = 0.01 * units.DEG / 3600
    s = replace(base, duration_s=2 * 3600, gyro=replace(base.gyro, bias=(0.0, drift, 0.0)))
    r = experiment.run_case(experiment.Case("orthogonal/paper/non-orthogonal-gyros", "orthogonal", "paper",
                                            "non-orthogonal", "main", s))
    assert r.attitude["heading_error_end_arcmin"] == pytest.approx(-1.2, rel=0.02)
    assert r.attitude["heading_error_max_arcmin"] == pytest.approx(1.2, rel=0.02)
    assert r.attitude["tilt_error_max_arcmin"] < 0.05  # a vertical drift tilts nothing
    assert r.series["heading_error_arcmin"][-1] == pytest.approx(-1.2, rel=0.02)

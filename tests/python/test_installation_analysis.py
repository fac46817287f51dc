"""Table 1 and the installation models (issue 3): the paper's numbers, a
hand-computed case, the two models' relations, the orthogonal array."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from rins.analysis import design, installation
from rins.sim.installation import condition_number, measurement_matrix

D = math.pi / 180

# Table 1 as printed in the paper (typed in, not computed)
PAPER_U = (2.9319, 3.2497, 4.1815, 5.3960, 5.0781, 4.1463, 2.0000)
PAPER_ROW7_NE = 2.8284


def test_table1_u_column_all_rows_to_4_decimals():
    for (alpha, beta, _), u in zip(installation.PAPER_TABLE1, PAPER_U):
        assert round(installation.eq8_equivalent(alpha, beta, 2.0).up, 4) == u


def test_table1_row7_north_and_east():
    alpha, beta, _ = installation.PAPER_TABLE1[6]
    e = installation.eq8_equivalent(alpha, beta, 2.0)
    assert round(e.north, 4) == PAPER_ROW7_NE
    assert round(e.east, 4) == PAPER_ROW7_NE


def test_eq8_formula_equals_the_paper_measurement_model():
    # Eq. 8 written out (installation.eq8_equivalent) against C bias computed
    # through the simulator's measurement matrix (M = C^-1): two implementations.
    rng = np.random.default_rng(2)
    for _ in range(50):
        alpha = rng.uniform(-80, 80, 3)
        beta = rng.uniform(-180, 180, 3)
        bias = rng.uniform(-3, 3, 3)
        if condition_number(measurement_matrix(np.radians(alpha), np.radians(beta))) > 1e6:
            continue
        a = installation.eq8_equivalent(alpha, beta, bias)
        b = installation.model_equivalent(alpha, beta, bias, "paper")
        assert (a.north, a.up) == pytest.approx((b.north, b.up), rel=1e-9, abs=1e-12)


def test_physical_model_hand_computed_case():
    # Axes (s = right, forward, up): u1 forward (alpha 0, beta 0); u2 = -(sin 90, cos 90, 0) =
    # left (alpha 0, beta 90); u3 = -(0, cos 45, 0) + sin 45 z (alpha 45, beta 0).
    # M x = (1, 1, 1):  x_y = 1;  -x_x = 1;  -x_y / sqrt2 + x_z / sqrt2 = 1  ->  x = (-1, 1, 1 + sqrt2).
    p = installation.physical_equivalent([0, 0, 45], [0, 90, 0], 1.0)
    assert p.north == pytest.approx(math.sqrt(2))
    assert p.up == pytest.approx(1 + math.sqrt(2))
    assert p.det == pytest.approx(1 / math.sqrt(2))  # expanding along the first row: -1 * (-1 * s - 0) = s
    # Paper model for the same axes: C (1,1,1) = u1 + u2 + u3 = (-1, 1 - 1/sqrt2, 1/sqrt2)
    e = installation.eq8_equivalent([0, 0, 45], [0, 90, 0], 1.0)
    assert e.north == pytest.approx(math.hypot(1, 1 - 1 / math.sqrt(2)))
    assert e.up == pytest.approx(1 / math.sqrt(2))


def test_orthogonal_set_gives_identity_up_to_signs():
    alpha, beta, _ = installation.PAPER_TABLE1[6]
    m = measurement_matrix(np.radians(alpha), np.radians(beta))
    np.testing.assert_allclose(np.abs(m), np.eye(3)[[1, 2, 0]], atol=1e-15)  # axes forward, up, left
    assert condition_number(m) == pytest.approx(1.0)


@pytest.mark.parametrize("row", range(7))
def test_inverse_times_m_is_identity_for_every_row(row):
    alpha, beta, _ = installation.PAPER_TABLE1[row]
    for model in ("physical", "paper"):
        m = measurement_matrix(np.radians(alpha), np.radians(beta), model)
        np.testing.assert_allclose(np.linalg.inv(m) @ m, np.eye(3), atol=1e-13)


def test_physical_and_paper_models_agree_only_when_orthogonal():
    ortho = installation.PAPER_TABLE1[6]
    assert installation.physical_equivalent(ortho[0], ortho[1], 2.0).up == pytest.approx(
        installation.eq8_equivalent(ortho[0], ortho[1], 2.0).up)
    row1 = installation.PAPER_TABLE1[0]
    assert abs(installation.physical_equivalent(row1[0], row1[1], 2.0).up
               - installation.eq8_equivalent(row1[0], row1[1], 2.0).up) > 0.5


def test_noise_amplification_is_one_for_orthogonal_and_more_otherwise():
    ortho = installation.PAPER_TABLE1[6]
    p = installation.physical_equivalent(ortho[0], ortho[1], 1.0)
    assert (p.noise_horizontal, p.noise_vertical) == pytest.approx((1.0, 1.0))
    for alpha, beta, _ in installation.PAPER_TABLE1[:6]:
        assert installation.physical_equivalent(alpha, beta, 1.0).noise_horizontal > 1.0


def test_l25_is_balanced_in_every_column_and_pair():
    oa = design.l25_array()
    assert oa.shape == (25, 6)
    for col in range(6):
        assert np.bincount(oa[:, col], minlength=5).tolist() == [5] * 5
    for c1, c2 in itertools.combinations(range(6), 2):
        pairs = {(a, b) for a, b in zip(oa[:, c1], oa[:, c2])}
        assert len(pairs) == 25  # every level pair exactly once


def test_orthogonal_experiment_range_analysis_is_consistent():
    r = design.orthogonal_experiment(2.0, "eq8")
    assert len(r.runs) == 25
    # U = 2 sum sin(alpha): the betas have no influence on U at all
    for beta in ("beta1", "beta2", "beta3"):
        assert r.ranges["U"][beta] == pytest.approx(0.0, abs=1e-12)
    assert r.best_levels_deg["U"]["alpha1"] == 15.0


def test_optimiser_respects_the_condition_bound():
    found = design.optimise("vertical", 2.0, "physical", cond_max=5.0, top=1, seed=3)
    best = found[0]
    assert abs(best.responses["U"]) < 1e-3
    assert best.responses["cond"] <= 5.0 + 1e-9


def test_cli_table1_json_has_the_documented_keys(repo):
    out = subprocess.run([sys.executable, "-m", "rins", "analyze", "table1", "--format", "json"],
                         capture_output=True, text=True, check=True, cwd=repo)
    rows = json.loads(out.stdout)
    assert len(rows) == 7
    for row in rows:
        for key in ("alpha_deg", "beta_deg", "paper", "eq8", "physical"):
            assert key in row
        assert set(row["paper"]) == {"N", "E", "U"}
        assert {"N", "E", "U", "condition_number"} <= set(row["physical"])
    assert rows[6]["eq8"]["N"] == pytest.approx(2.8284, abs=1e-4)


# ------------------------------------------- analysis that says what it knows


def test_table1_bias_rescales_every_column_and_names_the_sensor():
    rows = installation.table1_rows(5.0, "mGal")
    assert [r["paper"]["U"] for r in rows] == pytest.approx([2.5 * u for u in PAPER_U])  # the paper's, for 5 mGal
    assert rows[6]["eq8"]["N"] == pytest.approx(2.5 * 2 * math.sqrt(2)) and rows[6]["eq8"]["U"] == pytest.approx(5.0)
    gyro = installation.table1_rows(0.01, "deg/h")
    assert gyro[6]["physical"]["U"] == pytest.approx(0.01) and gyro[0]["paper"]["U"] == pytest.approx(PAPER_U[0] / 200)
    text = installation.format_table1(gyro)
    head = text.splitlines()[0]
    assert "(deg/h) for 0.01 deg/h gyro drift on each gyro axis" in head
    assert head.count("mGal") == 1 and "rescaled by 0.005" in head  # only where it says what the paper had
    assert "0.0146595" in text  # 2.9319 / 200, shown to the digits it has


def test_oa_counts_the_runs_behind_each_level_mean_and_calls_a_tie_a_tie():
    """L25 runs with b = 0 are (a, 0, a, a, a, a): alpha2 at 15 deg and three
    equal azimuths put the three axes in one vertical plane -- singular.  So
    alpha2's 15-deg level has no run and every level of alpha1 loses one."""
    phys = design.orthogonal_experiment(2.0, "physical")
    assert phys.singular_runs == [1, 6, 11, 16, 21]
    assert phys.level_runs["N"]["alpha2"] == [0, 5, 5, 5, 5]
    assert phys.level_runs["N"]["alpha1"] == [4, 4, 4, 4, 4]
    assert math.isnan(phys.k_means["N"]["alpha2"][0]) and phys.best_levels_deg["N"]["alpha2"] != 15.0
    text = design.format_orthogonal_experiment(phys, "physical")
    assert "5 of 25 runs are singular" in text and "(of the 4 levels with runs)" in text
    # Eq. 8: U = b sum sin(alpha_i) does not depend on beta at all: a five-way tie, not a "best"
    eq8 = design.orthogonal_experiment(2.0, "eq8")
    for beta in ("beta1", "beta2", "beta3"):
        assert eq8.best_levels_deg["U"][beta] is None and eq8.ties["U"][beta] == list(design.LEVELS_DEG)
    assert "alpha1 = alpha2 = alpha3 > beta1 = beta2 = beta3" in design.format_orthogonal_experiment(eq8, "eq8")
    # the installation is as singular under either model: Eq. 8 merely still has a value there
    assert eq8.singular_runs == [1, 6, 11, 16, 21]
    assert all(math.isfinite(eq8.runs[i - 1]["N"]) for i in eq8.singular_runs)
    assert "Eq. 8 still gives them values" in design.format_orthogonal_experiment(eq8, "eq8")


def test_cli_oa_json_is_strict_and_says_what_the_means_rest_on(repo):
    out = subprocess.run([sys.executable, "-m", "rins", "analyze", "oa", "--model", "physical", "--format", "json",
                          "--bias", "0.01 deg/h"], capture_output=True, text=True, check=True, cwd=repo)
    doc = json.loads(out.stdout, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert doc["unit"] == "deg/h" and doc["singular_runs"] == [1, 6, 11, 16, 21]
    assert doc["runs"][0]["N"] is None and doc["k_means"]["N"]["alpha2"][0] is None  # no run: null, not NaN
    assert doc["level_runs"]["N"]["alpha2"] == [0, 5, 5, 5, 5]


def _angles_of(u: np.ndarray) -> tuple[list[float], list[float]]:
    """Eq. 5's angles of three s-frame axes (axis 1 without, axes 2 and 3
    with the horizontal sign flip); docs/frames.md."""
    alpha, beta = [], []
    for i, (x, y, z) in enumerate(u):
        sign = 1.0 if i == 0 else -1.0
        alpha.append(math.degrees(math.asin(max(-1.0, min(1.0, z)))))
        beta.append(math.degrees(math.atan2(sign * x, sign * y)))
    return alpha, beta


def _responses(alpha, beta):
    r = design.evaluate(alpha, beta, 2.0, "physical")
    return [r["N"], abs(r["U"]), r["cond"], r["noise"], r["noise_vertical"]]


@pytest.mark.parametrize("seed", range(4))
def test_the_installation_symmetries_leave_every_response_and_a_single_flip_does_not(seed):
    rng = np.random.default_rng(seed)
    alpha, beta = rng.uniform(-70, 70, 3).tolist(), rng.uniform(-180, 180, 3).tolist()
    u = design.axes_of(alpha, beta)
    base = _responses(alpha, beta)
    g = rng.uniform(-math.pi, math.pi)
    rot = np.array([[math.cos(g), -math.sin(g), 0], [math.sin(g), math.cos(g), 0], [0, 0, 1]])
    transforms = {
        "permutation": u[[2, 0, 1]],
        "rotation about z": u @ rot.T,
        "mirror x": u * [-1, 1, 1],
        "upside down": u * [1, 1, -1],
        "all reversed": -u,
    }
    for name, v in transforms.items():
        a2, b2 = _angles_of(v)
        assert _responses(a2, b2) == pytest.approx(base, rel=1e-9), name
        assert design.same_design((alpha, beta), (a2, b2)), name
    one = u.copy()
    one[1] = -one[1]  # one sensor reversed: its bias now acts with the other sign
    a3, b3 = _angles_of(one)
    assert _responses(a3, b3)[:2] != pytest.approx(base[:2], rel=1e-3)
    assert not design.same_design((alpha, beta), (a3, b3))
    assert not design.same_design((alpha, beta), ([x + 3 for x in alpha], beta))


def test_the_report_gives_its_verdict_and_says_when_it_is_not_the_papers_24_h():
    from rins.analysis import experiment, report

    def entry(key, paper_model, physical, paper):
        return {"scheme": experiment.SCHEME_TITLES[key], "key": key,
                "paper": dict(zip(report.TABLE_KEYS, paper)),
                "variants": [{"model": "paper", "gyros": "non-orthogonal", "dPe_max_nmi": paper_model[0],
                              "dPn_max_nmi": paper_model[1]},
                             {"model": "physical", "gyros": "non-orthogonal", "dPe_max_nmi": physical[0],
                              "dPn_max_nmi": physical[1]}]}

    summary = [entry("orthogonal", (5, 7), (3, 4), experiment.PAPER_TABLE2["orthogonal"]),
               entry("scheme1", (2, 3), (5, 6), experiment.PAPER_TABLE2["scheme1"]),
               entry("scheme2", (3, 3.5), (2, 3), experiment.PAPER_TABLE2["scheme2"]),
               entry("scheme3", (1.5, 2), (4, 4.5), experiment.PAPER_TABLE2["scheme3"])]
    text = report.verdict(summary, 24 * 3600.0)
    assert "the paper's sensor model (Eq. 5) every non-orthogonal scheme beats the orthogonal one" in text
    assert "2 to 3.5 n mile against 7; best Non-orthogonal scheme 3" in text
    assert "physical sensor model only Non-orthogonal scheme 2 beats" in text
    assert "The paper's Table 2: all three beat" in text and "not comparable" not in text
    assert "1 h run: its maxima are not comparable with the paper's 24 h values" in report.verdict(summary, 3600.0)
    assert report.duration_caveat(24 * 3600.0) is None

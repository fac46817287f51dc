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

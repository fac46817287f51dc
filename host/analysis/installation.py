"""Equivalent error magnitudes of a non-orthogonal installation (paper, Eq. 8, Table 1).

Two models of what the sensors measure (docs/installation-analysis.md):

* eq8 — the paper's: the outputs are the components of the input in the
  non-orthogonal basis (Eq. 5, x_s = C p).  A bias vector on the sensor axes
  then acts in s as C bias, whose horizontal part turns with the table
  (modulated, N and E amplitude) and whose vertical part does not (U).  This
  is Eq. 8 with its two slips corrected (cos a3 cos b3, sin a3 grad_z).
* physical — a sensor on axis u_i measures u_i . x (M has rows u_i) and the
  firmware recovers x with M^-1: the equivalent s-frame bias is M^-1 bias.

Magnitudes are returned in the unit of the bias given (mGal in, mGal out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim.installation import condition_number, measurement_matrix

# Table 1 of the paper: alpha1..3, beta1..3 (deg), then N, E, U (mGal) for 2 mGal per axis.
PAPER_TABLE1 = (
    ((15, 30, 45), (60, 75, 60), (0.9497, 0.9497, 2.9319)),
    ((60, 15, 30), (45, 60, 75), (2.3660, 2.3660, 3.2497)),
    ((75, 60, 15), (30, 45, 60), (2.3660, 2.3660, 4.1815)),
    ((60, 75, 60), (15, 30, 45), (0.4122, 0.4122, 5.3960)),
    ((45, 60, 75), (60, 15, 30), (0.3660, 0.3660, 5.0781)),
    ((30, 45, 60), (75, 60, 15), (1.1840, 1.1840, 4.1463)),
    ((0, 90, 0), (0, 0, 90), (2.8284, 2.8284, 2.0000)),
)
PAPER_BIAS = 2.0  # mGal on each accelerometer axis, the value Table 1 implies (row 7: U = 2)
PAPER_SCHEME_ROWS = {"scheme1": 1, "scheme2": 3, "scheme3": 5, "orthogonal": 7}


@dataclass(frozen=True)
class Equivalent:
    """Equivalent error in the n-frame of a rotating triad."""

    north: float  # amplitude of the modulated north error
    east: float  # amplitude of the modulated east error (equal to north for single-axis rotation)
    up: float  # unmodulated vertical error


@dataclass(frozen=True)
class PhysicalEquivalent(Equivalent):
    det: float  # det M
    condition_number: float  # kappa_2(M)
    noise_horizontal: float  # noise amplification, horizontal (per axis, RMS of x and y)
    noise_vertical: float  # noise amplification, vertical


def eq8_equivalent(alpha_deg, beta_deg, bias) -> Equivalent:
    """The paper's Eq. 8 (slips corrected) for biases (3,) on the sensor axes.

    N = A cos(wt) + B sin(wt), E = B cos(wt) - A sin(wt), U = sum sin(a_i) b_i with
    A = cos a1 cos b1 b_x - cos a2 cos b2 b_y - cos a3 cos b3 b_z,
    B = cos a1 sin b1 b_x - cos a2 sin b2 b_y - cos a3 sin b3 b_z,
    so both horizontal amplitudes are sqrt(A^2 + B^2)."""
    a = np.radians(np.asarray(alpha_deg, dtype=float))
    b = np.radians(np.asarray(beta_deg, dtype=float))
    g = np.broadcast_to(np.asarray(bias, dtype=float), (3,))
    sign = np.array([1.0, -1.0, -1.0])
    coeff_a = float(np.sum(sign * np.cos(a) * np.cos(b) * g))
    coeff_b = float(np.sum(sign * np.cos(a) * np.sin(b) * g))
    amp = float(np.hypot(coeff_a, coeff_b))
    up = float(np.sum(np.sin(a) * g))
    return Equivalent(amp, amp, up)


def model_equivalent(alpha_deg, beta_deg, bias, model: str) -> Equivalent:
    """M^-1 bias for the given measurement model, split into the horizontal
    amplitude (s-frame x, y, which turn with the table) and the vertical part."""
    a = np.radians(np.asarray(alpha_deg, dtype=float))
    b = np.radians(np.asarray(beta_deg, dtype=float))
    m = measurement_matrix(a, b, model)
    eq = np.linalg.solve(m, np.broadcast_to(np.asarray(bias, dtype=float), (3,)))
    amp = float(np.hypot(eq[0], eq[1]))
    return Equivalent(amp, amp, float(eq[2]))


def noise_amplification_of(m: np.ndarray) -> tuple[float, float]:
    """Horizontal and vertical noise amplification of the compensation M^-1:
    equal, independent noise sigma on each sensor gives the s-frame
    covariance sigma^2 M^-1 M^-T, so the amplification per s axis is the
    square root of its diagonal; the horizontal one the RMS of x and y."""
    m_inv = np.linalg.inv(m)
    cov = m_inv @ m_inv.T
    return float(np.sqrt(0.5 * (cov[0, 0] + cov[1, 1]))), float(np.sqrt(cov[2, 2]))


def physical_equivalent(alpha_deg, beta_deg, bias) -> PhysicalEquivalent:
    """The physically consistent model (measurement u_i . x, compensation M^-1)."""
    a = np.radians(np.asarray(alpha_deg, dtype=float))
    b = np.radians(np.asarray(beta_deg, dtype=float))
    m = measurement_matrix(a, b, "physical")
    eq = np.linalg.inv(m) @ np.broadcast_to(np.asarray(bias, dtype=float), (3,))
    amp = float(np.hypot(eq[0], eq[1]))
    noise_horizontal, noise_vertical = noise_amplification_of(m)
    return PhysicalEquivalent(
        north=amp,
        east=amp,
        up=float(eq[2]),
        det=float(np.linalg.det(m)),
        condition_number=condition_number(m),
        noise_horizontal=noise_horizontal,
        noise_vertical=noise_vertical,
    )


def _nue(e: Equivalent) -> dict[str, float]:
    return {"N": e.north, "E": e.east, "U": e.up}


SENSORS = {"mGal": ("accelerometer", "accelerometer bias"), "deg/h": ("gyro", "gyro drift")}


def table1_rows(bias: float = PAPER_BIAS, unit: str = "mGal") -> list[dict]:
    """Table 1: the paper's N, E, U beside Eq. 8 (ours) and the physical model,
    with differences (ours - paper), as plain dicts (JSON-ready), for `bias`
    in `unit` on each sensor axis.  The equivalents are linear in the bias
    and the geometry is the same for gyros and accelerometers, so the paper's
    values (for 2 mGal) are rescaled to bias / 2 of theirs, in `unit`."""
    sensor, _ = SENSORS[unit]
    scale = bias / PAPER_BIAS
    rows = []
    for number, (alpha, beta, (n, e, u)) in enumerate(PAPER_TABLE1, start=1):
        paper = {"N": n * scale, "E": e * scale, "U": u * scale}
        eq8 = _nue(eq8_equivalent(alpha, beta, bias))
        phys = physical_equivalent(alpha, beta, bias)
        physical = _nue(phys) | {
            "det": phys.det,
            "condition_number": phys.condition_number,
            "noise_horizontal": phys.noise_horizontal,
            "noise_vertical": phys.noise_vertical,
        }
        rows.append(
            {
                "row": number,
                "alpha_deg": list(alpha),
                "beta_deg": list(beta),
                "bias": {"value": bias, "unit": unit, "sensor": sensor, "paper_scale": scale},
                "paper": paper,
                "eq8": eq8,
                "physical": physical,
                "eq8_minus_paper": {k: eq8[k] - paper[k] for k in paper},
                "physical_minus_paper": {k: physical[k] - paper[k] for k in paper},
            }
        )
    return rows


def format_table1(rows: list[dict]) -> str:
    """Plain-text Table 1 with both models beside the paper's numbers, every
    column in the unit of the bias and named for its sensor."""
    b = rows[0]["bias"]
    unit, (sensor, error) = b["unit"], SENSORS[b["unit"]]
    # the paper's four decimals, for the bias it had: more for a smaller one
    d = max(4, 4 - math.floor(math.log10(b["paper_scale"]))) if b["paper_scale"] > 0 else 4
    w = d + 5
    head = (
        f"{'row':>3} {'alpha (deg)':>12} {'beta (deg)':>12} | {'paper N/E':>{w}} {'U':>{w - 2}} | "
        f"{'Eq.8 N/E':>{w}} {'U':>{w - 2}} {'dN':>{w - 1}} {'dU':>{w - 1}} | {'phys N/E':>{w}} {'U':>{w - 1}} "
        f"{'cond':>6} {'noise h/v':>9}"
    )
    paper_note = ("the paper's values (for 2 mGal accelerometer bias)" if b["paper_scale"] == 1.0 and unit == "mGal"
                  else f"the paper's values (for 2 mGal accelerometer bias) rescaled by {b['paper_scale']:g} "
                       f"to {b['value']:g} {unit}")
    lines = [
        f"Table 1 - equivalent error magnitudes ({unit}) for {b['value']:g} {unit} {error} on each {sensor} axis; "
        f"paper: {paper_note}",
        head,
        "-" * len(head),
    ]
    def x(value: float, width: int = w, sign: str = "") -> str:
        return f"{round(value, d) + 0.0:{sign}{width}.{d}f}"  # + 0.0: no '-0.0000'

    for r in rows:
        p, e, ph = r["paper"], r["eq8"], r["physical"]
        lines.append(
            f"{r['row']:>3} {'/'.join(str(v) for v in r['alpha_deg']):>12} "
            f"{'/'.join(str(v) for v in r['beta_deg']):>12} | "
            f"{x(p['N'])} {x(p['U'], w - 2)} | {x(e['N'])} {x(e['U'], w - 2)} {x(e['N'] - p['N'], w - 1, '+')} "
            f"{x(e['U'] - p['U'], w - 1, '+')} | {x(ph['N'])} {x(ph['U'], w - 1)} {ph['condition_number']:6.2f} "
            f"{ph['noise_horizontal']:5.2f}/{ph['noise_vertical']:.2f}"
        )
    lines += [
        "",
        "Eq.8: the paper's formula (x_s = C p, slips corrected) reproduces U for every row and N/E for row 7;",
        "rows 1-6 N/E do not follow from Eq. 8 (see docs/installation-analysis.md).",
        f"phys: sensors measure u_i . x and the firmware inverts M: equivalent {error} M^-1 b, condition",
        "number of M and the noise amplification sqrt(diag(M^-1 M^-T)) horizontal/vertical.",
    ]
    return "\n".join(lines)

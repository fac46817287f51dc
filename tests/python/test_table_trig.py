"""cos and sin of the turntable angle, the simulator's own (stream 2): the
compiled kernel against its numpy twin bit for bit, both against an
extended-precision truth, the constants against the firmware's rins_libm.c
(their one derivation, tools/libm_coefficients.py), and the library's
functions beyond the range the reduction is exact in."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rins.sim import kernels
from rins.sim.table_trig import table_cos_sin

REPO = Path(__file__).resolve().parents[2]
CONSTANTS = ("PIO2_1", "PIO2_2", "PIO2_3", "PIO2_4", "TWO_OVER_PI") + tuple(f"SIN_{i}" for i in range(6)) + \
    tuple(f"COS_{i}" for i in range(6))


def compiled(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    theta = np.ascontiguousarray(theta, dtype=float)
    c, s = np.empty_like(theta), np.empty_like(theta)
    kernels.table_cos_sin_into(theta, c, s)
    return c, s


def angles() -> np.ndarray:
    """Random angles over the range a 24 h table run covers, multiples of pi/4
    and their neighbours (the quadrant edges), and small ones."""
    rng = np.random.default_rng(7)
    quarter = np.arange(-4000, 4001) * (math.pi / 4)
    edges = np.concatenate([quarter, np.nextafter(quarter, np.inf), np.nextafter(quarter, -np.inf)])
    return np.concatenate([rng.uniform(-1e4, 1e4, 400_000), rng.uniform(-2.9e6, 2.9e6, 100_000), edges,
                           rng.uniform(-1e-3, 1e-3, 10_000), [0.0, -0.0, 1e-300, -5e-324]])


def test_the_constants_are_the_firmwares():
    c_file = (REPO / "firmware" / "src" / "core" / "rins_libm.c").read_text()
    for name in CONSTANTS:
        literal = re.search(rf"#define {name} (-?0x[0-9a-f.]+p[+-]\d+)", c_file)
        assert literal is not None, name
        assert getattr(kernels, name) == float.fromhex(literal.group(1)), name
    # the reduction is exact while |k| < 2^21: PIO2_1..3 have at most 32 significant bits, so k PIO2_i
    # has at most 53
    for name in ("PIO2_1", "PIO2_2", "PIO2_3"):
        assert (math.frexp(getattr(kernels, name))[0] * 2**32).is_integer(), name
    assert kernels.TABLE_TRIG_LIMIT_RAD * kernels.TWO_OVER_PI < 2**21


def test_compiled_and_numpy_give_the_same_bits():
    theta = np.concatenate([angles(), [3.1e6, -4e6, 1e12, -1e300, np.inf, -np.inf, np.nan,
                                       kernels.TABLE_TRIG_LIMIT_RAD, np.nextafter(kernels.TABLE_TRIG_LIMIT_RAD, 0)]])
    c, s = compiled(theta)
    c_np, s_np = table_cos_sin(theta)
    assert c.tobytes() == c_np.tobytes()
    assert s.tobytes() == s_np.tobytes()


def ulps(value: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """|value - truth| in units of the last place of the double nearest the truth."""
    nearest = truth.astype(float)
    return np.abs((value.astype(np.longdouble) - truth) / np.spacing(np.abs(nearest)).astype(np.longdouble))


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63, reason="needs an extended-precision long double")
def test_within_two_and_a_half_ulp_of_the_true_value():
    """Against cosl and sinl of the same double (64-bit significands, so a
    truth 2^11 times finer than the result's last place)."""
    theta = angles()
    c, s = compiled(theta)
    x = theta.astype(np.longdouble)
    assert float(np.max(ulps(c, np.cos(x)))) < 2.5
    assert float(np.max(ulps(s, np.sin(x)))) < 2.5
    # and as close as the library's on average (both well under an ulp)
    assert float(np.mean(ulps(c, np.cos(x)))) < 0.5 and float(np.mean(ulps(s, np.sin(x)))) < 0.5


def test_beyond_the_exact_reduction_the_library_is_used():
    theta = np.array([3.0e6, -3.0e6, 1e7, -2.5e8, 1e300, np.inf, np.nan])
    c, s = compiled(theta)
    with np.errstate(invalid="ignore"):
        assert c.tobytes() == np.cos(theta).tobytes()
        assert s.tobytes() == np.sin(theta).tobytes()
    inside = np.nextafter(kernels.TABLE_TRIG_LIMIT_RAD, 0)
    c, s = compiled(np.array([inside]))
    assert c[0] == pytest.approx(math.cos(inside), abs=1e-15)
    assert s[0] == pytest.approx(math.sin(inside), abs=1e-15)

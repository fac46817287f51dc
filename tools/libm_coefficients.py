#!/usr/bin/env python3
"""Derives every constant of the navigation core's elementary functions
(firmware/src/core/rins_libm.c) with mpmath, and prints them as C.

    python3 tools/libm_coefficients.py          # the constants, as pasted into rins_libm.c
    python3 tools/libm_coefficients.py --check  # also: the minimax errors per degree

Not run at build time: its output is pasted into rins_libm.c, which names
this script as the provenance of each constant; tests/python/test_libm_constants.py
runs it again and checks that the C file holds exactly these values.

What it computes (methods, not code, from the literature):
  - pi/2 split into three 32-bit pieces and a 53-bit tail for Cody-Waite
    range reduction (Cody & Waite, Software Manual for the Elementary
    Functions, 1980, ch. 8; Muller, Elementary Functions, 3rd ed., ch. 11):
    k * piece is exact for |k| < 2^21.
  - 2/pi in 32-bit words for the Payne-Hanek reduction of large arguments
    (Payne & Hanek, SIGNUM Newsletter 18(1), 1983).
  - Minimax polynomials by the Remez exchange algorithm (Muller ch. 3):
      sin r = r + r^3 S(r^2)        on |r| <= pi/4, relative error
      cos r = 1 - r^2/2 + r^4 C(r^2) on |r| <= pi/4, absolute error (cos >= 0.7 there)
      atan u = u + u^3 A(u^2)       on |u| <= 3/16, relative error
  - atan(k/8), k = 2..8, pi/2 and pi as double-double (hi + lo).
  - The smallest distance of a double below 2^21 to a multiple of pi/2 (by
    the continued fraction of 2/pi), which sets the precision the reduction
    must keep.
"""

from __future__ import annotations

import argparse

import mpmath
from mpmath import mp, mpf

mp.dps = 40

PI = mp.pi
PIO2 = PI / 2


def to_double(x) -> float:
    """Round-to-nearest double of an mpmath number."""
    return float(mpmath.mpf(x))


def hexf(x: float) -> str:
    """C99 hex-float literal."""
    if x == 0.0:
        return "0x0p+0"
    return float.hex(x).replace("0x1.", "0x1.").replace("p+", "p+")


def c_literal(x: float) -> str:
    return f"{hexf(x)} /* {x:.17g} */"


def split_bits(x, bits: int) -> float:
    """x truncated to its leading `bits` significant bits (toward zero)."""
    e = mpmath.floor(mpmath.log(abs(x), 2))
    scale = mpf(2) ** (bits - 1 - e)
    return to_double(mpmath.floor(x * scale) / scale)


def pio2_pieces() -> list[float]:
    pieces = []
    with mp.workdps(100):
        rest = mp.pi / 2
        for _ in range(3):
            p = split_bits(rest, 32)
            pieces.append(p)
            rest -= mpf(p)
        pieces.append(to_double(rest))
    return pieces


def two_over_pi_words(n_words: int) -> list[int]:
    """Bits 1.. of 2/pi after the binary point, 32 to a word, most significant first."""
    value = mpf(2) / PI
    words = []
    with mp.workdps(n_words * 10 + 40):
        value = mpf(2) / mp.pi
        for _ in range(n_words):
            value *= 2**32
            w = int(mpmath.floor(value))
            words.append(w)
            value -= w
    return words


def remez(g, weight, lo, hi, degree: int, iterations: int = 12, grid: int = 800):
    """Polynomial p of the given degree minimising max |weight(z) (p(z) - g(z))|
    on [lo, hi] by the Remez exchange; returns (coefficients low to high, error)."""
    n = degree + 1
    # Chebyshev nodes as the first reference
    ref = [lo + (hi - lo) * (1 - mpmath.cos(PI * i / (n))) / 2 for i in range(n + 1)]
    zs = [lo + (hi - lo) * (1 - mpmath.cos(PI * i / (grid - 1))) / 2 for i in range(grid)]
    gz = [g(z) for z in zs]
    wz = [weight(z) for z in zs]
    coeffs = None
    for _ in range(iterations):
        a = mpmath.matrix(n + 1, n + 1)
        b = mpmath.matrix(n + 1, 1)
        for i, z in enumerate(ref):
            for j in range(n):
                a[i, j] = z**j
            a[i, n] = (-1) ** i / weight(z)
            b[i] = g(z)
        sol = mpmath.lu_solve(a, b)
        coeffs = [sol[j] for j in range(n)]
        err = [wz[i] * (mpmath.polyval(coeffs[::-1], z) - gz[i]) for i, z in enumerate(zs)]
        # new reference: the extrema of alternating sign, one per sign run
        runs = []
        start = 0
        for i in range(1, grid + 1):
            if i == grid or (err[i] >= 0) != (err[start] >= 0):
                k = max(range(start, i), key=lambda m: abs(err[m]))
                runs.append(k)
                start = i
        while len(runs) > n + 1:
            # drop the smaller end
            if abs(err[runs[0]]) < abs(err[runs[-1]]):
                runs.pop(0)
            else:
                runs.pop()
        if len(runs) < n + 1:
            break
        ref = [zs[k] for k in runs]
    max_err = max(abs(e) for e in err)
    return coeffs, max_err


def remez_doubles(g, weight, lo, hi, degree: int) -> list[float]:
    """Minimax coefficients rounded to doubles one at a time, low order first:
    each rounded coefficient is fixed and the rest refitted to what it left,
    (g(z) - sum_{i<j} c_i z^i) / z^j with weight weight(z) z^j, so that the
    rounding of the large low-order terms is absorbed by the others."""
    fixed: list[float] = []
    for j in range(degree + 1):
        def g_j(z, j=j):
            return (g(z) - sum(mpf(c) * z**i for i, c in enumerate(fixed))) / z**j

        def w_j(z, j=j):
            return weight(z) * z**j

        coeffs, _ = remez(g_j, w_j, lo, hi, degree - j)
        fixed.append(to_double(coeffs[0]))
    return fixed


def max_error_rounded(g, weight, lo, hi, coeffs_double: list[float], grid: int = 3000):
    worst = mpf(0)
    for i in range(grid):
        z = lo + (hi - lo) * mpf(i) / (grid - 1)
        p = mpmath.polyval([mpf(c) for c in coeffs_double[::-1]], z)
        worst = max(worst, abs(weight(z) * (p - g(z))))
    return worst


# --- the three approximations, in z = r^2 --------------------------------------------


def sin_tail(z):
    r = mpmath.sqrt(z)
    return (mpmath.sin(r) - r) / (r**3) if z > 0 else mpf(-1) / 6


def sin_weight(z):
    r = mpmath.sqrt(z)
    return r**3 / mpmath.sin(r) if z > 0 else mpf(0)


def cos_tail(z):
    return (mpmath.cos(mpmath.sqrt(z)) - 1 + z / 2) / (z**2) if z > 0 else mpf(1) / 24


def cos_weight(z):
    return z**2


def atan_tail(z):
    u = mpmath.sqrt(z)
    return (mpmath.atan(u) - u) / (u**3) if z > 0 else mpf(-1) / 3


def atan_weight(z):
    u = mpmath.sqrt(z)
    return u**3 / mpmath.atan(u) if z > 0 else mpf(0)


APPROXIMATIONS = {
    # name: (tail, weight, upper end in z, degree of the tail polynomial)
    "sin": (sin_tail, sin_weight, (PI / 4) ** 2, 5),
    "cos": (cos_tail, cos_weight, (PI / 4) ** 2, 5),
    "atan": (atan_tail, atan_weight, (mpf(3) / 16) ** 2, 7),
}


def convergents(a, q_max: int) -> list[tuple[int, int]]:
    """The convergents p/q of the continued fraction of a > 1 with q <= q_max."""
    p_prev, p = 1, int(mpmath.floor(a))
    q_prev, q = 0, 1
    out = [(p, q)]
    x = 1 / (a - p)
    while True:
        t = int(mpmath.floor(x))
        p_next, q_next = t * p + p_prev, t * q + q_prev
        if q_next > q_max:
            return out
        p_prev, p, q_prev, q = p, p_next, q, q_next
        out.append((p, q))
        x = 1 / (x - t)


def closest_to_multiple_of_pio2(max_exponent: int = 21) -> tuple[int, float]:
    """A lower bound on |x - k pi/2| (k >= 1) over doubles x in [2^-1, 2^max_exponent).
    Per binade [2^e, 2^(e+1)), x = m 2^(e-52) with 2^52 <= m < 2^53, so
    |x - k pi/2| = 2^(e-52) |m - k a| with a = (pi/2) 2^(52-e), k <= K = 2^53 / a.
    By Lagrange's best-approximation theorem min over 1 <= k <= K of |k a - m|
    is attained at the largest convergent denominator q_n <= K of the
    continued fraction of a (Muller, Elementary Functions, 11.3), so that
    value bounds the binade's distances from below.  Returns (binade, bound)."""
    worst = (0, mpf(1))
    with mp.workdps(80):
        for e in range(-1, max_exponent):
            a = mp.pi / 2 * mpf(2) ** (52 - e)
            p, q = convergents(a, int(mpmath.floor(mpf(2) ** 53 / a)))[-1]
            bound = abs(q * a - p) * mpf(2) ** (e - 52)
            if bound < worst[1]:
                worst = (e, bound)
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="also print minimax errors for neighbouring degrees")
    args = parser.parse_args()

    print(f"/* ---- generated by tools/libm_coefficients.py (mpmath {mpmath.__version__}) ---- */")
    p = pio2_pieces()
    for i, v in enumerate(p):
        print(f"#define PIO2_{i + 1} {c_literal(v)}")
    with mp.workdps(100):
        tail = mp.pi / 2 - sum(mpf(v) for v in p)
    print(f"/* pi/2 - (PIO2_1 + ... + PIO2_4) = {mpmath.nstr(tail, 5)} */")
    for name, value in (("PIO2", PIO2), ("PI", PI)):
        hi = to_double(value)
        lo = to_double(value - mpf(hi))
        print(f"#define {name}_HI {c_literal(hi)}")
        print(f"#define {name}_LO {c_literal(lo)}")
    print(f"#define TWO_OVER_PI {c_literal(to_double(2 / PI))}")
    for name, (g, w, hi, degree) in APPROXIMATIONS.items():
        degrees = range(max(2, degree - 2), degree + 2) if args.check else [degree]
        for d in degrees:
            # The weight vanishes at z = 0 (the relative error of r + r^3 S is
            # r^2 times that of S), so the reference starts just above it.
            coeffs, err = remez(g, w, hi * mpf(10) ** -4, hi, d)
            doubles = remez_doubles(g, w, hi * mpf(10) ** -4, hi, d)
            err_rounded = max_error_rounded(g, w, mpf(0), hi, doubles)
            note = (f"degree {d}: minimax error 2^{float(mpmath.log(err, 2)):.1f}, "
                    f"with double coefficients 2^{float(mpmath.log(err_rounded, 2)):.1f}")
            if d != degree:
                print(f"/* {name} {note} */")
                continue
            print(f"/* {name}: {note} */")
            for j, c in enumerate(doubles):
                print(f"#define {name.upper()}_{j} {c_literal(c)}")
    for k in range(2, 9):
        v = mpmath.atan(mpf(k) / 8)
        hi = to_double(v)
        lo = to_double(v - mpf(hi))
        print(f"/* atan({k}/8) */ {{{c_literal(hi)}, {c_literal(lo)}}},")
    words = two_over_pi_words(38)
    print(f"/* 2/pi, bits 1..{32 * len(words)} after the binary point */")
    for i in range(0, len(words), 6):
        print("    " + ", ".join(f"0x{w:08x}u" for w in words[i:i + 6]) + ",")
    e, d = closest_to_multiple_of_pio2()
    print(f"/* every double x in [0.5, 2^21) is at least 2^{float(mpmath.log(d, 2)):.2f} from a nonzero multiple "
          f"of pi/2 (closest in the binade [2^{e}, 2^{e + 1})) */")


if __name__ == "__main__":
    main()

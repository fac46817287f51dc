"""The simulator's per-sample loops, compiled (see jit.py).

Each kernel is the loop form of numpy expressions in imu.py and
turntable.py, written to give their bits: the same IEEE operations on the
same operands in the same order (a*b + c is two roundings here as there; no
pairwise sums: numpy's cumulative sums run in order too), the same library
calls (cos, sin, exp and log1pf of the C library; the table angle's cos and
sin are the simulator's own, table_trig.py in numpy), the same precisions
(single-precision noise draws, the turntable angle summed in x87 extended
precision as np.longdouble is).  tests/python/test_sim_reference.py holds
them to the numpy implementation they replaced (reference.py).

The loops are sample by sample, so a run cut into chunks of any size, or
measured by any number of threads, gives the same numbers.
"""

from __future__ import annotations

import math
import platform

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.random import _constants as _zig

from .jit import kernel

# 3-point Gauss-Legendre nodes and weights on [0, 1] (imu.py's _GL_X, _GL_W)
_GL_X0 = 0.5 - math.sqrt(15.0) / 10.0
_GL_X1 = 0.5
_GL_X2 = 0.5 + math.sqrt(15.0) / 10.0
_GL_W0 = 5.0 / 18.0
_GL_W1 = 8.0 / 18.0
_GL_W2 = 5.0 / 18.0

# ------------------------------------------------------------- turntable

# np.longdouble is the x87 80-bit format on x86 Linux; LLVM has the type
# (x86_fp80), numba does not, so the extended-precision running sum is an
# intrinsic.  Elsewhere turntable.py keeps numpy's longdouble cumsum.
LONGDOUBLE_IS_X87 = (platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")
                     and np.finfo(np.longdouble).nmant == 63)


class _X86Fp80(ir.Type):
    def _to_string(self) -> str:
        return "x86_fp80"

    def __eq__(self, other) -> bool:
        return isinstance(other, _X86Fp80)

    def __hash__(self) -> int:
        return hash("x86_fp80")


_FP80 = _X86Fp80()


@intrinsic
def _extended_cumsum(typingctx, acc, increments, out):
    """acc (one np.longdouble, as 16 bytes) += increments[i] in turn, in
    extended precision; out[i] = each partial sum rounded to double."""
    c_double = types.Array(types.float64, 1, "C")
    if not (isinstance(acc, types.Array) and acc.dtype == types.uint8 and acc.layout == "C"
            and increments == c_double and out == c_double):
        return None
    sig = types.void(acc, increments, out)

    def codegen(context, builder, signature, args):
        acc_a = context.make_array(signature.args[0])(context, builder, args[0])
        inc_a = context.make_array(signature.args[1])(context, builder, args[1])
        out_a = context.make_array(signature.args[2])(context, builder, args[2])
        acc_ptr = builder.bitcast(acc_a.data, _FP80.as_pointer())
        running = cgutils.alloca_once(builder, _FP80)
        builder.store(builder.load(acc_ptr), running)
        n = builder.extract_value(inc_a.shape, 0)
        with cgutils.for_range(builder, n) as loop:
            inc = builder.fpext(builder.load(builder.gep(inc_a.data, [loop.index])), _FP80)
            total = builder.fadd(builder.load(running), inc)
            builder.store(total, running)
            builder.store(builder.fptrunc(total, ir.DoubleType()), builder.gep(out_a.data, [loop.index]))
        builder.store(builder.load(running), acc_ptr)
        return context.get_dummy_value()

    return sig, codegen


@kernel
def propagate_steps(theta_acc, omega0, accel, step_s, theta_end, omega, increments):
    """turntable.propagate: omega[0] = omega0, omega[k] after step k (a
    running sum in order, as np.cumsum), theta_end[k - 1] after step k from
    the extended-precision angle theta_acc (updated); increments (n,) is
    scratch."""
    n = accel.size
    omega[0] = omega0
    for k in range(n):
        a = accel[k]
        increments[k] = omega[k] * step_s + 0.5 * a * step_s * step_s
        omega[k + 1] = omega[k] + a * step_s
    _extended_cumsum(theta_acc, increments, theta_end)


@kernel
def scheme_accelerations(head, period, first_step, out):
    """SchemePlan.accelerations: the head once, then the period cyclically."""
    n_head = head.size
    n_period = period.size
    for i in range(out.size):
        k = first_step + i - 1
        if k < n_head:
            out[i] = head[k]
        else:
            out[i] = period[(k - n_head) % n_period]


# ------------------------------------------ cos and sin of the table angle
# The simulator's own (stream 2, docs/simulator.md), not the C library's:
# one call of glibc's sin and cos was 10-13 ns a sample, these ~4 (scalar;
# 1.7 a sample in a vectorised loop).  Cody-Waite reduction by pi/2 in
# four parts and the minimax polynomials on [-pi/4, pi/4] of the firmware's
# rins_libm.c (its constants, in hex: tests/python/test_table_trig.py holds
# them equal to that file's), in plain double arithmetic, without its
# double-double tail: within 2.5 ulp of the true value (the library's:
# within 1), which at the 1e-8 rad of a gyro lsb is nothing.  k PIO2_i is
# exact for |k| < 2^21 (i = 1..3), so beyond TABLE_TRIG_LIMIT_RAD (a table
# turning 24 h at 5.5 rev/s) and for a NaN the library's functions are used.
# table_trig.py has the same operations in numpy (the reference's), bit for
# bit.

PIO2_1 = float.fromhex("0x1.921fb54400000p+0")
PIO2_2 = float.fromhex("0x1.0b4611a600000p-34")
PIO2_3 = float.fromhex("0x1.3198a2e000000p-69")
PIO2_4 = float.fromhex("0x1.b839a252049c1p-104")
TWO_OVER_PI = float.fromhex("0x1.45f306dc9c883p-1")
SIN_0 = float.fromhex("-0x1.5555555555548p-3")
SIN_1 = float.fromhex("0x1.111111110f730p-7")
SIN_2 = float.fromhex("-0x1.a01a019be921cp-13")
SIN_3 = float.fromhex("0x1.71de35552bdaep-19")
SIN_4 = float.fromhex("-0x1.ae5e4b847c84ep-26")
SIN_5 = float.fromhex("0x1.5d8b55cc461a6p-33")
COS_0 = float.fromhex("0x1.555555555554cp-5")
COS_1 = float.fromhex("-0x1.6c16c16c1521fp-10")
COS_2 = float.fromhex("0x1.a01a019cbf629p-16")
COS_3 = float.fromhex("-0x1.27e4f812b6681p-22")
COS_4 = float.fromhex("0x1.1ee9f1528a8d2p-29")
COS_5 = float.fromhex("-0x1.8fb130f732c81p-37")
TABLE_TRIG_LIMIT_RAD = 3.0e6  # < 2^21 pi / 2 = 3.29e6


@kernel(inline="always")
def _table_cos_sin_reduced(x):
    """(cos x, sin x) for |x| < TABLE_TRIG_LIMIT_RAD, without a branch (so
    that a loop of them is vectorised); anything for larger x."""
    k = np.rint(x * TWO_OVER_PI)
    r = (((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3) - k * PIO2_4
    z = r * r
    sin_r = r + (r * z) * (SIN_0 + z * (SIN_1 + z * (SIN_2 + z * (SIN_3 + z * (SIN_4 + z * SIN_5)))))
    cos_r = (1.0 - 0.5 * z) + (z * z) * (COS_0 + z * (COS_1 + z * (COS_2 + z * (COS_3 + z * (COS_4 + z * COS_5)))))
    # x = k pi/2 + r; k taken as 0 where it would not convert (NaN, infinities, huge: replaced afterwards)
    quadrant = np.int64(k if abs(x) < TABLE_TRIG_LIMIT_RAD else 0.0) & 3
    odd = (quadrant & 1) == 1
    cos_x = sin_r if odd else cos_r
    sin_x = cos_r if odd else sin_r
    cos_x = -cos_x if (quadrant == 1 or quadrant == 2) else cos_x
    sin_x = -sin_x if quadrant >= 2 else sin_x
    return cos_x, sin_x


@kernel
def table_cos_sin_into(theta, cos_out, sin_out):
    """cos_out[i], sin_out[i] = cos and sin of theta[i] (see above)."""
    beyond = 0
    for i in range(theta.size):
        cos_out[i], sin_out[i] = _table_cos_sin_reduced(theta[i])
        beyond += 0 if abs(theta[i]) < TABLE_TRIG_LIMIT_RAD else 1
    if beyond:
        for i in range(theta.size):
            if not abs(theta[i]) < TABLE_TRIG_LIMIT_RAD:
                cos_out[i] = math.cos(theta[i])
                sin_out[i] = math.sin(theta[i])


# ------------------------------------------------------- ideal increments

@kernel(inline="always")
def _mean_cos_sin_delta(om, a, lam, step_s):
    """Step averages of cos and sin of delta = om tau + a tau^2 / 2: the
    series in lam = om T for a table at a slow constant rate, else the
    3-point Gauss-Legendre rule."""
    if a != 0.0 or abs(lam) > 0.02:
        tau = _GL_X0 * step_s
        delta = om * tau + 0.5 * a * tau * tau
        mean_cos = 0.0 + _GL_W0 * math.cos(delta)
        mean_sin = 0.0 + _GL_W0 * math.sin(delta)
        tau = _GL_X1 * step_s
        delta = om * tau + 0.5 * a * tau * tau
        mean_cos += _GL_W1 * math.cos(delta)
        mean_sin += _GL_W1 * math.sin(delta)
        tau = _GL_X2 * step_s
        delta = om * tau + 0.5 * a * tau * tau
        mean_cos += _GL_W2 * math.cos(delta)
        mean_sin += _GL_W2 * math.sin(delta)
        return mean_cos, mean_sin
    l2 = lam * lam
    mean_cos = 1.0 - l2 / 6.0 * (1.0 - l2 / 20.0 * (1.0 - l2 / 42.0))
    mean_sin = lam * (0.5 - l2 / 24.0 * (1.0 - l2 / 30.0 * (1.0 - l2 / 56.0)))
    return mean_cos, mean_sin


@kernel
def steady_table(omega_prev, accel):
    """The table neither accelerates nor changes rate over these steps."""
    for k in range(accel.size):
        if accel[k] != 0.0 or omega_prev[k] != omega_prev[0]:
            return False
    return True


@kernel
def stationary_increments(theta_prev, omega_prev, accel, steady, omega_steady, step_s, omega_b, f_b, dtheta, dv,
                          cos_theta, sin_theta):
    """imu.IdealIncrements for a vehicle at rest, per sample: (n, 3) each;
    cos_theta and sin_theta (n,) are scratch.

    `steady` (steady_table of the whole chunk): as in the numpy path, the
    step averages are then those of the chunk's first rate, omega_steady,
    for every sample (taken once), and the table's own turn omits the (zero)
    acceleration term.  Given those, samples are independent: any part of a
    chunk can be computed apart (the simulation's two threads each take half)."""
    n = theta_prev.size
    w0, w1, w2 = omega_b[0], omega_b[1], omega_b[2]
    f0, f1, f2 = f_b[0], f_b[1], f_b[2]
    mean_cos, mean_sin = _mean_cos_sin_delta(omega_steady, 0.0, omega_steady * step_s, step_s)
    table_cos_sin_into(theta_prev, cos_theta, sin_theta)
    for k in range(n):
        om = omega_prev[k]
        a = accel[k]
        if not steady:
            mean_cos, mean_sin = _mean_cos_sin_delta(om, a, om * step_s, step_s)
        c0 = cos_theta[k]
        s0 = sin_theta[k]
        cw = c0 * mean_cos - s0 * mean_sin
        sw = s0 * mean_cos + c0 * mean_sin
        turn = om * step_s if steady else om * step_s + 0.5 * a * step_s * step_s
        dtheta[k, 0] = (cw * w0 + sw * w1) * step_s
        dtheta[k, 1] = (cw * w1 - sw * w0) * step_s
        dtheta[k, 2] = step_s * w2 + turn
        dv[k, 0] = (cw * f0 + sw * f1) * step_s
        dv[k, 1] = (cw * f1 - sw * f0) * step_s
        dv[k, 2] = step_s * f2


# ------------------------------------------------------------ noise draws
# numpy's SFC64 and its single-precision ziggurat (rng.py has the algorithm
# and the stream class); here so the triads' kernel can inline the draw.

_WI = np.ascontiguousarray(_zig.wi_float, dtype=np.float32)
_KI = np.ascontiguousarray(_zig.ki_float, dtype=np.uint32)
_FI = np.ascontiguousarray(_zig.fi_float, dtype=np.float32)
_R = np.float32(_zig.ziggurat_nor_r_f)
_INV_R = np.float32(_zig.ziggurat_nor_inv_r_f)
_U64 = np.uint64
_U32 = np.uint32
_F32 = np.float32

# state array layout: s0, s1, s2, counter, has_uint32, uinteger
STATE_WORDS = 6


@kernel(inline="always")
def _next_uint32(s0, s1, s2, s3, has32, buffered):
    """numpy's sfc64_next32 on the state in locals: (draw, new state)."""
    if has32 != 0:
        return _U32(buffered), s0, s1, s2, s3, _U64(0), buffered
    t = s0 + s1 + s3
    return (_U32(t & _U64(0xFFFFFFFF)), s1 ^ (s1 >> _U64(11)), s2 + (s2 << _U64(3)),
            ((s2 << _U64(24)) | (s2 >> _U64(40))) + t, s3 + _U64(1), _U64(1), t >> _U64(32))


@kernel(inline="always")
def _standard_normal_f32(s0, s1, s2, s3, has32, buffered):
    """numpy's random_standard_normal_f on the state in locals: (draw, new
    state)."""
    while True:
        r, s0, s1, s2, s3, has32, buffered = _next_uint32(s0, s1, s2, s3, has32, buffered)
        idx = r & _U32(0xFF)
        rabs = (r >> _U32(9)) & _U32(0x7FFFFF)
        x = _F32(rabs) * _WI[idx]
        if (r >> _U32(8)) & _U32(1):
            x = -x
        if rabs < _KI[idx]:
            return x, s0, s1, s2, s3, has32, buffered  # 99.3 % of the draws
        # a second 32-bit draw, as a float in [0, 1) (next_float)
        u, s0, s1, s2, s3, has32, buffered = _next_uint32(s0, s1, s2, s3, has32, buffered)
        uf = _F32(u >> _U32(8)) * _F32(1.0 / 16777216.0)
        if idx == 0:
            # the tail: two uniforms a try; the first is uf
            while True:
                xx = -_INV_R * np.log1p(-uf)
                u, s0, s1, s2, s3, has32, buffered = _next_uint32(s0, s1, s2, s3, has32, buffered)
                yy = -np.log1p(-(_F32(u >> _U32(8)) * _F32(1.0 / 16777216.0)))
                if yy + yy > xx * xx:
                    x = _R + xx
                    if (rabs >> _U32(8)) & _U32(1):
                        x = -x
                    return x, s0, s1, s2, s3, has32, buffered
                u, s0, s1, s2, s3, has32, buffered = _next_uint32(s0, s1, s2, s3, has32, buffered)
                uf = _F32(u >> _U32(8)) * _F32(1.0 / 16777216.0)
        # the wedge: float expression against a double exp, as in numpy's C
        if np.float64((_FI[idx - 1] - _FI[idx]) * uf + _FI[idx]) < math.exp(-0.5 * np.float64(x) * np.float64(x)):
            return x, s0, s1, s2, s3, has32, buffered


@kernel(inline="always")
def _three_normals_f32(s0, s1, s2, s3, has32, buffered):
    """Three draws in order (one sample of a triad): (draws, new state)."""
    n0, s0, s1, s2, s3, has32, buffered = _standard_normal_f32(s0, s1, s2, s3, has32, buffered)
    n1, s0, s1, s2, s3, has32, buffered = _standard_normal_f32(s0, s1, s2, s3, has32, buffered)
    n2, s0, s1, s2, s3, has32, buffered = _standard_normal_f32(s0, s1, s2, s3, has32, buffered)
    return n0, n1, n2, s0, s1, s2, s3, has32, buffered


@kernel
def fill_standard_normal_f32(state, out):
    """out[:] = numpy's random_standard_normal_f, drawn in order from state
    (updated).  The state in locals: a helper taking the state array would
    cost its reference counting on every draw."""
    s0, s1, s2, s3, has32, buffered = state[0], state[1], state[2], state[3], state[4], state[5]
    for i in range(out.size):
        out[i], s0, s1, s2, s3, has32, buffered = _standard_normal_f32(s0, s1, s2, s3, has32, buffered)
    state[0], state[1], state[2], state[3], state[4], state[5] = s0, s1, s2, s3, has32, buffered


# ------------------------------------------------------------ error model

@kernel
def gauss_markov_nodes(previous, drive, phi, out):
    """out[j] = phi * out[j - 1] + drive[j], from out[-1] = previous (3,)."""
    p0 = previous[0]
    p1 = previous[1]
    p2 = previous[2]
    for j in range(drive.shape[0]):
        p0 = phi * p0 + drive[j, 0]
        p1 = phi * p1 + drive[j, 1]
        p2 = phi * p2 + drive[j, 2]
        out[j, 0] = p0
        out[j, 1] = p1
        out[j, 2] = p2


@kernel(inline="always")
def _quantise(y, r, p, int_max):
    """One axis of one sample: (count, running sum, floor, saturated) from y,
    the running sum r of the fractions and the previous floor p (see
    triad_counts)."""
    w = np.trunc(y)
    r = math.copysign(y - w, y) + r
    f = np.floor(r)
    c = w + (f - p)
    if abs(c) > int_max:
        return min(max(c, -int_max), int_max), r, f, 1
    return c, r, f, 0


@kernel
def triad_counts(x, e, bias, sigma, use_noise, noise_state, gm_nodes, gm_first_node, gm_update_s, gm_scale, first_step,
                 step_s, remainder, int_max, counts):
    """SensorTriad.measure for increments x (n, 3): counts (n, 3) written,
    the quantisation remainder (3,) updated; returns the number of samples
    with a saturated axis.

    y_i = ((x0 e_i0 + x1 e_i1) + x2 e_i2) + bias_i, + draw_i sigma_i (when
    use_noise: single-precision standard normals drawn from noise_state, an
    Sfc64Stream's, updated, three a sample in axis order, as the numpy
    reference's sample-major draws), + b_GM,i(t_mid) gm_scale (when gm_nodes
    has rows); then
    the integer part and the fraction (modf, whose zero fraction has the sign
    of y), the fractions summed in order from the remainder (the first
    sample: fraction + remainder), counts = whole + the change of
    floor(running sum) (the first sample: whole + floor), clipped to
    +-int_max.

    b_GM is np.interp(t_mid, node times, nodes) between nodes every
    gm_update_s seconds from node gm_first_node: on [t_j, t_j+1),
    slope (t - t_j) + b_j with slope = (b_j+1 - b_j) / (t_j+1 - t_j), taken
    once per interval (the value numpy computes); b_j itself at t_j, and the
    end nodes outside (the node bookkeeping keeps every t_mid inside).

    One pass, the running sums carried in registers, the same operations in
    the same order as the numpy reference (so the same bits); the sample
    loop has no branch on what is switched on (a loop per case), which
    halves its time."""
    n = x.shape[0]
    if n == 0:
        return 0
    q0, q1, q2, q3, qh, qb = (noise_state[0], noise_state[1], noise_state[2], noise_state[3], noise_state[4],
                              noise_state[5])
    n_nodes = gm_nodes.shape[0]
    use_gm = n_nodes > 0
    e00, e01, e02 = e[0, 0], e[0, 1], e[0, 2]
    e10, e11, e12 = e[1, 0], e[1, 1], e[1, 2]
    e20, e21, e22 = e[2, 0], e[2, 1], e[2, 2]
    b0, b1, b2 = bias[0], bias[1], bias[2]
    sg0, sg1, sg2 = sigma[0], sigma[1], sigma[2]
    half_step = 0.5 * step_s
    r0, r1, r2 = remainder[0], remainder[1], remainder[2]  # running sums of the fractions
    p0 = p1 = p2 = 0.0  # previous floors: whole + (f - 0.0) is whole + f, bit for bit, -0.0 included
    saturated = 0
    # in segments of one Gauss-Markov interval: [t_j, t_next) with nodes g*,
    # slopes d* (flat: before the first node or from the last on)
    k = 0
    j = 0  # (the times increase: each interval's search starts from the last)
    while k < n:
        end = n
        t_j = 0.0
        g0 = g1 = g2 = d0 = d1 = d2 = 0.0
        flat = True
        if use_gm:
            t_mid = np.float64(first_step + k - 1) * step_s + half_step
            while j + 1 < n_nodes and np.float64(gm_first_node + j + 1) * gm_update_s <= t_mid:
                j += 1
            t_j = np.float64(gm_first_node + j) * gm_update_s
            g0, g1, g2 = gm_nodes[j, 0], gm_nodes[j, 1], gm_nodes[j, 2]
            t_next = np.inf
            if t_mid < t_j:
                t_next = t_j  # before the first node
            elif j + 1 < n_nodes:
                t_next = np.float64(gm_first_node + j + 1) * gm_update_s
                d0 = (gm_nodes[j + 1, 0] - g0) / (t_next - t_j)
                d1 = (gm_nodes[j + 1, 1] - g1) / (t_next - t_j)
                d2 = (gm_nodes[j + 1, 2] - g2) / (t_next - t_j)
                flat = False
            # the first sample at or after t_next: a guess from the division,
            # settled by the comparison itself (the same test, sample by sample)
            end = k + 1
            if t_next < np.inf:
                guess = int((t_next - half_step) / step_s) - first_step + 1
                end = min(max(guess, k + 1), n)
                while end > k + 1 and np.float64(first_step + end - 2) * step_s + half_step >= t_next:
                    end -= 1
            else:
                end = n
            while end < n and np.float64(first_step + end - 1) * step_s + half_step < t_next:
                end += 1
        if use_gm and use_noise:
            for m in range(k, end):
                x0, x1, x2 = x[m, 0], x[m, 1], x[m, 2]
                t_mid = np.float64(first_step + m - 1) * step_s + half_step
                at_node = flat or t_mid == t_j
                n0, n1, n2, q0, q1, q2, q3, qh, qb = _three_normals_f32(q0, q1, q2, q3, qh, qb)
                y0 = (x0 * e00 + x1 * e01 + x2 * e02 + b0) + np.float64(n0) * sg0
                y1 = (x0 * e10 + x1 * e11 + x2 * e12 + b1) + np.float64(n1) * sg1
                y2 = (x0 * e20 + x1 * e21 + x2 * e22 + b2) + np.float64(n2) * sg2
                y0 += (g0 if at_node else d0 * (t_mid - t_j) + g0) * gm_scale
                y1 += (g1 if at_node else d1 * (t_mid - t_j) + g1) * gm_scale
                y2 += (g2 if at_node else d2 * (t_mid - t_j) + g2) * gm_scale
                counts[m, 0], r0, p0, s0 = _quantise(y0, r0, p0, int_max)
                counts[m, 1], r1, p1, s1 = _quantise(y1, r1, p1, int_max)
                counts[m, 2], r2, p2, s2 = _quantise(y2, r2, p2, int_max)
                saturated += 1 if (s0 | s1 | s2) else 0
        elif use_gm:
            for m in range(k, end):
                x0, x1, x2 = x[m, 0], x[m, 1], x[m, 2]
                t_mid = np.float64(first_step + m - 1) * step_s + half_step
                at_node = flat or t_mid == t_j
                y0 = (x0 * e00 + x1 * e01 + x2 * e02 + b0) + (g0 if at_node else d0 * (t_mid - t_j) + g0) * gm_scale
                y1 = (x0 * e10 + x1 * e11 + x2 * e12 + b1) + (g1 if at_node else d1 * (t_mid - t_j) + g1) * gm_scale
                y2 = (x0 * e20 + x1 * e21 + x2 * e22 + b2) + (g2 if at_node else d2 * (t_mid - t_j) + g2) * gm_scale
                counts[m, 0], r0, p0, s0 = _quantise(y0, r0, p0, int_max)
                counts[m, 1], r1, p1, s1 = _quantise(y1, r1, p1, int_max)
                counts[m, 2], r2, p2, s2 = _quantise(y2, r2, p2, int_max)
                saturated += 1 if (s0 | s1 | s2) else 0
        elif use_noise:
            for m in range(k, end):
                x0, x1, x2 = x[m, 0], x[m, 1], x[m, 2]
                n0, n1, n2, q0, q1, q2, q3, qh, qb = _three_normals_f32(q0, q1, q2, q3, qh, qb)
                y0 = (x0 * e00 + x1 * e01 + x2 * e02 + b0) + np.float64(n0) * sg0
                y1 = (x0 * e10 + x1 * e11 + x2 * e12 + b1) + np.float64(n1) * sg1
                y2 = (x0 * e20 + x1 * e21 + x2 * e22 + b2) + np.float64(n2) * sg2
                counts[m, 0], r0, p0, s0 = _quantise(y0, r0, p0, int_max)
                counts[m, 1], r1, p1, s1 = _quantise(y1, r1, p1, int_max)
                counts[m, 2], r2, p2, s2 = _quantise(y2, r2, p2, int_max)
                saturated += 1 if (s0 | s1 | s2) else 0
        else:
            for m in range(k, end):
                x0, x1, x2 = x[m, 0], x[m, 1], x[m, 2]
                y0 = x0 * e00 + x1 * e01 + x2 * e02 + b0
                y1 = x0 * e10 + x1 * e11 + x2 * e12 + b1
                y2 = x0 * e20 + x1 * e21 + x2 * e22 + b2
                counts[m, 0], r0, p0, s0 = _quantise(y0, r0, p0, int_max)
                counts[m, 1], r1, p1, s1 = _quantise(y1, r1, p1, int_max)
                counts[m, 2], r2, p2, s2 = _quantise(y2, r2, p2, int_max)
                saturated += 1 if (s0 | s1 | s2) else 0
        k = end
    remainder[0] = r0 - p0
    remainder[1] = r1 - p1
    remainder[2] = r2 - p2
    noise_state[0], noise_state[1], noise_state[2] = q0, q1, q2
    noise_state[3], noise_state[4], noise_state[5] = q3, qh, qb
    return saturated


# --------------------------------------------------------------- encoder

@kernel
def encoder_readings(at_sample, theta, omega, accel, tau, bias, noise_f32, use_noise, noise_state, resolution,
                     inv_resolution, inv_two_pi, two_pi, rad_per_count, inv_rad_per_count, counts_per_turn, draws,
                     out):
    """Encoder.read: the angle theta (at_sample) or tau after (theta, omega,
    accel) (angle_at), + bias, + noise_f32 * draw in single precision (when
    use_noise: a standard normal a sample from noise_state, an
    Sfc64Stream's, updated), rounded to the resolution (when > 0), wrapped
    to one turn and rounded to whole counts.  draws (n,) float32 is
    scratch: the draws are made first, in order, so that the rest is a loop
    without a dependency from sample to sample (vectorised)."""
    n = out.size
    if use_noise:
        q0, q1, q2, q3, qh, qb = (noise_state[0], noise_state[1], noise_state[2], noise_state[3], noise_state[4],
                                  noise_state[5])
        for k in range(n):
            draws[k], q0, q1, q2, q3, qh, qb = _standard_normal_f32(q0, q1, q2, q3, qh, qb)
        noise_state[0], noise_state[1], noise_state[2] = q0, q1, q2
        noise_state[3], noise_state[4], noise_state[5] = q3, qh, qb
    for k in range(n):
        if at_sample:
            r = theta[k]
        else:
            r = theta[k] + omega[k] * tau + 0.5 * accel[k] * tau * tau
        r += bias
        if use_noise:
            r += np.float64(noise_f32 * draws[k])
        if resolution > 0.0:
            r *= inv_resolution
            r += 0.5
            r = np.floor(r)
            r *= resolution
        turns = np.floor(r * inv_two_pi)
        turns *= two_pi
        r -= turns
        r *= inv_rad_per_count
        r += 0.5
        r = np.floor(r)
        if r >= counts_per_turn:
            r -= counts_per_turn
        if r < 0.0:
            r += counts_per_turn
        out[k] = r * rad_per_count

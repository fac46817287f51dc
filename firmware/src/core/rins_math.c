/*
 * rins_math.c — matrix, quaternion and Euler-angle conversions (see rins_math.h).
 */
#include "rins/rins_math.h"

#include <float.h>

rins_mat3_t rins_mat3_mul(const rins_mat3_t *a, const rins_mat3_t *b)
{
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
        }
    }
    return r;
}

rins_mat3_t rins_mat3_transpose(const rins_mat3_t *a)
{
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = a->m[j][i];
        }
    }
    return r;
}

double rins_mat3_det(const rins_mat3_t *a)
{
    const double (*m)[3] = a->m;
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

int rins_mat3_inverse(const rins_mat3_t *a, rins_mat3_t *inverse)
{
    const double (*m)[3] = a->m;
    const double det = rins_mat3_det(a);
    double inv_det;
    rins_mat3_t r;

    if (!(fabs(det) >= DBL_MIN) || !isfinite(det)) {
        return -1;
    }
    inv_det = 1.0 / det;
    r.m[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv_det;
    r.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det;
    r.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det;
    r.m[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv_det;
    r.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det;
    r.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det;
    r.m[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv_det;
    r.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det;
    r.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det;
    *inverse = r;
    return 0;
}

/* Eigenvalues of a symmetric 3x3 matrix by cyclic Jacobi rotations.  A fixed
 * number of sweeps keeps the cost bounded and the result deterministic; for
 * 3x3 the off-diagonal mass falls below round-off within 6 sweeps. */
static void symmetric_eigenvalues(rins_mat3_t s, double eigenvalues[3])
{
    static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    int sweep;
    int k;
    int i;
    for (sweep = 0; sweep < 12; ++sweep) {
        for (k = 0; k < 3; ++k) {
            const int p = pairs[k][0];
            const int q = pairs[k][1];
            const double apq = s.m[p][q];
            double theta;
            double t;
            double c;
            double sn;
            double app;
            double aqq;
            if (apq == 0.0) {
                continue;
            }
            theta = (s.m[q][q] - s.m[p][p]) / (2.0 * apq);
            t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
            c = 1.0 / sqrt(t * t + 1.0);
            sn = t * c;
            app = s.m[p][p];
            aqq = s.m[q][q];
            s.m[p][p] = app - t * apq;
            s.m[q][q] = aqq + t * apq;
            s.m[p][q] = 0.0;
            s.m[q][p] = 0.0;
            for (i = 0; i < 3; ++i) {
                if (i != p && i != q) {
                    const double sip = s.m[i][p];
                    const double siq = s.m[i][q];
                    s.m[i][p] = c * sip - sn * siq;
                    s.m[p][i] = s.m[i][p];
                    s.m[i][q] = sn * sip + c * siq;
                    s.m[q][i] = s.m[i][q];
                }
            }
        }
    }
    eigenvalues[0] = s.m[0][0];
    eigenvalues[1] = s.m[1][1];
    eigenvalues[2] = s.m[2][2];
}

double rins_mat3_condition_number(const rins_mat3_t *a)
{
    const rins_mat3_t at = rins_mat3_transpose(a);
    const rins_mat3_t ata = rins_mat3_mul(&at, a);
    double ev[3];
    double lo;
    double hi;
    symmetric_eigenvalues(ata, ev);
    lo = fmin(ev[0], fmin(ev[1], ev[2]));
    hi = fmax(ev[0], fmax(ev[1], ev[2]));
    if (!(lo > 0.0) || !isfinite(hi)) {
        return HUGE_VAL; /* a double: INFINITY is a float (-Wdouble-promotion) */
    }
    return sqrt(hi / lo);
}

rins_mat3_t rins_mat3_frame_rotation_x(double angle_rad)
{
    double c;
    double s;
    rins_mat3_t r = {{{1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}};
    rins_sincos(angle_rad, &s, &c);
    r.m[1][1] = c;
    r.m[1][2] = s;
    r.m[2][1] = -s;
    r.m[2][2] = c;
    return r;
}

rins_mat3_t rins_mat3_frame_rotation_y(double angle_rad)
{
    double c;
    double s;
    rins_mat3_t r = {{{0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 0.0}}};
    rins_sincos(angle_rad, &s, &c);
    r.m[0][0] = c;
    r.m[0][2] = -s;
    r.m[2][0] = s;
    r.m[2][2] = c;
    return r;
}

rins_mat3_t rins_mat3_frame_rotation_z(double angle_rad)
{
    double c;
    double s;
    rins_mat3_t r = {{{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}}};
    rins_sincos(angle_rad, &s, &c);
    r.m[0][0] = c;
    r.m[0][1] = s;
    r.m[1][0] = -s;
    r.m[1][1] = c;
    return r;
}

rins_quat_t rins_quat_normalize(rins_quat_t q)
{
    const double n = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    const double s = (q.w < 0.0 ? -1.0 : 1.0) / n;
    return rins_quat(s * q.w, s * q.x, s * q.y, s * q.z);
}

rins_vec3_t rins_rotation_vector_from_quat(rins_quat_t q)
{
    const rins_quat_t n = rins_quat_normalize(q);
    const double s = sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
    const double angle = 2.0 * rins_atan2(s, n.w);
    double k;
    if (s < 1.0e-12) {
        k = 2.0; /* angle/s -> 2 as s -> 0 (sin(a/2) ~ a/2) */
    } else {
        k = angle / s;
    }
    return rins_vec3(k * n.x, k * n.y, k * n.z);
}

rins_mat3_t rins_dcm_from_quat(rins_quat_t q)
{
    const double ww = q.w * q.w;
    const double xx = q.x * q.x;
    const double yy = q.y * q.y;
    const double zz = q.z * q.z;
    const double xy = q.x * q.y;
    const double xz = q.x * q.z;
    const double yz = q.y * q.z;
    const double wx = q.w * q.x;
    const double wy = q.w * q.y;
    const double wz = q.w * q.z;
    rins_mat3_t c;
    c.m[0][0] = ww + xx - yy - zz;
    c.m[0][1] = 2.0 * (xy - wz);
    c.m[0][2] = 2.0 * (xz + wy);
    c.m[1][0] = 2.0 * (xy + wz);
    c.m[1][1] = ww - xx + yy - zz;
    c.m[1][2] = 2.0 * (yz - wx);
    c.m[2][0] = 2.0 * (xz - wy);
    c.m[2][1] = 2.0 * (yz + wx);
    c.m[2][2] = ww - xx - yy + zz;
    return c;
}

rins_quat_t rins_quat_from_dcm(const rins_mat3_t *c)
{
    const double (*m)[3] = c->m;
    const double trace = m[0][0] + m[1][1] + m[2][2];
    rins_quat_t q;
    if (trace >= m[0][0] && trace >= m[1][1] && trace >= m[2][2]) {
        const double w4 = 2.0 * sqrt(1.0 + trace);
        q = rins_quat(0.25 * w4, (m[2][1] - m[1][2]) / w4, (m[0][2] - m[2][0]) / w4,
                      (m[1][0] - m[0][1]) / w4);
    } else if (m[0][0] >= m[1][1] && m[0][0] >= m[2][2]) {
        const double x4 = 2.0 * sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]);
        q = rins_quat((m[2][1] - m[1][2]) / x4, 0.25 * x4, (m[0][1] + m[1][0]) / x4,
                      (m[0][2] + m[2][0]) / x4);
    } else if (m[1][1] >= m[2][2]) {
        const double y4 = 2.0 * sqrt(1.0 - m[0][0] + m[1][1] - m[2][2]);
        q = rins_quat((m[0][2] - m[2][0]) / y4, (m[0][1] + m[1][0]) / y4, 0.25 * y4,
                      (m[1][2] + m[2][1]) / y4);
    } else {
        const double z4 = 2.0 * sqrt(1.0 - m[0][0] - m[1][1] + m[2][2]);
        q = rins_quat((m[1][0] - m[0][1]) / z4, (m[0][2] + m[2][0]) / z4, (m[1][2] + m[2][1]) / z4,
                      0.25 * z4);
    }
    return rins_quat_normalize(q);
}

rins_mat3_t rins_dcm_swap_enu_ned(const rins_mat3_t *c)
{
    /* P C P with P swapping the first two axes and negating the third:
     * (P C P)[i][j] = s_i s_j C[p(i)][p(j)], p = (1, 0, 2), s = (1, 1, -1). */
    static const int perm[3] = {1, 0, 2};
    static const double sign[3] = {1.0, 1.0, -1.0};
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = sign[i] * sign[j] * c->m[perm[i]][perm[j]];
        }
    }
    return r;
}

rins_mat3_t rins_dcm_enu_from_euler(double roll_rad, double pitch_rad, double yaw_rad)
{
    /* Aerospace z-y-x sequence in NED/FRD: C_ned_frd = Rx(roll) Ry(pitch) Rz(yaw)
     * (frame rotations), then C_frd_ned is its transpose; then swap to ENU/RFU. */
    const rins_mat3_t rx = rins_mat3_frame_rotation_x(roll_rad);
    const rins_mat3_t ry = rins_mat3_frame_rotation_y(pitch_rad);
    const rins_mat3_t rz = rins_mat3_frame_rotation_z(yaw_rad);
    const rins_mat3_t ryz = rins_mat3_mul(&ry, &rz);
    const rins_mat3_t c_ned_frd = rins_mat3_mul(&rx, &ryz);
    const rins_mat3_t c_frd_ned = rins_mat3_transpose(&c_ned_frd);
    return rins_dcm_swap_enu_ned(&c_frd_ned);
}

void rins_euler_from_dcm_enu(const rins_mat3_t *c_b_n, double *roll_rad, double *pitch_rad,
                             double *yaw_rad)
{
    const rins_mat3_t c = rins_dcm_swap_enu_ned(c_b_n); /* C_frd_ned */
    double sin_pitch = -c.m[2][0];
    if (sin_pitch > 1.0) {
        sin_pitch = 1.0;
    } else if (sin_pitch < -1.0) {
        sin_pitch = -1.0;
    }
    *pitch_rad = rins_asin(sin_pitch);
    *roll_rad = rins_atan2(c.m[2][1], c.m[2][2]);
    *yaw_rad = rins_atan2(c.m[1][0], c.m[0][0]);
}

/*
 * rins_telemetry.c — solution -> MAVLink units and frames (see rins_telemetry.h).
 */
#include "rins/rins_telemetry.h"

#include <stddef.h>

#include "rins_limits.h"

static int32_t round_i32(double x)
{
    /* Round half away from zero, saturating (MAVLink ints never wrap). */
    const double r = (x >= 0.0) ? floor(x + 0.5) : ceil(x - 0.5);
    if (!(r < 2147483647.0)) {
        return (r > 0.0) ? 2147483647 : (int32_t)(-2147483647 - 1);
    }
    if (!(r > -2147483648.0)) {
        return (int32_t)(-2147483647 - 1);
    }
    return (int32_t)r;
}

static int16_t round_i16(double x)
{
    const int32_t r = round_i32(x);
    if (r > 32767) {
        return 32767;
    }
    if (r < -32768) {
        return -32768;
    }
    return (int16_t)r;
}

uint32_t rins_telemetry_time_boot_ms(double time_s)
{
    /* 2^32: the period of a uint32_t millisecond count. */
    const double wrap_ms = 4294967296.0;
    double ms;
    if (!(time_s >= 0.0 && time_s <= 1.0e300)) {
        return 0u;
    }
    ms = floor(time_s * 1000.0 + 0.5);
    if (ms >= wrap_ms) {
        ms = fmod(ms, wrap_ms); /* exact: in [0, 2^32) */
    }
    return (uint32_t)ms;
}

void rins_telemetry_compute(const rins_solution_t *solution, const rins_telemetry_origin_t *origin,
                            rins_telemetry_t *telemetry)
{
    const rins_solution_t *s = solution;
    rins_telemetry_t *t = telemetry;
    const double to_deg = 180.0 / RINS_PI;
    rins_mat3_t c_b_n;
    rins_mat3_t c_frd_ned;
    rins_quat_t q_frd_ned;
    double r_m;
    double r_n;
    double dlon;
    double heading_deg;
    rins_vec3_t omega_b;
    rins_vec3_t f_b;

    if (s == NULL || origin == NULL || t == NULL) {
        return;
    }
    c_b_n = rins_dcm_from_quat(rins_quat(s->q_b_n[0], s->q_b_n[1], s->q_b_n[2], s->q_b_n[3]));
    c_frd_ned = rins_dcm_swap_enu_ned(&c_b_n);
    q_frd_ned = rins_quat_from_dcm(&c_frd_ned);
    r_m = rins_earth_radius_meridian(origin->latitude_rad) + origin->height_m;
    r_n = rins_earth_radius_prime_vertical(origin->latitude_rad) + origin->height_m;
    t->time_boot_ms = rins_telemetry_time_boot_ms(s->time_s);
    t->roll_rad = (float)s->roll_rad;
    t->pitch_rad = (float)s->pitch_rad;
    t->yaw_rad = (float)s->yaw_rad;
    t->q_frd_ned[0] = (float)q_frd_ned.w;
    t->q_frd_ned[1] = (float)q_frd_ned.x;
    t->q_frd_ned[2] = (float)q_frd_ned.y;
    t->q_frd_ned[3] = (float)q_frd_ned.z;

    /* Vehicle body rate and specific force: the IMU's, turned from s to b by
     * the encoder angle, less the table's own rotation (about z). */
    {
        double c;
        double sn;
        const double *w = s->omega_is_s_rad_s;
        const double *f = s->f_s_m_s2;
        rins_sincos(s->encoder_angle_rad, &sn, &c);
        omega_b = rins_vec3(c * w[0] - sn * w[1], sn * w[0] + c * w[1], w[2] - s->encoder_rate_rad_s);
        f_b = rins_vec3(c * f[0] - sn * f[1], sn * f[0] + c * f[1], f[2]);
    }
    /* RFU -> FRD: (x, y, z)_FRD = (y, x, -z)_RFU */
    t->gyro_frd_rad_s[0] = (float)omega_b.y;
    t->gyro_frd_rad_s[1] = (float)omega_b.x;
    t->gyro_frd_rad_s[2] = (float)(-omega_b.z);
    t->acc_frd_m_s2[0] = (float)f_b.y;
    t->acc_frd_m_s2[1] = (float)f_b.x;
    t->acc_frd_m_s2[2] = (float)(-f_b.z);
    /* Body rates of ATTITUDE are the body-frame angular rate relative to
     * inertial space, as autopilots report them. */
    t->roll_rate_rad_s = t->gyro_frd_rad_s[0];
    t->pitch_rate_rad_s = t->gyro_frd_rad_s[1];
    t->yaw_rate_rad_s = t->gyro_frd_rad_s[2];

    t->lat_e7 = round_i32(s->latitude_rad * to_deg * 1.0e7);
    t->lon_e7 = round_i32(s->longitude_rad * to_deg * 1.0e7);
    t->alt_mm = round_i32(s->height_m * 1000.0);
    t->relative_alt_mm = round_i32((s->height_m - origin->height_m) * 1000.0);
    t->vx_cm_s = round_i16(s->velocity_enu_mps[1] * 100.0);
    t->vy_cm_s = round_i16(s->velocity_enu_mps[0] * 100.0);
    t->vz_cm_s = round_i16(-s->velocity_enu_mps[2] * 100.0);
    heading_deg = s->yaw_rad * to_deg;
    if (heading_deg < 0.0) {
        heading_deg += 360.0;
    }
    {
        const int32_t cdeg = round_i32(heading_deg * 100.0);
        t->heading_cdeg = (uint16_t)((cdeg >= 36000) ? cdeg - 36000 : cdeg);
    }

    dlon = s->longitude_rad - origin->longitude_rad;
    if (dlon > RINS_PI) {
        dlon -= RINS_LIMIT_TWO_PI;
    } else if (dlon < -RINS_PI) {
        dlon += RINS_LIMIT_TWO_PI;
    }
    t->x_m = (float)((s->latitude_rad - origin->latitude_rad) * r_m);
    t->y_m = (float)(dlon * r_n * rins_cos(origin->latitude_rad));
    t->z_m = (float)(-(s->height_m - origin->height_m));
    t->vx_m_s = (float)s->velocity_enu_mps[1];
    t->vy_m_s = (float)s->velocity_enu_mps[0];
    t->vz_m_s = (float)(-s->velocity_enu_mps[2]);

    t->turntable_angle_deg = (float)(s->encoder_angle_rad * to_deg);
    t->turntable_rate_deg_s = (float)(s->encoder_rate_rad_s * to_deg);
}

/*
 * rins_earth.h — WGS-84 earth model for local-level (ENU) navigation.
 *
 * Defining constants from NIMA TR8350.2 (WGS-84, 3rd ed.): semi-major axis a,
 * flattening f, earth rate omega_ie, GM; normal gravity by Somigliana's closed
 * form with the second-order height correction (TR8350.2 Eq. 4-1 and 4-3).
 * Frames: n = ENU (x east, y north, z up); see docs/frames.md.
 */
#ifndef RINS_EARTH_H
#define RINS_EARTH_H

#include "rins/rins_math.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RINS_WGS84_A_M 6378137.0                       /**< semi-major axis a */
#define RINS_WGS84_F (1.0 / 298.257223563)             /**< flattening f */
#define RINS_WGS84_E2 (RINS_WGS84_F * (2.0 - RINS_WGS84_F)) /**< first eccentricity squared */
#define RINS_WGS84_OMEGA_IE_RAD_S 7.292115e-5          /**< earth rate omega_ie */
#define RINS_WGS84_GM_M3_S2 3.986004418e14             /**< GM */
#define RINS_WGS84_GAMMA_EQUATOR_M_S2 9.7803253359     /**< normal gravity at the equator */
#define RINS_WGS84_GAMMA_POLE_M_S2 9.8321849378        /**< normal gravity at the poles */

/** Earth quantities at one point, everything the mechanisation needs per step. */
typedef struct {
    double sin_latitude;
    double cos_latitude;
    double tan_latitude;
    double inv_cos_latitude;        /**< 1 / cos L */
    double radius_meridian_m;       /**< R_M, meridian radius of curvature */
    double radius_prime_vertical_m; /**< R_N, prime-vertical radius of curvature */
    double radius_meridian_plus_height_m;
    double radius_prime_vertical_plus_height_m;
    double inv_radius_meridian_plus_height;       /**< 1 / (R_M + h), 1/m */
    double inv_radius_prime_vertical_plus_height; /**< 1 / (R_N + h), 1/m */
    rins_vec3_t omega_ie_n;     /**< earth rate in n (ENU), rad/s */
    rins_vec3_t omega_en_n;     /**< transport rate in n (ENU), rad/s */
    rins_vec3_t omega_in_n;     /**< omega_ie_n + omega_en_n */
    rins_vec3_t gravity_n;      /**< normal gravity vector in n (ENU): (0, 0, -gamma) */
} rins_earth_t;

/** Meridian radius of curvature R_M = a (1 - e^2) / (1 - e^2 sin^2 L)^(3/2). */
double rins_earth_radius_meridian(double latitude_rad);

/** Prime-vertical radius of curvature R_N = a / (1 - e^2 sin^2 L)^(1/2). */
double rins_earth_radius_prime_vertical(double latitude_rad);

/** Normal gravity magnitude (m/s^2) at geodetic latitude and ellipsoidal height:
 *  Somigliana on the ellipsoid times 1 - 2/a (1 + f + m - 2 f sin^2 L) h + 3 h^2 / a^2. */
double rins_earth_normal_gravity(double latitude_rad, double height_m);

/** Earth rate in ENU: (0, omega cos L, omega sin L). */
rins_vec3_t rins_earth_rate_n(double latitude_rad);

/** Transport rate in ENU for ENU velocity v:
 *  (-v_N / (R_M + h), v_E / (R_N + h), v_E tan L / (R_N + h)). */
rins_vec3_t rins_earth_transport_rate_n(double latitude_rad, double height_m, rins_vec3_t velocity_enu);

/** Fills every field of *earth for the given position and ENU velocity. */
void rins_earth_update(rins_earth_t *earth, double latitude_rad, double height_m,
                       rins_vec3_t velocity_enu);

/** Normal gravity from sin^2 L and 1 / sqrt(1 - e^2 sin^2 L) (the latter is
 *  shared with the radii in rins_earth_update_sincos).  Somigliana's
 *  constant k = b gamma_p / (a gamma_e) - 1 and the gravity ratio
 *  m = omega^2 a^2 b / GM are derived from the defining constants (folded
 *  at compile time), so that nothing here is a copied decimal. */
static inline double rins_earth_normal_gravity_from(double sin2_latitude, double inv_sqrt_w, double height_m)
{
    const double a = RINS_WGS84_A_M;
    const double b = RINS_WGS84_A_M * (1.0 - RINS_WGS84_F);
    const double k = b * RINS_WGS84_GAMMA_POLE_M_S2 / (a * RINS_WGS84_GAMMA_EQUATOR_M_S2) - 1.0;
    const double m = RINS_WGS84_OMEGA_IE_RAD_S * RINS_WGS84_OMEGA_IE_RAD_S * a * a * b / RINS_WGS84_GM_M3_S2;
    const double s2 = sin2_latitude;
    const double gamma0 = RINS_WGS84_GAMMA_EQUATOR_M_S2 * (1.0 + k * s2) * inv_sqrt_w;
    const double height_factor =
        1.0 - 2.0 / a * (1.0 + RINS_WGS84_F + m - 2.0 * RINS_WGS84_F * s2) * height_m +
        3.0 / (a * a) * height_m * height_m;
    return gamma0 * height_factor;
}

/** As rins_earth_update, from sin L = s and cos L = c at hand (the step
 *  carries them from step to step, rins_nav.c); c must be positive
 *  (|L| < 90 deg).  Inline: once per step. */
static inline void rins_earth_update_sincos(rins_earth_t *earth, double s, double c, double height_m,
                                            rins_vec3_t velocity_enu)
{
    /* Once per step: one sqrt and two divisions (the radii, transport rate,
     * gravity and the position update share the reciprocals: 1 / (R_M + h),
     * 1 / (R_N + h) and 1 / cos L from one reciprocal of their product). */
    double s2;
    double inv_sqrt_w;
    double r_n;
    double r_m;
    double r_m_h;
    double r_n_h;
    double inv_product;
    s2 = s * s;
    inv_sqrt_w = 1.0 / sqrt(1.0 - RINS_WGS84_E2 * s2);
    r_n = RINS_WGS84_A_M * inv_sqrt_w;
    r_m = r_n * (1.0 - RINS_WGS84_E2) * (inv_sqrt_w * inv_sqrt_w);
    r_m_h = r_m + height_m;
    r_n_h = r_n + height_m;
    inv_product = 1.0 / (r_m_h * r_n_h * c);

    earth->sin_latitude = s;
    earth->cos_latitude = c;
    earth->inv_cos_latitude = r_m_h * r_n_h * inv_product;
    earth->tan_latitude = s * earth->inv_cos_latitude;
    earth->radius_meridian_m = r_m;
    earth->radius_prime_vertical_m = r_n;
    earth->radius_meridian_plus_height_m = r_m_h;
    earth->radius_prime_vertical_plus_height_m = r_n_h;
    earth->inv_radius_meridian_plus_height = r_n_h * c * inv_product;
    earth->inv_radius_prime_vertical_plus_height = r_m_h * c * inv_product;
    earth->omega_ie_n = rins_vec3(0.0, RINS_WGS84_OMEGA_IE_RAD_S * c, RINS_WGS84_OMEGA_IE_RAD_S * s);
    earth->omega_en_n = rins_vec3(-velocity_enu.y * earth->inv_radius_meridian_plus_height,
                                  velocity_enu.x * earth->inv_radius_prime_vertical_plus_height,
                                  velocity_enu.x * earth->tan_latitude * earth->inv_radius_prime_vertical_plus_height);
    earth->omega_in_n = rins_vec3_add(earth->omega_ie_n, earth->omega_en_n);
    earth->gravity_n = rins_vec3(0.0, 0.0, -rins_earth_normal_gravity_from(s2, inv_sqrt_w, height_m));
}

#ifdef __cplusplus
}
#endif

#endif /* RINS_EARTH_H */

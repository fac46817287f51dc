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
    double radius_meridian_m;       /**< R_M, meridian radius of curvature */
    double radius_prime_vertical_m; /**< R_N, prime-vertical radius of curvature */
    double radius_meridian_plus_height_m;
    double radius_prime_vertical_plus_height_m;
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

#ifdef __cplusplus
}
#endif

#endif /* RINS_EARTH_H */

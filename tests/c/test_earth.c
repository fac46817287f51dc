/*
 * test_earth.c — WGS-84 model against published values.
 *
 * Sources of the expected numbers (typed in from the publications, not
 * computed by the code under test):
 *   - NIMA TR8350.2 (2000), Table 3.4: normal gravity on the ellipsoid at the
 *     equator 9.7803253359 m/s^2 and at the poles 9.8321849378 m/s^2.
 *   - Radii of curvature at 0 and 45 deg latitude as tabulated for WGS-84
 *     (e.g. Torge & Mueller, Geodesy, 4th ed., with a = 6378137 m,
 *     f = 1/298.257223563): R_M(0) = 6335439.327 m, R_N(0) = 6378137.000 m,
 *     R_M(45) = 6367381.816 m, R_N(45) = 6388838.290 m.
 *   - Free-air gradient of normal gravity near the surface: about
 *     -3.086e-6 s^-2 (0.3086 mGal/m), TR8350.2 Eq. 4-3 at 45 deg.
 */
#include "test_support.h"

#include "rins/rins_earth.h"

static void test_normal_gravity_equator_and_pole(void **state)
{
    (void)state;
    assert_near(rins_earth_normal_gravity(0.0, 0.0), 9.7803253359, 1e-10);
    assert_near(rins_earth_normal_gravity(0.5 * TEST_PI, 0.0), 9.8321849378, 1e-9);
    assert_near(rins_earth_normal_gravity(-0.5 * TEST_PI, 0.0), 9.8321849378, 1e-9);
}

static void test_normal_gravity_45_degrees_and_height(void **state)
{
    const double g0 = rins_earth_normal_gravity(45.0 * TEST_DEG, 0.0);
    const double g1000 = rins_earth_normal_gravity(45.0 * TEST_DEG, 1000.0);
    (void)state;
    /* Between the equator and pole values, nearer the mean (Somigliana is
     * close to linear in sin^2 L). */
    assert_true(g0 > 9.80619 && g0 < 9.80621);
    /* 1 km up: about 3.086 mGal/m * 1000 m less (to 0.5 %). */
    assert_near((g1000 - g0) / 1000.0, -3.086e-6, 0.015e-6);
}

static void test_radii(void **state)
{
    (void)state;
    assert_near(rins_earth_radius_meridian(0.0), 6335439.327, 1e-3);
    assert_near(rins_earth_radius_prime_vertical(0.0), 6378137.000, 1e-6);
    assert_near(rins_earth_radius_meridian(45.0 * TEST_DEG), 6367381.816, 1e-3);
    assert_near(rins_earth_radius_prime_vertical(45.0 * TEST_DEG), 6388838.290, 1e-3);
}

static void test_earth_rate_and_transport_rate(void **state)
{
    rins_earth_t e;
    const double lat = 30.0 * TEST_DEG;
    (void)state;
    rins_earth_update(&e, lat, 0.0, rins_vec3(10.0, -5.0, 0.0));
    assert_near(e.omega_ie_n.x, 0.0, 0.0);
    assert_near(e.omega_ie_n.y, 7.292115e-5 * cos(lat), 1e-20);
    assert_near(e.omega_ie_n.z, 7.292115e-5 * sin(lat), 1e-20);
    /* Going north at 5 m/s rotates the ENU frame about -east ... here v_N = -5 */
    assert_near(e.omega_en_n.x, 5.0 / rins_earth_radius_meridian(lat), 1e-18);
    assert_near(e.omega_en_n.y, 10.0 / rins_earth_radius_prime_vertical(lat), 1e-18);
    assert_near(e.omega_en_n.z, 10.0 * tan(lat) / rins_earth_radius_prime_vertical(lat), 1e-18);
    assert_near(e.gravity_n.z, -rins_earth_normal_gravity(lat, 0.0), 0.0);
    assert_near(e.gravity_n.x, 0.0, 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_normal_gravity_equator_and_pole),
        cmocka_unit_test(test_normal_gravity_45_degrees_and_height),
        cmocka_unit_test(test_radii),
        cmocka_unit_test(test_earth_rate_and_transport_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

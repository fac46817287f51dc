/*
 * test_math.c — vector, matrix, quaternion and Euler helpers: known rotations,
 * round trips, orthonormality.
 */
#include "test_support.h"

#include "rins/rins_math.h"

static void assert_vec_near(rins_vec3_t a, rins_vec3_t b, double tol)
{
    assert_near(a.x, b.x, tol);
    assert_near(a.y, b.y, tol);
    assert_near(a.z, b.z, tol);
}

static void assert_orthonormal(const rins_mat3_t *c, double tol)
{
    const rins_mat3_t ct = rins_mat3_transpose(c);
    const rins_mat3_t p = rins_mat3_mul(&ct, c);
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            assert_near(p.m[i][j], (i == j) ? 1.0 : 0.0, tol);
        }
    }
    assert_near(rins_mat3_det(c), 1.0, tol);
}

/* A deterministic spread of test attitudes (no RNG needed). */
static void sample_angles(int k, double *roll, double *pitch, double *yaw)
{
    *roll = (-170.0 + 37.0 * (double)k) * TEST_DEG;
    *pitch = (-85.0 + 17.0 * (double)(k % 11)) * TEST_DEG;
    *yaw = (-175.0 + 41.0 * (double)(k % 9)) * TEST_DEG;
    while (*roll > TEST_PI) {
        *roll -= 2.0 * TEST_PI;
    }
}

static void test_vector_basics(void **state)
{
    const rins_vec3_t x = rins_vec3(1.0, 0.0, 0.0);
    const rins_vec3_t y = rins_vec3(0.0, 1.0, 0.0);
    (void)state;
    assert_vec_near(rins_vec3_cross(x, y), rins_vec3(0.0, 0.0, 1.0), 0.0);
    assert_near(rins_vec3_dot(rins_vec3(1.0, 2.0, 3.0), rins_vec3(4.0, -5.0, 6.0)), 12.0, 0.0);
    assert_near(rins_vec3_norm(rins_vec3(3.0, 4.0, 12.0)), 13.0, 1e-15);
}

static void test_wrap_pi(void **state)
{
    (void)state;
    assert_near(rins_wrap_pi(3.0 * TEST_PI), TEST_PI, 1e-15); /* (-pi, pi]: +pi stays */
    /* the double nearest pi lies below pi, so +-TEST_PI are inside (-pi, pi] */
    assert_true(rins_wrap_pi(-TEST_PI) == -TEST_PI && rins_wrap_pi(TEST_PI) == TEST_PI);
    assert_near(rins_wrap_pi(-3.1415926535897936), TEST_PI, 1e-15); /* the double above pi, negated */
    assert_near(rins_wrap_pi(0.25 - 4.0 * TEST_PI), 0.25, 1e-14);
    assert_near(rins_wrap_pi(-0.1), -0.1, 0.0);
    /* O(1) for any angle (a loop of turns would take 1.6e16 rounds for 1e17
     * and never end for 1e300): 1e17 = 15915494309189534 turns - 2.65848873709468
     * rad (mpmath, 50 digits) */
    assert_near(rins_wrap_pi(1e17), -2.6584887370946804, 4.5e-16);
    assert_true(fabs(rins_wrap_pi(1e300)) <= TEST_PI);
    assert_true(isnan(rins_wrap_pi((double)INFINITY)) && isnan(rins_wrap_pi(-(double)INFINITY)) && isnan(rins_wrap_pi((double)NAN)));
}

static void test_frame_rotation_known(void **state)
{
    /* Frame b turned +90 deg about z: the a-frame x axis is b's -y axis. */
    const rins_mat3_t c = rins_mat3_frame_rotation_z(0.5 * TEST_PI);
    (void)state;
    assert_vec_near(rins_mat3_mul_vec(&c, rins_vec3(1.0, 0.0, 0.0)), rins_vec3(0.0, -1.0, 0.0), 1e-16);
    {
        const rins_mat3_t cx = rins_mat3_frame_rotation_x(0.5 * TEST_PI);
        const rins_mat3_t cy = rins_mat3_frame_rotation_y(0.5 * TEST_PI);
        assert_vec_near(rins_mat3_mul_vec(&cx, rins_vec3(0.0, 1.0, 0.0)), rins_vec3(0.0, 0.0, -1.0), 1e-16);
        assert_vec_near(rins_mat3_mul_vec(&cy, rins_vec3(0.0, 0.0, 1.0)), rins_vec3(-1.0, 0.0, 0.0), 1e-16);
    }
}

static void test_quaternion_known_rotation(void **state)
{
    /* 90 deg about z (active): x -> y. */
    const rins_quat_t q = rins_quat_from_rotation_vector(rins_vec3(0.0, 0.0, 0.5 * TEST_PI));
    (void)state;
    assert_near(q.w, sqrt(0.5), 3e-16);
    assert_near(q.z, sqrt(0.5), 3e-16);
    assert_vec_near(rins_quat_rotate(q, rins_vec3(1.0, 0.0, 0.0)), rins_vec3(0.0, 1.0, 0.0), 1e-15);
    {
        const rins_mat3_t c = rins_dcm_from_quat(q);
        assert_vec_near(rins_mat3_mul_vec(&c, rins_vec3(1.0, 0.0, 0.0)), rins_vec3(0.0, 1.0, 0.0), 1e-15);
    }
}

static void test_rotation_vector_series_matches_closed_form(void **state)
{
    /* Across the switch at |phi| = 1e-2 the series and sin/cos agree to round-off. */
    const double angles[] = {1e-9, 1e-5, 1e-3, 9.99e-3, 1.001e-2, 0.3, 3.0};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof angles / sizeof angles[0]; ++i) {
        const double a = angles[i];
        const rins_vec3_t axis = rins_vec3(2.0 / 7.0, 3.0 / 7.0, 6.0 / 7.0);
        const rins_quat_t q = rins_quat_from_rotation_vector(rins_vec3_scale(axis, a));
        assert_near(q.w, cos(0.5 * a), 5e-16);
        assert_near(q.x, axis.x * sin(0.5 * a), 5e-16);
        assert_near(q.z, axis.z * sin(0.5 * a), 5e-16);
        assert_vec_near(rins_rotation_vector_from_quat(q), rins_vec3_scale(axis, a), 4e-15);
    }
}

static void test_quaternion_composition_matches_dcm_product(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 20; ++k) {
        const rins_quat_t p = rins_quat_from_rotation_vector(rins_vec3(0.1 * k, -0.3, 0.05 * k));
        const rins_quat_t q = rins_quat_from_rotation_vector(rins_vec3(0.7, 0.2 * k, -0.1));
        const rins_mat3_t cp = rins_dcm_from_quat(p);
        const rins_mat3_t cq = rins_dcm_from_quat(q);
        const rins_mat3_t cpq = rins_mat3_mul(&cp, &cq);
        const rins_mat3_t c = rins_dcm_from_quat(rins_quat_mul(p, q));
        int i;
        int j;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                assert_near(c.m[i][j], cpq.m[i][j], 1e-15);
            }
        }
        assert_orthonormal(&c, 1e-15);
    }
}

static void test_dcm_quaternion_round_trip(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 40; ++k) {
        double roll;
        double pitch;
        double yaw;
        rins_mat3_t c;
        rins_mat3_t c2;
        int i;
        int j;
        sample_angles(k, &roll, &pitch, &yaw);
        c = rins_dcm_enu_from_euler(roll, pitch, yaw);
        assert_orthonormal(&c, 1e-15);
        c2 = rins_dcm_from_quat(rins_quat_from_dcm(&c));
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                assert_near(c2.m[i][j], c.m[i][j], 2e-15);
            }
        }
    }
}

static void test_euler_round_trip(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 40; ++k) {
        double roll;
        double pitch;
        double yaw;
        double r2;
        double p2;
        double y2;
        rins_mat3_t c;
        sample_angles(k, &roll, &pitch, &yaw);
        if (fabs(pitch) > 80.0 * TEST_DEG) {
            continue; /* roll and yaw are ill-conditioned near gimbal lock */
        }
        c = rins_dcm_enu_from_euler(roll, pitch, yaw);
        rins_euler_from_dcm_enu(&c, &r2, &p2, &y2);
        assert_near(r2, roll, 1e-13);
        assert_near(p2, pitch, 1e-13);
        assert_near(y2, yaw, 1e-13);
    }
}

static void test_euler_known_attitudes(void **state)
{
    /* Heading 90 deg (east): the body's forward axis (RFU y) points east (ENU x). */
    rins_mat3_t c = rins_dcm_enu_from_euler(0.0, 0.0, 0.5 * TEST_PI);
    (void)state;
    assert_vec_near(rins_mat3_mul_vec(&c, rins_vec3(0.0, 1.0, 0.0)), rins_vec3(1.0, 0.0, 0.0), 1e-15);
    /* Pitch +30 deg (nose up): forward has an up component sin 30. */
    c = rins_dcm_enu_from_euler(0.0, 30.0 * TEST_DEG, 0.0);
    assert_vec_near(rins_mat3_mul_vec(&c, rins_vec3(0.0, 1.0, 0.0)),
                    rins_vec3(0.0, cos(30.0 * TEST_DEG), sin(30.0 * TEST_DEG)), 1e-15);
    /* Roll +20 deg (right wing down): the right axis has a down component. */
    c = rins_dcm_enu_from_euler(20.0 * TEST_DEG, 0.0, 0.0);
    assert_vec_near(rins_mat3_mul_vec(&c, rins_vec3(1.0, 0.0, 0.0)),
                    rins_vec3(cos(20.0 * TEST_DEG), 0.0, -sin(20.0 * TEST_DEG)), 1e-15);
}

static void test_enu_ned_swap_is_an_involution(void **state)
{
    const rins_mat3_t c = rins_dcm_enu_from_euler(0.3, -0.2, 1.1);
    const rins_mat3_t n = rins_dcm_swap_enu_ned(&c);
    const rins_mat3_t back = rins_dcm_swap_enu_ned(&n);
    int i;
    int j;
    (void)state;
    assert_orthonormal(&n, 1e-15);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            assert_near(back.m[i][j], c.m[i][j], 0.0);
        }
    }
}

static void test_inverse_and_condition_number(void **state)
{
    rins_mat3_t a = {{{2.0, 0.0, 0.0}, {0.0, 0.5, 0.0}, {0.0, 0.0, 1.0}}};
    rins_mat3_t inv;
    rins_mat3_t b = {{{1.0, 2.0, 3.0}, {0.0, 1.0, 4.0}, {5.0, 6.0, 0.0}}};
    rins_mat3_t p;
    const rins_mat3_t singular = {{{1.0, 2.0, 3.0}, {2.0, 4.0, 6.0}, {0.0, 1.0, 1.0}}};
    int i;
    int j;
    (void)state;
    assert_near(rins_mat3_condition_number(&a), 4.0, 1e-14);
    assert_int_equal(rins_mat3_inverse(&b, &inv), 0);
    p = rins_mat3_mul(&b, &inv);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            assert_near(p.m[i][j], (i == j) ? 1.0 : 0.0, 1e-14);
        }
    }
    /* Known inverse of b: [[-24, 18, 5], [20, -15, -4], [-5, 4, 1]]. */
    assert_near(inv.m[0][0], -24.0, 1e-13);
    assert_near(inv.m[1][2], -4.0, 1e-13);
    assert_int_equal(rins_mat3_inverse(&singular, &inv), -1);
    assert_true(isinf(rins_mat3_condition_number(&singular)) ||
                rins_mat3_condition_number(&singular) > 1e15);
    /* A rotation has condition number 1. */
    a = rins_dcm_enu_from_euler(0.4, 0.3, -2.0);
    assert_near(rins_mat3_condition_number(&a), 1.0, 1e-13);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vector_basics),
        cmocka_unit_test(test_wrap_pi),
        cmocka_unit_test(test_frame_rotation_known),
        cmocka_unit_test(test_quaternion_known_rotation),
        cmocka_unit_test(test_rotation_vector_series_matches_closed_form),
        cmocka_unit_test(test_quaternion_composition_matches_dcm_product),
        cmocka_unit_test(test_dcm_quaternion_round_trip),
        cmocka_unit_test(test_euler_round_trip),
        cmocka_unit_test(test_euler_known_attitudes),
        cmocka_unit_test(test_enu_ned_swap_is_an_involution),
        cmocka_unit_test(test_inverse_and_condition_number),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

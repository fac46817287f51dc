/*
 * test_compensation.c — installation geometry and compensation of a triad.
 *
 * The expected geometry is written here straight from the paper's Eq. 5 in
 * the paper's own axes (X forward/roll, Y up/yaw, Z right/pitch), then moved
 * to our s = (right, forward, up); the code under test builds it its own way.
 */
#include "test_support.h"

#include "rins/rins_compensation.h"
#include "rins/rins_status.h"

#include <string.h>

/* Table 1 of the paper: alpha1..3, beta1..3 in degrees; row 7 is orthogonal. */
static const double table1_deg[7][6] = {
    {15, 30, 45, 60, 75, 60},
    {60, 15, 30, 45, 60, 75},
    {75, 60, 15, 30, 45, 60},
    {60, 75, 60, 15, 30, 45},
    {45, 60, 75, 60, 15, 30},
    {30, 45, 60, 75, 60, 15},
    {0, 90, 0, 0, 0, 90},
};

/* Eq. 5 column i in the paper's axes, then (X, Y, Z) -> (x, y, z) = (Z, X, Y). */
static void paper_axis_s(const double row_deg[6], int i, double u[3])
{
    const double a = row_deg[i] * TEST_DEG;
    const double b = row_deg[3 + i] * TEST_DEG;
    const double sign = (i == 0) ? 1.0 : -1.0;
    const double paper_x = sign * cos(a) * cos(b);
    const double paper_y = sin(a);
    const double paper_z = sign * cos(a) * sin(b);
    u[0] = paper_z;
    u[1] = paper_x;
    u[2] = paper_y;
}

static void fill_config(rins_triad_config_t *c, const double row_deg[6], rins_installation_model_t model)
{
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        c->alpha_rad[i] = row_deg[i] * TEST_DEG;
        c->beta_rad[i] = row_deg[3 + i] * TEST_DEG;
        c->lsb[i] = 1.0e-9;
        c->scale_factor_error[i] = 0.0;
        c->bias[i] = 0.0;
        for (j = 0; j < 3; ++j) {
            c->misalignment_rad[i][j] = 0.0;
            c->measurement_matrix[i][j] = 0.0;
        }
    }
    c->model = model;
    c->form = RINS_CALIBRATION_ANGLES;
}

/* A full measurement matrix K written here from the axes of Eq. 5 (rows u_i)
 * with the scale factors and small rotations a lab calibration would find. */
static void fill_matrix_config(rins_triad_config_t *c, const double row_deg[6], const double scale[3])
{
    int i;
    int j;
    fill_config(c, row_deg, RINS_INSTALLATION_PHYSICAL);
    c->form = RINS_CALIBRATION_MATRIX;
    for (i = 0; i < 3; ++i) {
        double u[3];
        paper_axis_s(row_deg, i, u);
        for (j = 0; j < 3; ++j) {
            c->measurement_matrix[i][j] = (1.0 + scale[i]) * u[j];
        }
    }
    /* Garbage in the fields the MATRIX form ignores must not matter. */
    c->alpha_rad[0] = 99.0;
    c->scale_factor_error[1] = 5.0;
    c->model = (rins_installation_model_t)7;
}

static const double step_s = 0.01;

static void test_axes_follow_eq5(void **state)
{
    int r;
    int i;
    (void)state;
    for (r = 0; r < 7; ++r) {
        for (i = 0; i < 3; ++i) {
            double u[3];
            const rins_vec3_t got =
                rins_installation_axis(table1_deg[r][i] * TEST_DEG, table1_deg[r][3 + i] * TEST_DEG, i);
            paper_axis_s(table1_deg[r], i, u);
            assert_near(got.x, u[0], 1e-15);
            assert_near(got.y, u[1], 1e-15);
            assert_near(got.z, u[2], 1e-15);
        }
    }
}

static void test_physical_model_round_trip_all_table1_sets(void **state)
{
    /* A sensor on u_i measures u_i . x: counts_i = u_i . x / lsb. */
    const double x[3] = {0.0123, -0.0456, 0.0981}; /* m/s over one step */
    int r;
    (void)state;
    for (r = 0; r < 7; ++r) {
        rins_triad_config_t cfg;
        rins_triad_t triad;
        double counts[3];
        int i;
        int bad = 99;
        rins_vec3_t back;
        fill_config(&cfg, table1_deg[r], RINS_INSTALLATION_PHYSICAL);
        assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_OK);
        assert_int_equal(bad, -1);
        for (i = 0; i < 3; ++i) {
            double u[3];
            paper_axis_s(table1_deg[r], i, u);
            counts[i] = (u[0] * x[0] + u[1] * x[1] + u[2] * x[2]) / cfg.lsb[i];
        }
        back = rins_triad_compensate(&triad, counts);
        assert_near(back.x, x[0], 1e-12 * 0.1);
        assert_near(back.y, x[1], 1e-12 * 0.1);
        assert_near(back.z, x[2], 1e-12 * 0.1);
        /* Relative to |x|, as the requirement reads: 1e-12. */
        assert_at_most(fabs(back.x - x[0]) / 0.1, 1e-12);
    }
}

static void test_paper_model_round_trip_all_table1_sets(void **state)
{
    /* Paper's Eq. 5: x = C p, so outputs p give back C p. */
    const double p[3] = {0.0321, 0.0654, -0.0189};
    int r;
    (void)state;
    for (r = 0; r < 7; ++r) {
        rins_triad_config_t cfg;
        rins_triad_t triad;
        double counts[3];
        double expected[3] = {0.0, 0.0, 0.0};
        int i;
        rins_vec3_t back;
        fill_config(&cfg, table1_deg[r], RINS_INSTALLATION_PAPER_EQ5);
        assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, NULL), RINS_OK);
        for (i = 0; i < 3; ++i) {
            double u[3];
            int k;
            paper_axis_s(table1_deg[r], i, u);
            for (k = 0; k < 3; ++k) {
                expected[k] += u[k] * p[i];
            }
            counts[i] = p[i] / cfg.lsb[i];
        }
        back = rins_triad_compensate(&triad, counts);
        assert_near(back.x, expected[0], 1e-13);
        assert_near(back.y, expected[1], 1e-13);
        assert_near(back.z, expected[2], 1e-13);
    }
}

static void test_calibration_is_inverted(void **state)
{
    /* counts * lsb = (I + dK)(I + dC) M x + bias T: compensation returns x. */
    const double x[3] = {-0.021, 0.034, 0.0978};
    rins_triad_config_t cfg;
    rins_triad_t triad;
    double mx[3];
    double cmx[3];
    double counts[3];
    int i;
    int j;
    rins_vec3_t back;
    (void)state;
    fill_config(&cfg, table1_deg[4], RINS_INSTALLATION_PHYSICAL);
    cfg.scale_factor_error[0] = 5e-6;
    cfg.scale_factor_error[1] = -3e-6;
    cfg.scale_factor_error[2] = 1e-5;
    cfg.misalignment_rad[0][1] = 2e-5;
    cfg.misalignment_rad[1][2] = -1e-5;
    cfg.misalignment_rad[2][0] = 3e-5;
    cfg.bias[0] = 2e-5;
    cfg.bias[1] = -1e-5;
    cfg.bias[2] = 4e-5;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, NULL), RINS_OK);
    for (i = 0; i < 3; ++i) {
        double u[3];
        paper_axis_s(table1_deg[4], i, u);
        mx[i] = u[0] * x[0] + u[1] * x[1] + u[2] * x[2];
    }
    for (i = 0; i < 3; ++i) {
        cmx[i] = mx[i];
        for (j = 0; j < 3; ++j) {
            cmx[i] += cfg.misalignment_rad[i][j] * mx[j];
        }
        counts[i] = ((1.0 + cfg.scale_factor_error[i]) * cmx[i] + cfg.bias[i] * step_s) / cfg.lsb[i];
    }
    back = rins_triad_compensate(&triad, counts);
    assert_near(back.x, x[0], 1e-13);
    assert_near(back.y, x[1], 1e-13);
    assert_near(back.z, x[2], 1e-13);
}

static void test_orthogonal_set_is_identity_up_to_signs(void **state)
{
    rins_mat3_t m;
    int i;
    int j;
    (void)state;
    {
        double alpha[3];
        double beta[3];
        for (i = 0; i < 3; ++i) {
            alpha[i] = table1_deg[6][i] * TEST_DEG;
            beta[i] = table1_deg[6][3 + i] * TEST_DEG;
        }
        assert_int_equal(rins_installation_matrix(alpha, beta, RINS_INSTALLATION_PHYSICAL, &m), 0);
    }
    for (i = 0; i < 3; ++i) {
        int nonzero = 0;
        for (j = 0; j < 3; ++j) {
            if (fabs(m.m[i][j]) > 1e-15) {
                ++nonzero;
                assert_near(fabs(m.m[i][j]), 1.0, 1e-15);
            }
        }
        assert_int_equal(nonzero, 1);
    }
}

static void test_singular_and_near_singular_sets_are_rejected(void **state)
{
    /* All three axes in the plane perpendicular to the rotation axis. */
    const double coplanar_deg[6] = {0, 0, 0, 0, 45, 90};
    /* Third axis 0.2 deg out of the plane of the first two: kappa_2 > 100. */
    const double near_deg[6] = {0, 0, 0.2, 0, 90, 45};
    rins_triad_config_t cfg;
    rins_triad_t triad;
    (void)state;
    fill_config(&cfg, coplanar_deg, RINS_INSTALLATION_PHYSICAL);
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, NULL), RINS_ERR_GYRO_SINGULAR);
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, NULL), RINS_ERR_ACCEL_SINGULAR);
    fill_config(&cfg, coplanar_deg, RINS_INSTALLATION_PAPER_EQ5);
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, NULL), RINS_ERR_ACCEL_SINGULAR);
    fill_config(&cfg, near_deg, RINS_INSTALLATION_PHYSICAL);
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, NULL), RINS_ERR_ACCEL_SINGULAR);
    assert_string_equal(rins_status_field(RINS_ERR_ACCEL_SINGULAR), "accel.installation");
    assert_string_equal(rins_status_field(RINS_ERR_GYRO_SINGULAR), "gyro.installation");
}

static void test_field_errors_name_the_field_and_axis(void **state)
{
    rins_triad_config_t cfg;
    rins_triad_t triad;
    int bad = -5;
    (void)state;
    fill_config(&cfg, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    cfg.alpha_rad[1] = 2.0; /* > pi/2 */
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_ALPHA);
    assert_int_equal(bad, 1);
    assert_string_equal(rins_status_field(RINS_ERR_GYRO_ALPHA), "gyro.alpha_rad");
    fill_config(&cfg, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    cfg.lsb[2] = 0.0;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_ERR_ACCEL_LSB);
    assert_int_equal(bad, 2);
    fill_config(&cfg, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    cfg.misalignment_rad[1][1] = 1e-6; /* the diagonal belongs to the scale factor */
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_ERR_ACCEL_MISALIGNMENT);
    fill_config(&cfg, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    cfg.bias[0] = (double)NAN;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_BIAS);
    fill_config(&cfg, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    cfg.model = (rins_installation_model_t)7;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_MODEL);
    assert_true(rins_status_range(RINS_ERR_GYRO_MODEL)[0] != '\0');
}

static void test_measurement_matrix_is_inverted(void **state)
{
    /* counts * lsb = K x + bias T with a full K: compensation returns x. */
    const double x[3] = {0.0157, -0.0402, 0.0979};
    const double scale[3] = {3e-4, -2e-4, 5e-4};
    rins_triad_config_t cfg;
    rins_triad_t triad;
    double counts[3];
    int i;
    int bad = 7;
    rins_vec3_t back;
    (void)state;
    fill_matrix_config(&cfg, table1_deg[2], scale);
    cfg.bias[0] = 3e-4;
    cfg.bias[1] = -2e-4;
    cfg.bias[2] = 1e-4;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_OK);
    assert_int_equal(bad, -1);
    for (i = 0; i < 3; ++i) {
        const double *k = cfg.measurement_matrix[i];
        counts[i] = (k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + cfg.bias[i] * step_s) / cfg.lsb[i];
    }
    back = rins_triad_compensate(&triad, counts);
    assert_near(back.x, x[0], 1e-13);
    assert_near(back.y, x[1], 1e-13);
    assert_near(back.z, x[2], 1e-13);
}

static void test_matrix_form_equals_angles_form_for_the_same_sensor(void **state)
{
    /* K = (I + dK) M written by hand equals what the ANGLES form builds. */
    const double scale[3] = {1e-5, -4e-6, 7e-6};
    rins_triad_config_t angles;
    rins_triad_config_t matrix;
    rins_triad_t a;
    rins_triad_t k;
    int i;
    int j;
    (void)state;
    fill_config(&angles, table1_deg[0], RINS_INSTALLATION_PHYSICAL);
    for (i = 0; i < 3; ++i) {
        angles.scale_factor_error[i] = scale[i];
    }
    fill_matrix_config(&matrix, table1_deg[0], scale);
    assert_int_equal(rins_triad_init(&a, &angles, step_s, RINS_TRIAD_GYRO, NULL), RINS_OK);
    assert_int_equal(rins_triad_init(&k, &matrix, step_s, RINS_TRIAD_GYRO, NULL), RINS_OK);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            assert_near(k.counts_to_s.m[i][j], a.counts_to_s.m[i][j], 1e-14 * angles.lsb[j]);
        }
    }
    assert_near(k.condition_number, a.condition_number, 1e-9);
}

static void test_bad_measurement_matrix_is_rejected_naming_the_field(void **state)
{
    const double scale[3] = {0.0, 0.0, 0.0};
    rins_triad_config_t cfg;
    rins_triad_t triad;
    int bad = -5;
    (void)state;
    assert_near(rins_triad_condition_limit(), RINS_INSTALLATION_CONDITION_LIMIT, 0.0);
    /* Third row nearly the first: kappa_2 far above the limit. */
    fill_matrix_config(&cfg, table1_deg[1], scale);
    cfg.measurement_matrix[2][0] = cfg.measurement_matrix[0][0];
    cfg.measurement_matrix[2][1] = cfg.measurement_matrix[0][1];
    cfg.measurement_matrix[2][2] = cfg.measurement_matrix[0][2] + 1e-4;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_MATRIX_CONDITION);
    assert_true(triad.condition_number > rins_triad_condition_limit());
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_ERR_ACCEL_MATRIX_CONDITION);
    assert_string_equal(rins_status_field(RINS_ERR_ACCEL_MATRIX_CONDITION), "accel.measurement_matrix");
    assert_non_null(strstr(rins_status_range(RINS_ERR_ACCEL_MATRIX_CONDITION), "100"));
    /* A NaN or huge entry names the row. */
    fill_matrix_config(&cfg, table1_deg[1], scale);
    cfg.measurement_matrix[1][2] = (double)NAN;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_ERR_ACCEL_MATRIX);
    assert_int_equal(bad, 1);
    cfg.measurement_matrix[1][2] = 0.0;
    cfg.measurement_matrix[2][0] = RINS_CALIBRATION_MATRIX_ENTRY_LIMIT * 1.0000001;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_MATRIX);
    assert_int_equal(bad, 2);
    assert_string_equal(rins_status_field(RINS_ERR_GYRO_MATRIX), "gyro.measurement_matrix");
    /* lsb and bias are still checked; an unknown form is refused. */
    fill_matrix_config(&cfg, table1_deg[1], scale);
    cfg.lsb[0] = -1.0;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_GYRO, &bad), RINS_ERR_GYRO_LSB);
    fill_matrix_config(&cfg, table1_deg[1], scale);
    cfg.form = (rins_calibration_form_t)2;
    assert_int_equal(rins_triad_init(&triad, &cfg, step_s, RINS_TRIAD_ACCEL, &bad), RINS_ERR_ACCEL_FORM);
    assert_string_equal(rins_status_field(RINS_ERR_ACCEL_FORM), "accel.form");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_axes_follow_eq5),
        cmocka_unit_test(test_physical_model_round_trip_all_table1_sets),
        cmocka_unit_test(test_paper_model_round_trip_all_table1_sets),
        cmocka_unit_test(test_calibration_is_inverted),
        cmocka_unit_test(test_orthogonal_set_is_identity_up_to_signs),
        cmocka_unit_test(test_singular_and_near_singular_sets_are_rejected),
        cmocka_unit_test(test_field_errors_name_the_field_and_axis),
        cmocka_unit_test(test_measurement_matrix_is_inverted),
        cmocka_unit_test(test_matrix_form_equals_angles_form_for_the_same_sensor),
        cmocka_unit_test(test_bad_measurement_matrix_is_rejected_naming_the_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/*
 * rins_compensation.c — installation geometry (Eq. 5) and the inverse of the
 * sensor error model (Eq. 1) for one triad.
 */
#include "rins/rins_compensation.h"

#include <stddef.h>

#include "rins_limits.h"

rins_vec3_t rins_installation_axis(double alpha_rad, double beta_rad, int index)
{
    /* Column `index` of Eq. 5, rewritten from the paper's (forward, up, right)
     * axes to our s = (right, forward, up). */
    const double horizontal_sign = (index == 0) ? 1.0 : -1.0;
    double sa;
    double ca;
    double sb;
    double cb;
    rins_sincos(alpha_rad, &sa, &ca);
    rins_sincos(beta_rad, &sb, &cb);
    return rins_vec3(horizontal_sign * ca * sb, horizontal_sign * ca * cb, sa);
}

int rins_installation_matrix(const double alpha_rad[3], const double beta_rad[3],
                             rins_installation_model_t model, rins_mat3_t *measurement_matrix)
{
    rins_mat3_t rows_u;
    int i;
    for (i = 0; i < 3; ++i) {
        const rins_vec3_t u = rins_installation_axis(alpha_rad[i], beta_rad[i], i);
        rows_u.m[i][0] = u.x;
        rows_u.m[i][1] = u.y;
        rows_u.m[i][2] = u.z;
    }
    if (model == RINS_INSTALLATION_PHYSICAL) {
        /* A sensor on axis u_i measures u_i . x: M has rows u_i. */
        *measurement_matrix = rows_u;
        return 0;
    }
    /* Paper (Eq. 5): x = C p with C = [u_1 u_2 u_3] = rows_u^T, so p = C^-1 x. */
    {
        const rins_mat3_t c = rins_mat3_transpose(&rows_u);
        return rins_mat3_inverse(&c, measurement_matrix);
    }
}

static int in_range(double value, double lo, double hi)
{
    /* NaN fails both comparisons, so it is out of every range. */
    return value >= lo && value <= hi;
}

double rins_triad_condition_limit(void)
{
    return RINS_INSTALLATION_CONDITION_LIMIT;
}

/* The fields both forms use: lsb and bias. */
static int validate_lsb_bias(const rins_triad_config_t *config, rins_triad_id_t id, int *bad_index)
{
    const double bias_limit = (id == RINS_TRIAD_GYRO) ? RINS_LIMIT_GYRO_BIAS : RINS_LIMIT_ACCEL_BIAS;
    int i;
    for (i = 0; i < 3; ++i) {
        *bad_index = i;
        if (!(config->lsb[i] > 0.0) || !(config->lsb[i] <= RINS_LIMIT_LSB_MAX)) {
            return RINS_ERR_TRIAD_LSB;
        }
        if (!in_range(config->bias[i], -bias_limit, bias_limit)) {
            return RINS_ERR_TRIAD_BIAS;
        }
    }
    *bad_index = -1;
    return RINS_OK;
}

static int validate_matrix_entries(const rins_triad_config_t *config, int *bad_index)
{
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        *bad_index = i;
        for (j = 0; j < 3; ++j) {
            const double k = config->measurement_matrix[i][j];
            if (!in_range(k, -RINS_CALIBRATION_MATRIX_ENTRY_LIMIT, RINS_CALIBRATION_MATRIX_ENTRY_LIMIT)) {
                return RINS_ERR_TRIAD_MATRIX;
            }
        }
    }
    *bad_index = -1;
    return RINS_OK;
}

static int validate(const rins_triad_config_t *config, rins_triad_id_t id, int *bad_index)
{
    int i;
    int j;
    int rc;
    *bad_index = -1;
    if (config->form != RINS_CALIBRATION_ANGLES && config->form != RINS_CALIBRATION_MATRIX) {
        return RINS_ERR_TRIAD_FORM;
    }
    if (config->form == RINS_CALIBRATION_MATRIX) {
        rc = validate_lsb_bias(config, id, bad_index);
        return (rc != RINS_OK) ? rc : validate_matrix_entries(config, bad_index);
    }
    for (i = 0; i < 3; ++i) {
        *bad_index = i;
        if (!in_range(config->alpha_rad[i], -RINS_LIMIT_HALF_PI, RINS_LIMIT_HALF_PI)) {
            return RINS_ERR_TRIAD_ALPHA;
        }
        if (!in_range(config->beta_rad[i], -RINS_LIMIT_TWO_PI, RINS_LIMIT_TWO_PI)) {
            return RINS_ERR_TRIAD_BETA;
        }
    }
    *bad_index = -1;
    if (config->model != RINS_INSTALLATION_PHYSICAL && config->model != RINS_INSTALLATION_PAPER_EQ5) {
        return RINS_ERR_TRIAD_MODEL;
    }
    rc = validate_lsb_bias(config, id, bad_index);
    if (rc != RINS_OK) {
        return rc;
    }
    for (i = 0; i < 3; ++i) {
        *bad_index = i;
        if (!in_range(config->scale_factor_error[i], -RINS_LIMIT_SCALE_FACTOR, RINS_LIMIT_SCALE_FACTOR)) {
            return RINS_ERR_TRIAD_SCALE_FACTOR;
        }
        for (j = 0; j < 3; ++j) {
            const double m = config->misalignment_rad[i][j];
            if ((i == j && m != 0.0) ||
                !in_range(m, -RINS_LIMIT_MISALIGNMENT_RAD, RINS_LIMIT_MISALIGNMENT_RAD)) {
                return RINS_ERR_TRIAD_MISALIGNMENT;
            }
        }
    }
    *bad_index = -1;
    return RINS_OK;
}

/* M and K = (I + dK)(I + dC) M (ANGLES form), or M = K = the calibrated
 * matrix (MATRIX form); -1 when the paper model's C is singular. */
static int sensor_model_of(const rins_triad_config_t *config, rins_mat3_t *m, rins_mat3_t *sensor_model)
{
    rins_mat3_t scale_misalignment;
    int i;
    int j;
    if (config->form == RINS_CALIBRATION_MATRIX) {
        /* A lab calibration's K: the whole sensor model in one matrix. */
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                sensor_model->m[i][j] = config->measurement_matrix[i][j];
            }
        }
        *m = *sensor_model;
        return 0;
    }
    if (rins_installation_matrix(config->alpha_rad, config->beta_rad, config->model, m) != 0) {
        return -1;
    }
    /* (I + dK)(I + dC): row i of (I + dC) scaled by (1 + k_i). */
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            const double identity = (i == j) ? 1.0 : 0.0;
            scale_misalignment.m[i][j] =
                (1.0 + config->scale_factor_error[i]) * (identity + config->misalignment_rad[i][j]);
        }
    }
    *sensor_model = rins_mat3_mul(&scale_misalignment, m);
    return 0;
}

int rins_triad_sensor_matrix(const rins_triad_config_t *config, rins_mat3_t *sensor_matrix)
{
    rins_mat3_t m;
    if (config == NULL || sensor_matrix == NULL) {
        return -1;
    }
    return sensor_model_of(config, &m, sensor_matrix);
}

int rins_triad_init(rins_triad_t *triad, const rins_triad_config_t *config, double step_s,
                    rins_triad_id_t id, int *bad_index)
{
    const int base = (id == RINS_TRIAD_GYRO) ? RINS_ERR_GYRO_BASE : RINS_ERR_ACCEL_BASE;
    const int singular = (config != NULL && config->form == RINS_CALIBRATION_MATRIX)
                             ? RINS_ERR_TRIAD_MATRIX_CONDITION
                             : RINS_ERR_TRIAD_SINGULAR;
    int index = -1;
    int offset;
    rins_mat3_t m;
    rins_mat3_t sensor_model;
    rins_mat3_t inverse;
    int i;
    int j;

    if (triad == NULL || config == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    offset = validate(config, id, &index);
    if (bad_index != NULL) {
        *bad_index = index;
    }
    if (offset != RINS_OK) {
        return base - offset;
    }
    if (sensor_model_of(config, &m, &sensor_model) != 0) {
        return base - singular;
    }
    triad->condition_number = rins_mat3_condition_number(&sensor_model);
    if (!(triad->condition_number <= RINS_INSTALLATION_CONDITION_LIMIT) ||
        rins_mat3_inverse(&sensor_model, &inverse) != 0) {
        return base - singular;
    }
    triad->measurement_matrix = m;
    {
        const rins_vec3_t bias_increment =
            rins_vec3(config->bias[0] * step_s, config->bias[1] * step_s, config->bias[2] * step_s);
        triad->bias_increment_s = rins_mat3_mul_vec(&inverse, bias_increment);
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            triad->counts_to_s.m[i][j] = inverse.m[i][j] * config->lsb[j];
        }
    }
    return RINS_OK;
}

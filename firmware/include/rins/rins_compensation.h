/*
 * rins_compensation.h — from raw counts on three non-orthogonal sensitive axes
 * to the increment vector in the IMU's own Cartesian frame s.
 *
 * Installation (paper, Fig. 1 and Eq. 5).  Axis i is given by its elevation
 * alpha_i above the plane perpendicular to the rotation axis and its azimuth
 * beta_i about that axis, measured from the vehicle's forward (roll) axis
 * towards its right (pitch) axis.  Its unit vector in s (RFU: x right,
 * y forward, z up along the rotation axis) is the i-th column of Eq. 5:
 *     u_1 = ( cos a1 sin b1,  cos a1 cos b1, sin a1)
 *     u_i = (-cos ai sin bi, -cos ai cos bi, sin ai)   for i = 2, 3
 * (Eq. 5 negates the horizontal part of axes 2 and 3; we keep that so the
 * paper's angle sets mean what they mean in the paper).
 *
 * Measurement model, sensor error model of Eq. 1 generalised to a
 * non-orthogonal triad, per step of length T:
 *     counts * lsb = (I + dK)(I + dC) M x + bias * T + noise
 * with x the true increment in s, dK = diag(scale-factor errors), dC the
 * misalignment matrix (zero diagonal).  M depends on the model:
 *   RINS_INSTALLATION_PHYSICAL:  M has rows u_i^T: a sensor on axis u_i
 *       measures u_i . x (what a real accelerometer or gyro does);
 *   RINS_INSTALLATION_PAPER_EQ5: M = C^-1 with C = [u_1 u_2 u_3] the matrix
 *       of Eq. 5, i.e. the sensors output the components of x in the
 *       non-orthogonal basis, which is how the paper's Eq. 5-8 treat them.
 * Compensation inverts the model with the calibration parameters given:
 *     x = M^-1 (I + dC)^-1 (I + dK)^-1 (counts * lsb - bias * T),
 * precomputed at init as one matrix and one offset (one 3x3 product per step).
 *
 * Two forms of calibration (rins_triad_config_t.form):
 *   RINS_CALIBRATION_ANGLES  the drawing's alpha, beta (and model) with small
 *       scale-factor errors dK and misalignments dC around them, as above;
 *   RINS_CALIBRATION_MATRIX  the full measurement matrix K = (I + dK)(I + dC) M
 *       as a lab calibration estimates it (docs/calibration.md):
 *           counts * lsb = K x + bias * T + noise,   x = K^-1 (counts * lsb - bias * T).
 *       Row i of K is sensor axis i's actual sensitive direction in s times its
 *       scale factor; a non-orthogonal installation is one full 3x3 matrix,
 *       not small angles around an orthogonal frame.  alpha, beta, model,
 *       scale_factor_error and misalignment_rad are then ignored.
 * Either way the matrix inverted must have kappa_2 <= rins_triad_condition_limit().
 */
#ifndef RINS_COMPENSATION_H
#define RINS_COMPENSATION_H

#include "rins/rins_math.h"
#include "rins/rins_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Which sensor triad a configuration belongs to (selects the error codes). */
typedef enum {
    RINS_TRIAD_GYRO = 0,
    RINS_TRIAD_ACCEL = 1
} rins_triad_id_t;

/** Which measurement model the sensors follow (see the file comment). */
typedef enum {
    RINS_INSTALLATION_PHYSICAL = 0,
    RINS_INSTALLATION_PAPER_EQ5 = 1
} rins_installation_model_t;

/** How a triad's calibration is given (see the file comment). */
typedef enum {
    RINS_CALIBRATION_ANGLES = 0, /**< alpha/beta/model + scale_factor_error + misalignment_rad */
    RINS_CALIBRATION_MATRIX = 1  /**< measurement_matrix, e.g. from a lab calibration */
} rins_calibration_form_t;

/** Largest entry accepted in a calibrated measurement matrix (a sensitive
 *  axis times its scale factor is ~1; the paper model's C^-1 stays below 10
 *  for any installation within the condition limit). */
#define RINS_CALIBRATION_MATRIX_ENTRY_LIMIT 10.0

/** Installation and calibration of one sensor triad.  Index i = sensor axis i+1. */
typedef struct {
    double alpha_rad[3];                 /**< elevation of each axis, [-pi/2, pi/2] */
    double beta_rad[3];                  /**< azimuth of each axis, [-2 pi, 2 pi] */
    rins_installation_model_t model;     /**< measurement model */
    double lsb[3];                       /**< increment per count: rad (gyro) or m/s (accel), (0, 1] */
    double scale_factor_error[3];        /**< diagonal of dK, dimensionless, |.| <= 0.1 */
    double misalignment_rad[3][3];       /**< dC, zero diagonal, |.| <= 0.1 rad */
    double bias[3];                      /**< per sensor axis: rad/s (gyro, |.| <= 1) or m/s^2 (accel, |.| <= 100) */
    rins_calibration_form_t form;        /**< ANGLES (the default) or MATRIX */
    double measurement_matrix[3][3];     /**< MATRIX form only: K, row i = sensor axis i, column j = s axis j,
                                              dimensionless, finite, |.| <= RINS_CALIBRATION_MATRIX_ENTRY_LIMIT,
                                              kappa_2(K) <= rins_triad_condition_limit() */
} rins_triad_config_t;

/** A compensated triad, ready to turn counts into s-frame increments. */
typedef struct {
    rins_mat3_t counts_to_s;          /**< M^-1 (I+dC)^-1 (I+dK)^-1 diag(lsb) */
    rins_vec3_t bias_increment_s;     /**< M^-1 (I+dC)^-1 (I+dK)^-1 bias * T */
    rins_mat3_t measurement_matrix;   /**< M (ANGLES form) or K (MATRIX form) */
    double condition_number;          /**< kappa_2 of the matrix inverted: (I+dK)(I+dC) M, or K */
} rins_triad_t;

/** Unit vector u_i (i = 0, 1, 2) of a sensitive axis in s, from Eq. 5's columns. */
rins_vec3_t rins_installation_axis(double alpha_rad, double beta_rad, int index);

/** Measurement matrix M of a triad for the given model (see the file comment).
 *  Returns 0, or -1 when the paper model's C is singular (M undefined). */
int rins_installation_matrix(const double alpha_rad[3], const double beta_rad[3],
                             rins_installation_model_t model, rins_mat3_t *measurement_matrix);

/** The condition-number bound of the matrix a triad inverts
 *  (RINS_INSTALLATION_CONDITION_LIMIT), exported so that bindings and tools
 *  read the one constant instead of repeating it. */
double rins_triad_condition_limit(void);

/** The whole sensor model K a triad's compensation inverts, for a valid
 *  configuration (rins_triad_init accepted it): the MATRIX form's
 *  measurement_matrix, or (I + dK)(I + dC) M(alpha, beta, model) in ANGLES
 *  form -- what a calibration estimates, in either form (the firmware reports
 *  it as parameters).  Returns 0, or -1 for NULL or a singular paper-model C. */
int rins_triad_sensor_matrix(const rins_triad_config_t *config, rins_mat3_t *sensor_matrix);

/**
 * Validates *config field by field and precomputes the compensation for a
 * fixed step of step_s seconds.  Returns RINS_OK or the triad's error code
 * for the first invalid field (RINS_ERR_GYRO_* or RINS_ERR_ACCEL_*); when
 * bad_index is not NULL it receives the offending axis index (0..2) or -1
 * (for measurement_matrix: the row).
 * ANGLES form: a near-singular installation, kappa_2 > the limit, gives
 * RINS_ERR_GYRO_SINGULAR / RINS_ERR_ACCEL_SINGULAR.  MATRIX form: a
 * non-finite or too large entry gives RINS_ERR_*_MATRIX, an ill-conditioned
 * matrix RINS_ERR_*_MATRIX_CONDITION (both name "<triad>.measurement_matrix").
 */
int rins_triad_init(rins_triad_t *triad, const rins_triad_config_t *config, double step_s,
                    rins_triad_id_t id, int *bad_index);

/** Compensated increment in s for one sample of raw counts (one 3x3 product). */
static inline rins_vec3_t rins_triad_compensate(const rins_triad_t *triad, const double counts[3])
{
    const rins_vec3_t raw = rins_vec3(counts[0], counts[1], counts[2]);
    return rins_vec3_sub(rins_mat3_mul_vec(&triad->counts_to_s, raw), triad->bias_increment_s);
}

#ifdef __cplusplus
}
#endif

#endif /* RINS_COMPENSATION_H */

/*
 * rins_sil.h — batch entry point for software-in-the-loop runs: steps the
 * navigation core over arrays of samples in one call (no per-sample call
 * overhead from Python), writing the solution every `output_every` steps.
 *
 * Chunked use is seamless: outputs are taken when the core's own step count
 * is a multiple of output_every, so consecutive calls on consecutive chunks
 * give the same outputs as one call on the whole.
 */
#ifndef RINS_SIL_H
#define RINS_SIL_H

#include <stddef.h>
#include <stdint.h>

#include "rins/rins_ins.h"
#include "rins/rins_nav.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Per-call tally of what the steps returned. */
typedef struct {
    uint64_t steps;                /**< steps taken in this call */
    uint64_t samples_rejected;     /**< steps that returned RINS_ERR_SAMPLE_* */
    uint64_t encoder_rejected;     /**< steps that returned RINS_ERR_ENCODER_NOT_FINITE or _OUT_OF_RANGE */
    uint64_t outputs;              /**< solutions written */
} rins_sil_tally_t;

/**
 * Steps *nav over n_samples samples.  gyro_counts and accel_counts are
 * n_samples x 3 row-major arrays of raw counts, encoder_angle_rad has
 * n_samples entries.  After each step whose step count is a multiple of
 * output_every (>= 1), the solution is written to outputs[j++] while
 * j < max_outputs.  Returns RINS_OK, or RINS_ERR_NULL_ARGUMENT /
 * RINS_ERR_NOT_INITIALISED / RINS_ERR_STEP (output_every == 0) without stepping.
 */
int rins_sil_run(rins_nav_t *nav, const double *gyro_counts, const double *accel_counts,
                 const double *encoder_angle_rad, size_t n_samples, size_t output_every,
                 rins_solution_t *outputs, size_t max_outputs, rins_sil_tally_t *tally);

/**
 * The same batch loop for the INS (start-up modes and alignment, rins_ins.h):
 * at each output the solution goes to outputs[j] and, when statuses is not
 * NULL, the alignment status to statuses[j].  Returns as rins_sil_run.
 */
int rins_sil_ins_run(rins_ins_t *ins, const double *gyro_counts, const double *accel_counts,
                     const double *encoder_angle_rad, size_t n_samples, size_t output_every,
                     rins_solution_t *outputs, rins_ins_status_t *statuses, size_t max_outputs,
                     rins_sil_tally_t *tally);

/**
 * sizeof the public type named `type_name` ("rins_solution_t", ...), for a
 * binding to check its mirrors of the structs against the library it loaded
 * (host/core.py checks every one); 0 for a name that is not one of them or
 * NULL.  The names: rins_triad_config_t, rins_nav_config_t,
 * rins_imu_sample_t, rins_solution_t, rins_sensor_spec_t,
 * rins_alignment_plan_t, rins_ins_config_t, rins_ins_status_t,
 * rins_sil_tally_t, rins_telemetry_origin_t, rins_telemetry_t.
 */
uint32_t rins_sil_sizeof(const char *type_name);

#ifdef __cplusplus
}
#endif

#endif /* RINS_SIL_H */

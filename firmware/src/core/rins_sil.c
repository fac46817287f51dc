/*
 * rins_sil.c — the batch loops over sample arrays (see rins_sil.h).
 */
#include "rins/rins_sil.h"

#include "rins/rins_telemetry.h"

/* One loop for both entry points: `step` advances the state, `output`
 * writes solution j (and status j when there are statuses), `nav` is the
 * navigation core inside the state (for the step count and the tallies). */
typedef int (*sil_step_fn)(void *state, const rins_imu_sample_t *sample);
typedef void (*sil_output_fn)(const void *state, rins_solution_t *solution, rins_ins_status_t *status);

static int nav_step(void *state, const rins_imu_sample_t *sample)
{
    return rins_nav_step((rins_nav_t *)state, sample);
}

static void nav_output(const void *state, rins_solution_t *solution, rins_ins_status_t *status)
{
    (void)status;
    rins_nav_get_solution((const rins_nav_t *)state, solution);
}

static int ins_step(void *state, const rins_imu_sample_t *sample)
{
    return rins_ins_step((rins_ins_t *)state, sample);
}

static void ins_output(const void *state, rins_solution_t *solution, rins_ins_status_t *status)
{
    rins_ins_get_solution((const rins_ins_t *)state, solution);
    if (status != NULL) {
        rins_ins_get_status((const rins_ins_t *)state, status);
    }
}

static int run_batch(void *state, const rins_nav_t *nav, sil_step_fn step, sil_output_fn output,
                     const double *gyro_counts, const double *accel_counts, const double *encoder_angle_rad,
                     size_t n_samples, size_t output_every, rins_solution_t *outputs, rins_ins_status_t *statuses,
                     size_t max_outputs, rins_sil_tally_t *tally)
{
    size_t k;
    size_t written = 0u;
    rins_imu_sample_t sample;
    uint64_t samples_rejected0;
    uint64_t encoder_rejected0;

    if (tally == NULL || (n_samples > 0u && (gyro_counts == NULL || accel_counts == NULL ||
                                             encoder_angle_rad == NULL))) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    if (!nav->initialised) {
        return RINS_ERR_NOT_INITIALISED;
    }
    if (output_every == 0u) {
        return RINS_ERR_STEP;
    }
    tally->steps = 0u;
    tally->outputs = 0u;
    samples_rejected0 = nav->samples_rejected;
    encoder_rejected0 = nav->encoder_rejected;
    for (k = 0u; k < n_samples; ++k) {
        sample.gyro_counts[0] = gyro_counts[3u * k];
        sample.gyro_counts[1] = gyro_counts[3u * k + 1u];
        sample.gyro_counts[2] = gyro_counts[3u * k + 2u];
        sample.accel_counts[0] = accel_counts[3u * k];
        sample.accel_counts[1] = accel_counts[3u * k + 1u];
        sample.accel_counts[2] = accel_counts[3u * k + 2u];
        sample.encoder_angle_rad = encoder_angle_rad[k];
        (void)step(state, &sample); /* bad samples are counted by the core */
        ++tally->steps;
        if (outputs != NULL && written < max_outputs && nav->steps % output_every == 0u) {
            output(state, &outputs[written], (statuses != NULL) ? &statuses[written] : NULL);
            ++written;
        }
    }
    tally->outputs = written;
    tally->samples_rejected = nav->samples_rejected - samples_rejected0;
    tally->encoder_rejected = nav->encoder_rejected - encoder_rejected0;
    return RINS_OK;
}

int rins_sil_run(rins_nav_t *nav, const double *gyro_counts, const double *accel_counts,
                 const double *encoder_angle_rad, size_t n_samples, size_t output_every,
                 rins_solution_t *outputs, size_t max_outputs, rins_sil_tally_t *tally)
{
    if (nav == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    return run_batch(nav, nav, nav_step, nav_output, gyro_counts, accel_counts, encoder_angle_rad, n_samples,
                     output_every, outputs, NULL, max_outputs, tally);
}

int rins_sil_ins_run(rins_ins_t *ins, const double *gyro_counts, const double *accel_counts,
                     const double *encoder_angle_rad, size_t n_samples, size_t output_every,
                     rins_solution_t *outputs, rins_ins_status_t *statuses, size_t max_outputs,
                     rins_sil_tally_t *tally)
{
    if (ins == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    if (!ins->initialised) {
        return RINS_ERR_NOT_INITIALISED;
    }
    return run_batch(ins, &ins->nav, ins_step, ins_output, gyro_counts, accel_counts, encoder_angle_rad, n_samples,
                     output_every, outputs, statuses, max_outputs, tally);
}

/* ------------------------------------------------------------ type sizes */

typedef struct {
    const char *name;
    uint32_t size;
} type_size_t;

static const type_size_t TYPE_SIZES[] = {
    {"rins_triad_config_t", (uint32_t)sizeof(rins_triad_config_t)},
    {"rins_nav_config_t", (uint32_t)sizeof(rins_nav_config_t)},
    {"rins_imu_sample_t", (uint32_t)sizeof(rins_imu_sample_t)},
    {"rins_solution_t", (uint32_t)sizeof(rins_solution_t)},
    {"rins_sensor_spec_t", (uint32_t)sizeof(rins_sensor_spec_t)},
    {"rins_alignment_plan_t", (uint32_t)sizeof(rins_alignment_plan_t)},
    {"rins_ins_config_t", (uint32_t)sizeof(rins_ins_config_t)},
    {"rins_ins_status_t", (uint32_t)sizeof(rins_ins_status_t)},
    {"rins_sil_tally_t", (uint32_t)sizeof(rins_sil_tally_t)},
    {"rins_telemetry_origin_t", (uint32_t)sizeof(rins_telemetry_origin_t)},
    {"rins_telemetry_t", (uint32_t)sizeof(rins_telemetry_t)},
};

/* The core takes nothing from the C library but libm: its own compare. */
static int same_name(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        ++a;
        ++b;
    }
    return *a == *b;
}

uint32_t rins_sil_sizeof(const char *type_name)
{
    size_t i;
    if (type_name == NULL) {
        return 0u;
    }
    for (i = 0u; i < sizeof TYPE_SIZES / sizeof TYPE_SIZES[0]; ++i) {
        if (same_name(TYPE_SIZES[i].name, type_name)) {
            return TYPE_SIZES[i].size;
        }
    }
    return 0u;
}

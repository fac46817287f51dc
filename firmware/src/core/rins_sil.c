/*
 * rins_sil.c — the batch loop over sample arrays (see rins_sil.h).
 */
#include "rins/rins_sil.h"

int rins_sil_run(rins_nav_t *nav, const double *gyro_counts, const double *accel_counts,
                 const double *encoder_angle_rad, size_t n_samples, size_t output_every,
                 rins_solution_t *outputs, size_t max_outputs, rins_sil_tally_t *tally)
{
    size_t k;
    size_t written = 0u;
    rins_imu_sample_t sample;
    uint64_t samples_rejected0;
    uint64_t encoder_rejected0;

    if (nav == NULL || tally == NULL || (n_samples > 0u && (gyro_counts == NULL || accel_counts == NULL ||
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
        (void)rins_nav_step(nav, &sample); /* bad samples are counted by the core */
        ++tally->steps;
        if (outputs != NULL && written < max_outputs && nav->steps % output_every == 0u) {
            rins_nav_get_solution(nav, &outputs[written]);
            ++written;
        }
    }
    tally->outputs = written;
    tally->samples_rejected = nav->samples_rejected - samples_rejected0;
    tally->encoder_rejected = nav->encoder_rejected - encoder_rejected0;
    return RINS_OK;
}

/*
 * fuzz_nav.c — the navigation core (rins_nav_step) and the INS around it
 * (rins_ins_step: coarse alignment, the Kalman filter, feedback) on
 * arbitrary doubles: counts and encoder angles of any value, NaN and
 * infinities included, or int32 counts as the CAN link carries them; a few
 * configurations (held or free vertical channel, given attitude or
 * self-alignment with a plan short enough to reach every phase).
 *
 * Contracts: every step returns (libFuzzer's -timeout catches a hang); what
 * the core rejects it flags (a count not finite or beyond 2^31: the
 * sample-rejected health bit; an encoder angle not finite or beyond 2 pi:
 * the encoder-invalid bit; a refused state: the state-invalid bit and the
 * code); the state is never NaN, whatever the input (a step that would
 * make it so is not committed).
 */
#include "fuzz_support.h"

#include "rins/rins_ins.h"
#include "rins/rins_nav.h"
#include "solution_check.h"

static rins_ins_t ins_storage;

static double count_of(fuzz_reader_t *r, int as_int32)
{
    if (as_int32) {
        return (double)(int32_t)fuzz_u32(r);
    }
    return fuzz_double(r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader_t r = fuzz_reader(data, size);
    rins_ins_config_t cfg;
    rins_ins_t *ins = &ins_storage;
    const uint8_t setup = fuzz_u8(&r);
    int steps = 0;
    rins_ins_config_default(&cfg);
    if ((setup & 1u) != 0u) {
        cfg.nav.vertical_mode = RINS_VERTICAL_FREE;
    }
    if ((setup & 2u) != 0u) {
        /* self-alignment at 1 s steps: 10 s coarse, 20 s fine, then NAV */
        cfg.startup = RINS_STARTUP_SELF_ALIGN;
        cfg.nav.step_s = 1.0;
        cfg.alignment.coarse_time_s = 10.0;
        cfg.alignment.fine_time_s = 20.0;
        cfg.alignment.fine_min_time_s = 0.0;
        cfg.alignment.filter_period_s = 1.0;
        cfg.alignment.measurement_period_s = (setup & 8u) ? 1.0 : 2.0;
        cfg.alignment.after = (setup & 4u) ? RINS_AFTER_ALIGN_DAMPED : RINS_AFTER_ALIGN_FREE_INERTIAL;
        cfg.alignment.measurements = 1u + (uint32_t)((setup >> 4) % 3u);
    }
    if ((setup & 0x40u) != 0u) {
        /* coarse sensors: full-scale counts are far beyond any valid state */
        int i;
        for (i = 0; i < 3; ++i) {
            cfg.nav.gyro.lsb[i] = 1.0e-3;
            cfg.nav.accel.lsb[i] = 1.0e-2;
        }
    }
    FUZZ_CONTRACT(rins_ins_init(ins, &cfg) == RINS_OK);
    while (fuzz_left(&r) >= 4u && steps < 1024) {
        rins_imu_sample_t sample;
        rins_solution_t sol;
        const uint8_t how = fuzz_u8(&r);
        const uint8_t repeat = fuzz_u8(&r);
        int sample_bad = 0;
        int encoder_bad;
        int rc;
        int i;
        int k;
        for (i = 0; i < 3; ++i) {
            sample.gyro_counts[i] = count_of(&r, (how & 1u) != 0u);
        }
        for (i = 0; i < 3; ++i) {
            sample.accel_counts[i] = count_of(&r, (how & 2u) != 0u);
        }
        sample.encoder_angle_rad = ((how & 4u) != 0u) ? (double)fuzz_u32(&r) * (6.283185307179586 / 4294967296.0)
                                                      : fuzz_double(&r);
        for (i = 0; i < 3; ++i) {
            sample_bad |= !(fabs(sample.gyro_counts[i]) <= 2147483648.0) || !(fabs(sample.accel_counts[i]) <= 2147483648.0);
        }
        encoder_bad = !(fabs(sample.encoder_angle_rad) <= 6.283185307179586);
        /* the same sample for a while: long runs of any input */
        for (k = 0; k <= (int)(repeat % 64u); ++k) {
            rc = rins_ins_step(ins, &sample);
            ++steps;
            rins_ins_get_solution(ins, &sol);
            FUZZ_CONTRACT(solution_finite(&sol));
            FUZZ_CONTRACT(sample_bad == ((sol.health & RINS_HEALTH_IMU_SAMPLE_REJECTED) != 0u));
            FUZZ_CONTRACT(encoder_bad == ((sol.health & RINS_HEALTH_ENCODER_INVALID) != 0u));
            FUZZ_CONTRACT((rc == RINS_ERR_STATE_INVALID) == ((sol.health & RINS_HEALTH_STATE_INVALID) != 0u) ||
                          rc != RINS_ERR_STATE_INVALID);
            if (rc == RINS_ERR_STATE_INVALID) {
                FUZZ_CONTRACT((sol.health & RINS_HEALTH_STATE_INVALID) != 0u);
            } else if (rc == RINS_OK) {
                FUZZ_CONTRACT(!sample_bad && !encoder_bad);
            }
        }
    }
    {
        rins_ins_status_t status;
        rins_ins_get_status(ins, &status);
        FUZZ_CONTRACT(status.phase <= (uint32_t)RINS_PHASE_NAV);
    }
    return 0;
}

/*
 * test_reliability.c — regression tests of the reliability campaign
 * (issue 9): each finding, with the behaviour now defined.
 *   - telemetry rates: a tiny positive rate is refused (no float -> uint32
 *     overflow in the period), config and PARAM_SET alike;
 *   - time_boot_ms: wraps modulo 2^32 ms by a defined rule, also when a
 *     peer's skips push the clock past 49.7 days; one skip adds at most
 *     FW_MAX_GAP_TIME_S;
 *   - the configuration file: lines of any length, a long comment's tail is
 *     never a key, directories / devices / NUL bytes refused;
 *   - a NaN or diverged navigation state is detected, flagged, not
 *     committed, and the firmware recovers;
 *   - the link counters go out in FW_LINK_STATUS.
 */
#define _POSIX_C_SOURCE 200809L

#include "test_support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config_file.h"
#include "fd_frame.h"
#include "fw_app.h"
#include "rins/rins_nav.h"
#include "rins/rins_telemetry.h"
#include "rins_can_db.h"
#include "solution_check.h"

/* ------------------------------------------------------------ helpers */

static fw_app_t app_storage; /* large: off the stack */
static fw_outbox_t out_storage;

static fw_app_t *make_app(const fw_config_t *cfg)
{
    char error[256];
    memset(&out_storage, 0, sizeof out_storage);
    assert_int_equal(fw_app_init(&app_storage, cfg, error, sizeof error), 0);
    return &app_storage;
}

/* IMU_SAMPLE seq with accelerometer counts dv_1 (forward: north for the
 * default attitude, roughly) and dv_2 (up). */
static rins_can_frame_t imu_frame(uint32_t seq, int32_t dv_1, int32_t dv_2)
{
    struct rins_can_db_imu_sample_t m;
    rins_can_frame_t fr = fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, NULL, RINS_CAN_DB_IMU_SAMPLE_LENGTH);
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.dv_1 = dv_1;
    m.dv_2 = dv_2;
    assert_int_equal(rins_can_db_imu_sample_pack(fr.data, &m, sizeof fr.data), RINS_CAN_DB_IMU_SAMPLE_LENGTH);
    return fr;
}

static void clear(fw_outbox_t *out)
{
    out->n_frames = 0u;
    out->n_texts = 0u;
    out->n_telemetry = 0u;
}

/* One frame, and the work it leaves, as a platform does it: the frame, then
 * fw_app_poll while fw_app_pending (the next frame only once fw_app_ready). */
static void give_frame(fw_app_t *app, const rins_can_frame_t *fr, double now_s,
                       void (*inspect)(const fw_app_t *, const fw_outbox_t *, void *), void *context)
{
    assert_true(fw_app_ready(app));
    (void)fw_app_on_frame(app, fr, now_s, &out_storage);
    for (;;) {
        fw_app_flush_ack(app, &out_storage);
        if (inspect != NULL) {
            inspect(app, &out_storage, context);
        }
        clear(&out_storage);
        if (!fw_app_pending(app) && fw_app_ready(app)) {
            break;
        }
        (void)fw_app_poll(app, now_s, &out_storage);
    }
}

/* TT_ENCODER seq at angle 0, then IMU_SAMPLE seq, at wall time now_s, and
 * the app's work left over as a platform does it (fw_app_poll while
 * fw_app_pending, at most FW_APP_MAX_STEPS_PER_CALL steps a call), each
 * outbox shown to `inspect` and cleared in between. */
static void give_sample(fw_app_t *app, uint32_t seq, int32_t dv_1, int32_t dv_2, double now_s,
                        void (*inspect)(const fw_app_t *, const fw_outbox_t *, void *), void *context)
{
    struct rins_can_db_tt_encoder_t e;
    rins_can_frame_t fr = fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, NULL, RINS_CAN_DB_TT_ENCODER_LENGTH);
    memset(&e, 0, sizeof e);
    e.seq = seq;
    assert_int_equal(rins_can_db_tt_encoder_pack(fr.data, &e, sizeof fr.data), RINS_CAN_DB_TT_ENCODER_LENGTH);
    give_frame(app, &fr, now_s, inspect, context);
    fr = imu_frame(seq, dv_1, dv_2);
    give_frame(app, &fr, now_s, inspect, context);
}

static int texts_containing(const fw_outbox_t *out, const char *what)
{
    size_t i;
    int n = 0;
    for (i = 0; i < out->n_texts; ++i) {
        n += strstr(out->texts[i].text, what) != NULL;
    }
    return n;
}

/* A file in the temporary directory with these bytes; its path in path[]. */
static void temp_file(char path[64], const char *bytes, size_t n)
{
    int fd;
    (void)snprintf(path, 64, "/tmp/rins-test-config-XXXXXX");
    fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, bytes, n), (ssize_t)n);
    assert_int_equal(close(fd), 0);
}

/* ---------------------------------------------------- telemetry rates */

static void test_a_tiny_telemetry_rate_is_refused_in_the_configuration(void **state)
{
    fw_config_t cfg;
    char error[256];
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_set(&cfg, "telemetry.attitude_hz", "1e-300", error, sizeof error), -1);
    assert_non_null(strstr(error, "telemetry.attitude_hz"));
    assert_non_null(strstr(error, "0.001"));
    assert_true(cfg.telemetry.attitude_hz == 10.0);
    /* the edges: 0 is off, the smallest rate is allowed */
    assert_int_equal(fw_config_set(&cfg, "telemetry.attitude_hz", "0", error, sizeof error), 0);
    assert_int_equal(fw_config_set(&cfg, "telemetry.attitude_hz", "0.001", error, sizeof error), 0);
    assert_int_equal(fw_config_set(&cfg, "telemetry.attitude_hz", "0.000999", error, sizeof error), -1);
}

static void count_attitude_items(const fw_app_t *app, const fw_outbox_t *out, void *context)
{
    size_t i;
    (void)app;
    for (i = 0; i < out->n_telemetry; ++i) {
        if ((out->telemetry[i].kinds & FW_TEL_ATTITUDE) != 0u) {
            ++*(uint32_t *)context;
        }
    }
}

static void test_a_tiny_telemetry_rate_is_refused_by_param_set_and_telemetry_goes_on(void **state)
{
    fw_config_t cfg;
    fw_app_t *app;
    int index;
    float value = 0.0f;
    char name[FW_PARAM_NAME_LEN + 1];
    uint32_t k;
    uint32_t items = 0u;
    (void)state;
    fw_config_default(&cfg);
    app = make_app(&cfg);
    index = fw_app_param_find("TEL_ATT_HZ");
    assert_true(index >= 0);
    assert_int_equal(fw_app_param_set(app, (uint16_t)index, 1e-30f), -1);
    assert_int_equal(fw_app_param_get(app, (uint16_t)index, name, &value), 0);
    assert_true(value == 10.0f); /* unchanged, and reads back so */
    assert_int_equal(fw_app_param_set(app, (uint16_t)index, 0.0009f), -1);
    /* 10 Hz at 100 Hz: one attitude item every 10 samples, still */
    for (k = 1u; k <= 100u; ++k) {
        give_sample(app, k, 0, 97930000, 0.01 * (double)k, count_attitude_items, &items);
    }
    assert_int_equal(items, 10u);
}

/* ------------------------------------------------------- time_boot_ms */

static void test_time_boot_ms_wraps_modulo_2_to_the_32(void **state)
{
    (void)state;
    assert_int_equal(rins_telemetry_time_boot_ms(0.0), 0u);
    assert_int_equal(rins_telemetry_time_boot_ms(1.2344), 1234u);
    assert_int_equal(rins_telemetry_time_boot_ms(4294967.295), 4294967295u);
    assert_int_equal(rins_telemetry_time_boot_ms(4294967.296), 0u); /* 2^32 ms */
    assert_int_equal(rins_telemetry_time_boot_ms(4294967.297), 1u);
    /* 50 days: 4 320 000 000 ms - 2^32 */
    assert_int_equal(rins_telemetry_time_boot_ms(50.0 * 86400.0), 25032704u);
    /* 2^40 ms: a multiple of 2^32 */
    assert_int_equal(rins_telemetry_time_boot_ms(1099511627.776), 0u);
    assert_int_equal(rins_telemetry_time_boot_ms(-1.0), 0u);
    assert_int_equal(rins_telemetry_time_boot_ms((double)NAN), 0u);
    assert_int_equal(rins_telemetry_time_boot_ms((double)INFINITY), 0u);
    assert_true(rins_telemetry_time_boot_ms(1.0e300) < 4294967296.0); /* defined, whatever it is */
}

static void check_time_boot_ms(const fw_app_t *app, const fw_outbox_t *out, void *context)
{
    size_t i;
    for (i = 0; i < out->n_telemetry; ++i) {
        /* steps of 1 s: time_boot_ms = steps * 1000 mod 2^32 (an item only for a
         * received sample, the last step of the call that made it) */
        const uint64_t ms = (uint64_t)app->counters.steps * 1000u;
        assert_int_equal(out->telemetry[i].telemetry.time_boot_ms, (uint32_t)(ms % 4294967296u));
        if (ms >= 4294967296u) {
            ++*(uint32_t *)context;
        }
    }
}

/* A peer that skips 3600 sequence numbers at a time with 1 s steps takes
 * the simulated clock past 49.7 days in a second of wall time; telemetry
 * time then wraps by the rule (the sanitizer build aborts on the old
 * out-of-range conversion). */
static void test_skipping_peer_takes_time_boot_ms_past_the_wrap(void **state)
{
    fw_config_t cfg;
    fw_app_t *app;
    char error[256];
    uint32_t seq = 1u;
    uint32_t wrapped = 0u;
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_set(&cfg, "step_s", "1", error, sizeof error), 0);
    assert_int_equal(fw_config_set(&cfg, "link.max_gap_steps", "3600", error, sizeof error), 0);
    assert_int_equal(fw_config_set(&cfg, "telemetry.imu_hz", "0", error, sizeof error), 0);
    app = make_app(&cfg);
    while (app->counters.steps < 4400000u) {
        give_sample(app, seq, 0, 0, 0.0, check_time_boot_ms, &wrapped);
        seq += 3601u; /* 3600 missing: filled */
    }
    assert_true(wrapped > 0u);
}

static void test_one_skip_adds_at_most_an_hour(void **state)
{
    fw_config_t cfg;
    fw_app_t app;
    char error[256];
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_set(&cfg, "step_s", "1", error, sizeof error), 0);
    assert_int_equal(fw_config_set(&cfg, "link.max_gap_steps", "3601", error, sizeof error), 0);
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_non_null(strstr(error, "link.max_gap_steps"));
    assert_non_null(strstr(error, "3600 s"));
}

/* ------------------------------------------------- configuration file */

static void test_a_long_comment_line_is_one_comment(void **state)
{
    /* "#" and 1022 x: the old reader's 1023-byte piece ended there, and the
     * rest of the line was taken as a line of its own. */
    char text[1200];
    char path[64];
    char error[512];
    fw_config_t cfg;
    size_t n;
    (void)state;
    text[0] = '#';
    memset(text + 1, 'x', 1022u);
    n = 1023u;
    n += (size_t)snprintf(text + n, sizeof text - n, "rotation.scheme = bogus\nbogus_key = 1\n");
    temp_file(path, text, n);
    fw_config_default(&cfg);
    assert_int_equal(fw_config_load_file(&cfg, path, error, sizeof error), -1);
    (void)unlink(path);
    /* the error is the real line 2, not the comment's tail */
    assert_non_null(strstr(error, ":2: bogus_key: unknown key"));
    assert_true(cfg.rotation.scheme == RINS_ROTATION_CONTINUOUS);
}

static void test_a_long_assignment_is_refused_and_a_last_line_without_newline_is_read(void **state)
{
    char text[1600];
    char path[64];
    char error[512];
    fw_config_t cfg;
    size_t n;
    (void)state;
    n = (size_t)snprintf(text, sizeof text, "rotation.dwell_s = 12.5\nrotation.positions_rad = 0");
    while (n < 1300u) {
        text[n++] = ' ';
    }
    n += (size_t)snprintf(text + n, sizeof text - n, ", 1\n");
    temp_file(path, text, n);
    fw_config_default(&cfg);
    assert_int_equal(fw_config_load_file(&cfg, path, error, sizeof error), -1);
    (void)unlink(path);
    assert_non_null(strstr(error, ":2: line longer than 1023 bytes"));

    n = (size_t)snprintf(text, sizeof text, "# no newline at the end\nrotation.dwell_s = 7");
    temp_file(path, text, n);
    fw_config_default(&cfg);
    assert_int_equal(fw_config_load_file(&cfg, path, error, sizeof error), 0);
    (void)unlink(path);
    assert_true(cfg.rotation.dwell_s == 7.0);
}

static void test_a_directory_a_device_and_a_nul_byte_are_refused(void **state)
{
    char path[64];
    char error[512];
    fw_config_t cfg;
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_load_file(&cfg, "/tmp", error, sizeof error), -1);
    assert_non_null(strstr(error, "/tmp: not a regular file"));
    assert_int_equal(fw_config_load_file(&cfg, "/dev/zero", error, sizeof error), -1);
    assert_non_null(strstr(error, "not a regular file"));
    temp_file(path, "step_s = 0.01\n\0step_s = 0.02\n", 29u);
    assert_int_equal(fw_config_load_file(&cfg, path, error, sizeof error), -1);
    (void)unlink(path);
    assert_non_null(strstr(error, ":2: a NUL byte"));
}

/* ---------------------------------------------------- navigation state */

/* An accelerometer of 1 m/s per count: a full-scale count is 2^31 m/s in
 * one step, far beyond any valid state. */
static void runaway_config(rins_nav_config_t *cfg)
{
    rins_nav_config_default(cfg);
    cfg->accel.lsb[0] = 1.0;
    cfg->accel.lsb[1] = 1.0;
    cfg->accel.lsb[2] = 1.0;
}

static void test_a_diverging_step_is_flagged_and_not_committed(void **state)
{
    static rins_nav_t nav;
    rins_nav_config_t cfg;
    rins_imu_sample_t sample;
    rins_solution_t before;
    rins_solution_t after;
    int k;
    (void)state;
    runaway_config(&cfg);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    memset(&sample, 0, sizeof sample);
    sample.accel_counts[1] = 9.8 * cfg.step_s; /* about 0: a resting IMU's 0.098 m/s rounds to 0 counts */
    sample.encoder_angle_rad = 0.0;
    assert_int_equal(rins_nav_step(&nav, &sample), RINS_OK);
    rins_nav_get_solution(&nav, &before);
    sample.accel_counts[0] = 2147483647.0; /* 2^31 m/s east in 10 ms */
    for (k = 0; k < 100; ++k) {
        assert_int_equal(rins_nav_step(&nav, &sample), RINS_ERR_STATE_INVALID);
        rins_nav_get_solution(&nav, &after);
        assert_true((after.health & RINS_HEALTH_STATE_INVALID) != 0u);
        /* the last valid state, bit for bit */
        assert_true(after.latitude_rad == before.latitude_rad && after.longitude_rad == before.longitude_rad);
        assert_true(after.velocity_enu_mps[0] == before.velocity_enu_mps[0]);
        assert_true(after.q_s_n[0] == before.q_s_n[0] && after.q_s_n[3] == before.q_s_n[3]);
        assert_true(after.steps == before.steps + (uint64_t)k + 1u); /* the clock runs on */
    }
    assert_int_equal(nav.states_rejected, 100u);
    sample.accel_counts[0] = 0.0;
    assert_int_equal(rins_nav_step(&nav, &sample), RINS_OK);
    rins_nav_get_solution(&nav, &after);
    assert_true((after.health & RINS_HEALTH_STATE_INVALID) == 0u);
    assert_true(solution_finite(&after));
}

static void test_finite_input_never_leaves_a_nan_state(void **state)
{
    static rins_nav_t nav;
    rins_nav_config_t cfg;
    rins_imu_sample_t sample;
    rins_solution_t sol;
    int k;
    int i;
    (void)state;
    runaway_config(&cfg);
    cfg.gyro.lsb[0] = 1.0;
    cfg.gyro.lsb[1] = 1.0;
    cfg.gyro.lsb[2] = 1.0;
    cfg.vertical_mode = RINS_VERTICAL_FREE;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    for (k = 0; k < 2000; ++k) {
        /* full-scale counts of alternating sign: every kind of growth */
        for (i = 0; i < 3; ++i) {
            sample.gyro_counts[i] = ((k + i) % 3 == 0) ? 2147483647.0 : -2147483648.0;
            sample.accel_counts[i] = ((k * 7 + i) % 5 < 2) ? 2147483647.0 : (double)(k % 1000) * 1.0e4;
        }
        sample.encoder_angle_rad = 6.283185307179586 * (double)(k % 97) / 97.0;
        (void)rins_nav_step(&nav, &sample);
        rins_nav_get_solution(&nav, &sol);
        assert_true(solution_finite(&sol));
    }
    assert_true(nav.states_rejected > 0u);
}

static void test_nan_corrections_and_states_are_refused(void **state)
{
    static rins_nav_t nav;
    rins_nav_config_t cfg;
    rins_solution_t before;
    rins_solution_t after;
    const rins_vec3_t zero = rins_vec3(0.0, 0.0, 0.0);
    (void)state;
    rins_nav_config_default(&cfg);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    rins_nav_get_solution(&nav, &before);
    assert_int_equal(rins_nav_correct(&nav, rins_vec3((double)NAN, 0.0, 0.0), zero, zero), RINS_ERR_STATE_INVALID);
    assert_int_equal(rins_nav_correct(&nav, zero, rins_vec3(0.0, 1.0e9, 0.0), zero), RINS_ERR_STATE_INVALID);
    assert_int_equal(rins_nav_set_state(&nav, rins_quat((double)NAN, 0.0, 0.0, 0.0), zero, 0.5, 1.0, 0.0),
                     RINS_ERR_STATE_INVALID);
    assert_int_equal(rins_nav_set_state(&nav, rins_quat(0.0, 0.0, 0.0, 0.0), zero, 0.5, 1.0, 0.0),
                     RINS_ERR_STATE_INVALID);
    rins_nav_get_solution(&nav, &after);
    assert_true(after.q_s_n[0] == before.q_s_n[0] && after.velocity_enu_mps[1] == before.velocity_enu_mps[1]);
    assert_true(solution_finite(&after));
    /* a small correction still applies */
    assert_int_equal(rins_nav_correct(&nav, zero, rins_vec3(0.0, 0.5, 0.0), zero), RINS_OK);
    rins_nav_get_solution(&nav, &after);
    assert_near(after.velocity_enu_mps[1], before.velocity_enu_mps[1] - 0.5, 1e-15);
}

typedef struct {
    int announced;
    int reinit_texts;
    uint16_t ack_health;
    uint16_t ack_faults;
} invalid_seen_t;

static void watch_invalid_state(const fw_app_t *app, const fw_outbox_t *out, void *context)
{
    invalid_seen_t *seen = context;
    size_t i;
    (void)app;
    for (i = 0; i < out->n_frames; ++i) {
        if (out->frames[i].id == RINS_CAN_DB_FW_ACK_FRAME_ID) {
            struct rins_can_db_fw_ack_t a;
            assert_int_equal(rins_can_db_fw_ack_unpack(&a, out->frames[i].data, out->frames[i].len), 0);
            seen->ack_health = (uint16_t)(seen->ack_health | a.health);
            seen->ack_faults = (uint16_t)(seen->ack_faults | a.faults);
        }
    }
    seen->announced += texts_containing(out, "navigation state invalid");
    seen->reinit_texts += texts_containing(out, "re-initialised from the configuration");
}

static void test_the_firmware_flags_and_recovers_from_an_invalid_state(void **state)
{
    fw_config_t cfg;
    fw_app_t *app;
    char error[256];
    uint32_t k;
    invalid_seen_t seen = {0, 0, 0u, 0u};
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_set(&cfg, "accel.lsb", "1", error, sizeof error), 0);
    app = make_app(&cfg);
    for (k = 1u; k <= 150u; ++k) {
        give_sample(app, k, 2147483647, 97930000, 0.01 * (double)k, watch_invalid_state, &seen); /* 2^31 m/s forward */
    }
    assert_int_equal(seen.announced, 1);                 /* once */
    assert_int_equal(seen.reinit_texts, 1);
    assert_true((seen.ack_faults & FW_FAULT_NAV_INVALID) != 0u);
    assert_true((seen.ack_health & RINS_HEALTH_STATE_INVALID) != 0u); /* the navigation's bits, 0..7 */
    assert_int_equal(app->counters.nav_invalid, 150u); /* every step refused */
    assert_int_equal(app->counters.nav_reinits, 1u);   /* after 100 of them (1 s) */
    assert_int_equal(app->counters.steps, 150u);
    {
        rins_solution_t sol;
        rins_ins_get_solution(&app->ins, &sol);
        assert_true(solution_finite(&sol));
        assert_near(sol.latitude_rad, cfg.nav.latitude_rad, 1e-9); /* re-initialised there */
    }
}

/* ------------------------------------------------------- link counters */

static void fake_link(void *context, fw_link_stats_t *stats)
{
    const uint64_t *base = context;
    stats->rx_malformed = fw_app_saturate_u32(base[0]);
    stats->rx_foreign = fw_app_saturate_u32(base[1]);
    stats->rx_seq_gaps = fw_app_saturate_u32(base[2]);
    stats->tx_errors = fw_app_saturate_u32(base[3]);
    stats->tx_retries = fw_app_saturate_u32(base[4]);
}

static const rins_can_frame_t *find_frame(const fw_outbox_t *out, uint32_t id)
{
    size_t i;
    for (i = 0; i < out->n_frames; ++i) {
        if (out->frames[i].id == id) {
            return &out->frames[i];
        }
    }
    return NULL;
}

static void test_link_counters_go_out_with_fw_status(void **state)
{
    fw_config_t cfg;
    fw_app_t *app;
    uint64_t counters[5] = {2000u, 3u, 4u, 5u, 6u};
    const rins_can_frame_t *fr;
    struct rins_can_db_fw_link_status_t m;
    (void)state;
    fw_config_default(&cfg);
    app = make_app(&cfg);
    /* no source: zeros */
    fw_app_status_frames(app, &out_storage);
    fr = find_frame(&out_storage, RINS_CAN_DB_FW_LINK_STATUS_FRAME_ID);
    assert_non_null(fr);
    assert_int_equal(fr->len, 20u);
    assert_int_equal(rins_can_db_fw_link_status_unpack(&m, fr->data, fr->len), 0);
    assert_int_equal(m.rx_malformed, 0u);
    clear(&out_storage);
    fw_app_set_link_stats_source(app, fake_link, counters);
    fw_app_status_frames(app, &out_storage);
    fr = find_frame(&out_storage, RINS_CAN_DB_FW_LINK_STATUS_FRAME_ID);
    assert_non_null(fr);
    assert_int_equal(rins_can_db_fw_link_status_unpack(&m, fr->data, fr->len), 0);
    assert_int_equal(m.rx_malformed, 2000u);
    assert_int_equal(m.rx_foreign, 3u);
    assert_int_equal(m.rx_seq_gaps, 4u);
    assert_int_equal(m.tx_errors, 5u);
    assert_int_equal(m.tx_retries, 6u);
    clear(&out_storage);
    counters[0] = (uint64_t)1u << 40; /* saturates */
    fw_app_status_frames(app, &out_storage);
    fr = find_frame(&out_storage, RINS_CAN_DB_FW_LINK_STATUS_FRAME_ID);
    assert_int_equal(rins_can_db_fw_link_status_unpack(&m, fr->data, fr->len), 0);
    assert_int_equal(m.rx_malformed, 4294967295u);
    /* our own message coming back on a loopback bus is not a fault */
    clear(&out_storage);
    (void)fw_app_on_frame(app, fr, 0.0, &out_storage);
    assert_int_equal(fw_app_faults(app), 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_tiny_telemetry_rate_is_refused_in_the_configuration),
        cmocka_unit_test(test_a_tiny_telemetry_rate_is_refused_by_param_set_and_telemetry_goes_on),
        cmocka_unit_test(test_time_boot_ms_wraps_modulo_2_to_the_32),
        cmocka_unit_test(test_skipping_peer_takes_time_boot_ms_past_the_wrap),
        cmocka_unit_test(test_one_skip_adds_at_most_an_hour),
        cmocka_unit_test(test_a_long_comment_line_is_one_comment),
        cmocka_unit_test(test_a_long_assignment_is_refused_and_a_last_line_without_newline_is_read),
        cmocka_unit_test(test_a_directory_a_device_and_a_nul_byte_are_refused),
        cmocka_unit_test(test_a_diverging_step_is_flagged_and_not_committed),
        cmocka_unit_test(test_finite_input_never_leaves_a_nan_state),
        cmocka_unit_test(test_nan_corrections_and_states_are_refused),
        cmocka_unit_test(test_the_firmware_flags_and_recovers_from_an_invalid_state),
        cmocka_unit_test(test_link_counters_go_out_with_fw_status),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

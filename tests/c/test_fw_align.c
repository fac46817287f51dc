/*
 * test_fw_align.c — the INS inside the application: the start-up and
 * calibration configuration keys and their errors (the core's field names
 * and ranges), a self-alignment of a level IMU at rest facing north fed as
 * CAN frames (it finds north and level, not the configured attitude; the
 * STATUSTEXT, HEARTBEAT state and telemetry follow its phases), the
 * alignment parameters, and ESTIMATOR_STATUS / NAMED_VALUE_FLOAT as bytes.
 */
#include "test_support.h"

#include <stdio.h>
#include <string.h>

#include "fd_frame.h"
#include "fw_app.h"
#include "fw_internal.h"
#include "fw_mavlink.h"
#include "rins_can_db.h"

#define STEP 0.01
#define LATITUDE (30.0 * TEST_DEG)
#define EARTH_RATE 7.292115e-5 /* WGS-84, rad/s */
#define GYRO_LSB 1e-10         /* the defaults' rad and m/s per count */
#define ACCEL_LSB 1e-9

typedef struct {
    fw_app_t app;
    fw_outbox_t out;
    double gyro_sum[3]; /* increments so far in counts: each step's counts are the whole part's change */
    double accel_sum[3];
    uint32_t texts_seen;
    char texts[64][FW_TEXT_LEN + 1];
} fixture_t;

static fixture_t fixture; /* the app is large: off the test's stack */

static void config_set(fw_config_t *cfg, const char *key, const char *value)
{
    char error[256];
    if (fw_config_set(cfg, key, value, error, sizeof error) != 0) {
        fail_msg("%s = %s: %s", key, value, error);
    }
}

/* A short self-alignment of the default (orthogonal) IMU, the table still. */
static fixture_t *start(double coarse_s, double fine_s)
{
    fixture_t *f = &fixture;
    fw_config_t cfg;
    char error[256];
    char value[32];
    memset(f, 0, sizeof *f);
    fw_config_default(&cfg);
    config_set(&cfg, "startup", "self-align");
    config_set(&cfg, "rotation.scheme", "none");
    (void)snprintf(value, sizeof value, "%.17g", coarse_s);
    config_set(&cfg, "alignment.coarse_time_s", value);
    (void)snprintf(value, sizeof value, "%.17g", fine_s);
    config_set(&cfg, "alignment.fine_time_s", value);
    config_set(&cfg, "alignment.fine_min_time_s", "0");
    if (fw_app_init(&f->app, &cfg, error, sizeof error) != 0) {
        fail_msg("%s", error);
    }
    f->app.counters.frames_sent = 1u; /* what a platform counts once its TT_COMMAND(0) is out: past BOOT */
    return f;
}

/* The sensors of a level IMU at rest facing north: s = (east, north, up);
 * default axes 1 forward (north), 2 up, 3 left (west). */
static void step_at_rest(fixture_t *f, uint32_t seq)
{
    const double g = 9.7932; /* about the gravity at 30 deg; the alignment does not need it exactly */
    const double rate[3] = {EARTH_RATE * cos(LATITUDE), EARTH_RATE * sin(LATITUDE), 0.0};
    const double force[3] = {0.0, g, 0.0};
    struct rins_can_db_imu_sample_t m;
    struct rins_can_db_tt_encoder_t e;
    uint8_t data[RINS_CAN_DB_IMU_SAMPLE_LENGTH];
    rins_can_frame_t fr;
    int32_t gyro[3];
    int32_t accel[3];
    size_t i;
    int k;
    for (k = 0; k < 3; ++k) {
        const double g0 = floor(f->gyro_sum[k]);
        const double a0 = floor(f->accel_sum[k]);
        f->gyro_sum[k] += rate[k] * STEP / GYRO_LSB;
        f->accel_sum[k] += force[k] * STEP / ACCEL_LSB;
        gyro[k] = (int32_t)(floor(f->gyro_sum[k]) - g0);
        accel[k] = (int32_t)(floor(f->accel_sum[k]) - a0);
    }
    memset(&e, 0, sizeof e);
    e.seq = seq;
    fr = fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, NULL, RINS_CAN_DB_TT_ENCODER_LENGTH);
    assert_true(rins_can_db_tt_encoder_pack(fr.data, &e, sizeof fr.data) > 0);
    (void)fw_app_on_frame(&f->app, &fr, 0.0, &f->out);
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.dtheta_1 = gyro[0];
    m.dtheta_2 = gyro[1];
    m.dtheta_3 = gyro[2];
    m.dv_1 = accel[0];
    m.dv_2 = accel[1];
    m.dv_3 = accel[2];
    assert_int_equal(rins_can_db_imu_sample_pack(data, &m, sizeof data), (int)sizeof data);
    fr = fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, data, (uint8_t)sizeof data);
    (void)fw_app_on_frame(&f->app, &fr, 0.0, &f->out);
    for (i = 0; i < f->out.n_texts && f->texts_seen < 64u; ++i) {
        (void)snprintf(f->texts[f->texts_seen++], FW_TEXT_LEN + 1, "%s", f->out.texts[i].text);
    }
    f->out.n_texts = 0u;
    f->out.n_frames = 0u;
    f->out.n_telemetry = 0u;
}

static int seen(const fixture_t *f, const char *what)
{
    uint32_t i;
    int n = 0;
    for (i = 0; i < f->texts_seen; ++i) {
        n += strstr(f->texts[i], what) != NULL;
    }
    return n;
}

static void run_to(fixture_t *f, uint32_t *seq, double time_s)
{
    while ((double)*seq * STEP < time_s - 0.5 * STEP) {
        step_at_rest(f, ++*seq);
    }
}

/* ------------------------------------------------------ configuration */

static void test_startup_and_plan_keys_reach_the_core(void **state)
{
    fw_config_t cfg;
    rins_ins_config_t ins;
    char error[256];
    (void)state;
    fw_config_default(&cfg);
    /* the defaults are the core's own */
    rins_ins_config_default(&ins);
    assert_int_equal(cfg.startup, RINS_STARTUP_GIVEN_ATTITUDE);
    assert_true(cfg.alignment.coarse_time_s == ins.alignment.coarse_time_s &&
                cfg.alignment.fine_time_s == ins.alignment.fine_time_s &&
                cfg.alignment.gyro.random_walk[0] == ins.alignment.gyro.random_walk[0] &&
                cfg.alignment.correlation_time_s == ins.alignment.correlation_time_s);
    config_set(&cfg, "startup", "self-align");
    config_set(&cfg, "alignment.coarse_time_s", "180");
    config_set(&cfg, "alignment.fine_time_s", "900");
    config_set(&cfg, "alignment.fine_min_time_s", "120");
    config_set(&cfg, "alignment.heading_sigma_threshold_rad", "1e-5");
    config_set(&cfg, "alignment.tilt_sigma_threshold_rad", "2e-6");
    config_set(&cfg, "alignment.after", "damped");
    config_set(&cfg, "alignment.filter_period_s", "0.5");
    config_set(&cfg, "alignment.measurement_period_s", "2");
    config_set(&cfg, "alignment.measurements", "both");
    config_set(&cfg, "alignment.velocity_sigma_mps", "0.25");
    config_set(&cfg, "alignment.displacement_sigma_m", "3");
    config_set(&cfg, "alignment.initial_tilt_sigma_rad", "0.01");
    config_set(&cfg, "alignment.initial_heading_sigma_rad", "0.1");
    config_set(&cfg, "alignment.gyro.random_walk_rad_sqrt_s", "1e-7, 2e-7, 3e-7");
    config_set(&cfg, "alignment.gyro.bias_sigma_rad_s", "5e-8");
    config_set(&cfg, "alignment.gyro.bias_instability_rad_s", "1e-9");
    config_set(&cfg, "alignment.accel.random_walk_m_s_sqrt_s", "1e-5");
    config_set(&cfg, "alignment.accel.bias_sigma_m_s2", "2e-5, 3e-5, 4e-5");
    config_set(&cfg, "alignment.accel.bias_instability_m_s2", "1e-6");
    config_set(&cfg, "alignment.correlation_time_s", "7200");
    fw_config_ins(&cfg, &ins);
    assert_int_equal(ins.startup, RINS_STARTUP_SELF_ALIGN);
    assert_true(ins.alignment.coarse_time_s == 180.0 && ins.alignment.fine_time_s == 900.0);
    assert_true(ins.alignment.fine_min_time_s == 120.0);
    assert_true(ins.alignment.heading_sigma_threshold_rad == 1e-5 && ins.alignment.tilt_sigma_threshold_rad == 2e-6);
    assert_int_equal(ins.alignment.after, RINS_AFTER_ALIGN_DAMPED);
    assert_true(ins.alignment.filter_period_s == 0.5 && ins.alignment.measurement_period_s == 2.0);
    assert_int_equal(ins.alignment.measurements, RINS_ALIGN_MEASURE_VELOCITY | RINS_ALIGN_MEASURE_DISPLACEMENT);
    assert_true(ins.alignment.velocity_sigma_mps == 0.25 && ins.alignment.displacement_sigma_m == 3.0);
    assert_true(ins.alignment.initial_tilt_sigma_rad == 0.01 && ins.alignment.initial_heading_sigma_rad == 0.1);
    assert_true(ins.alignment.gyro.random_walk[2] == 3e-7 && ins.alignment.gyro.bias_sigma[1] == 5e-8);
    assert_true(ins.alignment.gyro.bias_instability[0] == 1e-9 && ins.alignment.accel.random_walk[2] == 1e-5);
    assert_true(ins.alignment.accel.bias_sigma[2] == 4e-5 && ins.alignment.accel.bias_instability[1] == 1e-6);
    assert_true(ins.alignment.correlation_time_s == 7200.0);
    /* words that are not values, and keys that are not keys, name the key */
    assert_int_equal(fw_config_set(&cfg, "startup", "align", error, sizeof error), -1);
    assert_non_null(strstr(error, "startup: expected 'given'"));
    assert_int_equal(fw_config_set(&cfg, "alignment.after", "stop", error, sizeof error), -1);
    assert_non_null(strstr(error, "alignment.after: expected 'free'"));
    assert_int_equal(fw_config_set(&cfg, "alignment.measurements", "gps", error, sizeof error), -1);
    assert_int_equal(fw_config_set(&cfg, "alignment.coarse_time", "120", error, sizeof error), -1);
    assert_non_null(strstr(error, "alignment.coarse_time: unknown key"));
    assert_int_equal(fw_config_set(&cfg, "alignment.gyro.random_walk", "1e-7", error, sizeof error), -1);
    assert_int_equal(fw_config_set(&cfg, "gyro.form", "table", error, sizeof error), -1);
    assert_non_null(strstr(error, "gyro.form: expected 'angles'"));
    assert_int_equal(fw_config_set(&cfg, "accel.measurement_matrix", "1, 0, 0, 0, 1, 0, 0, 0", error, sizeof error),
                     -1);
}

/* Every range is the core's: the message names the key the file used. */
static void test_bad_plan_and_ill_conditioned_calibration_name_the_field(void **state)
{
    static fw_app_t app;
    fw_config_t cfg;
    char error[256];
    (void)state;
    fw_config_default(&cfg);
    config_set(&cfg, "startup", "self-align");
    config_set(&cfg, "alignment.coarse_time_s", "5");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_string_equal(error, "alignment.coarse_time_s: out of range; allowed: [10, 3600] s");
    config_set(&cfg, "alignment.coarse_time_s", "120");
    config_set(&cfg, "alignment.accel.bias_sigma_m_s2", "1e-5, 0, 1e-5");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_string_equal(error, "alignment.accel.bias_sigma_m_s2[1]: out of range; allowed: (0, 100] m/s^2 per axis");
    config_set(&cfg, "alignment.accel.bias_sigma_m_s2", "1e-5");
    /* GIVEN does not look at the plan (today's behaviour) */
    config_set(&cfg, "alignment.coarse_time_s", "5");
    config_set(&cfg, "startup", "given");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), 0);
    /* a measurement matrix with singular values 1, 1, 1/1000: kappa_2 = 1000 */
    config_set(&cfg, "gyro.form", "matrix");
    config_set(&cfg, "gyro.measurement_matrix", "0, 1, 0,  0, 0, 0.001,  -1, 0, 0");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_non_null(strstr(error, "gyro.measurement_matrix: ill-conditioned, condition number 1000;"));
    assert_non_null(strstr(error, "kappa_2 <= 100"));
    /* the same with a well-conditioned third row is accepted, and it is what compensates */
    config_set(&cfg, "gyro.measurement_matrix", "0, 1, 0,  0, 0, 1,  -1, 0, 0");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), 0);
    config_set(&cfg, "accel.form", "matrix");
    config_set(&cfg, "accel.measurement_matrix", "0, 1, 0,  0, 0, 1,  -1, 0, 11");
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_string_equal(error, "accel.measurement_matrix[2]: out of range; allowed: finite entries in [-10.0, 10.0], "
                               "row = sensor axis, column = s axis");
}

/* -------------------------------------------------------- the alignment */

static void test_self_alignment_finds_north_and_level_and_reports_each_phase(void **state)
{
    fixture_t *f = start(20.0, 40.0);
    uint32_t seq = 0u;
    rins_solution_t sol;
    rins_ins_status_t st;
    fw_alignment_telemetry_t t;
    (void)state;
    /* configured 5 deg roll and yaw are not used: only the position */
    assert_int_equal(fw_app_system_status(&f->app, 1), FW_STATE_STANDBY); /* no sample yet: not aligning */
    run_to(f, &seq, 10.0);
    assert_int_equal(fw_app_system_status(&f->app, 1), FW_STATE_CALIBRATING);
    assert_int_equal(fw_app_system_status(&f->app, 0), FW_STATE_CRITICAL);
    assert_int_equal(seen(f, "align COARSE 20 s, then FINE <= 40 s"), 1);
    fw_app_alignment_telemetry(&f->app, &f->out, &t);
    assert_int_equal(t.self_align, 1u);
    assert_int_equal(t.phase, RINS_PHASE_COARSE);
    assert_int_equal(t.estimator_flags, FW_ESTIMATOR_CONST_POS_MODE); /* no attitude yet */
    assert_true(isnan(t.heading_sigma_deg) && isnan(t.pos_horiz_accuracy_m));
    run_to(f, &seq, 30.0);
    assert_int_equal(seen(f, "align FINE at 20.0 s: hdg sigma 7200 arcsec"), 1); /* the 2 deg prior */
    fw_app_alignment_telemetry(&f->app, &f->out, &t);
    assert_int_equal(t.estimator_flags, FW_ESTIMATOR_CONST_POS_MODE);
    assert_true(t.heading_sigma_deg < 2.0f && t.vel_ratio >= 0.0f && t.vel_ratio < 1.0f);
    assert_true(t.pos_horiz_accuracy_m > 0.0f);
    run_to(f, &seq, 61.0);
    assert_int_equal(fw_app_system_status(&f->app, 1), FW_STATE_ACTIVE);
    rins_ins_get_status(&f->app.ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_near(st.time_to_nav_s, 60.0, 1e-9);
    {
        char expected[FW_TEXT_LEN + 1];
        (void)snprintf(expected, sizeof expected, "align NAV at 60.0 s: hdg sigma %.4g arcsec",
                       st.heading_sigma_rad / TEST_DEG * 3600.0);
        assert_int_equal(seen(f, expected), 1);
    }
    assert_int_equal(seen(f, "align tilt sigma"), 1);
    assert_int_equal(seen(f, "fine time"), 1);
    fw_app_alignment_telemetry(&f->app, &f->out, &t);
    assert_int_equal(t.estimator_flags, FW_ESTIMATOR_ATTITUDE | FW_ESTIMATOR_VELOCITY_HORIZ |
                                            FW_ESTIMATOR_POS_HORIZ_REL | FW_ESTIMATOR_POS_HORIZ_ABS);
    assert_true(t.vel_ratio == 0.0f && isnan(t.pos_horiz_accuracy_m)); /* free inertial: nothing measured */
    /* north and level, whatever the configuration said (roll 5, yaw 5 deg) */
    rins_ins_get_solution(&f->app.ins, &sol);
    assert_at_most(fabs(sol.roll_rad), 1.0 / 3600.0 * TEST_DEG);
    assert_at_most(fabs(sol.pitch_rad), 1.0 / 3600.0 * TEST_DEG);
    assert_at_most(fabs(sol.yaw_rad), 10.0 / 3600.0 * TEST_DEG); /* perfect sensors: far inside the sigma */
    assert_int_equal(seen(f, "align"), 4); /* COARSE, FINE, NAV + tilt: nothing twice */
}

static void test_given_attitude_sends_no_alignment_texts(void **state)
{
    fixture_t *f = &fixture;
    fw_config_t cfg;
    char error[256];
    fw_alignment_telemetry_t t;
    uint32_t seq = 0u;
    (void)state;
    memset(f, 0, sizeof *f);
    fw_config_default(&cfg);
    assert_int_equal(fw_app_init(&f->app, &cfg, error, sizeof error), 0);
    f->app.counters.frames_sent = 1u; /* past BOOT, as on a platform */
    run_to(f, &seq, 2.0);
    assert_int_equal(seen(f, "align"), 0);
    assert_int_equal(fw_app_system_status(&f->app, 1), FW_STATE_ACTIVE);
    fw_app_alignment_telemetry(&f->app, &f->out, &t);
    assert_int_equal(t.self_align, 0u);
    assert_int_equal(t.estimator_flags, FW_ESTIMATOR_ATTITUDE | FW_ESTIMATOR_VELOCITY_HORIZ |
                                            FW_ESTIMATOR_POS_HORIZ_REL | FW_ESTIMATOR_POS_HORIZ_ABS);
}

/* ------------------------------------------------------- parameters */

static float param(const fixture_t *f, const char *name)
{
    char got[FW_PARAM_NAME_LEN + 1];
    float value = -1.0f;
    const int index = fw_app_param_find(name);
    assert_true(index >= 0);
    assert_int_equal(fw_app_param_get(&f->app, (uint16_t)index, got, &value), 0);
    assert_string_equal(got, name);
    return value;
}

static int set(fixture_t *f, const char *name, float value)
{
    const int index = fw_app_param_find(name);
    assert_true(index >= 0);
    return fw_app_param_set(&f->app, (uint16_t)index, value);
}

static void test_alignment_parameters_change_the_plan_the_calibration_is_read_only(void **state)
{
    fixture_t *f = start(20.0, 600.0);
    uint32_t seq = 0u;
    rins_ins_status_t st;
    (void)state;
    /* the documented table: 9 of the application, 7 of the start-up, 26 of the calibration */
    assert_int_equal(fw_app_param_count(), 42u);
    assert_true(param(f, "ALN_MODE") == 1.0f && param(f, "ALN_COARSE_S") == 20.0f);
    assert_true(param(f, "ALN_FINE_S") == 600.0f && param(f, "TEL_ALN_HZ") == 1.0f);
    /* the default calibration: ANGLES form, the orthogonal drawing's K (axes forward, up, left) */
    assert_true(param(f, "CAL_G_FORM") == 0.0f);
    assert_near(param(f, "CAL_G_K12"), 1.0, 1e-7);
    assert_near(param(f, "CAL_G_K23"), 1.0, 1e-7);
    assert_near(param(f, "CAL_A_K31"), -1.0, 1e-7);
    assert_near(param(f, "CAL_A_K11"), 0.0, 1e-7);
    assert_true(param(f, "CAL_G_B1_DPH") == 0.0f && param(f, "CAL_A_B3_MGAL") == 0.0f);
    assert_int_equal(set(f, "CAL_G_K11", 0.5f), -1);
    assert_int_equal(set(f, "CAL_A_B1_MGAL", 1.0f), -1);
    /* before the first sample a new coarse time is in force at once */
    assert_int_equal(set(f, "ALN_COARSE_S", 10.0f), 0);
    assert_int_equal(set(f, "ALN_COARSE_S", 5.0f), -1); /* the core's [10, 3600] s */
    assert_true(param(f, "ALN_COARSE_S") == 10.0f);
    assert_int_equal(set(f, "ALN_MODE", 2.0f), -1);
    assert_int_equal(set(f, "ALN_FINE_MIN_S", 700.0f), -1); /* above the fine time */
    assert_int_equal(set(f, "TEL_ALN_HZ", 1000.0f), -1);   /* above the IMU rate */
    run_to(f, &seq, 12.0);
    assert_int_equal(seen(f, "align FINE at 10.0 s"), 1);
    /* during the run: the coarse time waits for the next start, the fine criteria act now */
    assert_int_equal(set(f, "ALN_COARSE_S", 30.0f), 0);
    assert_true(param(f, "ALN_COARSE_S") == 30.0f);
    assert_int_equal(set(f, "ALN_HDG_THR_AMIN", 120.0f), 0); /* 2 deg: met at once */
    assert_near(param(f, "ALN_HDG_THR_AMIN"), 120.0, 1e-4);
    run_to(f, &seq, 14.0);
    rins_ins_get_status(&f->app.ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_true((st.flags & RINS_ALIGN_FLAG_THRESHOLDS_MET) != 0u);
    assert_int_equal(seen(f, "thresholds met"), 1);
    /* a navigation reset starts the alignment again, with the 30 s coarse time now */
    assert_int_equal(fw_app_command(&f->app, FW_CMD_NAV_RESET, 0.0f, &f->out), 0u);
    run_to(f, &seq, 15.0);
    assert_int_equal(seen(f, "align COARSE 30 s"), 1);
    assert_int_equal(fw_app_system_status(&f->app, 1), FW_STATE_CALIBRATING);
}

static void test_calibration_parameters_read_the_matrix_in_force(void **state)
{
    fixture_t *f = &fixture;
    fw_config_t cfg;
    char error[256];
    (void)state;
    memset(f, 0, sizeof *f);
    fw_config_default(&cfg);
    config_set(&cfg, "gyro.form", "matrix");
    config_set(&cfg, "gyro.measurement_matrix", "0.01, 1.0002, -0.003,  0.002, 0.004, 0.9997,  -0.9999, 0.0005, 0.001");
    config_set(&cfg, "gyro.bias", "4.84813681109536e-08, 0, -9.69627362219072e-08"); /* 0.01, 0, -0.02 deg/h */
    config_set(&cfg, "accel.bias", "2e-5");                                           /* 2 mGal */
    assert_int_equal(fw_app_init(&f->app, &cfg, error, sizeof error), 0);
    f->app.counters.frames_sent = 1u; /* past BOOT, as on a platform */
    assert_true(param(f, "CAL_G_FORM") == 1.0f && param(f, "CAL_A_FORM") == 0.0f);
    assert_true(param(f, "CAL_G_K12") == 1.0002f && param(f, "CAL_G_K23") == 0.9997f);
    assert_true(param(f, "CAL_G_K31") == -0.9999f && param(f, "CAL_G_K33") == 0.001f);
    assert_near(param(f, "CAL_G_B1_DPH"), 0.01, 1e-8);
    assert_near(param(f, "CAL_G_B3_DPH"), -0.02, 1e-8);
    assert_near(param(f, "CAL_A_B2_MGAL"), 2.0, 1e-6);
    assert_int_equal(set(f, "CAL_G_FORM", 0.0f), -1);
}

/* ------------------------------------------------------------ MAVLink */

typedef struct {
    uint8_t bytes[4096];
    size_t length;
} stream_t;

static void on_stream(void *context, const uint8_t *bytes, size_t length)
{
    stream_t *s = context;
    assert_true(s->length + length <= sizeof s->bytes);
    memcpy(s->bytes + s->length, bytes, length);
    s->length += length;
}

static void on_reply(void *context, const uint8_t *bytes, size_t length)
{
    (void)context;
    (void)bytes;
    (void)length;
}

static void test_estimator_status_and_named_values_on_the_wire(void **state)
{
    fixture_t *f = start(20.0, 40.0);
    static stream_t stream;
    static uint8_t buffer[1400];
    fw_mavlink_t mav;
    fw_mavlink_port_t port;
    fw_telemetry_item_t item;
    mavlink_status_t status;
    mavlink_message_t work;
    mavlink_message_t msg;
    mavlink_estimator_status_t es;
    mavlink_heartbeat_t hb;
    uint32_t seq = 0u;
    size_t i;
    int named = 0;
    int estimator = 0;
    (void)state;
    run_to(f, &seq, 30.0);
    memset(&stream, 0, sizeof stream);
    port.context = &stream;
    port.send_stream = on_stream;
    port.send_reply = on_reply;
    assert_int_equal(fw_mavlink_init(&mav, 1u, 200u, buffer, sizeof buffer, &port), FW_MAVLINK_OK);
    memset(&item, 0, sizeof item);
    item.kinds = FW_TEL_ALIGNMENT | FW_TEL_STATUS;
    item.telemetry.time_boot_ms = 30000u;
    fw_app_alignment_telemetry(&f->app, &f->out, &item.alignment);
    fw_mavlink_pack_telemetry(&mav, &f->app, &item);
    fw_mavlink_flush(&mav);
    memset(&status, 0, sizeof status);
    memset(&work, 0, sizeof work);
    for (i = 0; i < stream.length; ++i) {
        if (mavlink_frame_char_buffer(&work, &status, stream.bytes[i], &msg, NULL) != MAVLINK_FRAMING_OK) {
            continue;
        }
        if (msg.msgid == MAVLINK_MSG_ID_HEARTBEAT) {
            mavlink_msg_heartbeat_decode(&msg, &hb);
            assert_int_equal(hb.system_status, MAV_STATE_CALIBRATING);
        } else if (msg.msgid == MAVLINK_MSG_ID_ESTIMATOR_STATUS) {
            mavlink_msg_estimator_status_decode(&msg, &es);
            assert_true(es.time_usec == 30000000u);
            assert_int_equal(es.flags, ESTIMATOR_CONST_POS_MODE);
            assert_true(es.vel_ratio == item.alignment.vel_ratio && es.mag_ratio == 0.0f);
            assert_true(es.pos_horiz_accuracy == item.alignment.pos_horiz_accuracy_m);
            ++estimator;
        } else if (msg.msgid == MAVLINK_MSG_ID_NAMED_VALUE_FLOAT) {
            char name[MAVLINK_MSG_NAMED_VALUE_FLOAT_FIELD_NAME_LEN + 1];
            memset(name, 0, sizeof name);
            (void)mavlink_msg_named_value_float_get_name(&msg, name);
            if (strcmp(name, "hdg_sig") == 0) {
                assert_true(mavlink_msg_named_value_float_get_value(&msg) == item.alignment.heading_sigma_deg);
            }
            assert_true(strcmp(name, "hdg_sig") == 0 || strcmp(name, "tilt_sig") == 0 || strncmp(name, "gbias_", 6) == 0 ||
                        strncmp(name, "abias_", 6) == 0);
            ++named;
        }
    }
    assert_int_equal(estimator, 1);
    assert_int_equal(named, 8); /* two sigmas, three gyro and three accelerometer biases */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_startup_and_plan_keys_reach_the_core),
        cmocka_unit_test(test_bad_plan_and_ill_conditioned_calibration_name_the_field),
        cmocka_unit_test(test_self_alignment_finds_north_and_level_and_reports_each_phase),
        cmocka_unit_test(test_given_attitude_sends_no_alignment_texts),
        cmocka_unit_test(test_alignment_parameters_change_the_plan_the_calibration_is_read_only),
        cmocka_unit_test(test_calibration_parameters_read_the_matrix_in_force),
        cmocka_unit_test(test_estimator_status_and_named_values_on_the_wire),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

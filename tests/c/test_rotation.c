/*
 * test_rotation.c — the rotation-scheme scheduler: which command, when.
 * The "turntable" here is a simple ideal one driven by the test: the encoder
 * follows the commanded motion exactly.
 */
#include "test_support.h"

#include "rins/rins_rotation.h"

static rins_rotation_config_t config(rins_rotation_scheme_t scheme)
{
    rins_rotation_config_t c;
    c.scheme = scheme;
    c.rate_rad_s = 6.0 * TEST_DEG;
    c.turns_per_reversal = 2u;
    c.positions_rad[0] = 0.0;
    c.positions_rad[1] = 0.5 * TEST_PI;
    c.positions_rad[2] = TEST_PI;
    c.n_positions = 3u;
    c.dwell_s = 1.0;
    return c;
}

static void test_continuous_gives_one_rate_command(void **state)
{
    rins_rotation_t r;
    rins_rotation_config_t c = config(RINS_ROTATION_CONTINUOUS);
    rins_turntable_command_t cmd;
    int k;
    int issued = 0;
    (void)state;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_OK);
    for (k = 0; k < 1000; ++k) {
        if (rins_rotation_update(&r, 0.01 * k, fmod(c.rate_rad_s * 0.01 * k, 2 * TEST_PI), &cmd)) {
            ++issued;
            assert_int_equal(cmd.mode, RINS_TURNTABLE_RATE);
            assert_near(cmd.rate_rad_s, c.rate_rad_s, 0.0);
        }
    }
    assert_int_equal(issued, 1);
    rins_rotation_set_running(&r, 0);
    assert_int_equal(rins_rotation_update(&r, 10.0, 0.0, &cmd), 1);
    assert_int_equal(cmd.mode, RINS_TURNTABLE_STOP);
    assert_int_equal(rins_rotation_update(&r, 10.01, 0.0, &cmd), 0);
}

/* Drives an ideal table through MOVE commands: it turns at the commanded
 * rate and stops on the target.  Returns the commands issued. */
static int drive(rins_rotation_t *r, double seconds, rins_turntable_command_t *log, int max_log, double noise)
{
    double angle = 0.0;
    double target = 0.0;
    double rate = 0.0;
    int n = 0;
    int k;
    for (k = 0; k < (int)(seconds / 0.01); ++k) {
        rins_turntable_command_t cmd;
        /* deterministic pseudo-noise in [-noise/2, noise/2) */
        const double hash = sin(12.9898 * (double)k) * 43758.5453;
        const double reading = fmod(angle + noise * (hash - floor(hash) - 0.5) + 100 * TEST_PI, 2 * TEST_PI);
        if (rins_rotation_update(r, 0.01 * k, reading, &cmd)) {
            if (n < max_log) {
                log[n] = cmd;
            }
            ++n;
            if (cmd.mode == RINS_TURNTABLE_MOVE) {
                target = angle + cmd.angle_rad;
                rate = fabs(cmd.rate_rad_s);
            }
        }
        if (fabs(target - angle) <= rate * 0.01) {
            angle = target;
        } else {
            angle += (target > angle ? 1.0 : -1.0) * rate * 0.01;
        }
    }
    return n;
}

static void test_reversing_alternates_n_turns_closed_on_the_encoder(void **state)
{
    rins_rotation_t r;
    rins_rotation_config_t c = config(RINS_ROTATION_REVERSING);
    rins_turntable_command_t log[8];
    int n;
    (void)state;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_OK);
    /* 2 turns at 6 deg/s take 120 s each: in 500 s, 4 legs and a fifth started */
    n = drive(&r, 500.0, log, 8, 1e-5);
    assert_int_equal(n, 5);
    assert_int_equal(log[0].mode, RINS_TURNTABLE_MOVE);
    assert_near(log[0].angle_rad, 4 * TEST_PI, 1e-12);
    assert_near(log[1].angle_rad, -4 * TEST_PI, 1e-12);
    assert_near(log[2].angle_rad, 4 * TEST_PI, 1e-12);
}

static void test_positions_dwell_then_move_by_the_differences(void **state)
{
    rins_rotation_t r;
    rins_rotation_config_t c = config(RINS_ROTATION_POSITIONS);
    rins_turntable_command_t log[16];
    int n;
    (void)state;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_OK);
    n = drive(&r, 200.0, log, 16, 0.0);
    assert_true(n >= 4);
    assert_int_equal(log[0].mode, RINS_TURNTABLE_STOP); /* dwell at the first position */
    assert_near(log[1].angle_rad, 0.5 * TEST_PI, 1e-12);
    assert_near(log[2].angle_rad, 0.5 * TEST_PI, 1e-12);
    assert_near(log[3].angle_rad, -TEST_PI, 1e-12); /* back from the last to the first */
}

static void test_invalid_configurations_name_the_field(void **state)
{
    rins_rotation_t r;
    rins_rotation_config_t c = config(RINS_ROTATION_REVERSING);
    (void)state;
    c.rate_rad_s = 0.0;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_ERR_ROTATION_RATE);
    c = config(RINS_ROTATION_REVERSING);
    c.turns_per_reversal = 0u;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_ERR_ROTATION_TURNS);
    c = config(RINS_ROTATION_POSITIONS);
    c.n_positions = 9u;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_ERR_ROTATION_POSITIONS);
    c = config(RINS_ROTATION_POSITIONS);
    c.dwell_s = -1.0;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_ERR_ROTATION_DWELL);
    c.scheme = (rins_rotation_scheme_t)9;
    assert_int_equal(rins_rotation_init(&r, &c), RINS_ERR_ROTATION_SCHEME);
    assert_string_equal(rins_status_field(RINS_ERR_ROTATION_RATE), "rotation.rate_rad_s");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_continuous_gives_one_rate_command),
        cmocka_unit_test(test_reversing_alternates_n_turns_closed_on_the_encoder),
        cmocka_unit_test(test_positions_dwell_then_move_by_the_differences),
        cmocka_unit_test(test_invalid_configurations_name_the_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

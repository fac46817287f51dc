/*
 * test_fw_app.c — the virtual target's frame handling without sockets:
 * lock-step, re-sequencing (frames in any order, encoder readings matched by
 * seq: the same bits as in order), every fault rule (detected, counted,
 * flagged, announced once, survived), bounded work per call, end of run,
 * parameters and commands.
 */
#include "test_support.h"

#include <stdio.h>
#include <string.h>

#include "fd_frame.h"
#include "fw_app.h"
#include "rins_can_db.h"

#define RATE (6.0 * TEST_DEG)
#define STEP 0.01

typedef struct {
    fw_app_t app;
    fw_outbox_t out;
    double now;
} fixture_t;

static fixture_t *setup(void)
{
    static fixture_t f; /* the app is large: keep it off the test's stack */
    fw_config_t cfg;
    char error[256];
    fw_config_default(&cfg);
    memset(&f, 0, sizeof f);
    assert_int_equal(fw_app_init(&f.app, &cfg, error, sizeof error), 0);
    return &f;
}

/* Drains the outbox like main.c would, keeping the texts for inspection. */
static void drain_frames(fixture_t *f)
{
    f->out.n_frames = 0u;
    f->out.n_telemetry = 0u;
}

/* Counts of a level, north-facing IMU at rest (orthogonal default triad:
 * axes forward, up, left), roughly: gravity on axis 2. */
static uint32_t send_imu(fixture_t *f, uint32_t seq, uint8_t status)
{
    struct rins_can_db_imu_sample_t m;
    uint8_t data[RINS_CAN_DB_IMU_SAMPLE_LENGTH];
    rins_can_frame_t fr;
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.status = status;
    m.dv_2 = 97930000; /* 9.793 m/s^2 * 10 ms / 1e-9 m/s */
    assert_int_equal(rins_can_db_imu_sample_pack(data, &m, sizeof data), (int)sizeof data);
    fr = fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, data, (uint8_t)sizeof data);
    f->now += STEP;
    f->out.n_telemetry = 0u; /* drained as main.c would (frames are looked at by some tests) */
    return fw_app_on_frame(&f->app, &fr, f->now, &f->out);
}

/* The frames of sample seq with counts and an encoder reading that differ
 * from sample to sample (so a sample stepped with another's data, or with
 * another's reading, gives other bits). */
static rins_can_frame_t varied_imu(uint32_t seq)
{
    struct rins_can_db_imu_sample_t m;
    uint8_t data[RINS_CAN_DB_IMU_SAMPLE_LENGTH];
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.dtheta_1 = (int32_t)((seq * 7919u) % 2001u) - 1000;
    m.dtheta_3 = (int32_t)((seq * 104729u) % 4001u) - 2000;
    m.dv_1 = (int32_t)((seq * 15485863u) % 20001u) - 10000;
    m.dv_2 = 97930000;
    (void)rins_can_db_imu_sample_pack(data, &m, sizeof data);
    return fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, data, (uint8_t)sizeof data);
}

static rins_can_frame_t varied_encoder(uint32_t seq)
{
    struct rins_can_db_tt_encoder_t m;
    uint8_t data[RINS_CAN_DB_TT_ENCODER_LENGTH];
    const double angle = RATE * STEP * (double)seq + 1e-5 * (double)(seq % 13u);
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.angle = (uint32_t)floor(angle / (2.0 * TEST_PI / 4294967296.0) + 0.5);
    (void)rins_can_db_tt_encoder_pack(data, &m, sizeof data);
    return fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, data, (uint8_t)sizeof data);
}

/* Gives a frame the way main.c does: only while the app is ready, polling
 * (draining the outbox) while it is not; checks the per-call bound; returns
 * the steps taken. */
static uint32_t give(fixture_t *f, const rins_can_frame_t *fr)
{
    uint32_t steps = 0u;
    uint32_t n;
    int calls = 0;
    while (!fw_app_ready(&f->app)) {
        drain_frames(f);
        n = fw_app_poll(&f->app, f->now, &f->out);
        assert_at_most(n, FW_APP_MAX_STEPS_PER_CALL);
        steps += n;
        assert_true(++calls < 100000);
    }
    drain_frames(f);
    n = fw_app_on_frame(&f->app, fr, f->now, &f->out);
    assert_at_most(n, FW_APP_MAX_STEPS_PER_CALL);
    return steps + n;
}

/* Ends the run at last_seq and works until it is ended; returns the steps. */
static uint32_t end_run(fixture_t *f, uint32_t last_seq)
{
    struct rins_can_db_host_control_t m;
    uint8_t data[RINS_CAN_DB_HOST_CONTROL_LENGTH];
    rins_can_frame_t fr;
    uint32_t steps;
    uint32_t n;
    int calls = 0;
    m.command = 2u;
    m.last_seq = last_seq;
    (void)rins_can_db_host_control_pack(data, &m, sizeof data);
    fr = fd_frame(RINS_CAN_DB_HOST_CONTROL_FRAME_ID, data, (uint8_t)sizeof data);
    steps = give(f, &fr);
    while (!f->app.ended) {
        drain_frames(f);
        n = fw_app_poll(&f->app, f->now, &f->out);
        assert_at_most(n, FW_APP_MAX_STEPS_PER_CALL);
        steps += n;
        assert_true(++calls < 100000);
    }
    return steps;
}

static void send_encoder(fixture_t *f, uint32_t seq, double angle_rad, uint8_t status)
{
    struct rins_can_db_tt_encoder_t m;
    uint8_t data[RINS_CAN_DB_TT_ENCODER_LENGTH];
    rins_can_frame_t fr;
    double a = fmod(angle_rad, 2.0 * TEST_PI);
    if (a < 0.0) {
        a += 2.0 * TEST_PI;
    }
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.angle = (uint32_t)fmod(floor(a / (2.0 * TEST_PI / 4294967296.0) + 0.5), 4294967296.0);
    m.status = status;
    assert_int_equal(rins_can_db_tt_encoder_pack(data, &m, sizeof data), (int)sizeof data);
    fr = fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, data, (uint8_t)sizeof data);
    (void)fw_app_on_frame(&f->app, &fr, f->now, &f->out);
}

static void sample(fixture_t *f, uint32_t seq)
{
    send_encoder(f, seq, RATE * STEP * (double)seq, 0u);
    (void)send_imu(f, seq, 0u);
}

/* Past the reorder timeout but within the IMU timeout (1 s): what
 * waits for a missing frame is released, call after call as main.c does;
 * returns the steps taken. */
static uint32_t settle(fixture_t *f)
{
    uint32_t steps = 0u;
    uint32_t n;
    int calls = 0;
    do {
        f->out.n_frames = 0u;
        f->out.n_telemetry = 0u;
        n = fw_app_poll(&f->app, f->now + f->app.config.link.reorder_timeout_s + 0.05, &f->out);
        assert_at_most(n, FW_APP_MAX_STEPS_PER_CALL);
        steps += n;
        assert_true(++calls < 10000);
    } while (n > 0u || fw_app_pending(&f->app));
    return steps;
}

static int texts_containing(const fixture_t *f, const char *what)
{
    size_t i;
    int n = 0;
    for (i = 0; i < f->out.n_texts; ++i) {
        n += strstr(f->out.texts[i].text, what) != NULL;
    }
    return n;
}

static void clear(fixture_t *f)
{
    f->out.n_frames = 0u;
    f->out.n_texts = 0u;
    f->out.n_telemetry = 0u;
}

static void test_clean_run_steps_acks_and_reports(void **state)
{
    fixture_t *f = setup();
    uint32_t k;
    uint32_t acks = 0u;
    uint32_t last_acked = 0u;
    (void)state;
    fw_app_hello(&f->app, &f->out);
    assert_int_equal(f->out.n_frames, 2u);
    assert_int_equal(f->out.frames[0].id, RINS_CAN_DB_TT_COMMAND_FRAME_ID);
    {
        struct rins_can_db_tt_command_t c;
        assert_int_equal(rins_can_db_tt_command_unpack(&c, f->out.frames[0].data, f->out.frames[0].len), 0);
        assert_int_equal(c.seq, 0u);
        assert_int_equal(c.mode, RINS_TURNTABLE_RATE);
        assert_near(c.rate, RATE, 1e-15);
    }
    clear(f);
    for (k = 1u; k <= 300u; ++k) {
        size_t i;
        sample(f, k);
        if (k % 7u == 0u) { /* main.c flushes after reading a batch */
            fw_app_flush_ack(&f->app, &f->out);
        }
        for (i = 0; i < f->out.n_frames; ++i) {
            if (f->out.frames[i].id == RINS_CAN_DB_FW_ACK_FRAME_ID) {
                struct rins_can_db_fw_ack_t a;
                assert_int_equal(rins_can_db_fw_ack_unpack(&a, f->out.frames[i].data, f->out.frames[i].len), 0);
                assert_true(a.seq > last_acked);
                assert_int_equal(a.faults, 0u);
                last_acked = a.seq;
                ++acks;
            }
        }
        assert_true(f->out.n_telemetry <= 1u);
        if (k % 10u == 0u) { /* 10 Hz attitude and position at 100 Hz */
            assert_int_equal(f->out.n_telemetry, 1u);
            assert_true((f->out.telemetry[0].kinds & (FW_TEL_ATTITUDE | FW_TEL_POSITION)) == (FW_TEL_ATTITUDE | FW_TEL_POSITION));
            assert_int_equal(f->out.telemetry[0].telemetry.time_boot_ms, k * 10u);
        }
        drain_frames(f);
    }
    assert_int_equal(acks, 300u / 7u);
    assert_int_equal(f->app.counters.steps, 300u);
    assert_int_equal(f->app.counters.imu_received, 300u);
    assert_int_equal(f->out.n_texts, 0u);
    assert_int_equal(fw_app_faults(&f->app), 0u);
}

static void test_gap_is_filled_counted_and_announced_once(void **state)
{
    fixture_t *f = setup();
    (void)state;
    sample(f, 1u);
    sample(f, 2u);
    send_encoder(f, 5u, RATE * STEP * 5.0, 0u);
    assert_int_equal(send_imu(f, 5u, 0u), 0u); /* 5 waits for 3 and 4 */
    assert_int_equal(f->app.counters.imu_missing, 0u);
    assert_int_equal(f->app.last_seq, 2u);
    assert_int_equal(settle(f), 3u); /* timed out: 3 and 4 filled, then 5 */
    assert_int_equal(f->app.counters.imu_missing, 2u);
    assert_int_equal(f->app.counters.steps, 5u);
    assert_int_equal(f->app.counters.samples_rejected, 0u); /* fills are not rejections */
    assert_true((f->app.faults_since_ack & FW_FAULT_IMU_GAP) != 0u);
    (void)send_imu(f, 9u, 0u);
    (void)settle(f);
    assert_int_equal(f->app.counters.imu_missing, 5u);
    assert_int_equal(f->app.counters.encoder_stale, 0u); /* 6..8 filled (no reading used), 9 alone: 1 missed */
    assert_int_equal(texts_containing(f, "missing"), 1);
}

/* A full buffer declares the gap without any timeout: a frame
 * link.reorder_depth samples ahead of the missing one. */
static void test_gap_is_declared_when_the_buffer_is_full(void **state)
{
    fixture_t *f = setup();
    const uint32_t depth = f->app.config.link.reorder_depth;
    uint32_t k;
    (void)state;
    f->app.config.link.reorder_timeout_s = 60.0; /* no timeout in this test */
    sample(f, 1u);
    for (k = 3u; k < 2u + depth; ++k) { /* 2 lost; 3 .. depth+1 wait */
        sample(f, k);
        drain_frames(f);
    }
    assert_int_equal(f->app.counters.steps, 1u);
    assert_true(fw_app_ready(&f->app));
    sample(f, 2u + depth); /* depth ahead of 2: 2 is declared missing */
    while (fw_app_pending(&f->app)) {
        drain_frames(f);
        (void)fw_app_poll(&f->app, f->now, &f->out);
    }
    assert_int_equal(f->app.counters.imu_missing, 1u);
    assert_int_equal(f->app.counters.steps, 2u + depth);
    assert_int_equal(f->app.counters.imu_out_of_order, 0u);
    (void)send_imu(f, 2u, 0u); /* too late now: out of order, dropped */
    assert_int_equal(f->app.counters.imu_out_of_order, 1u);
    assert_int_equal(f->app.counters.steps, 2u + depth);
}

static void test_duplicate_out_of_order_and_resync(void **state)
{
    fixture_t *f = setup();
    uint32_t k;
    (void)state;
    for (k = 1u; k <= 10u; ++k) {
        sample(f, k);
    }
    assert_int_equal(send_imu(f, 10u, 0u), 0u); /* stepped already */
    assert_int_equal(f->app.counters.imu_duplicate, 1u);
    assert_int_equal(send_imu(f, 4u, 0u), 0u);
    assert_int_equal(f->app.counters.imu_duplicate, 2u);
    (void)send_imu(f, 12u, 0u);
    (void)send_imu(f, 12u, 0u); /* waiting in the buffer: a duplicate too */
    assert_int_equal(f->app.counters.imu_duplicate, 3u);
    assert_int_equal(f->app.counters.imu_out_of_order, 0u);
    assert_int_equal(f->app.counters.steps, 10u);
    (void)settle(f); /* 11 filled, 12 stepped */
    assert_int_equal(send_imu(f, 11u, 0u), 0u); /* filled before it came: out of order */
    assert_int_equal(f->app.counters.imu_out_of_order, 1u);
    assert_int_equal(f->app.counters.steps, 12u);
    /* a jump beyond link.max_gap_steps (1000) resynchronises instead of filling */
    (void)send_imu(f, 5000u, 0u);
    (void)settle(f);
    assert_int_equal(f->app.counters.steps, 13u);
    assert_int_equal(f->app.last_seq, 5000u);
    assert_int_equal(f->app.counters.resyncs, 1u);
    assert_int_equal(f->app.counters.imu_missing, 1u); /* only 11 */
    assert_int_equal(texts_containing(f, "repeated"), 1);
    assert_int_equal(texts_containing(f, "out of order"), 1);
    assert_int_equal(texts_containing(f, "resynchronised"), 1);
}

/* The same samples through a transport that reorders like the real ones
 * (each sample's IMU frame before its encoder frame, as cannelloni -s sorts
 * them; blocks shuffled, as datagrams and leftovers come; duplicates;
 * foreign frames) give the same bits as in order: the second run is the
 * truth the first is checked against. */
static void test_any_arrival_order_gives_the_bits_of_the_ordered_run(void **state)
{
    enum { N = 3000,
           BLOCK = 40 }; /* frames per shuffled block: 20 samples, under the depth of 64 */
    static fw_app_t ordered;
    static rins_can_frame_t frames[2 * N];
    static rins_can_frame_t shuffled[3 * N]; /* 2 N, a duplicate every 17, a foreign frame every 100 */
    fixture_t *f;
    rins_solution_t a;
    rins_solution_t b;
    uint32_t k;
    size_t i;
    size_t n = 0u;
    uint32_t lcg = 12345u;
    uint32_t imu_duplicates = 0u;
    uint32_t foreign = 0u;
    const uint8_t eight[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    (void)state;
    for (k = 1u; k <= N; ++k) {
        frames[2u * (k - 1u)] = varied_imu(k);
        frames[2u * (k - 1u) + 1u] = varied_encoder(k);
    }
    /* in order (encoder first, as the simulator sends) */
    f = setup();
    for (k = 0u; k < N; ++k) {
        (void)give(f, &frames[2u * k + 1u]);
        (void)give(f, &frames[2u * k]);
    }
    (void)end_run(f, N);
    ordered = f->app;
    /* shuffled */
    for (i = 0u; i < 2u * N; i += BLOCK) {
        rins_can_frame_t block[BLOCK];
        size_t j;
        memcpy(block, &frames[i], sizeof block);
        for (j = BLOCK - 1u; j > 0u; --j) {
            size_t r;
            rins_can_frame_t t;
            lcg = lcg * 1103515245u + 12345u;
            r = (size_t)((lcg >> 8) % (j + 1u));
            t = block[j];
            block[j] = block[r];
            block[r] = t;
        }
        for (j = 0u; j < BLOCK; ++j) {
            shuffled[n++] = block[j];
            if ((i + j) % 17u == 0u) {
                shuffled[n++] = block[j]; /* a duplicate */
                imu_duplicates += block[j].id == RINS_CAN_DB_IMU_SAMPLE_FRAME_ID;
            }
            if ((i + j) % 100u == 0u) {
                shuffled[n++] = fd_frame(0x7ABu, eight, 8u); /* foreign traffic */
                ++foreign;
            }
        }
    }
    f = setup();
    for (i = 0u; i < n; ++i) {
        (void)give(f, &shuffled[i]);
    }
    (void)end_run(f, N);
    rins_ins_get_solution(&ordered.ins, &a);
    rins_ins_get_solution(&f->app.ins, &b);
    assert_int_equal(b.steps, N);
    assert_memory_equal(&a, &b, sizeof a);
    assert_int_equal(f->app.counters.imu_missing, 0u);
    assert_int_equal(f->app.counters.encoder_stale, 0u);
    assert_int_equal(f->app.counters.encoder_jump, 0u);
    assert_int_equal(f->app.counters.imu_out_of_order, 0u);
    assert_true(f->app.counters.imu_reordered > N / 10u);
    assert_int_equal(f->app.counters.imu_duplicate, imu_duplicates);
    assert_int_equal(f->app.counters.unknown_frames, foreign);
    assert_int_equal(ordered.counters.imu_reordered, 0u);
    assert_int_equal(fw_app_faults(&f->app) & (FW_FAULT_IMU_GAP | FW_FAULT_ENCODER_STALE), 0u);
}

/* One frame once cost up to link.max_gap_steps (1000) fill steps; now no
 * call takes more than FW_APP_MAX_STEPS_PER_CALL, the rest is done over
 * later calls, and the run still ends right. */
static void test_work_per_call_is_bounded_and_the_run_still_completes(void **state)
{
    fixture_t *f = setup();
    rins_can_frame_t fr;
    uint32_t j;
    uint32_t total = 0u;
    (void)state;
    fr = varied_encoder(1u);
    total += give(f, &fr);
    fr = varied_imu(1u);
    total += give(f, &fr);
    for (j = 1u; j <= 10u; ++j) { /* each 1000 samples ahead: 999 to fill */
        fr = varied_imu(1u + 1000u * j);
        total += give(f, &fr);
        assert_true(f->app.counters.steps <= 1u + 1000u * j);
    }
    total += end_run(f, 10001u);
    assert_int_equal(total, 10001u);
    assert_int_equal(f->app.counters.steps, 10001u);
    assert_int_equal(f->app.counters.imu_missing, 10001u - 11u);
    assert_int_equal(f->app.counters.resyncs, 0u);
    assert_int_equal(f->app.last_seq, 10001u);
}

static void test_saturated_sample_is_used_and_flagged(void **state)
{
    fixture_t *f = setup();
    (void)state;
    sample(f, 1u);
    send_encoder(f, 2u, RATE * STEP * 2.0, 0u);
    assert_int_equal(send_imu(f, 2u, 0x01u), 1u);
    assert_int_equal(f->app.counters.imu_saturated, 1u);
    assert_true((fw_app_faults(&f->app) & FW_FAULT_IMU_SATURATED) != 0u);
}

static void test_encoder_stale_jump_fault_and_recovery(void **state)
{
    fixture_t *f = setup();
    uint32_t k;
    (void)state;
    for (k = 1u; k <= 100u; ++k) {
        sample(f, k);
    }
    /* 60 readings lost at 6 deg/s (0.063 rad turned, more than the 0.05 rad
     * jump bound): stale while they are missing, but the first reading after
     * is where the prediction says, so it is accepted, not a jump. */
    f->app.config.link.reorder_timeout_s = 0.9; /* longer than the 60 samples take to come */
    for (k = 101u; k <= 160u; ++k) {
        (void)send_imu(f, k, 0u);
        drain_frames(f);
    }
    assert_int_equal(f->app.counters.steps, 100u); /* each waits for its reading */
    assert_int_equal(settle(f), 60u);               /* until the timeout: none is coming */
    assert_int_equal(f->app.counters.encoder_stale, 58u); /* from the 3rd missing reading on */
    sample(f, 161u);
    sample(f, 162u);
    assert_int_equal(f->app.counters.encoder_jump, 0u);
    /* a real jump: one reading a radian off is rejected */
    send_encoder(f, 163u, RATE * STEP * 163.0 + 1.0, 0u);
    (void)send_imu(f, 163u, 0u);
    assert_int_equal(f->app.counters.encoder_jump, 1u);
    sample(f, 164u);
    assert_int_equal(f->app.counters.encoder_jump, 1u); /* back on track */
    /* the table really moved: after encoder_stale_steps (3) rejections the
     * reading becomes the reference */
    for (k = 165u; k <= 170u; ++k) {
        send_encoder(f, k, RATE * STEP * (double)k + 1.0, 0u);
        (void)send_imu(f, k, 0u);
    }
    assert_int_equal(f->app.counters.encoder_jump, 4u);
    /* a turntable-reported fault */
    send_encoder(f, 171u, RATE * STEP * 171.0 + 1.0, 0x01u);
    (void)send_imu(f, 171u, 0u);
    assert_int_equal(f->app.counters.encoder_faults, 1u);
    assert_int_equal(texts_containing(f, "stale"), 1);
    assert_int_equal(texts_containing(f, "jumped"), 1);
    assert_int_equal(texts_containing(f, "encoder fault"), 1);
    assert_int_equal(f->app.counters.steps, 171u);
}

static void test_unknown_and_malformed_frames(void **state)
{
    fixture_t *f = setup();
    const uint8_t eight[8] = {0};
    rins_can_frame_t fr;
    (void)state;
    fr = fd_frame(0x7ABu, eight, 8u);
    assert_int_equal(fw_app_on_frame(&f->app, &fr, 0.0, &f->out), 0u);
    fr = fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, eight, 8u); /* an IMU id with 8 bytes */
    assert_int_equal(fw_app_on_frame(&f->app, &fr, 0.0, &f->out), 0u);
    fr = fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, eight, 8u);
    fr.fd = 0u; /* classic, wrong length */
    (void)fw_app_on_frame(&f->app, &fr, 0.0, &f->out);
    fr = fd_frame(0x100u, eight, 8u);
    fr.extended = 1u;
    (void)fw_app_on_frame(&f->app, &fr, 0.0, &f->out);
    assert_int_equal(f->app.counters.unknown_frames, 2u);
    assert_int_equal(f->app.counters.malformed_frames, 2u);
    assert_int_equal(f->app.counters.steps, 0u);
}

static void test_end_of_run_fills_the_tail_and_reports(void **state)
{
    fixture_t *f = setup();
    struct rins_can_db_host_control_t m;
    uint8_t data[RINS_CAN_DB_HOST_CONTROL_LENGTH];
    rins_can_frame_t fr;
    size_t i;
    int status_frames = 0;
    (void)state;
    sample(f, 1u);
    sample(f, 2u);
    clear(f);
    m.command = 2u;
    m.last_seq = 6u;
    assert_int_equal(rins_can_db_host_control_pack(data, &m, sizeof data), (int)sizeof data);
    fr = fd_frame(RINS_CAN_DB_HOST_CONTROL_FRAME_ID, data, (uint8_t)sizeof data);
    assert_int_equal(fw_app_on_frame(&f->app, &fr, 1.0, &f->out), 4u);
    assert_true(f->app.ended);
    assert_int_equal(f->app.counters.imu_missing, 4u);
    for (i = 0; i < f->out.n_frames; ++i) {
        status_frames += f->out.frames[i].id == RINS_CAN_DB_FW_STATUS_FRAME_ID ||
                         f->out.frames[i].id == RINS_CAN_DB_FW_STATUS2_FRAME_ID;
    }
    assert_int_equal(status_frames, 2);
    assert_int_equal(texts_containing(f, "run ended"), 1);
}

static void test_timeout_is_raised_once_and_cleared(void **state)
{
    fixture_t *f = setup();
    (void)state;
    sample(f, 1u);
    fw_app_poll(&f->app, f->now + 0.5, &f->out);
    assert_int_equal(f->app.counters.imu_timeouts, 0u);
    fw_app_poll(&f->app, f->now + 1.5, &f->out);
    fw_app_poll(&f->app, f->now + 2.5, &f->out);
    assert_int_equal(f->app.counters.imu_timeouts, 1u);
    assert_true((fw_app_faults(&f->app) & FW_FAULT_IMU_TIMEOUT) != 0u);
    f->now += 3.0;
    sample(f, 2u);
    fw_app_flush_ack(&f->app, &f->out);
    assert_true((fw_app_faults(&f->app) & FW_FAULT_IMU_TIMEOUT) == 0u);
    assert_int_equal(texts_containing(f, "late"), 1);
}

static void test_parameters_and_commands(void **state)
{
    fixture_t *f = setup();
    char name[FW_PARAM_NAME_LEN + 1];
    float value;
    const int scheme = fw_app_param_find("ROT_SCHEME");
    const int att = fw_app_param_find("TEL_ATT_HZ");
    (void)state;
    assert_int_equal(fw_app_param_count(), 9u + 33u); /* the application's 9, then start-up and calibration */
    assert_true(scheme >= 0 && att >= 0);
    assert_int_equal(fw_app_param_find("NO_SUCH"), -1);
    assert_int_equal(fw_app_param_get(&f->app, (uint16_t)att, name, &value), 0);
    assert_string_equal(name, "TEL_ATT_HZ");
    assert_near(value, 10.0, 0.0);
    assert_int_equal(fw_app_param_set(&f->app, (uint16_t)att, 5.0f), 0);
    assert_int_equal(f->app.every_attitude, 20u);
    assert_int_equal(fw_app_param_set(&f->app, (uint16_t)att, 500.0f), -1); /* above the IMU rate */
    assert_int_equal(fw_app_param_set(&f->app, (uint16_t)scheme, 7.0f), -1);
    assert_int_equal(fw_app_param_set(&f->app, (uint16_t)scheme, 1.5f), -1);
    /* stop the rotation; a later scheme change keeps it stopped */
    assert_int_equal(fw_app_command(&f->app, FW_CMD_ROTATION, 0.0f, &f->out), 0u);
    assert_int_equal(fw_app_param_set(&f->app, (uint16_t)scheme, 2.0f), 0);
    assert_int_equal(f->app.rotation.running, 0);
    assert_int_equal(fw_app_command(&f->app, FW_CMD_ROTATION, 3.0f, &f->out), 2u); /* denied */
    assert_int_equal(fw_app_command(&f->app, FW_CMD_NAV_RESET, 0.0f, &f->out), 0u);
    assert_int_equal(fw_app_command(&f->app, 400u, 0.0f, &f->out), 3u); /* unsupported */
}

static void test_bad_configuration_names_the_field(void **state)
{
    fw_config_t cfg;
    static fw_app_t app;
    char error[256];
    (void)state;
    fw_config_default(&cfg);
    assert_int_equal(fw_config_set(&cfg, "gyro.alpha_rad", "0, 2, 0", error, sizeof error), 0);
    assert_int_equal(fw_app_init(&app, &cfg, error, sizeof error), -1);
    assert_non_null(strstr(error, "gyro.alpha_rad[1]"));
    assert_non_null(strstr(error, "[-90, 90] deg"));
    assert_int_equal(fw_config_set(&cfg, "gyro.alpah_rad", "0", error, sizeof error), -1);
    assert_non_null(strstr(error, "unknown key"));
    assert_int_equal(fw_config_set(&cfg, "gyro.lsb", "1e-9, x", error, sizeof error), -1);
    assert_int_equal(fw_config_set(&cfg, "rotation.scheme", "spin", error, sizeof error), -1);
    assert_non_null(strstr(error, "continuous"));
}

static void test_configuration_lines(void **state)
{
    fw_config_t cfg;
    char error[256];
    char line[128];
    (void)state;
    fw_config_default(&cfg);
    (void)snprintf(line, sizeof line, "  # a comment line\r\n");
    assert_int_equal(fw_config_parse_line(&cfg, line, "f.conf", 1u, error, sizeof error), 0);
    (void)snprintf(line, sizeof line, "\t\n");
    assert_int_equal(fw_config_parse_line(&cfg, line, "f.conf", 2u, error, sizeof error), 0);
    (void)snprintf(line, sizeof line, " rotation.dwell_s\t=  12.5 # s\n");
    assert_int_equal(fw_config_parse_line(&cfg, line, "f.conf", 3u, error, sizeof error), 0);
    assert_true(cfg.rotation.dwell_s == 12.5);
    (void)snprintf(line, sizeof line, "step_s 0.01\n");
    assert_int_equal(fw_config_parse_line(&cfg, line, "f.conf", 4u, error, sizeof error), -1);
    assert_string_equal(error, "f.conf:4: expected 'key = value'");
    (void)snprintf(line, sizeof line, "telemetry.imu_hz = 2000\n");
    assert_int_equal(fw_config_parse_line(&cfg, line, "f.conf", 5u, error, sizeof error), -1);
    assert_string_equal(error, "f.conf:5: telemetry.imu_hz: expected 0 (off) or a rate in [0.001, 1000] Hz");
    assert_true(cfg.telemetry.imu_hz == 10.0);
    /* the reorder buffer: depth within the fixed capacity, a positive timeout */
    assert_int_equal(fw_config_set(&cfg, "link.reorder_depth", "128", error, sizeof error), 0);
    assert_int_equal(cfg.link.reorder_depth, 128u);
    assert_int_equal(fw_config_set(&cfg, "link.reorder_depth", "257", error, sizeof error), -1);
    assert_string_equal(error, "link.reorder_depth: expected an integer in [1, 256]");
    assert_int_equal(fw_config_set(&cfg, "link.reorder_depth", "0", error, sizeof error), -1);
    assert_int_equal(fw_config_set(&cfg, "link.reorder_timeout_s", "0", error, sizeof error), -1);
    assert_string_equal(error, "link.reorder_timeout_s: expected a time in (0, 60] s");
    assert_int_equal(fw_config_set(&cfg, "link.reorder_timeout_s", "0.25", error, sizeof error), 0);
    assert_true(cfg.link.reorder_timeout_s == 0.25);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_run_steps_acks_and_reports),
        cmocka_unit_test(test_gap_is_filled_counted_and_announced_once),
        cmocka_unit_test(test_gap_is_declared_when_the_buffer_is_full),
        cmocka_unit_test(test_duplicate_out_of_order_and_resync),
        cmocka_unit_test(test_any_arrival_order_gives_the_bits_of_the_ordered_run),
        cmocka_unit_test(test_work_per_call_is_bounded_and_the_run_still_completes),
        cmocka_unit_test(test_saturated_sample_is_used_and_flagged),
        cmocka_unit_test(test_encoder_stale_jump_fault_and_recovery),
        cmocka_unit_test(test_unknown_and_malformed_frames),
        cmocka_unit_test(test_end_of_run_fills_the_tail_and_reports),
        cmocka_unit_test(test_timeout_is_raised_once_and_cleared),
        cmocka_unit_test(test_parameters_and_commands),
        cmocka_unit_test(test_bad_configuration_names_the_field),
        cmocka_unit_test(test_configuration_lines),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

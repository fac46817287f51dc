/*
 * rins_rotation.c — rotation scheme scheduler (see rins_rotation.h).
 */
#include "rins/rins_rotation.h"

#include <math.h>
#include <stddef.h>

#include "rins/rins_math.h"
#include "rins_limits.h"

/* A move is done when the encoder has stayed within MOVE_TOLERANCE_RAD of the
 * target for SETTLE_STEPS steps in a row (robust to encoder noise, which does
 * not accumulate: the travelled angle telescopes to last minus first). */
#define MOVE_TOLERANCE_RAD 1.0e-3
#define SETTLE_STEPS 20u

static int validate(const rins_rotation_config_t *c)
{
    uint32_t i;
    if (c->scheme != RINS_ROTATION_NONE && c->scheme != RINS_ROTATION_CONTINUOUS &&
        c->scheme != RINS_ROTATION_REVERSING && c->scheme != RINS_ROTATION_POSITIONS) {
        return RINS_ERR_ROTATION_SCHEME;
    }
    if (c->scheme == RINS_ROTATION_NONE) {
        return RINS_OK;
    }
    if (!(fabs(c->rate_rad_s) > 0.0 && fabs(c->rate_rad_s) <= 10.0)) {
        return RINS_ERR_ROTATION_RATE;
    }
    if (c->scheme == RINS_ROTATION_REVERSING && (c->turns_per_reversal < 1u || c->turns_per_reversal > 1000u)) {
        return RINS_ERR_ROTATION_TURNS;
    }
    if (c->scheme == RINS_ROTATION_POSITIONS) {
        if (c->n_positions < 1u || c->n_positions > RINS_ROTATION_MAX_POSITIONS) {
            return RINS_ERR_ROTATION_POSITIONS;
        }
        for (i = 0u; i < c->n_positions; ++i) {
            if (!(fabs(c->positions_rad[i]) <= RINS_LIMIT_TWO_PI)) {
                return RINS_ERR_ROTATION_POSITIONS;
            }
        }
        if (!(c->dwell_s >= 0.0 && c->dwell_s <= 86400.0)) {
            return RINS_ERR_ROTATION_DWELL;
        }
    }
    return RINS_OK;
}

int rins_rotation_init(rins_rotation_t *rotation, const rins_rotation_config_t *config)
{
    int rc;
    if (rotation == NULL || config == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    rc = validate(config);
    if (rc != RINS_OK) {
        return rc;
    }
    rotation->config = *config;
    rotation->running = 1;
    rotation->command_pending = 1;
    rotation->moving = 0;
    rotation->index = 0u;
    rotation->move_target_rad = 0.0;
    rotation->travelled_rad = 0.0;
    rotation->last_encoder_rad = 0.0;
    rotation->dwell_until_s = 0.0;
    rotation->move_deadline_s = 0.0;
    rotation->rest_steps = 0u;
    rotation->have_encoder = 0;
    rotation->last.mode = RINS_TURNTABLE_STOP;
    rotation->last.rate_rad_s = 0.0;
    rotation->last.angle_rad = 0.0;
    return RINS_OK;
}

void rins_rotation_set_running(rins_rotation_t *rotation, int running)
{
    if (rotation == NULL || (running != 0) == (rotation->running != 0)) {
        return;
    }
    rotation->running = (running != 0);
    rotation->command_pending = 1;
    rotation->moving = 0;
}

rins_turntable_command_t rins_rotation_last_command(const rins_rotation_t *rotation)
{
    return rotation->last;
}

static void issue(rins_rotation_t *r, rins_turntable_mode_t mode, double rate, double angle,
                  rins_turntable_command_t *command)
{
    r->last.mode = mode;
    r->last.rate_rad_s = rate;
    r->last.angle_rad = angle;
    *command = r->last;
    r->command_pending = 0;
}

static void start_move(rins_rotation_t *r, double time_s, double angle, rins_turntable_command_t *command)
{
    r->moving = 1;
    r->rest_steps = 0u;
    r->move_target_rad = r->travelled_rad + angle;
    /* Should the encoder never confirm the move (a table that stalls, an
     * encoder that is lost), the scheme goes on after three times the move's
     * duration at the rate plus a minute, instead of waiting for ever. */
    r->move_deadline_s = time_s + 3.0 * fabs(angle) / fabs(r->config.rate_rad_s) + 60.0;
    issue(r, RINS_TURNTABLE_MOVE, fabs(r->config.rate_rad_s), angle, command);
}

static double next_leg(const rins_rotation_t *r)
{
    /* Legs alternate +N turns, -N turns, starting in the sense of the rate. */
    const double sense = (r->config.rate_rad_s > 0.0) ? 1.0 : -1.0;
    const double leg = (double)r->config.turns_per_reversal * RINS_LIMIT_TWO_PI * sense;
    return ((r->index % 2u) == 0u) ? leg : -leg;
}

static double next_position_move(const rins_rotation_t *r)
{
    const uint32_t n = r->config.n_positions;
    const uint32_t from = r->index % n;
    const uint32_t to = (from + 1u) % n;
    return r->config.positions_rad[to] - r->config.positions_rad[from];
}

int rins_rotation_update(rins_rotation_t *rotation, double time_s, double encoder_angle_rad,
                         rins_turntable_command_t *command)
{
    rins_rotation_t *r = rotation;
    if (r == NULL || command == NULL) {
        return 0;
    }
    /* Unwrapped angle turned so far, from the encoder (closes the moves). */
    if (isfinite(encoder_angle_rad)) {
        if (r->have_encoder) {
            r->travelled_rad += rins_wrap_pi(encoder_angle_rad - r->last_encoder_rad);
        }
        r->rest_steps = (r->moving && fabs(r->travelled_rad - r->move_target_rad) < MOVE_TOLERANCE_RAD)
                            ? r->rest_steps + 1u
                            : 0u;
        r->last_encoder_rad = encoder_angle_rad;
        r->have_encoder = 1;
    }
    if (!r->running) {
        if (r->command_pending) {
            issue(r, RINS_TURNTABLE_STOP, 0.0, 0.0, command);
            return 1;
        }
        return 0;
    }
    switch (r->config.scheme) {
    case RINS_ROTATION_NONE:
        if (r->command_pending) {
            issue(r, RINS_TURNTABLE_STOP, 0.0, 0.0, command);
            return 1;
        }
        return 0;
    case RINS_ROTATION_CONTINUOUS:
        if (r->command_pending) {
            issue(r, RINS_TURNTABLE_RATE, r->config.rate_rad_s, 0.0, command);
            return 1;
        }
        return 0;
    case RINS_ROTATION_REVERSING:
        if (r->command_pending) {
            start_move(r, time_s, next_leg(r), command);
            return 1;
        }
        if (r->moving && (r->rest_steps >= SETTLE_STEPS || time_s > r->move_deadline_s)) {
            ++r->index;
            start_move(r, time_s, next_leg(r), command);
            return 1;
        }
        return 0;
    case RINS_ROTATION_POSITIONS:
        if (r->command_pending) {
            /* Start by dwelling at the first position (where the table is). */
            r->command_pending = 0;
            r->moving = 0;
            r->dwell_until_s = time_s + r->config.dwell_s;
            issue(r, RINS_TURNTABLE_STOP, 0.0, 0.0, command);
            return 1;
        }
        if (r->moving) {
            if (r->rest_steps >= SETTLE_STEPS || time_s > r->move_deadline_s) {
                r->moving = 0;
                r->index = (r->index + 1u) % r->config.n_positions;
                r->dwell_until_s = time_s + r->config.dwell_s;
            }
            return 0;
        }
        if (time_s >= r->dwell_until_s) {
            start_move(r, time_s, next_position_move(r), command);
            return 1;
        }
        return 0;
    default:
        return 0;
    }
}

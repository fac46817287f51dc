/*
 * rins_rotation.h — the rotation scheme: which turntable command to give,
 * and when.  Pure computation, driven once per navigation step by the time
 * and the encoder; the platform layer sends the commands it returns.
 *
 * Schemes (single-axis rotation modulation):
 *   NONE        the table stays where it is (STOP once);
 *   CONTINUOUS  turn at `rate` for ever (one RATE command);
 *   REVERSING   turn `turns_per_reversal` full turns, then as many back, ...
 *               (MOVE commands of +-N turns, the next one when the encoder
 *               shows the previous move done: settled within 1e-3 rad of
 *               the commanded angle for 20 steps);
 *   POSITIONS   stop-and-rotate: MOVE to the next position (the signed
 *               difference, the last back to the first), dwell `dwell_s`
 *               at rest, MOVE on ...
 * Moves are closed on the encoder, so the scheme keeps its pattern whatever
 * the command latency of the turntable.
 */
#ifndef RINS_ROTATION_H
#define RINS_ROTATION_H

#include <stdint.h>

#include "rins/rins_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RINS_ROTATION_MAX_POSITIONS 8

typedef enum {
    RINS_ROTATION_NONE = 0,
    RINS_ROTATION_CONTINUOUS = 1,
    RINS_ROTATION_REVERSING = 2,
    RINS_ROTATION_POSITIONS = 3
} rins_rotation_scheme_t;

/** Turntable command modes (the TT_COMMAND message of firmware/can/rins.dbc). */
typedef enum {
    RINS_TURNTABLE_STOP = 0,
    RINS_TURNTABLE_RATE = 1,
    RINS_TURNTABLE_POSITION = 2,
    RINS_TURNTABLE_MOVE = 3
} rins_turntable_mode_t;

typedef struct {
    rins_rotation_scheme_t scheme;
    double rate_rad_s;                                  /**< turning rate (sign: sense), 0 < |.| <= 10 rad/s */
    uint32_t turns_per_reversal;                        /**< REVERSING: [1, 1000] */
    double positions_rad[RINS_ROTATION_MAX_POSITIONS];  /**< POSITIONS: the stops */
    uint32_t n_positions;                               /**< POSITIONS: [1, 8] */
    double dwell_s;                                     /**< POSITIONS: rest at each stop, [0, 86400] s */
} rins_rotation_config_t;

typedef struct {
    rins_turntable_mode_t mode;
    double rate_rad_s;
    double angle_rad;  /**< POSITION: target; MOVE: relative angle */
} rins_turntable_command_t;

/** Scheme state; fields are private. */
typedef struct {
    rins_rotation_config_t config;
    int running;                   /**< 0 after rins_rotation_set_running(.., 0) */
    int command_pending;           /**< a command is to be (re)issued */
    int moving;                    /**< a MOVE is under way */
    uint32_t index;                /**< POSITIONS: stop we are at; REVERSING: leg count */
    double move_target_rad;        /**< travelled angle at which the move is done */
    double travelled_rad;          /**< unwrapped encoder angle since init */
    double last_encoder_rad;
    double dwell_until_s;
    double move_deadline_s;        /**< a move not confirmed by then is taken as done */
    uint32_t rest_steps;           /**< consecutive steps settled at the move's target */
    int have_encoder;
    rins_turntable_command_t last;
} rins_rotation_t;

/** Validates the configuration (RINS_ERR_ROTATION_* naming the field) and
 *  starts the scheme: the first update returns its first command. */
int rins_rotation_init(rins_rotation_t *rotation, const rins_rotation_config_t *config);

/**
 * One step: given the time and the encoder angle at the step's end, returns
 * 1 and fills *command when a command is to be sent now, else 0.
 */
int rins_rotation_update(rins_rotation_t *rotation, double time_s, double encoder_angle_rad,
                         rins_turntable_command_t *command);

/** Stops (running = 0: a STOP command follows) or resumes the scheme. */
void rins_rotation_set_running(rins_rotation_t *rotation, int running);

/** The last command issued. */
rins_turntable_command_t rins_rotation_last_command(const rins_rotation_t *rotation);

#ifdef __cplusplus
}
#endif

#endif /* RINS_ROTATION_H */

/*
 * fw_app.h — the firmware's portable application: CAN frames in, navigation
 * steps, turntable commands, acknowledgements, status and telemetry out.
 *
 * No I/O here, and no clock: fw_app_on_frame() turns one received frame
 * into work and fills an outbox (CAN frames to send, STATUSTEXT lines,
 * telemetry due), which the platform's main loop sends (the Linux target:
 * platform/linux/main.c); the wall time comes in as an argument.  That keeps
 * the lock-step protocol and every fault rule testable without sockets, and
 * the same objects run on every platform.  No heap, no globals.
 *
 * Bounded time (libcanard style): every call takes at most
 * FW_APP_MAX_STEPS_PER_CALL navigation steps, and fewer when the outbox
 * fills (a step may add a TT_COMMAND, status frames and a telemetry item);
 * the rest of the work (a gap being filled, samples released by a full
 * reorder buffer, the tail at run end) waits for the next call: the
 * platform calls fw_app_poll() while fw_app_pending() says so, draining the
 * outbox, sending acks and serving MAVLink in between.  One frame thus never
 * costs more than FW_APP_MAX_STEPS_PER_CALL steps (about 30 us on the Linux
 * target), however far its sequence number jumps.  While a frame waits for
 * room in the reorder buffer fw_app_ready() is 0: the platform then leaves
 * further frames in its receive queue (back-pressure; the lock-step window
 * bounds them) and polls until it is 1 again.
 *
 * Lock-step protocol (docs/can.md): the simulator sends TT_ENCODER(k) and
 * IMU_SAMPLE(k); each IMU sample is one navigation step; FW_ACK(k) says
 * every sample up to k is consumed (sent once per batch of input read).
 * Before the first sample the firmware announces itself with TT_COMMAND(0)
 * (its first turntable command) and FW_ACK(0), repeated until the first
 * sample arrives.
 *
 * Re-sequencing (fw_reorder.h): frames of one sample may arrive in any
 * order, split over datagrams, delayed, duplicated or interleaved with other
 * traffic.  IMU samples and encoder readings are filed by their seq in a
 * reorder buffer of link.reorder_depth samples; sample k is stepped when its
 * IMU sample and its encoder reading are both in and every sample before it
 * is stepped.  A sample that arrives before its predecessor waits (counted
 * as reordered, absorbed: FW_STATUS2 imu_reordered, no fault); a missing
 * frame is declared only when the buffer is full (a frame arrives
 * link.reorder_depth samples ahead), when the oldest frame waiting is older
 * than link.reorder_timeout_s of wall time, or at the run's end.
 *
 * Faults, each detected, counted (FW_STATUS), flagged (FW_ACK.faults,
 * SYS_STATUS) and announced once in STATUSTEXT, and survived:
 *   IMU gap         samples missing (declared as above): each is stepped with
 *                   the previous increments (the core's hold) so the time base
 *                   stays right; a jump beyond link.max_gap_steps past the
 *                   buffer resynchronises instead;
 *   IMU duplicate   a sample already in the buffer or stepped: dropped,
 *                   re-acknowledged;
 *   IMU out of order a sample arriving after it was declared missing and
 *                   filled (or too old to tell): dropped;
 *   IMU timeout     no sample for link.imu_timeout_s of wall time while none
 *                   waits in the reorder buffer (late; frames waiting for a
 *                   missing one make it missing instead, after
 *                   link.reorder_timeout_s);
 *   encoder stale   no TT_ENCODER for the sample (declared like a gap, the
 *                   reading matched by seq, never by arrival order): the core
 *                   extrapolates;
 *   encoder jump    a reading farther than link.encoder_jump_rad from the
 *                   prediction (last accepted reading and rate): rejected,
 *                   the core extrapolates; after link.encoder_stale_steps
 *                   rejections in a row the reading becomes the reference;
 *   unknown frame   an identifier not in the DBC (for this node);
 *   malformed frame a known identifier with the wrong length or not FD;
 *   navigation invalid the core refused a step whose state would be NaN or
 *                   diverged (it keeps the last valid one): after 1 s of
 *                   them in a row the navigation is re-initialised from the
 *                   configuration (fw_app_recovery.c).
 * The link's own counters below the frames (malformed datagrams, foreign
 * senders, ...) come from the platform (fw_app_set_link_stats_source) and go
 * out in FW_LINK_STATUS with FW_STATUS (fw_app_link.c).
 */
#ifndef FW_APP_H
#define FW_APP_H

#include <stddef.h>
#include <stdint.h>

#include "fw_config.h"
#include "rins/rins_ins.h"
#include "fw_reorder.h"
#include "rins/rins_nav.h"
#include "rins/rins_rotation.h"
#include "rins/rins_telemetry.h"
#include "rins_can_frame.h"

/* Fault bits (FW_ACK.faults; docs/can.md). */
#define FW_FAULT_IMU_GAP 0x0001u
#define FW_FAULT_IMU_DUPLICATE 0x0002u
#define FW_FAULT_IMU_OUT_OF_ORDER 0x0004u
#define FW_FAULT_IMU_TIMEOUT 0x0008u
#define FW_FAULT_ENCODER_STALE 0x0010u
#define FW_FAULT_ENCODER_JUMP 0x0020u
#define FW_FAULT_UNKNOWN_FRAME 0x0040u
#define FW_FAULT_MALFORMED_FRAME 0x0080u
#define FW_FAULT_IMU_SATURATED 0x0100u
#define FW_FAULT_RESYNC 0x0200u
#define FW_FAULT_ENCODER_FAULT 0x0400u
#define FW_FAULT_SAMPLE_REJECTED 0x0800u
#define FW_FAULT_NAV_INVALID 0x1000u /* the navigation state went NaN / diverged (fw_app_recovery.c) */
#define FW_FAULT_COUNT 13

/* What a telemetry item carries (the MAVLink messages fw_mavlink.h packs for it). */
#define FW_TEL_ATTITUDE 0x01u   /* ATTITUDE, ATTITUDE_QUATERNION */
#define FW_TEL_POSITION 0x02u   /* GLOBAL_POSITION_INT, LOCAL_POSITION_NED */
#define FW_TEL_IMU 0x04u        /* HIGHRES_IMU */
#define FW_TEL_TURNTABLE 0x08u  /* NAMED_VALUE_FLOAT tt_angle, tt_rate */
#define FW_TEL_STATUS 0x10u     /* HEARTBEAT, SYS_STATUS */
#define FW_TEL_ALIGNMENT 0x20u  /* ESTIMATOR_STATUS; self-aligning: NAMED_VALUE_FLOAT hdg_sig, tilt_sig, biases */

/* ESTIMATOR_STATUS_FLAGS bits the app sets (the MAVLink common set; fw_mavlink.c
 * checks them against the generated enum). */
#define FW_ESTIMATOR_ATTITUDE 0x0001u
#define FW_ESTIMATOR_VELOCITY_HORIZ 0x0002u
#define FW_ESTIMATOR_VELOCITY_VERT 0x0004u
#define FW_ESTIMATOR_POS_HORIZ_REL 0x0008u
#define FW_ESTIMATOR_POS_HORIZ_ABS 0x0010u
#define FW_ESTIMATOR_POS_VERT_ABS 0x0020u
#define FW_ESTIMATOR_CONST_POS_MODE 0x0080u

/* Innovation check threshold of ESTIMATOR_STATUS's test ratios, in sigmas:
 * ratio = |innovation| / (gate sqrt(innovation variance)).  The filter itself
 * gates nothing; a ratio above 1 is announced once (the message asks for it). */
#define FW_INNOVATION_GATE_SIGMAS 5.0

/* MAV_STATE values of HEARTBEAT.system_status (the MAVLink common set;
 * fw_mavlink.c checks them against the generated enum). */
#define FW_STATE_BOOT 1u
#define FW_STATE_CALIBRATING 2u
#define FW_STATE_STANDBY 3u
#define FW_STATE_ACTIVE 4u
#define FW_STATE_CRITICAL 5u

#define FW_OUTBOX_FRAMES 64
#define FW_OUTBOX_TEXTS 8
#define FW_OUTBOX_TELEMETRY 4
#define FW_TEXT_LEN 200 /* STATUSTEXT goes out in chunks of 50 (fw_mavlink.h) */

/** The INS's alignment status at a telemetry instant, in MAVLink's units
 *  (fw_app_align.c): what ESTIMATOR_STATUS and the NAMED_VALUE_FLOATs carry. */
typedef struct {
    uint8_t self_align;          /* start-up SELF_ALIGN: the NAMED_VALUE_FLOATs are sent */
    uint8_t phase;               /* rins_ins_phase_t */
    uint16_t estimator_flags;    /* FW_ESTIMATOR_* */
    float vel_ratio;             /* innovation test ratios (0: no measurement in force) */
    float pos_horiz_ratio;
    float pos_vert_ratio;
    float pos_horiz_accuracy_m;  /* the filter's 1-sigma, sqrt(P_EE + P_NN); NaN when it does not run */
    float pos_vert_accuracy_m;
    float heading_sigma_deg;     /* NaN before the filter starts */
    float tilt_sigma_deg;
    float gyro_bias_deg_h[3];    /* estimates fed into the compensation, s frame */
    float accel_bias_mgal[3];
} fw_alignment_telemetry_t;

/** The most navigation steps one call (fw_app_on_frame, fw_app_poll) takes. */
#define FW_APP_MAX_STEPS_PER_CALL 32u

typedef struct {
    uint32_t kinds;  /* FW_TEL_* */
    uint16_t faults; /* for SYS_STATUS: every fault since the last status item */
    rins_telemetry_t telemetry;
    fw_alignment_telemetry_t alignment; /* FW_TEL_ALIGNMENT */
} fw_telemetry_item_t;

typedef struct {
    uint8_t severity;  /* MAV_SEVERITY_* */
    char text[FW_TEXT_LEN + 1];
} fw_text_t;

/** Work for the platform after handling input.  Overflow is counted, not lost silently. */
typedef struct {
    rins_can_frame_t frames[FW_OUTBOX_FRAMES];
    size_t n_frames;
    fw_text_t texts[FW_OUTBOX_TEXTS];
    size_t n_texts;
    fw_telemetry_item_t telemetry[FW_OUTBOX_TELEMETRY];
    size_t n_telemetry;
    uint32_t overflow;
} fw_outbox_t;

typedef struct {
    uint32_t imu_received;
    uint32_t imu_missing;
    uint32_t imu_duplicate;
    uint32_t imu_out_of_order;
    uint32_t imu_timeouts;
    uint32_t imu_saturated;
    uint32_t resyncs;
    uint32_t encoder_stale;
    uint32_t encoder_jump;
    uint32_t encoder_faults;
    uint32_t unknown_frames;
    uint32_t malformed_frames;
    uint32_t steps;
    uint32_t samples_rejected;
    uint32_t frames_sent;
    uint32_t outbox_overflow;
    uint32_t nav_invalid;       /* steps the core refused to commit (RINS_ERR_STATE_INVALID) */
    uint32_t nav_reinits;       /* re-initialisations from the configuration after them */
    uint32_t imu_reordered;  /* IMU samples that arrived before a predecessor: put back in order */
} fw_counters_t;

/** Counters of the platform's CAN link, below the frames the app sees
 *  (the transport's datagrams or reads; rins_can.h's rins_can_stats_t on
 *  Linux), saturated to 32 bits.  Reported in FW_LINK_STATUS. */
typedef struct {
    uint32_t rx_malformed;  /* dropped as malformed */
    uint32_t rx_foreign;    /* from another sender, RTR and error frames */
    uint32_t rx_seq_gaps;   /* transport sequence gaps */
    uint32_t tx_errors;     /* sends that finally failed */
    uint32_t tx_retries;    /* retries after a full queue */
} fw_link_stats_t;

/** The platform's function that fills *stats (the app has no I/O of its own). */
typedef void (*fw_link_stats_source_t)(void *context, fw_link_stats_t *stats);

typedef struct {
    fw_config_t config;
    rins_ins_t ins;                    /* the INS: start-up mode, alignment, navigation (rins_ins.h) */
    rins_rotation_t rotation;
    rins_telemetry_origin_t origin;
    /* sample sequence: the reorder buffer; last_seq = every sample up to it stepped */
    int started;
    int ended;
    uint32_t last_seq;
    fw_reorder_t reorder;
    uint32_t highest_imu_seq;     /* the highest IMU seq received (valid once started) */
    int have_imu_seq;
    int reorder_announced;
    /* a frame waiting for room in the reorder buffer (fw_app_ready() == 0) */
    int parked;
    int parked_is_imu;
    uint32_t parked_seq;
    fw_reorder_slot_t parked_frame;
    int resync_pending;           /* parked frame too far ahead: release what is kept, then jump */
    /* run end asked for (HOST_CONTROL run end): release through end_seq, then report */
    int end_pending;
    int end_fill;                 /* fill the missing tail (0: too far, only release what is kept) */
    uint32_t end_seq;
    /* encoder */
    int have_used_encoder;
    double last_used_encoder_rad;
    double encoder_rate_step_rad;      /* accepted change per step */
    uint32_t encoder_steps_since_used;
    uint32_t encoder_rejected_in_row;
    uint32_t encoder_missed;
    /* turntable command issued before the first sample (re-sent until it starts) */
    rins_can_frame_t hello[2];
    /* faults */
    uint16_t faults_step;       /* set while handling the current step */
    uint16_t faults_since_ack;
    uint16_t faults_announced;
    uint16_t faults_since_status;
    int ack_pending;
    uint16_t commands_issued;  /* TT_COMMANDs issued at steps (FW_ACK.commands) */
    int timeout_active;
    double last_imu_wall_s;
    /* periods in steps (0: off) */
    uint32_t every_attitude;
    uint32_t every_position;
    uint32_t every_imu;
    uint32_t every_turntable;
    uint32_t every_status;
    uint32_t every_can_status;
    uint32_t every_alignment;
    /* alignment reporting (fw_app_align.c) */
    uint32_t announced_phase;          /* the phase last announced in STATUSTEXT, or FW_PHASE_NONE */
    int innovation_warned;             /* an innovation test ratio above 1 was announced */
    fw_counters_t counters;
    /* link counters (fw_app_link.c) and navigation recovery (fw_app_recovery.c) */
    fw_link_stats_source_t link_stats_source;
    void *link_stats_context;
    uint32_t nav_invalid_in_row;
} fw_app_t;

/** Validates the configuration (core and rotation init) and prepares the
 *  start-up frames.  Returns 0, or -1 with "field: allowed range" in error. */
int fw_app_init(fw_app_t *app, const fw_config_t *config, char *error, size_t error_size);

/** The frames announcing the firmware before the first sample: TT_COMMAND(0), FW_ACK(0). */
void fw_app_hello(const fw_app_t *app, fw_outbox_t *out);

/** Handles one received CAN frame at wall time now_s, then steps what is
 *  ready (at most FW_APP_MAX_STEPS_PER_CALL); returns the navigation steps
 *  taken.  Call it only while fw_app_ready() is 1 (a frame given otherwise
 *  is counted as an outbox overflow and dropped). */
uint32_t fw_app_on_frame(fw_app_t *app, const rins_can_frame_t *frame, double now_s, fw_outbox_t *out);

/** 1 when the app takes a frame now; 0 while a frame waits for room in the
 *  reorder buffer (keep the next frames queued and call fw_app_poll()). */
int fw_app_ready(const fw_app_t *app);

/** 1 when work is left that needs no new input (call fw_app_poll() again
 *  without waiting): a parked frame, a run end being completed, or a head
 *  sample that can be stepped now. */
int fw_app_pending(const fw_app_t *app);

/** The acknowledgement of the samples consumed since the last one (one
 *  cumulative FW_ACK for everything read in one go, not one per sample:
 *  the lock-step window only needs the last sequence consumed). */
void fw_app_flush_ack(fw_app_t *app, fw_outbox_t *out);

/** Periodic work at wall time now_s: the IMU timeout, samples waiting longer
 *  than link.reorder_timeout_s declared, and work left by earlier calls, at
 *  most FW_APP_MAX_STEPS_PER_CALL steps; returns the steps taken. */
uint32_t fw_app_poll(fw_app_t *app, double now_s, fw_outbox_t *out);

/** Re-initialises the navigation from the configured initial state at the
 *  current encoder angle (MAVLink navigation reset): a self-aligning INS
 *  starts its alignment again with the plan in force; the step count goes on. */
int fw_app_reset_navigation(fw_app_t *app);

/** HEARTBEAT.system_status (MAV_STATE), the one place it is decided, the
 *  first that holds: CRITICAL when `healthy` is 0 (SYS_STATUS health short of
 *  what is present: a fault active or since the last status); BOOT before
 *  anything went out on CAN (no TT_COMMAND(0) yet); STANDBY announced but no
 *  samples yet, or the run has ended; CALIBRATING while the INS aligns itself
 *  (phase COARSE or FINE); ACTIVE navigating. */
uint8_t fw_app_system_status(const fw_app_t *app, int healthy);

/** FW_STATUS and FW_STATUS2 now (end of run, or on request). */
void fw_app_status_frames(fw_app_t *app, fw_outbox_t *out);

/** Faults active now: in the last step, since the last ack, or a timeout under way. */
uint16_t fw_app_faults(const fw_app_t *app);

/* ------------------------------------------------- link counters (fw_app_link.c) */

/** Tells the app where the link counters come from (NULL: none, all zero);
 *  it reads them when it sends FW_LINK_STATUS (with FW_STATUS). */
void fw_app_set_link_stats_source(fw_app_t *app, fw_link_stats_source_t source, void *context);

/** The link counters now (zeros without a source). */
void fw_app_link_stats(const fw_app_t *app, fw_link_stats_t *stats);

/** Saturates a 64-bit counter to 32 bits (what the reports carry). */
uint32_t fw_app_saturate_u32(uint64_t value);

/* ----------------------------------------------------------- parameters */

#define FW_PARAM_NAME_LEN 16

/** Number of MAVLink parameters. */
uint16_t fw_app_param_count(void);

/** Name (NUL-terminated, <= 16 chars) and value of parameter `index`; 0 or -1. */
int fw_app_param_get(const fw_app_t *app, uint16_t index, char name[FW_PARAM_NAME_LEN + 1], float *value);

/** Index of the parameter called `name`, or -1. */
int fw_app_param_find(const char *name);

/** Sets a parameter (rotation scheme and rate, telemetry rates, alignment
 *  plan; the calibration parameters are read-only); 0, or -1 if the value is
 *  out of range or read-only (the parameter keeps its value). */
int fw_app_param_set(fw_app_t *app, uint16_t index, float value);

/* MAVLink commands (COMMAND_LONG): */
#define FW_CMD_ROTATION 31010u  /* MAV_CMD_USER_1: param1 = 1 start, 0 stop the rotation scheme */
#define FW_CMD_NAV_RESET 31011u /* MAV_CMD_USER_2: navigation reset */

/** Executes a command; returns a MAV_RESULT (0 accepted, 2 denied, 3 unsupported, 4 failed). */
uint8_t fw_app_command(fw_app_t *app, uint16_t command, float param1, fw_outbox_t *out);

#endif /* FW_APP_H */

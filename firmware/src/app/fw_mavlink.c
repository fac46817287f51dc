/*
 * fw_mavlink.c — the MAVLink component's way out: the one stream every
 * message takes, telemetry, status and texts (see fw_mavlink.h; receiving:
 * fw_mavlink_rx.c, signing: fw_mavlink_signing.c).
 */
#include "fw_mavlink.h"

#include <string.h>

#include "fw_mavlink_internal.h"

/* The app's copies of MAVLink constants (it does not include the generated
 * headers) must be MAVLink's: a mismatch is a compile error (negative size). */
typedef char fw_state_values_are_mavlinks[(FW_STATE_BOOT == MAV_STATE_BOOT && FW_STATE_CALIBRATING == MAV_STATE_CALIBRATING &&
                                           FW_STATE_STANDBY == MAV_STATE_STANDBY &&
                                           FW_STATE_ACTIVE == MAV_STATE_ACTIVE &&
                                           FW_STATE_CRITICAL == MAV_STATE_CRITICAL)
                                              ? 1
                                              : -1];
typedef char fw_estimator_flags_are_mavlinks[(FW_ESTIMATOR_ATTITUDE == ESTIMATOR_ATTITUDE &&
                                              FW_ESTIMATOR_VELOCITY_HORIZ == ESTIMATOR_VELOCITY_HORIZ &&
                                              FW_ESTIMATOR_VELOCITY_VERT == ESTIMATOR_VELOCITY_VERT &&
                                              FW_ESTIMATOR_POS_HORIZ_REL == ESTIMATOR_POS_HORIZ_REL &&
                                              FW_ESTIMATOR_POS_HORIZ_ABS == ESTIMATOR_POS_HORIZ_ABS &&
                                              FW_ESTIMATOR_POS_VERT_ABS == ESTIMATOR_POS_VERT_ABS &&
                                              FW_ESTIMATOR_CONST_POS_MODE == ESTIMATOR_CONST_POS_MODE)
                                                 ? 1
                                                 : -1];

int fw_mavlink_init(fw_mavlink_t *mav, uint8_t system_id, uint8_t component_id, uint8_t *stream, size_t capacity,
                    const fw_mavlink_port_t *port)
{
    if (mav == NULL) {
        return FW_MAVLINK_ERR_ARGUMENT;
    }
    memset(mav, 0, sizeof *mav);
    if (stream == NULL || port == NULL || port->send_stream == NULL) {
        return FW_MAVLINK_ERR_ARGUMENT;
    }
    if (capacity < MAVLINK_MAX_PACKET_LEN) {
        return FW_MAVLINK_ERR_CAPACITY;
    }
    mav->port = *port;
    mav->stream = stream;
    mav->stream_capacity = capacity;
    mav->system_id = system_id;
    mav->component_id = component_id;
    return FW_MAVLINK_OK;
}

void fw_mavlink_flush(fw_mavlink_t *mav)
{
    if (mav->stream_len == 0u) {
        return;
    }
    mav->port.send_stream(mav->port.context, mav->stream, mav->stream_len);
    mav->stream_len = 0u;
}

/* Messages are packed back to back into the stream buffer (MAVLink parsers
 * read UDP and UARTs alike as a byte stream), so a fast run sends a few
 * datagrams per telemetry instant instead of ten.  Every message takes this
 * way, in the order it was packed, so the sequence numbers on the wire
 * increase strictly. */
void fw_mavlink_emit(fw_mavlink_t *mav, const mavlink_message_t *msg)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    const uint16_t len = mavlink_msg_to_send_buffer(buf, msg);
    if (mav->stream_len + len > mav->stream_capacity) {
        fw_mavlink_flush(mav);
    }
    memcpy(mav->stream + mav->stream_len, buf, len);
    mav->stream_len += len;
}

void fw_mavlink_reply(fw_mavlink_t *mav, const mavlink_message_t *msg)
{
    fw_mavlink_emit(mav, msg);
    fw_mavlink_flush(mav);
    if (mav->port.send_reply != NULL) {
        uint8_t buf[MAVLINK_MAX_PACKET_LEN];
        const uint16_t len = mavlink_msg_to_send_buffer(buf, msg);
        mav->port.send_reply(mav->port.context, buf, len);
    }
}

void fw_mavlink_stream_message(fw_mavlink_t *mav, const mavlink_message_t *msg)
{
    fw_mavlink_emit(mav, msg);
}

/* A fixed-size MAVLink char field: zero-filled, not necessarily terminated. */
static void fill_field(char *field, size_t size, const char *text, size_t n)
{
    memset(field, 0, size);
    memcpy(field, text, (n < size) ? n : size);
}

/* A text of up to 50 characters is one STATUSTEXT with id 0.  A longer one
 * goes in chunks of 50 with a common non-zero id and chunk_seq 0, 1, ...;
 * a receiver takes a chunk shorter than 50 as the last, so a length that is
 * a multiple of 50 ends with an empty chunk (MAVLink's STATUSTEXT). */
void fw_mavlink_pack_text(fw_mavlink_t *mav, uint8_t severity, const char *text)
{
    const size_t chunk = MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN;
    size_t n = strlen(text);
    size_t offset = 0u;
    uint8_t seq = 0u;
    uint16_t id = 0u;
    if (n > FW_TEXT_LEN) {
        n = FW_TEXT_LEN;
    }
    if (n > chunk) {
        mav->text_id = (uint8_t)((mav->text_id == 255u) ? 1u : mav->text_id + 1u);
        id = mav->text_id;
    }
    do {
        mavlink_message_t msg;
        char field[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN];
        const size_t part = (n - offset < chunk) ? n - offset : chunk;
        /* The pack function copies the whole field: give it a full-size buffer. */
        fill_field(field, sizeof field, text + offset, part);
        (void)mavlink_msg_statustext_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg, severity,
                                                 field, id, seq);
        fw_mavlink_emit(mav, &msg);
        offset += part;
        ++seq;
        if (part < chunk) {
            break;
        }
    } while (id != 0u);
}

void fw_mavlink_pack_telemetry(fw_mavlink_t *mav, const fw_app_t *app, const fw_telemetry_item_t *item)
{
    const rins_telemetry_t *t = &item->telemetry;
    mavlink_message_t msg;
    if ((item->kinds & FW_TEL_ATTITUDE) != 0u) {
        const float repr_offset[4] = {0.0f, 0.0f, 0.0f, 0.0f};
        (void)mavlink_msg_attitude_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg, t->time_boot_ms,
                                               t->roll_rad, t->pitch_rad, t->yaw_rad, t->roll_rate_rad_s,
                                               t->pitch_rate_rad_s, t->yaw_rate_rad_s);
        fw_mavlink_emit(mav, &msg);
        (void)mavlink_msg_attitude_quaternion_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                          t->time_boot_ms, t->q_frd_ned[0], t->q_frd_ned[1],
                                                          t->q_frd_ned[2], t->q_frd_ned[3], t->roll_rate_rad_s,
                                                          t->pitch_rate_rad_s, t->yaw_rate_rad_s, repr_offset);
        fw_mavlink_emit(mav, &msg);
    }
    if ((item->kinds & FW_TEL_POSITION) != 0u) {
        (void)mavlink_msg_global_position_int_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                          t->time_boot_ms, t->lat_e7, t->lon_e7, t->alt_mm,
                                                          t->relative_alt_mm, t->vx_cm_s, t->vy_cm_s, t->vz_cm_s,
                                                          t->heading_cdeg);
        fw_mavlink_emit(mav, &msg);
        (void)mavlink_msg_local_position_ned_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                         t->time_boot_ms, t->x_m, t->y_m, t->z_m, t->vx_m_s, t->vy_m_s,
                                                         t->vz_m_s);
        fw_mavlink_emit(mav, &msg);
    }
    if ((item->kinds & FW_TEL_IMU) != 0u) {
        /* fields_updated: acc and gyro (bits 0..5) */
        (void)mavlink_msg_highres_imu_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                  (uint64_t)t->time_boot_ms * 1000u, t->acc_frd_m_s2[0],
                                                  t->acc_frd_m_s2[1], t->acc_frd_m_s2[2], t->gyro_frd_rad_s[0],
                                                  t->gyro_frd_rad_s[1], t->gyro_frd_rad_s[2], 0.0f, 0.0f, 0.0f, 0.0f,
                                                  0.0f, 0.0f, 0.0f, 0x003Fu, 0u);
        fw_mavlink_emit(mav, &msg);
    }
    if ((item->kinds & FW_TEL_TURNTABLE) != 0u) {
        char name[MAVLINK_MSG_NAMED_VALUE_FLOAT_FIELD_NAME_LEN];
        fill_field(name, sizeof name, "tt_angle", 8u);
        (void)mavlink_msg_named_value_float_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                        t->time_boot_ms, name, t->turntable_angle_deg);
        fw_mavlink_emit(mav, &msg);
        fill_field(name, sizeof name, "tt_rate", 7u);
        (void)mavlink_msg_named_value_float_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                        t->time_boot_ms, name, t->turntable_rate_deg_s);
        fw_mavlink_emit(mav, &msg);
    }
    if ((item->kinds & FW_TEL_STATUS) != 0u) {
        fw_mavlink_pack_status(mav, app, item->faults);
        fw_mavlink_pack_link_status(mav, app, t->time_boot_ms);
    }
    if ((item->kinds & FW_TEL_ALIGNMENT) != 0u) {
        fw_mavlink_pack_alignment(mav, t->time_boot_ms, &item->alignment);
    }
}

static void named_value(fw_mavlink_t *mav, uint32_t time_boot_ms, const char *text, float value)
{
    mavlink_message_t msg;
    char name[MAVLINK_MSG_NAMED_VALUE_FLOAT_FIELD_NAME_LEN];
    fill_field(name, sizeof name, text, strlen(text));
    (void)mavlink_msg_named_value_float_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                    time_boot_ms, name, value);
    fw_mavlink_emit(mav, &msg);
}

void fw_mavlink_pack_alignment(fw_mavlink_t *mav, uint32_t time_boot_ms, const fw_alignment_telemetry_t *a)
{
    mavlink_message_t msg;
    static const char *const gyro_names[3] = {"gbias_x", "gbias_y", "gbias_z"};
    static const char *const accel_names[3] = {"abias_x", "abias_y", "abias_z"};
    int i;
    /* no magnetometer, terrain or airspeed: their ratios are 0 */
    (void)mavlink_msg_estimator_status_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                   (uint64_t)time_boot_ms * 1000u, a->estimator_flags, a->vel_ratio,
                                                   a->pos_horiz_ratio, a->pos_vert_ratio, 0.0f, 0.0f, 0.0f,
                                                   a->pos_horiz_accuracy_m, a->pos_vert_accuracy_m);
    fw_mavlink_emit(mav, &msg);
    if (!a->self_align) {
        return;
    }
    named_value(mav, time_boot_ms, "hdg_sig", a->heading_sigma_deg);
    named_value(mav, time_boot_ms, "tilt_sig", a->tilt_sigma_deg);
    for (i = 0; i < 3; ++i) {
        named_value(mav, time_boot_ms, gyro_names[i], a->gyro_bias_deg_h[i]);
    }
    for (i = 0; i < 3; ++i) {
        named_value(mav, time_boot_ms, accel_names[i], a->accel_bias_mgal[i]);
    }
}

/* ------------------------------------------------------------------ status */

#define SENSORS_IMU (MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL)
#define SENSORS_TURNTABLE MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
#define SENSORS_LINK MAV_SYS_STATUS_SENSOR_RC_RECEIVER
#define SENSORS_NAV MAV_SYS_STATUS_AHRS
#define SENSORS_PRESENT (SENSORS_IMU | SENSORS_TURNTABLE | SENSORS_LINK | SENSORS_NAV)
/* No geofence here, none breached: its health bit is set, as autopilots do
 * (MAVProxy announces "fence breach" when it is clear). */
#define SENSORS_HEALTHY (SENSORS_PRESENT | MAV_SYS_STATUS_GEOFENCE)

/* SYS_STATUS health: the sensors the faults touch are unhealthy. */
static uint32_t health_of(uint16_t faults)
{
    uint32_t health = SENSORS_HEALTHY;
    if ((faults & (FW_FAULT_IMU_SATURATED | FW_FAULT_SAMPLE_REJECTED)) != 0u) {
        health &= ~(uint32_t)SENSORS_IMU;
    }
    if ((faults & (FW_FAULT_ENCODER_STALE | FW_FAULT_ENCODER_JUMP | FW_FAULT_ENCODER_FAULT)) != 0u) {
        health &= ~(uint32_t)SENSORS_TURNTABLE;
    }
    if ((faults & (FW_FAULT_IMU_GAP | FW_FAULT_IMU_DUPLICATE | FW_FAULT_IMU_OUT_OF_ORDER | FW_FAULT_IMU_TIMEOUT |
                   FW_FAULT_UNKNOWN_FRAME | FW_FAULT_MALFORMED_FRAME | FW_FAULT_RESYNC)) != 0u) {
        health &= ~(uint32_t)SENSORS_LINK;
    }
    if ((faults & FW_FAULT_NAV_INVALID) != 0u) {
        health &= ~(uint32_t)SENSORS_NAV;
    }
    return health;
}

/* The state itself is the app's (fw_app_system_status); here only what
 * "healthy" means in SYS_STATUS terms. */
uint8_t fw_mavlink_system_status(const fw_app_t *app, uint16_t faults)
{
    return fw_app_system_status(app, health_of(faults) == SENSORS_HEALTHY);
}

static uint16_t clip16(uint32_t v)
{
    return (v > 65535u) ? 65535u : (uint16_t)v;
}

static void pack_named_int(fw_mavlink_t *mav, uint32_t time_boot_ms, const char *name, uint32_t value)
{
    mavlink_message_t msg;
    char field[MAVLINK_MSG_NAMED_VALUE_INT_FIELD_NAME_LEN];
    fill_field(field, sizeof field, name, strlen(name));
    (void)mavlink_msg_named_value_int_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                  time_boot_ms, field,
                                                  (value > 0x7FFFFFFFu) ? 0x7FFFFFFF : (int32_t)value);
    fw_mavlink_emit(mav, &msg);
}

void fw_mavlink_pack_status(fw_mavlink_t *mav, const fw_app_t *app, uint16_t faults)
{
    mavlink_message_t msg;
    const fw_counters_t *c = &app->counters;
    const uint32_t health = health_of(faults);
    const uint32_t received = c->imu_received + c->imu_missing;
    fw_link_stats_t link_stats;
    (void)mavlink_msg_heartbeat_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg, FW_MAVLINK_TYPE,
                                            FW_MAVLINK_AUTOPILOT, 0u, 0u, fw_mavlink_system_status(app, faults));
    fw_mavlink_emit(mav, &msg);
    fw_app_link_stats(app, &link_stats);
    (void)mavlink_msg_sys_status_pack_status(
        mav->system_id, mav->component_id, &mav->tx_status, &msg, SENSORS_PRESENT, SENSORS_PRESENT, health, 0u,
        UINT16_MAX, -1, -1,
        /* drop_rate_comm in centi-percent of samples */
        clip16(received == 0u ? 0u : (uint32_t)((10000.0 * (double)c->imu_missing) / (double)received)),
        /* errors_comm: bad frames, and bad or foreign datagrams below them */
        clip16(c->malformed_frames + c->unknown_frames + link_stats.rx_malformed + link_stats.rx_foreign),
        clip16(c->imu_missing), clip16(c->imu_duplicate + c->imu_out_of_order),
        clip16(c->encoder_stale + c->encoder_jump + c->encoder_faults), clip16(c->imu_timeouts), 0u, 0u, 0u);
    fw_mavlink_emit(mav, &msg);
    if (mav->signing_on) {
        const uint32_t time_boot_ms = rins_telemetry_time_boot_ms((double)c->steps * app->config.nav.step_s);
        pack_named_int(mav, time_boot_ms, "sig_unsign", mav->rejected_unsigned);
        pack_named_int(mav, time_boot_ms, "sig_badsig", mav->rejected_bad_signature);
    }
}

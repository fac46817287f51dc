/*
 * rins_telemetry.h — the navigation solution in the units and frames MAVLink
 * carries: NED / FRD, degrees * 1e7, millimetres, centimetres per second,
 * single-precision floats.  Pure computation, so that the firmware's
 * telemetry and a SIL run (through the shared library) convert the same
 * solution to the same bits.
 *
 * Frames: MAVLink attitude is body FRD relative to NED (the internal frames
 * are RFU / ENU, docs/frames.md).  HIGHRES_IMU carries the compensated IMU
 * data turned into the vehicle body frame with the encoder angle (so the
 * table's own rotation is removed from the rates).  Heights are ellipsoidal
 * (WGS-84), not above mean sea level.  The local NED position is relative to
 * the initial position, by the local radii of curvature there.
 */
#ifndef RINS_TELEMETRY_H
#define RINS_TELEMETRY_H

#include <stdint.h>

#include "rins/rins_nav.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The point LOCAL_POSITION_NED is relative to. */
typedef struct {
    double latitude_rad;
    double longitude_rad;
    double height_m;
} rins_telemetry_origin_t;

typedef struct {
    uint32_t time_boot_ms;     /**< simulated time: steps * step (rins_telemetry_time_boot_ms: wraps after 49.7 days) */
    /* ATTITUDE */
    float roll_rad;
    float pitch_rad;
    float yaw_rad;
    float roll_rate_rad_s;
    float pitch_rate_rad_s;
    float yaw_rate_rad_s;
    /* ATTITUDE_QUATERNION: FRD -> NED, (w, x, y, z) */
    float q_frd_ned[4];
    /* GLOBAL_POSITION_INT */
    int32_t lat_e7;
    int32_t lon_e7;
    int32_t alt_mm;            /**< ellipsoidal height */
    int32_t relative_alt_mm;   /**< above the initial height */
    int16_t vx_cm_s;           /**< north */
    int16_t vy_cm_s;           /**< east */
    int16_t vz_cm_s;           /**< down */
    uint16_t heading_cdeg;     /**< [0, 35999] */
    /* LOCAL_POSITION_NED */
    float x_m;
    float y_m;
    float z_m;
    float vx_m_s;
    float vy_m_s;
    float vz_m_s;
    /* HIGHRES_IMU (body FRD) */
    float acc_frd_m_s2[3];
    float gyro_frd_rad_s[3];
    /* NAMED_VALUE_FLOAT */
    float turntable_angle_deg;
    float turntable_rate_deg_s;
} rins_telemetry_t;

/** Converts a solution (see the file comment). */
void rins_telemetry_compute(const rins_solution_t *solution, const rins_telemetry_origin_t *origin,
                            rins_telemetry_t *telemetry);

/**
 * MAVLink's time_boot_ms of a time in seconds: round(time_s * 1000) modulo
 * 2^32, i.e. a free-running 32-bit millisecond count that wraps to 0 after
 * 2^32 ms (49.7 days) as it does on any autopilot; 0 for a negative, NaN or
 * infinite time.  Defined for every double (no float -> integer conversion
 * out of range).
 */
uint32_t rins_telemetry_time_boot_ms(double time_s);

#ifdef __cplusplus
}
#endif

#endif /* RINS_TELEMETRY_H */

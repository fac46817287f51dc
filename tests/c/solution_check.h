/*
 * solution_check.h — checks of a navigation solution shared by the C tests
 * and the fuzz targets (no test framework here).
 */
#ifndef RINS_SOLUTION_CHECK_H
#define RINS_SOLUTION_CHECK_H

#include <math.h>

#include "rins/rins_nav.h"

/** 1 if every state quantity of the solution is finite (a NaN or infinite
 *  position, velocity, attitude or encoder angle makes it 0). */
static inline int solution_finite(const rins_solution_t *s)
{
    int ok = isfinite(s->latitude_rad) && isfinite(s->longitude_rad) && isfinite(s->height_m) &&
             isfinite(s->roll_rad) && isfinite(s->pitch_rad) && isfinite(s->yaw_rad) &&
             isfinite(s->encoder_angle_rad);
    int i;
    for (i = 0; i < 3; ++i) {
        ok = ok && isfinite(s->velocity_enu_mps[i]);
    }
    for (i = 0; i < 4; ++i) {
        ok = ok && isfinite(s->q_s_n[i]) && isfinite(s->q_b_n[i]);
    }
    return ok;
}

#endif /* RINS_SOLUTION_CHECK_H */

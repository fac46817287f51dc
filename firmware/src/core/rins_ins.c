/*
 * rins_ins.c — start-up modes and the alignment state machine (see rins_ins.h;
 * the configuration's defaults and the plan's checks: rins_ins_config.c).
 */
#include "rins/rins_ins.h"

#include <stddef.h>

#include "rins_limits.h"

/* ----------------------------------------------------------- initialisation */

static uint64_t steps_of(double time_s, double step_s)
{
    return (uint64_t)floor(time_s / step_s + 0.5);
}

/* Sensor axes -> s: the compensation without the lsb and the bias,
 * M^-1 (I + dC)^-1 (I + dK)^-1 (a sensor-axis error e enters s as W e). */
static rins_mat3_t axes_to_s(const rins_triad_t *triad, const rins_triad_config_t *config)
{
    rins_mat3_t w = triad->counts_to_s;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            w.m[i][j] /= config->lsb[j];
        }
    }
    return w;
}

int rins_ins_init(rins_ins_t *ins, const rins_ins_config_t *config)
{
    int rc;
    int index = -1;
    const rins_alignment_plan_t *p;

    if (ins == NULL || config == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    ins->initialised = 0;
    rc = rins_nav_init(&ins->nav, &config->nav);
    ins->config_error_index = rins_nav_config_error_index(&ins->nav);
    if (rc != RINS_OK) {
        return rc;
    }
    if (config->startup != RINS_STARTUP_GIVEN_ATTITUDE && config->startup != RINS_STARTUP_SELF_ALIGN) {
        return RINS_ERR_STARTUP_MODE;
    }
    ins->startup = config->startup;
    ins->plan = config->alignment;
    ins->latitude_rad = config->nav.latitude_rad;
    ins->longitude_rad = config->nav.longitude_rad;
    ins->height_m = config->nav.height_m;
    ins->gyro_bias_estimate_s = rins_vec3(0.0, 0.0, 0.0);
    ins->accel_bias_estimate_s = rins_vec3(0.0, 0.0, 0.0);
    ins->aux_velocity_up_mps = 0.0;
    ins->aux_height_m = 0.0;
    ins->step_in_filter = 0u;
    ins->filter_in_measurement = 0u;
    ins->phase_start_step = 0u;
    ins->innovation_sigmas[0] = (double)NAN;
    ins->innovation_sigmas[1] = (double)NAN;
    ins->innovation_sigmas[2] = (double)NAN;
    rins_earth_update(&ins->earth, ins->latitude_rad, ins->height_m, rins_vec3(0.0, 0.0, 0.0));
    ins->gyro_axes_to_s = axes_to_s(&ins->nav.gyro, &config->nav.gyro);
    ins->accel_axes_to_s = axes_to_s(&ins->nav.accel, &config->nav.accel);

    if (ins->startup == RINS_STARTUP_GIVEN_ATTITUDE) {
        ins->phase = RINS_PHASE_NAV;
        ins->flags = 0u;
        ins->nav_start_step = 0u;
        ins->filter_started = 0;
        ins->initialised = 1;
        return RINS_OK;
    }

    p = &config->alignment;
    rc = rins_ins_check_plan(p, config->nav.step_s, &index);
    ins->config_error_index = index;
    if (rc != RINS_OK) {
        return rc;
    }
    ins->coarse_steps = steps_of(p->coarse_time_s, config->nav.step_s);
    ins->fine_steps = steps_of(p->fine_time_s, config->nav.step_s);
    ins->fine_min_steps = steps_of(p->fine_min_time_s, config->nav.step_s);
    ins->steps_per_filter = (uint32_t)steps_of(p->filter_period_s, config->nav.step_s);
    ins->filters_per_measurement = (uint32_t)steps_of(p->measurement_period_s, p->filter_period_s);
    {
        /* one epoch a second (or a step, if steps are longer), the Hann
         * window over the planned coarse time */
        const uint64_t per_epoch = steps_of(1.0, config->nav.step_s);
        const uint32_t steps_per_epoch = (uint32_t)((per_epoch > 0u) ? per_epoch : 1u);
        rins_coarse_init(&ins->coarse, config->nav.step_s, ins->latitude_rad, ins->height_m, steps_per_epoch,
                         (uint32_t)(ins->coarse_steps / steps_per_epoch));
    }
    /* At rest at the configured position until the coarse attitude exists. */
    (void)rins_nav_set_state(&ins->nav, ins->nav.q_s_n, rins_vec3(0.0, 0.0, 0.0), ins->latitude_rad,
                             ins->longitude_rad, ins->height_m);
    ins->phase = RINS_PHASE_COARSE;
    ins->flags = RINS_ALIGN_FLAG_SELF_ALIGN;
    ins->nav_start_step = 0u;
    ins->filter_started = 0;
    ins->initialised = 1;
    return RINS_OK;
}

/* ---------------------------------------------------------- the transitions */

static void enter_nav(rins_ins_t *ins, uint32_t flag)
{
    ins->phase = RINS_PHASE_NAV;
    ins->phase_start_step = ins->nav.steps;
    ins->nav_start_step = ins->nav.steps;
    ins->flags |= flag;
    if (ins->plan.after == RINS_AFTER_ALIGN_FREE_INERTIAL) {
        ins->flags &= ~RINS_ALIGN_FLAG_FILTER_RUNNING;
    }
}

/* W diag(v) W^T: per-axis variances (or densities) mapped into s. */
static rins_mat3_t axes_covariance_s(const rins_mat3_t *w, const double v0, const double v1, const double v2)
{
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = w->m[i][0] * v0 * w->m[j][0] + w->m[i][1] * v1 * w->m[j][1] + w->m[i][2] * v2 * w->m[j][2];
        }
    }
    return r;
}

static rins_mat3_t spec_covariance_s(const rins_mat3_t *w, const double sigma[3], double factor)
{
    return axes_covariance_s(w, factor * sigma[0] * sigma[0], factor * sigma[1] * sigma[1],
                             factor * sigma[2] * sigma[2]);
}

static void start_fine(rins_ins_t *ins)
{
    const rins_alignment_plan_t *p = &ins->plan;
    rins_kf_model_t model;
    rins_kf_prior_t prior;
    rins_mat3_t c_s_n;
    const double walk = 2.0 / p->correlation_time_s;
    int i;

    model.gyro_noise_density_s = spec_covariance_s(&ins->gyro_axes_to_s, p->gyro.random_walk, 1.0);
    model.accel_noise_density_s = spec_covariance_s(&ins->accel_axes_to_s, p->accel.random_walk, 1.0);
    model.gyro_bias_walk_density_s = spec_covariance_s(&ins->gyro_axes_to_s, p->gyro.bias_instability, walk);
    model.accel_bias_walk_density_s = spec_covariance_s(&ins->accel_axes_to_s, p->accel.bias_instability, walk);
    model.vertical_free = (ins->nav.vertical_mode == RINS_VERTICAL_FREE);
    model.vertical_coriolis = model.vertical_free;
    prior.attitude_sigma_rad[0] = p->initial_tilt_sigma_rad;
    prior.attitude_sigma_rad[1] = p->initial_tilt_sigma_rad;
    prior.attitude_sigma_rad[2] = p->initial_heading_sigma_rad;
    for (i = 0; i < 3; ++i) {
        prior.velocity_sigma_mps[i] = p->velocity_sigma_mps;
        prior.position_sigma_m[i] = p->displacement_sigma_m;
    }
    prior.gyro_bias_covariance_s = spec_covariance_s(&ins->gyro_axes_to_s, p->gyro.bias_sigma, 1.0);
    prior.accel_bias_covariance_s = spec_covariance_s(&ins->accel_axes_to_s, p->accel.bias_sigma, 1.0);
    c_s_n = rins_dcm_from_quat(ins->nav.q_s_n);
    rins_kf_init(&ins->kf, &model, &prior, &c_s_n);
    ins->filter_started = 1;
    ins->aux_velocity_up_mps = 0.0;
    ins->aux_height_m = 0.0;
    ins->step_in_filter = 0u;
    ins->filter_in_measurement = 0u;
    rins_earth_update(&ins->earth, ins->nav.latitude_rad, ins->nav.height_m, ins->nav.velocity_n);
    ins->phase = RINS_PHASE_FINE;
    ins->phase_start_step = ins->nav.steps;
    ins->flags |= RINS_ALIGN_FLAG_FILTER_RUNNING;
}

/* --------------------------------------------------------------- the phases */

static void coarse_step(rins_ins_t *ins)
{
    rins_coarse_t *c = &ins->coarse;
    const int epoch_end = (c->steps + 1u) % c->steps_per_epoch == 0u;
    const int done = c->steps + 1u >= ins->coarse_steps;
    rins_coarse_step(c, ins->nav.dtheta_previous_s, ins->nav.dv_previous_s);
    if (epoch_end || done) {
        rins_quat_t q = ins->nav.q_s_n;
        if (rins_coarse_solve(c, &q) != 0 && done) {
            ins->flags |= RINS_ALIGN_FLAG_COARSE_FAILED;
        }
        /* the provisional (or final) attitude, at rest at the configured position */
        (void)rins_nav_set_state(&ins->nav, q, rins_vec3(0.0, 0.0, 0.0), ins->latitude_rad, ins->longitude_rad,
                                 ins->height_m);
    }
    if (done) {
        if (ins->fine_steps > 0u) {
            start_fine(ins);
        } else {
            enter_nav(ins, 0u);
        }
    }
}

/* One scalar update; *largest keeps the largest normalised innovation
 * |z - x| / sqrt(P + r) of the group, taken before the update (read only:
 * the filter's arithmetic is the same with or without it). */
static int update(rins_ins_t *ins, int index, double z, double r, double *largest)
{
    const double nu = fabs(z - ins->kf.x[index]) / sqrt(ins->kf.p[index][index] + r);
    if (!(nu <= *largest)) {
        *largest = nu;
    }
    return rins_kf_update(&ins->kf, index, z, r);
}

static void measure(rins_ins_t *ins)
{
    const rins_alignment_plan_t *p = &ins->plan;
    const rins_nav_t *nav = &ins->nav;
    const int hold = (nav->vertical_mode == RINS_VERTICAL_HOLD);
    int rejected = 0;
    if (p->measurements & RINS_ALIGN_MEASURE_VELOCITY) {
        /* zero velocity: the error is the velocity itself */
        const double r = p->velocity_sigma_mps * p->velocity_sigma_mps;
        double *nu = &ins->innovation_sigmas[0];
        *nu = 0.0;
        rejected |= update(ins, RINS_KF_VELOCITY + 0, nav->velocity_n.x, r, nu);
        rejected |= update(ins, RINS_KF_VELOCITY + 1, nav->velocity_n.y, r, nu);
        rejected |= update(ins, RINS_KF_VELOCITY + 2, hold ? ins->aux_velocity_up_mps : nav->velocity_n.z, r, nu);
    }
    if (p->measurements & RINS_ALIGN_MEASURE_DISPLACEMENT) {
        /* zero displacement from the configured (mean) position, in metres */
        const double r = p->displacement_sigma_m * p->displacement_sigma_m;
        const double east = rins_wrap_pi(nav->longitude_rad - ins->longitude_rad) *
                            ins->earth.radius_prime_vertical_plus_height_m * ins->earth.cos_latitude;
        const double north = (nav->latitude_rad - ins->latitude_rad) * ins->earth.radius_meridian_plus_height_m;
        const double up = hold ? ins->aux_height_m : nav->height_m - ins->height_m;
        ins->innovation_sigmas[1] = 0.0;
        ins->innovation_sigmas[2] = 0.0;
        rejected |= update(ins, RINS_KF_POSITION + 0, east, r, &ins->innovation_sigmas[1]);
        rejected |= update(ins, RINS_KF_POSITION + 1, north, r, &ins->innovation_sigmas[1]);
        rejected |= update(ins, RINS_KF_POSITION + 2, up, r, &ins->innovation_sigmas[2]);
    }
    if (rejected) {
        ins->flags |= RINS_ALIGN_FLAG_UPDATE_REJECTED;
    }
}

static rins_vec3_t state_vector(const rins_kf_t *kf, int first)
{
    return rins_vec3(kf->x[first], kf->x[first + 1], kf->x[first + 2]);
}

static void feed_back(rins_ins_t *ins)
{
    const rins_kf_t *kf = &ins->kf;
    const rins_vec3_t dv = state_vector(kf, RINS_KF_VELOCITY);
    const rins_vec3_t dp = state_vector(kf, RINS_KF_POSITION);
    const rins_vec3_t eps = state_vector(kf, RINS_KF_GYRO_BIAS);
    const rins_vec3_t nabla = state_vector(kf, RINS_KF_ACCEL_BIAS);
    rins_mat3_t c_s_n;
    if (rins_nav_correct(&ins->nav, state_vector(kf, RINS_KF_ATTITUDE), dv, dp) != RINS_OK) {
        /* A NaN or diverged estimate: nothing of it is fed back (the biases
         * neither), the errors start again from zero. */
        ins->flags |= RINS_ALIGN_FLAG_UPDATE_REJECTED;
        c_s_n = rins_dcm_from_quat(ins->nav.q_s_n);
        rins_kf_reset_errors(&ins->kf, &c_s_n);
        return;
    }
    rins_nav_correct_biases(&ins->nav, eps, nabla);
    ins->gyro_bias_estimate_s = rins_vec3_add(ins->gyro_bias_estimate_s, eps);
    ins->accel_bias_estimate_s = rins_vec3_add(ins->accel_bias_estimate_s, nabla);
    if (ins->nav.vertical_mode == RINS_VERTICAL_HOLD) {
        ins->aux_velocity_up_mps -= dv.z;
        ins->aux_height_m -= dp.z;
    }
    c_s_n = rins_dcm_from_quat(ins->nav.q_s_n);
    rins_kf_reset_errors(&ins->kf, &c_s_n);
}

static void check_fine_done(rins_ins_t *ins)
{
    const rins_alignment_plan_t *p = &ins->plan;
    const uint64_t elapsed = ins->nav.steps - ins->phase_start_step;
    const int any_threshold = p->heading_sigma_threshold_rad > 0.0 || p->tilt_sigma_threshold_rad > 0.0;
    int met = any_threshold;
    if (p->heading_sigma_threshold_rad > 0.0 &&
        !(rins_kf_sigma(&ins->kf, RINS_KF_ATTITUDE + 2) <= p->heading_sigma_threshold_rad)) {
        met = 0;
    }
    if (p->tilt_sigma_threshold_rad > 0.0 &&
        !(rins_kf_sigma(&ins->kf, RINS_KF_ATTITUDE + 0) <= p->tilt_sigma_threshold_rad &&
          rins_kf_sigma(&ins->kf, RINS_KF_ATTITUDE + 1) <= p->tilt_sigma_threshold_rad)) {
        met = 0;
    }
    if (met && elapsed >= ins->fine_min_steps) {
        enter_nav(ins, RINS_ALIGN_FLAG_THRESHOLDS_MET);
    } else if (elapsed >= ins->fine_steps) {
        enter_nav(ins, any_threshold ? RINS_ALIGN_FLAG_FINE_TIMEOUT : 0u);
    }
}

static void filter_step(rins_ins_t *ins)
{
    rins_nav_t *nav = &ins->nav;
    const double t = nav->step_s;
    const rins_mat3_t c_s_n = rins_dcm_from_quat(nav->q_s_n);
    const rins_vec3_t dv_n = rins_kf_accumulate(&ins->kf, &c_s_n, nav->dv_previous_s, t);

    if (nav->vertical_mode == RINS_VERTICAL_HOLD) {
        /* The filter's own vertical channel (the mechanisation holds v_up = 0):
         * v_up' = f_up - g + v_N^2 / R_M + (2 w cos L + v_E / R_N) v_E. */
        const rins_earth_t *e = &ins->earth;
        const double v_e = nav->velocity_n.x;
        const double v_n = nav->velocity_n.y;
        const double v_old = ins->aux_velocity_up_mps;
        const double coriolis = v_n * v_n / e->radius_meridian_plus_height_m +
                                (2.0 * e->omega_ie_n.y + v_e / e->radius_prime_vertical_plus_height_m) * v_e;
        ins->aux_velocity_up_mps += dv_n.z + (e->gravity_n.z + coriolis) * t;
        ins->aux_height_m += 0.5 * t * (v_old + ins->aux_velocity_up_mps);
    }
    if (++ins->step_in_filter < ins->steps_per_filter) {
        return;
    }
    ins->step_in_filter = 0u;
    rins_earth_update(&ins->earth, nav->latitude_rad, nav->height_m, nav->velocity_n);
    rins_kf_predict(&ins->kf, &ins->earth);
    if (++ins->filter_in_measurement >= ins->filters_per_measurement) {
        ins->filter_in_measurement = 0u;
        measure(ins);
        feed_back(ins);
    }
    if (ins->phase == RINS_PHASE_FINE) {
        check_fine_done(ins);
    }
}

/* ---------------------------------------------------------------- the step */

int rins_ins_step(rins_ins_t *ins, const rins_imu_sample_t *sample)
{
    int rc;
    if (ins == NULL || sample == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    if (!ins->initialised) {
        return RINS_ERR_NOT_INITIALISED;
    }
    rc = rins_nav_step(&ins->nav, sample);
    switch (ins->phase) {
    case RINS_PHASE_COARSE:
        coarse_step(ins);
        break;
    case RINS_PHASE_FINE:
        filter_step(ins);
        break;
    case RINS_PHASE_NAV:
    default:
        if (ins->flags & RINS_ALIGN_FLAG_FILTER_RUNNING) {
            filter_step(ins);
        }
        break;
    }
    return rc;
}

/* ------------------------------------------------------------ the outputs */

void rins_ins_get_solution(const rins_ins_t *ins, rins_solution_t *solution)
{
    rins_nav_get_solution(&ins->nav, solution);
}

void rins_ins_get_status(const rins_ins_t *ins, rins_ins_status_t *status)
{
    const double step = ins->nav.step_s;
    const double unknown = (double)NAN;
    int i;
    int j;
    status->phase = (uint32_t)ins->phase;
    status->flags = ins->flags;
    if (ins->kf.updates_rejected > 0u && ins->filter_started) {
        status->flags |= RINS_ALIGN_FLAG_UPDATE_REJECTED;
    }
    status->phase_time_s = (double)(ins->nav.steps - ins->phase_start_step) * step;
    status->time_to_nav_s = (ins->phase == RINS_PHASE_NAV) ? (double)ins->nav_start_step * step : unknown;
    for (i = 0; i < 3; ++i) {
        const int have = ins->filter_started;
        status->attitude_sigma_rad[i] = have ? rins_kf_sigma(&ins->kf, RINS_KF_ATTITUDE + i) : unknown;
        status->velocity_sigma_mps[i] = have ? rins_kf_sigma(&ins->kf, RINS_KF_VELOCITY + i) : unknown;
        status->position_sigma_m[i] = have ? rins_kf_sigma(&ins->kf, RINS_KF_POSITION + i) : unknown;
        status->gyro_bias_sigma_rad_s[i] = have ? rins_kf_sigma(&ins->kf, RINS_KF_GYRO_BIAS + i) : unknown;
        status->accel_bias_sigma_m_s2[i] = have ? rins_kf_sigma(&ins->kf, RINS_KF_ACCEL_BIAS + i) : unknown;
        for (j = 0; j < 3; ++j) {
            status->attitude_covariance_rad2[i][j] = have ? ins->kf.p[RINS_KF_ATTITUDE + i][RINS_KF_ATTITUDE + j] : unknown;
        }
    }
    status->gyro_bias_estimate_rad_s[0] = ins->gyro_bias_estimate_s.x;
    status->gyro_bias_estimate_rad_s[1] = ins->gyro_bias_estimate_s.y;
    status->gyro_bias_estimate_rad_s[2] = ins->gyro_bias_estimate_s.z;
    status->accel_bias_estimate_m_s2[0] = ins->accel_bias_estimate_s.x;
    status->accel_bias_estimate_m_s2[1] = ins->accel_bias_estimate_s.y;
    status->accel_bias_estimate_m_s2[2] = ins->accel_bias_estimate_s.z;
    status->heading_sigma_rad = status->attitude_sigma_rad[2];
    status->tilt_sigma_rad = ins->filter_started ? fmax(status->attitude_sigma_rad[0], status->attitude_sigma_rad[1])
                                                 : unknown;
    status->filter_updates = ins->filter_started ? ins->kf.updates : 0u;
    status->filter_updates_rejected = ins->filter_started ? ins->kf.updates_rejected : 0u;
    status->velocity_innovation_sigmas = ins->innovation_sigmas[0];
    status->position_horizontal_innovation_sigmas = ins->innovation_sigmas[1];
    status->position_vertical_innovation_sigmas = ins->innovation_sigmas[2];
}

int rins_ins_set_fine_criteria(rins_ins_t *ins, double fine_time_s, double fine_min_time_s,
                               double heading_sigma_threshold_rad, double tilt_sigma_threshold_rad)
{
    rins_alignment_plan_t plan;
    int index = -1;
    int rc;
    if (ins == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    if (!ins->initialised) {
        return RINS_ERR_NOT_INITIALISED;
    }
    plan = ins->plan;
    plan.fine_time_s = fine_time_s;
    plan.fine_min_time_s = fine_min_time_s;
    plan.heading_sigma_threshold_rad = heading_sigma_threshold_rad;
    plan.tilt_sigma_threshold_rad = tilt_sigma_threshold_rad;
    rc = rins_ins_check_plan(&plan, ins->nav.step_s, &index);
    if (rc != RINS_OK) {
        return rc;
    }
    ins->plan = plan;
    ins->fine_steps = steps_of(plan.fine_time_s, ins->nav.step_s);
    ins->fine_min_steps = steps_of(plan.fine_min_time_s, ins->nav.step_s);
    return RINS_OK;
}

uint32_t rins_ins_get_phase(const rins_ins_t *ins)
{
    return (uint32_t)ins->phase;
}

int rins_ins_config_error_index(const rins_ins_t *ins)
{
    return (ins != NULL) ? ins->config_error_index : -1;
}

uint32_t rins_ins_sizeof_config(void)
{
    return (uint32_t)sizeof(rins_ins_config_t);
}

uint32_t rins_ins_sizeof_state(void)
{
    return (uint32_t)sizeof(rins_ins_t);
}

uint32_t rins_ins_sizeof_status(void)
{
    return (uint32_t)sizeof(rins_ins_status_t);
}

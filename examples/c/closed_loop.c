/*
 * closed_loop.c: a symosc-generated controller driving a MuJoCo plant, without Python.
 *
 *   symosc_closed_loop PLANT.mjb CLOSED_LOOP.txt
 *
 * Both files come from symosc.sim.export (examples/c/export.py). The program runs the loop
 * of symosc.sim.loop: at every control step t_k = k control_dt it reads q, dq from mjData,
 * evaluates the task references (minimum-jerk line or hold, relative to the start pose),
 * records the task errors (position ‖x_d − x‖ in m, angle ‖log3(R_d Rᵀ)‖ in rad, world
 * axes), calls the generated tau function, clips the torque at the effort limits, holds it
 * over `substeps` mj_step calls (zero-order hold), and prints the run's metrics as JSON in
 * the fields of `symosc simulate --json` (RMS over the samples t_0..t_K, max, final).
 *
 * Exit code: 0 success, 1 the run diverged or the controller reported a fault in `status`
 * (a bit other than bit 0), 2 bad input (one line on stderr).
 *
 * Build: examples/c/CMakeLists.txt compiles the controller's <prefix>.c with the flags symosc
 * built its library with (meta.json "build", e.g. -O3 -std=c99), so the torques are those
 * Python gets, bit for bit.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

#include SYMOSC_CONTROLLER_HEADER
#include "params.h"
#include "so3.h"

/* The generated functions of prefix SYMOSC_PREFIX (e.g. panda_osc): TAU(_n_in) is panda_osc_tau_n_in. */
#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define TAU(suffix) CAT(CAT(SYMOSC_PREFIX, _tau), suffix)
#define SPEC_SHA256 CAT(SYMOSC_PREFIX, _spec_sha256)

/* Status bit 0 (value 1): a task inertia was damped near a singularity; the torque is still
 * usable. Every other bit (see meta.json "status_bits") is a fault: stop the robot. */
#define STATUS_USABLE 1L

typedef struct {
    double sum_sq, max, final; /* over the samples: Σ e², max e, last e */
} stats;

typedef struct {
    const casadi_real *arg[TAU(_SZ_ARG)];
    casadi_real *res[TAU(_SZ_RES)];
    casadi_int iw[TAU(_SZ_IW) + 1];
    casadi_real w[TAU(_SZ_W) + 1];
    double q[LOOP_MAX_NV], dq[LOOP_MAX_NV];               /* rad, rad/s */
    double x_d[LOOP_MAX_TASKS][3], R_d[LOOP_MAX_TASKS][9]; /* m, world; world <- frame, column-major */
    double v_d[LOOP_MAX_TASKS][6], a_d[LOOP_MAX_TASKS][6]; /* kept rows, world */
    double tau[LOOP_MAX_NV], status;                       /* N·m; bit field */
} controller;

typedef struct {
    int site;
    int has_position, has_orientation;
    double p0[3], R0[9]; /* start pose: m, world; world <- frame, row-major */
} task_state;

static char mujoco_warning[1024];

static void one_line(char *text) {
    for (char *c = text; *c; ++c)
        if (*c == '\n' || *c == '\r') *c = ' ';
}

static void on_mujoco_error(const char *message) {
    char text[1024];
    snprintf(text, sizeof text, "%s", message);
    one_line(text);
    fprintf(stderr, "MuJoCo error: %s\n", text);
    exit(2);
}

static void on_mujoco_warning(const char *message) {
    snprintf(mujoco_warning, sizeof mujoco_warning, "%s", message);
    one_line(mujoco_warning);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Entries of a dense CasADi sparsity pattern, or -1 for a sparse one. */
static int dense_size(const casadi_int *sp) {
    const casadi_int nrow = sp[0], ncol = sp[1];
    if (sp[2] == 1 || sp[2 + ncol] == nrow * ncol) return (int)(nrow * ncol); /* compact or full CCS */
    return -1;
}

/* Is name the reference <letter><j + 1>_d of task j (x1_d, R1_d, v1_d, a1_d, ...)? */
static int is_reference(const char *name, char letter, int j) {
    char reference[32];
    snprintf(reference, sizeof reference, "%c%d_d", letter, j + 1);
    return strcmp(name, reference) == 0;
}

/* Point every input of the tau function at its buffer, by name (see meta.json). */
static int bind(controller *c, const loop_params *p, const task_state *tasks) {
    const int n_in = (int)TAU(_n_in)(), n_out = (int)TAU(_n_out)();
    if (n_in > TAU(_SZ_ARG) || n_out > TAU(_SZ_RES)) return fprintf(stderr, "controller: bad work sizes\n"), 2;
    for (int i = 0; i < n_in; ++i) {
        const char *name = TAU(_name_in)(i);
        const int size = dense_size(TAU(_sparsity_in)(i));
        int expected = -1;
        if (strcmp(name, "q") == 0) c->arg[i] = c->q, expected = p->nv;
        if (strcmp(name, "dq") == 0) c->arg[i] = c->dq, expected = p->nv;
        for (int j = 0; j < p->ntask && expected < 0; ++j) {
            if (is_reference(name, 'x', j) && tasks[j].has_position) c->arg[i] = c->x_d[j], expected = 3;
            if (is_reference(name, 'R', j) && tasks[j].has_orientation) c->arg[i] = c->R_d[j], expected = 9;
            if (is_reference(name, 'v', j)) c->arg[i] = c->v_d[j], expected = p->task[j].nrows;
            if (is_reference(name, 'a', j)) c->arg[i] = c->a_d[j], expected = p->task[j].nrows;
        }
        const loop_input *constant = expected < 0 ? loop_params_input(p, name) : NULL;
        if (constant) c->arg[i] = constant->value, expected = constant->n;
        if (expected < 0) return fprintf(stderr, "parameters: no value for controller input '%s'\n", name), 2;
        if (size != expected)
            return fprintf(stderr, "parameters: controller input '%s' has %d entries, given %d\n", name, size,
                           expected), 2;
    }
    for (int i = 0; i < n_out; ++i) {
        const char *name = TAU(_name_out)(i);
        const int size = dense_size(TAU(_sparsity_out)(i));
        if (strcmp(name, "tau") == 0 && size == p->nv) c->res[i] = c->tau;
        if (strcmp(name, "status") == 0 && size == 1) c->res[i] = &c->status;
    }
    return 0;
}

/* Minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its derivatives, clamped to [0, 1]
 * (symosc.sim.trajectory.min_jerk, same operations). */
static void min_jerk(double tau, double out[3]) {
    if (tau <= 0.0) { out[0] = out[1] = out[2] = 0.0; return; }
    if (tau >= 1.0) { out[0] = 1.0; out[1] = out[2] = 0.0; return; }
    const double t2 = tau * tau;
    out[0] = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2);
    out[1] = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
    out[2] = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
}

/* (φ, φ̇, φ̈) at t (s): minimum jerk over move_time (line) or 1 (hold: a step at t = 0). */
static void profile(const loop_params *p, double t, double phi[3]) {
    phi[0] = 1.0, phi[1] = phi[2] = 0.0;
    if (!p->line_reference) return;
    const double T = p->move_time;
    min_jerk((t - 0.0) / T, phi);
    phi[1] = phi[1] / T, phi[2] = phi[2] / (T * T);
}

/* Task references at t (s) and the errors of the current pose, world axes
 * (symosc.sim.trajectory.TaskReference.at, same operations):
 * x_d = x_0 + o φ, v_d = o φ̇, a_d = o φ̈; R_d = exp3(â θ) R_0, ω_d = â θ̇, α_d = â θ̈ with
 * θ = |r| φ; each on the kept rows. Errors: position ‖x_d − x‖ (m), angle ‖log3(R_d Rᵀ)‖ (rad). */
static void references(controller *c, const loop_params *p, const task_state *tasks, const mjData *d, double t,
                       double *pos_error, double *ang_error) {
    double phi[3];
    profile(p, t, phi);
    for (int j = 0; j < p->ntask; ++j) {
        const loop_task *task = &p->task[j];
        const task_state *s = &tasks[j];
        double v6[6] = {0}, a6[6] = {0}, full[6], R[9];
        for (int a = 0; a < 3; ++a) {
            c->x_d[j][a] = s->p0[a] + task->offset[a] * phi[0];
            v6[a] = task->offset[a] * phi[1], a6[a] = task->offset[a] * phi[2];
            full[a] = c->x_d[j][a] - d->site_xpos[3 * s->site + a];
        }
        memcpy(R, s->R0, sizeof R);
        if (task->angle > 0.0) {
            const double theta[3] = {task->angle * phi[0], task->angle * phi[1], task->angle * phi[2]};
            double v[3], E[9];
            for (int a = 0; a < 3; ++a) {
                v[a] = task->axis[a] * theta[0];
                v6[3 + a] = task->axis[a] * theta[1], a6[3 + a] = task->axis[a] * theta[2];
            }
            so3_exp3(v, E);
            so3_compose(E, s->R0, p->fused_products, R);
        }
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 3; ++col) c->R_d[j][r + 3 * col] = R[3 * r + col];
        so3_rotation_error(R, d->site_xmat + 9 * s->site, p->fused_products, full + 3);
        double pos = 0.0, ang = 0.0;
        for (int k = 0; k < task->nrows; ++k) {
            const int row = task->rows[k];
            c->v_d[j][k] = v6[row], c->a_d[j][k] = a6[row];
            if (row < 3) pos += full[row] * full[row];
            else ang += full[row] * full[row];
        }
        pos_error[j] = sqrt(pos), ang_error[j] = sqrt(ang);
    }
}

static void accumulate(stats *s, double e) {
    s->sum_sq += e * e;
    s->max = e > s->max ? e : s->max;
    s->final = e;
}

static void print_stats(const char *what, const char *unit, const stats *s, int samples) {
    printf(", \"rms_%s_%s\": %.17g, \"max_%s_%s\": %.17g, \"final_%s_%s\": %.17g", what, unit,
           sqrt(s->sum_sq / samples), what, unit, s->max, what, unit, s->final);
}

static int setup(const mjModel *m, const loop_params *p, task_state *tasks) {
    const double dt = m->opt.timestep;
    if (fabs(p->substeps * dt - p->control_dt) > 1e-9 * p->control_dt)
        return fprintf(stderr, "model: timestep %g s times %d substeps is not control_dt %g s\n", dt, p->substeps,
                       p->control_dt), 2;
    for (int i = 0; i < p->nv; ++i)
        if (p->qpos_adr[i] >= m->nq || p->dof_adr[i] >= m->nv || p->actuator[i] >= m->nu)
            return fprintf(stderr, "parameters: joint index %d is not in the model\n", i), 2;
    mjData *d = mj_makeData(m); /* start poses at q_start, as symosc.sim.loop.start_poses */
    for (int i = 0; i < p->nv; ++i) d->qpos[p->qpos_adr[i]] = p->q_start[i];
    mj_kinematics(m, d);
    for (int j = 0; j < p->ntask; ++j) {
        task_state *s = &tasks[j];
        s->site = mj_name2id(m, mjOBJ_SITE, p->task[j].site);
        if (s->site < 0) return mj_deleteData(d), fprintf(stderr, "model: no site '%s'\n", p->task[j].site), 2;
        for (int k = 0; k < p->task[j].nrows; ++k) {
            s->has_position |= p->task[j].rows[k] < 3;
            s->has_orientation |= p->task[j].rows[k] >= 3;
        }
        memcpy(s->p0, d->site_xpos + 3 * s->site, sizeof s->p0);
        memcpy(s->R0, d->site_xmat + 9 * s->site, sizeof s->R0);
    }
    mj_deleteData(d);
    return 0;
}

/* The first reason to stop at this sample (symosc.sim.loop.run_loop's checks, same order). */
static int diverged(const mjModel *m, const mjData *d, const loop_params *p, const controller *c,
                    const double *pos, const double *ang, char *reason, size_t size) {
    for (int i = 0; i < m->nq; ++i)
        if (!isfinite(d->qpos[i])) return snprintf(reason, size, "non-finite state"), 1;
    for (int i = 0; i < m->nv; ++i)
        if (!isfinite(d->qvel[i])) return snprintf(reason, size, "non-finite state"), 1;
    if (d->warning[mjWARN_BADQACC].number > 0)
        return snprintf(reason, size, "MuJoCo reported a bad acceleration (state reset)"), 1;
    for (int i = 0; i < p->nv; ++i)
        if (fabs(c->dq[i]) > p->max_speed) return snprintf(reason, size, "joint speed above %g", p->max_speed), 1;
    for (int j = 0; j < p->ntask; ++j) {
        if (pos[j] > p->max_position_m)
            return snprintf(reason, size, "task '%s' position error %.3g m > %g m", p->task[j].name, pos[j],
                            p->max_position_m), 1;
        if (ang[j] > p->max_angle_rad)
            return snprintf(reason, size, "task '%s' angle error %.3g rad > %g rad", p->task[j].name, ang[j],
                            p->max_angle_rad), 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 3) return fprintf(stderr, "usage: %s PLANT.mjb CLOSED_LOOP.txt\n", argv[0]), 2;
    static loop_params p;
    if (loop_params_read(argv[2], &p)) return 2;
    if (strcmp(p.spec_sha256, SPEC_SHA256()) != 0)
        return fprintf(stderr, "%s: exported for controller spec %s, this program has %s (rebuild with "
                       "SYMOSC_CONTROLLER_DIR = the export's controller folder)\n", argv[2], p.spec_sha256,
                       SPEC_SHA256()), 2;
    if (mj_version() != mjVERSION_HEADER)
        return fprintf(stderr, "libmujoco %s does not match its headers (%d)\n", mj_versionString(),
                       mjVERSION_HEADER), 2;
    mju_user_error = on_mujoco_error;
    mju_user_warning = on_mujoco_warning;
    mjModel *m = mj_loadModel(argv[1], NULL);
    if (!m) return fprintf(stderr, "%s: not a MuJoCo %s binary model (%s)\n", argv[1], mj_versionString(),
                           mujoco_warning), 2;
    static task_state tasks[LOOP_MAX_TASKS];
    static controller c;
    if (setup(m, &p, tasks) || bind(&c, &p, tasks)) return mj_deleteModel(m), 2;

    mjData *d = mj_makeData(m); /* at q_start, at rest (symosc.sim.loop.start_data) */
    for (int i = 0; i < p.nv; ++i) d->qpos[p.qpos_adr[i]] = p.q_start[i];
    mj_forward(m, d);
    stats pos_stats[LOOP_MAX_TASKS] = {{0}}, ang_stats[LOOP_MAX_TASKS] = {{0}};
    double pos[LOOP_MAX_TASKS], ang[LOOP_MAX_TASKS], previous[LOOP_MAX_NV], applied[LOOP_MAX_NV];
    double max_abs_tau = 0.0, status_max = 0.0, controller_time = 0.0;
    long saturations = 0, fault = 0;
    int stop = 0, k = 0;
    char reason[256] = "";
    const double start = now();
    for (k = 0; k <= p.steps; ++k) {
        mj_kinematics(m, d); /* site poses of the current state */
        for (int i = 0; i < p.nv; ++i) c.q[i] = d->qpos[p.qpos_adr[i]], c.dq[i] = d->qvel[p.dof_adr[i]];
        references(&c, &p, tasks, d, (double)k * p.control_dt, pos, ang);
        for (int j = 0; j < p.ntask; ++j) accumulate(&pos_stats[j], pos[j]), accumulate(&ang_stats[j], ang[j]);
        stop = diverged(m, d, &p, &c, pos, ang, reason, sizeof reason);
        if (stop || k == p.steps) break;

        const double before = now();
        const int failed = TAU()(c.arg, c.res, c.iw, c.w, 0);
        controller_time += now() - before;
        status_max = c.status > status_max ? c.status : status_max;
        fault = failed || !isfinite(c.status) ? -1L : (long)c.status & ~STATUS_USABLE;
        if (fault) { /* a fault: stop here (a robot would brake) */
            snprintf(reason, sizeof reason, "controller returned %d, status %g: fault", failed, c.status);
            break;
        }
        for (int i = 0; i < p.nv; ++i) {
            applied[i] = p.delay_steps == 0 || k == 0 ? c.tau[i] : previous[i];
            previous[i] = c.tau[i];
            const double limit = p.effort_limit[i];
            saturations += fabs(applied[i]) > limit;
            applied[i] = applied[i] < -limit ? -limit : (applied[i] > limit ? limit : applied[i]);
            max_abs_tau = fabs(applied[i]) > max_abs_tau ? fabs(applied[i]) : max_abs_tau;
            d->ctrl[p.actuator[i]] = applied[i];
        }
        for (int s = 0; s < p.substeps; ++s) mj_step(m, d);
    }
    const double wall = now() - start;
    const int steps = stop || fault ? k : p.steps, samples = k + 1;

    printf("{\"robot\": \"%s\", \"controller\": \"%s\", \"scenario\": \"%s\", \"dt\": %.17g, \"control_dt\": %.17g, "
           "\"duration\": %.17g, \"diverged\": %s, \"diverged_reason\": \"%s\", \"fault\": %s, \"steps\": %d, "
           "\"simulated_time\": %.17g, \"max_abs_tau\": %.17g, \"saturation_count\": %ld, \"status_max\": %.17g, "
           "\"wall_time_s\": %.17g, \"controller_ns_per_call\": %.17g, \"mujoco\": \"%s\", \"tasks\": [",
           p.robot, p.controller, p.scenario, m->opt.timestep, p.control_dt, p.duration, stop ? "true" : "false",
           reason, fault ? "true" : "false", steps, (double)k * p.control_dt, max_abs_tau, saturations, status_max,
           wall, steps ? 1e9 * controller_time / steps : 0.0, mj_versionString());
    for (int j = 0; j < p.ntask; ++j) {
        printf("%s{\"name\": \"%s\"", j ? ", " : "", p.task[j].name);
        if (tasks[j].has_position) print_stats("pos", "m", &pos_stats[j], samples);
        if (tasks[j].has_orientation) print_stats("ang", "rad", &ang_stats[j], samples);
        printf("}");
    }
    printf("]}\n");
    mj_deleteData(d);
    mj_deleteModel(m);
    return stop || fault ? 1 : 0;
}

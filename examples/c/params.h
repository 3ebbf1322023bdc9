/*
 * params.h: the loop parameter file written by symosc.sim.export (closed_loop.txt).
 *
 * One "key values..." line per parameter, '#' starts a comment; the keys and units are
 * documented in symosc/sim/export.py.
 */
#ifndef SYMOSC_EXAMPLE_PARAMS_H
#define SYMOSC_EXAMPLE_PARAMS_H

#define LOOP_MAX_NV 64
#define LOOP_MAX_TASKS 8
#define LOOP_MAX_INPUTS 32
#define LOOP_MAX_VALUES 64
#define LOOP_NAME 128

typedef struct {
    char name[LOOP_NAME];
    char site[LOOP_NAME];  /* MuJoCo site of the task frame */
    int nrows, rows[6];    /* kept rows of the 6-row frame Jacobian: 0-2 linear, 3-5 angular */
    double offset[3];      /* m, world: displacement of the reference from the start pose */
    double axis[3], angle; /* rotation of the reference: unit axis (world), angle (rad); 0: held */
} loop_task;

typedef struct {
    char name[LOOP_NAME];
    int n;
    double value[LOOP_MAX_VALUES]; /* column-major */
} loop_input;

typedef struct {
    char robot[LOOP_NAME], controller[LOOP_NAME], scenario[LOOP_NAME], spec_sha256[LOOP_NAME];
    int fused_products;    /* 1: 3×3 products as fused multiply-add chains (as numpy there), 0: plain */
    int line_reference;    /* 1: minimum-jerk line over move_time; 0: hold (step at t = 0) */
    double move_time;      /* s */
    double duration;       /* s */
    double control_dt;     /* s */
    int steps, substeps, delay_steps;
    double max_speed;      /* rad/s or m/s */
    double max_position_m, max_angle_rad;
    int nv;
    int qpos_adr[LOOP_MAX_NV], dof_adr[LOOP_MAX_NV], actuator[LOOP_MAX_NV];
    double q_start[LOOP_MAX_NV];      /* rad or m */
    double effort_limit[LOOP_MAX_NV]; /* N·m or N, inf: none */
    int ntask;
    loop_task task[LOOP_MAX_TASKS];
    int ninput;
    loop_input input[LOOP_MAX_INPUTS];
} loop_params;

/* Read path into p. Returns 0, or 2 after printing one line "path:line: ..." to stderr. */
int loop_params_read(const char *path, loop_params *p);

/* The constant input called name, or NULL. */
const loop_input *loop_params_input(const loop_params *p, const char *name);

#endif

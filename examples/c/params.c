/*
 * params.c: reader of closed_loop.txt (see params.h and symosc/sim/export.py).
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"

#define FORMAT_VERSION 1
#define MAX_TOKENS (LOOP_MAX_VALUES + 16)

enum kind { TEXT, REAL, INTEGER, INTEGERS, REALS };

static const struct field {
    const char *key;
    enum kind kind;
    size_t offset;
} FIELDS[] = {
    {"robot", TEXT, offsetof(loop_params, robot)},
    {"controller", TEXT, offsetof(loop_params, controller)},
    {"scenario", TEXT, offsetof(loop_params, scenario)},
    {"spec_sha256", TEXT, offsetof(loop_params, spec_sha256)},
    {"product", TEXT, 0},   /* fused | plain | other, into fused_products */
    {"reference", TEXT, 0}, /* line | hold, into line_reference */
    {"move_time", REAL, offsetof(loop_params, move_time)},
    {"duration", REAL, offsetof(loop_params, duration)},
    {"control_dt", REAL, offsetof(loop_params, control_dt)},
    {"steps", INTEGER, offsetof(loop_params, steps)},
    {"substeps", INTEGER, offsetof(loop_params, substeps)},
    {"delay_steps", INTEGER, offsetof(loop_params, delay_steps)},
    {"max_speed", REAL, offsetof(loop_params, max_speed)},
    {"max_position_m", REAL, offsetof(loop_params, max_position_m)},
    {"max_angle_rad", REAL, offsetof(loop_params, max_angle_rad)},
    {"nv", INTEGER, offsetof(loop_params, nv)},
    {"qpos_adr", INTEGERS, offsetof(loop_params, qpos_adr)},
    {"dof_adr", INTEGERS, offsetof(loop_params, dof_adr)},
    {"actuator", INTEGERS, offsetof(loop_params, actuator)},
    {"q_start", REALS, offsetof(loop_params, q_start)},
    {"effort_limit", REALS, offsetof(loop_params, effort_limit)},
};
#define NFIELDS ((int)(sizeof FIELDS / sizeof FIELDS[0]))

static int fail(const char *path, int line, const char *format, ...) {
    va_list args;
    va_start(args, format);
    fprintf(stderr, "%s:%d: ", path, line);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    return 2;
}

/* A finite number, or +inf when allow_inf; the whole token. */
static int real(const char *token, int allow_inf, double *out) {
    char *end;
    errno = 0;
    *out = strtod(token, &end);
    if (end == token || *end != '\0' || isnan(*out)) return 0;
    return isfinite(*out) ? errno != ERANGE : allow_inf && *out > 0;
}

static int integer(const char *token, int *out) {
    char *end;
    errno = 0;
    const long value = strtol(token, &end, 10);
    if (end == token || *end != '\0' || errno == ERANGE || value < -1000000000L || value > 1000000000L) return 0;
    *out = (int)value;
    return 1;
}

static int text(const char *token, char *out) {
    if (strlen(token) >= LOOP_NAME) return 0;
    strcpy(out, token);
    return 1;
}

/* Split at blanks; returns the count, or -1 when there are more than max tokens. */
static int split(char *line, char **tokens, int max) {
    int n = 0;
    for (char *t = strtok(line, " \t\r\n"); t; t = strtok(NULL, " \t\r\n")) {
        if (n == max) return -1;
        tokens[n++] = t;
    }
    return n;
}

/* "task NAME SITE rows R... offset X Y Z axis X Y Z angle A" */
static int read_task(const char *path, int line, char **tok, int n, loop_params *p) {
    static const char *const form = "expected 'task NAME SITE rows R... offset X Y Z axis X Y Z angle A'";
    if (p->ntask == LOOP_MAX_TASKS) return fail(path, line, "field 'task': more than %d tasks", LOOP_MAX_TASKS);
    loop_task *task = &p->task[p->ntask];
    if (n < 4 || !text(tok[1], task->name) || !text(tok[2], task->site) || strcmp(tok[3], "rows") != 0)
        return fail(path, line, "field 'task': %s", form);
    int k = 4;
    for (; k < n && strcmp(tok[k], "offset") != 0; ++k) {
        int row;
        if (task->nrows == 6 || !integer(tok[k], &row) || row < 0 || row > 5 ||
            (task->nrows > 0 && row <= task->rows[task->nrows - 1]))
            return fail(path, line, "field 'task': rows must be increasing integers in 0..5, got '%s'", tok[k]);
        task->rows[task->nrows++] = row;
    }
    if (task->nrows == 0 || n - k != 10 || strcmp(tok[k + 4], "axis") != 0 || strcmp(tok[k + 8], "angle") != 0)
        return fail(path, line, "field 'task': %s", form);
    double *const values[7] = {&task->offset[0], &task->offset[1], &task->offset[2], &task->axis[0],
                               &task->axis[1], &task->axis[2], &task->angle};
    const int at[7] = {1, 2, 3, 5, 6, 7, 9};
    for (int v = 0; v < 7; ++v)
        if (!real(tok[k + at[v]], 0, values[v]))
            return fail(path, line, "field 'task': '%s' is not a finite number", tok[k + at[v]]);
    p->ntask++;
    return 0;
}

/* "input NAME V..." */
static int read_input(const char *path, int line, char **tok, int n, loop_params *p) {
    if (p->ninput == LOOP_MAX_INPUTS) return fail(path, line, "field 'input': more than %d inputs", LOOP_MAX_INPUTS);
    loop_input *input = &p->input[p->ninput];
    if (n < 3 || !text(tok[1], input->name)) return fail(path, line, "field 'input': expected 'input NAME V...'");
    if (loop_params_input(p, input->name)) return fail(path, line, "field 'input': '%s' given twice", input->name);
    if (n - 2 > LOOP_MAX_VALUES)
        return fail(path, line, "field 'input': more than %d values for '%s'", LOOP_MAX_VALUES, input->name);
    for (int k = 2; k < n; ++k)
        if (!real(tok[k], 0, &input->value[input->n++]))
            return fail(path, line, "field 'input': value '%s' of '%s' is not a finite number", tok[k], input->name);
    p->ninput++;
    return 0;
}

static int read_field(const char *path, int line, const struct field *field, char **tok, int n, loop_params *p) {
    char *base = (char *)p + field->offset;
    if ((field->kind == TEXT || field->kind == REAL || field->kind == INTEGER) && n != 2)
        return fail(path, line, "field '%s': expected one value", field->key);
    if ((field->kind == INTEGERS || field->kind == REALS) && n - 1 != p->nv)
        return fail(path, line, "field '%s': expected nv = %d values (nv must come first), got %d",
                    field->key, p->nv, n - 1);
    int ok = 1;
    switch (field->kind) {
    case TEXT:
        if (strcmp(field->key, "reference") == 0) {
            p->line_reference = strcmp(tok[1], "line") == 0;
            ok = p->line_reference || strcmp(tok[1], "hold") == 0;
        } else if (strcmp(field->key, "product") == 0) {
            p->fused_products = strcmp(tok[1], "fused") == 0;
            ok = p->fused_products || strcmp(tok[1], "plain") == 0 || strcmp(tok[1], "other") == 0;
        } else {
            ok = text(tok[1], base);
        }
        break;
    case REAL: ok = real(tok[1], 0, (double *)base); break;
    case INTEGER: ok = integer(tok[1], (int *)base); break;
    case INTEGERS:
        for (int k = 1; k < n && ok; ++k) ok = integer(tok[k], (int *)base + k - 1) && ((int *)base)[k - 1] >= 0;
        break;
    case REALS:
        for (int k = 1; k < n && ok; ++k)
            ok = real(tok[k], strcmp(field->key, "effort_limit") == 0, (double *)base + k - 1);
        break;
    }
    if (!ok) return fail(path, line, "field '%s': bad value", field->key);
    if (strcmp(field->key, "nv") == 0 && (p->nv < 1 || p->nv > LOOP_MAX_NV))
        return fail(path, line, "field 'nv': %d is not in 1..%d", p->nv, LOOP_MAX_NV);
    return 0;
}

static int check(const char *path, int line, const loop_params *p) {
    if (p->ntask == 0) return fail(path, line, "no 'task' line");
    if (!(p->control_dt > 0.0) || !(p->move_time > 0.0) || !(p->duration > 0.0))
        return fail(path, line, "fields 'control_dt', 'move_time' and 'duration' must be positive");
    if (p->steps < 1 || p->substeps < 1 || (p->delay_steps != 0 && p->delay_steps != 1))
        return fail(path, line, "fields 'steps' and 'substeps' must be >= 1, 'delay_steps' 0 or 1");
    return 0;
}

int loop_params_read(const char *path, loop_params *p) {
    FILE *file = fopen(path, "r");
    if (!file) return fail(path, 0, "cannot open (%s)", strerror(errno));
    memset(p, 0, sizeof *p);
    static char buffer[1 << 16];
    char *tok[MAX_TOKENS];
    int seen[NFIELDS] = {0}, line = 0, version = 0, status = 0;
    while (status == 0 && fgets(buffer, sizeof buffer, file)) {
        ++line;
        if (!strchr(buffer, '\n') && !feof(file)) {
            status = fail(path, line, "line longer than %d characters", (int)sizeof buffer - 1);
            break;
        }
        char *hash = strchr(buffer, '#');
        if (hash) *hash = '\0';
        const int n = split(buffer, tok, MAX_TOKENS);
        if (n < 0) status = fail(path, line, "more than %d values", MAX_TOKENS - 1);
        if (n <= 0) continue;
        if (!version) {
            if (n != 2 || strcmp(tok[0], "symosc_closed_loop") != 0 || !integer(tok[1], &version) ||
                version != FORMAT_VERSION)
                status = fail(path, line, "not a symosc closed-loop file (first line 'symosc_closed_loop %d')",
                              FORMAT_VERSION);
            continue;
        }
        if (strcmp(tok[0], "task") == 0) {
            status = read_task(path, line, tok, n, p);
            continue;
        }
        if (strcmp(tok[0], "input") == 0) {
            status = read_input(path, line, tok, n, p);
            continue;
        }
        int f = 0;
        while (f < NFIELDS && strcmp(FIELDS[f].key, tok[0]) != 0) ++f;
        if (f == NFIELDS) status = fail(path, line, "unknown field '%s'", tok[0]);
        else if (seen[f]++) status = fail(path, line, "field '%s' given twice", tok[0]);
        else status = read_field(path, line, &FIELDS[f], tok, n, p);
    }
    fclose(file);
    if (status) return status;
    if (!version) return fail(path, line, "empty file");
    for (int f = 0; f < NFIELDS; ++f)
        if (!seen[f]) return fail(path, line, "field '%s' is missing", FIELDS[f].key);
    return check(path, line, p);
}

const loop_input *loop_params_input(const loop_params *p, const char *name) {
    for (int i = 0; i < p->ninput; ++i)
        if (strcmp(p->input[i].name, name) == 0) return &p->input[i];
    return NULL;
}

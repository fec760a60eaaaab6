/* model.h -- what a generated model.c tells the shared FMI 2.0 layer (fmi2Functions.c).
 *
 * A native FMU is fmi2Functions.c + the equations generated from prhts/ (equations.c,
 * fmu/native/equations.py) + one generated model.c (fmu/native/generate.py): its
 * variables with their value references, start values and range checks, and the one
 * function that turns parameter values into the packed parameters and the start state.
 */
#ifndef PRHTS_NATIVE_MODEL_H
#define PRHTS_NATIVE_MODEL_H

#include <stddef.h>
#include <stdint.h> /* Python ints are int64_t in the generated C (translate.py) */

/* the largest buffers any model needs (generate.py checks its models against them) */
#define PRHTS_MAX_VALUES 64   /* parameter values */
#define PRHTS_MAX_INPUTS 4
#define PRHTS_MAX_OUTPUTS 32
#define PRHTS_MAX_P 128       /* packed parameters */
#define PRHTS_MAX_Y 64        /* states with the port-work quadratures */
#define PRHTS_WORK_ROWS 10    /* integrator.WORK_ROWS (generate.py checks) */

typedef enum { VAR_REAL, VAR_INTEGER, VAR_BOOLEAN } prhts_type;

typedef enum {
    ROLE_PARAMETER,  /* a fixed parameter: values[index] */
    ROLE_INPUT,      /* a continuous input: inputs[3 index] (value, rate, time set) */
    ROLE_OUTPUT,     /* fmu_ode.outputs entry index */
    ROLE_CALCULATED  /* model.calculated(index, ...) */
} prhts_role;

typedef enum {
    CHECK_NONE,
    CHECK_FINITE,      /* finite */
    CHECK_MIN,         /* finite and >= lo */
    CHECK_POSITIVE,    /* > 0 */
    CHECK_NONNEGATIVE, /* >= 0 */
    CHECK_INTEGER,     /* an integer >= 1 */
    CHECK_RANGE        /* lo <= value < hi (integer_bounds: and an integer) */
} prhts_check;

typedef struct {
    unsigned int vr;
    const char *name;
    prhts_type type;
    prhts_role role;
    int index;
    double start;
    prhts_check check;
    double lo, hi;
    int integer_bounds;
    const char *label; /* how a message names it, e.g. "GearTrainParams.zeta" */
} prhts_variable;

typedef struct {
    const char *identifier;
    const char *guid;
    int64_t ode_model; /* fmu_ode.GEAR_TRAIN or TORQUE_CONVERTER */
    int n_variables;
    const prhts_variable *variables;
    int n_values, n_inputs, n_outputs;
    int substeps_slot; /* values[] slot of the parameter substeps */
    int max_substeps;
    double time_tolerance;      /* slave.TIME_TOLERANCE */
    double max_internal_steps;  /* fmu_ode.MAX_INTERNAL_STEPS */
    /* packed parameters p and start state y (ports zeroed) from the parameter values;
     * 0, or -1 with the reason in msg (a rule broken, or where Python would have raised) */
    int (*start)(const double *values, double *p, int64_t *n_p, double *y, int64_t *n_y,
                 char *msg, size_t len);
    /* calculated parameter index from p and the internal step bound */
    double (*calculated)(int index, const double *p, double h_max);
} prhts_model;

extern const prhts_model prhts_model_info;

/* the generated equations (equations.c) the layer calls, each with a fault buffer last */
#include "equations.h"

#endif

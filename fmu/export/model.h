/* model.h -- what the one FMI 2.0 front end (fmi2Functions.c) knows of a model.
 *
 * Every prhts FMU is fmi2Functions.c over one back end (in the style of the Modelica
 * Reference-FMUs' fmi2Functions.c over a model's config.h and model.c):
 *  - the native back end (fmu/native/backend.c): the C generated from prhts/ (equations.c)
 *    and a generated model.c with the variable table (fmu/native/generate.py);
 *  - the Python back end (python_backend.c): the FMU's bundled Python (its PythonFMU
 *    slave's package), which gives the variable table at fmi2Instantiate and runs the
 *    same equations, compiled by numba where the host can import it.
 * The front end holds every FMI rule (modes, checks, messages, the FMU states); a back end
 * only evaluates the equations.
 */
#ifndef PRHTS_MODEL_H
#define PRHTS_MODEL_H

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
    double time_tolerance;     /* slave.TIME_TOLERANCE */
    double max_internal_steps; /* fmu_ode.MAX_INTERNAL_STEPS */
} prhts_model;

#define PRHTS_FAULT_LEN 240 /* a fault buffer (the generated equations.h says the same) */

/* The equations behind the front end.  Every function with a fault buffer leaves it
 * empty, or puts there why the equations failed (where Python raises); ctx is what open
 * returned for the instance. */
typedef struct {
    /* The model and a context for one instance (its resource location and the GUID the
     * host gave); NULL with the reason in msg, *fatal set if no instance of this FMU can
     * work in this process (no usable Python). */
    void *(*open)(const char *resource_uri, const char *guid, const prhts_model **model,
                  int *fatal, char *msg, size_t len);
    void (*close)(void *ctx);
    /* packed parameters p and start state y (ports zeroed) from the parameter values, and
     * the internal steps one fmi2DoStep may take; 0 (msg: a note for the log, maybe
     * empty), 1 (msg: a warning), or -1 with the reason in msg (a rule broken) */
    int (*start)(void *ctx, const double *values, double *p, int64_t *n_p, double *y,
                 int64_t *n_y, double *step_limit, char *msg, size_t len);
    /* fmu_ode.max_step, fmu_ode.internal_steps, fmu_ode.advance (0, or TOO_MANY_STEPS
     * with y untouched), fmu_ode.outputs; u: (value, derivative, time set) per input */
    double (*max_step)(void *ctx, int64_t model, double t, double *y, int64_t n_y, double *u,
                       int64_t n_u, double *p, int64_t n_p, double *work, char *fault);
    double (*internal_steps)(void *ctx, double step, int64_t substeps, double h_max,
                             char *fault);
    int64_t (*advance)(void *ctx, int64_t model, double t, double *y, int64_t n_y, double step,
                       int64_t substeps, double h_max, double *u, int64_t n_u, double *p,
                       int64_t n_p, double *work, char *fault);
    void (*outputs)(void *ctx, int64_t model, double t, double *y, int64_t n_y, double *u,
                    int64_t n_u, double *p, int64_t n_p, double *out, int64_t n_out,
                    double *scratch, char *fault);
    /* calculated parameter index from p and the internal step bound */
    double (*calculated)(void *ctx, int index, const double *p, double h_max);
    /* after the front end has logged a failure (the Python back end raises a Python
     * host's KeyboardInterrupt or SystemExit of the call in the host again from here on:
     * not before, or the host's logger would meet it) */
    void (*logged)(void *ctx);
} prhts_backend;

extern const prhts_backend prhts_equations; /* the back end this FMU is built with */

#define PRHTS_TOO_MANY_STEPS 2 /* fmu_ode.TOO_MANY_STEPS (generate.py checks) */

#endif

/* fmi2Functions.c -- the one FMI 2.0 Co-Simulation front end of every prhts FMU.
 *
 * In the style of the Modelica Reference-FMUs: this file holds every FMI rule, and a back
 * end (model.h) only the equations: the native FMUs link the C generated from prhts/
 * (fmu/native/backend.c), the PythonFMU pair the FMU's bundled Python (python_backend.c).
 * Both pairs therefore follow one set of rules, word for word: the variables and their
 * checks (the variable table), the first-order hold of the inputs
 * (fmi2SetRealInputDerivatives, order 1), the internal step bound (fmu_ode.max_step), FMU
 * states that carry their mode and parameters (fmu_state.h), a communication point that
 * must be the instance's time, and an error status with a log message (never a crash,
 * never a non-finite value with fmi2OK) for anything wrong.
 *
 * The FMI state machine is one mode per instance and, per function, a mask of the modes
 * it is allowed in (ENTER below), checked on entry: fmi2_modes.h.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "prhts_fmi2.h"
#include "fmi2_modes.h" /* the state machine: modes and allowed-mode masks */
#include "fmu_state.h"  /* the serialized FMU-state format, shared with the PythonFMU pair */
#include "model.h"

/* --- the instance ----------------------------------------------------------------------- */
/* An FMU state is its serialized bytes (fmu_state.h), so that serializing is a copy and
 * a deserialized state is the one that was checked. */
typedef struct State {
    unsigned char *bytes; /* malloc'd: 8-aligned for state_view */
    size_t size;
    struct State *next;
} State;

typedef struct {
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    int log_all; /* messages of status OK wanted: no categories, or "logAll", given */
    const prhts_model *M; /* the back end's variable table (model.h) */
    void *ctx;            /* the back end's context of this instance */
    int mode;
    int initialized;
    double start_time, time;
    double values[PRHTS_MAX_VALUES];
    double inputs[3 * PRHTS_MAX_INPUTS]; /* value, rate, time set */
    double p[PRHTS_MAX_P];
    int64_t n_p;
    double y[PRHTS_MAX_Y], y_next[PRHTS_MAX_Y];
    int64_t n_y;
    double h_max;
    double step_limit; /* internal steps one fmi2DoStep may take (the back end's) */
    char note[PRHTS_FAULT_LEN]; /* what the back end said at the start (logged on exit init) */
    int warned; /* the note is a warning */
    double work[PRHTS_WORK_ROWS * PRHTS_MAX_Y];
    double out[PRHTS_MAX_OUTPUTS], scratch[PRHTS_MAX_Y];
    /* before initialisation: the start state of the values, inputs and start time set so
     * far with its outputs, computed once per change of them (set_values and the other
     * setters clear start_ready): a host may read every output one reference at a time */
    int start_ready;
    double start_p[PRHTS_MAX_P], start_y[PRHTS_MAX_Y], start_h, start_out[PRHTS_MAX_OUTPUTS];
    int64_t start_n_p, start_n_y;
    char fault[PRHTS_FAULT_LEN]; /* the last equation call's error where Python raises */
    State *states;
} Instance;

static const prhts_backend *B = &prhts_equations;

static void logf_(Instance *c, fmi2Status status, const char *fmt, ...)
{
    char msg[1024], escaped[2 * sizeof msg];
    va_list ap;
    if (c == NULL || c->logger == NULL)
        return;
    if (status == fmi2OK && !(c->logging_on && c->log_all))
        return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *category = status == fmi2OK        ? "logAll"
                           : status == fmi2Warning ? "logStatusWarning"
                           : status == fmi2Discard ? "logStatusDiscard"
                           : status == fmi2Error   ? "logStatusError"
                                                   : "logStatusFatal";
    /* The logger takes the message as a printf format: C hosts (libcosim, ecos) format
     * it, FMPy passes it on as it is.  A message without '%' reads right in both; in one
     * with '%' each is doubled, which C hosts print as one. */
    char *q = escaped;
    for (const char *p = msg; *p; p++) {
        *q++ = *p;
        if (*p == '%')
            *q++ = '%';
    }
    *q = '\0';
    c->logger(c->env, c->name, status, category, escaped);
}

/* on entry of every function but fmi2Instantiate: a live instance in an allowed mode */
static int allowed(Instance *c, const char *function, int modes)
{
    if (c == NULL)
        return 0;
    if (!(c->mode & modes)) {
        char why[300];
        mode_refusal(c->mode, modes, NULL, 0, why, sizeof why);
        logf_(c, fmi2Error, "%s: %s", function, why);
        return 0;
    }
    return 1;
}

#define ENTER(function)                                                                        \
    Instance *c = (Instance *)component;                                                       \
    if (!allowed(c, MODES(function)))                                                          \
        return fmi2Error;

static fmi2Status fail(Instance *c, const char *function, const char *fmt, ...)
{
    char msg[900];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    logf_(c, fmi2Error, "%s: %s", function, msg);
    B->logged(c->ctx);
    return fmi2Error;
}

static const prhts_variable *find(const Instance *c, unsigned int vr)
{
    for (int i = 0; i < c->M->n_variables; i++)
        if (c->M->variables[i].vr == vr)
            return &c->M->variables[i];
    return NULL;
}

static const char *type_name(prhts_type t)
{
    return t == VAR_REAL ? "Real" : t == VAR_INTEGER ? "Integer" : "Boolean";
}

/* --- checks (generated from the dataclasses' ranges: model.c) ------------------------------ */
/* whether x passes v's check (generated from the dataclass's range) */
static int value_ok(const prhts_variable *v, double x)
{
    switch (v->check) {
    case CHECK_NONE: return 1;
    case CHECK_FINITE: return isfinite(x);
    case CHECK_MIN: return isfinite(x) && x >= v->lo;
    case CHECK_POSITIVE: return isfinite(x) && x > 0;
    case CHECK_NONNEGATIVE: return isfinite(x) && x >= 0;
    case CHECK_INTEGER: return isfinite(x) && x == floor(x) && x >= 1;
    case CHECK_RANGE:
        return isfinite(x) && !(v->integer_bounds && x != floor(x)) && v->lo <= x && x < v->hi;
    default: return isfinite(x);
    }
}

/* 1 if x passes v's check, else 0 after logging why, in the dataclass's words */
static int check_value(Instance *c, const char *function, const prhts_variable *v, double x)
{
    if (value_ok(v, x))
        return 1;
    const char *label = v->label;
    char got[40], lo[40]; /* as the PythonFMU pair's Python writes them */
    if (v->type == VAR_REAL)
        repr_double(got, sizeof got, x);
    else
        snprintf(got, sizeof got, "%.0f", x);
    repr_double(lo, sizeof lo, v->lo);
    if (!isfinite(x))
        fail(c, function, "%s must be finite (got %s)", label, got);
    else if (v->check == CHECK_MIN)
        fail(c, function, "%s must be >= %s (got %s)", label, lo, got);
    else if (v->check == CHECK_POSITIVE)
        fail(c, function, "%s must be > 0 (got %s)", label, got);
    else if (v->check == CHECK_NONNEGATIVE)
        fail(c, function, "%s must be >= 0 (got %s)", label, got);
    else if (v->check == CHECK_INTEGER)
        fail(c, function, "%s must be an integer >= 1 (got %s)", label, got);
    else if (v->integer_bounds && x != floor(x))
        fail(c, function, "%s must be an integer (got %s)", label, got);
    else if (v->integer_bounds)
        fail(c, function, "%s must be an integer in [%.0f, %.0f] (got %s)", label, v->lo,
             v->hi - 1, got);
    else
        fail(c, function, "%s must be in [%g, %g) (got %s)", label, v->lo, v->hi, got);
    return 0;
}

static const char *input_name(const Instance *c, int i)
{
    for (int k = 0; k < c->M->n_variables; k++)
        if (c->M->variables[k].role == ROLE_INPUT && c->M->variables[k].index == i)
            return c->M->variables[k].name;
    return "?";
}

/* the reason if an input's value or slope is not finite (into msg), else 0 */
static int bad_input(const Instance *c, char *msg, size_t len)
{
    for (int i = 0; i < c->M->n_inputs; i++) {
        double value = c->inputs[3 * i], slope = c->inputs[3 * i + 1];
        if (!isfinite(value)) {
            snprintf(msg, len, "input %s must be finite (got %.17g)", input_name(c, i), value);
            return 1;
        }
        if (!isfinite(slope)) {
            snprintf(msg, len, "the derivative of input %s must be finite (got %.17g)",
                     input_name(c, i), slope);
            return 1;
        }
    }
    return 0;
}

/* --- the start state ------------------------------------------------------------------------ */
/* p, y and h_max of the start state the parameter values define, at the start time (each
 * input's hold restarts there); 0, or -1 with the reason in msg */
static int start_state(Instance *c, double *p, int64_t *n_p, double *y, int64_t *n_y,
                       double *h_max, char *msg, size_t len)
{
    double substeps = c->values[c->M->substeps_slot];
    if (!(substeps >= 1 && substeps <= c->M->max_substeps)) {
        snprintf(msg, len, "substeps must be in [1, %d] (got %.17g)", c->M->max_substeps, substeps);
        return -1;
    }
    if (bad_input(c, msg, len))
        return -1;
    int rc = B->start(c->ctx, c->values, p, n_p, y, n_y, &c->step_limit, msg, len);
    if (rc < 0)
        return -1;
    snprintf(c->note, sizeof c->note, "%s", msg);
    c->warned = rc == 1;
    msg[0] = '\0';
    for (int64_t j = 0; j < *n_y; j++)
        if (!isfinite(y[j])) {
            snprintf(msg, len, "the start state is not finite");
            return -1;
        }
    double u[3 * PRHTS_MAX_INPUTS];
    memcpy(u, c->inputs, sizeof u);
    for (int i = 0; i < c->M->n_inputs; i++)
        u[3 * i + 2] = c->start_time;
    *h_max = B->max_step(c->ctx, c->M->ode_model, c->start_time, y, *n_y, u, 3 * c->M->n_inputs, p,
                         *n_p, c->work, c->fault);
    if (c->fault[0] != '\0') {
        snprintf(msg, len, "the internal step bound: %s", c->fault);
        return -1;
    }
    if (!(*h_max > 0) || isnan(*h_max)) {
        snprintf(msg, len, "the internal step bound is not positive (%g s)", *h_max);
        return -1;
    }
    return 0;
}

/* exit initialisation (or a state restored into a fresh instance): Step Complete, or why not */
static int initialize(Instance *c, const char *function)
{
    char msg[800];
    if (start_state(c, c->p, &c->n_p, c->y, &c->n_y, &c->h_max, msg, sizeof msg) != 0) {
        fail(c, function, "%s", msg);
        return 0;
    }
    c->time = c->start_time;
    for (int i = 0; i < c->M->n_inputs; i++)
        c->inputs[3 * i + 2] = c->time;
    c->initialized = 1;
    c->mode = MODE_STEP_COMPLETE;
    if (c->note[0] != '\0')
        logf_(c, c->warned ? fmi2Warning : fmi2OK, "%s: %s", function, c->note);
    return 1;
}

/* 1, or 0 after logging where the outputs just computed met what Python refuses (the
 * PythonFMU slave's words: the variable read, then the exception) */
static int outputs_faultless(Instance *c, const char *function, const char *name)
{
    if (c->fault[0] == '\0')
        return 1;
    fail(c, function, "%s: %s", name, c->fault);
    return 0;
}

/* before initialisation: the start state and its outputs in c->start_*, computed if the
 * values, inputs or start time changed since; 1, or 0 after logging why not */
static int cached_start(Instance *c, const char *function, const char *name)
{
    char msg[800];
    if (c->start_ready)
        return 1;
    if (start_state(c, c->start_p, &c->start_n_p, c->start_y, &c->start_n_y, &c->start_h, msg,
                    sizeof msg) != 0) {
        fail(c, function, "%s: no start state for these parameters: %s", name, msg);
        return 0;
    }
    double u[3 * PRHTS_MAX_INPUTS];
    memcpy(u, c->inputs, sizeof u);
    for (int i = 0; i < c->M->n_inputs; i++)
        u[3 * i + 2] = c->start_time;
    B->outputs(c->ctx, c->M->ode_model, c->start_time, c->start_y, c->start_n_y, u,
               3 * c->M->n_inputs, c->start_p, c->start_n_p, c->start_out, c->M->n_outputs,
               c->scratch, c->fault);
    if (!outputs_faultless(c, function, name))
        return 0;
    c->start_ready = 1;
    return 1;
}

/* outputs of the current state, or (before initialisation) of the start state */
static int evaluate_outputs(Instance *c, const char *function, const char *name)
{
    if (c->initialized) {
        B->outputs(c->ctx, c->M->ode_model, c->time, c->y, c->n_y, c->inputs, 3 * c->M->n_inputs,
                   c->p, c->n_p, c->out, c->M->n_outputs, c->scratch, c->fault);
        return outputs_faultless(c, function, name);
    }
    if (!cached_start(c, function, name))
        return 0;
    memcpy(c->out, c->start_out, sizeof c->out);
    return 1;
}

static int calculated(Instance *c, const char *function, const char *name, int index,
                      double *value)
{
    if (c->initialized) {
        *value = B->calculated(c->ctx, index, c->p, c->h_max);
        return 1;
    }
    if (!cached_start(c, function, name))
        return 0;
    *value = B->calculated(c->ctx, index, c->start_p, c->start_h);
    return 1;
}

/* --- inquiry and life cycle ----------------------------------------------------------------- */
/* the start values of the parameters and inputs */
static void defaults(Instance *c)
{
    for (int i = 0; i < c->M->n_variables; i++) {
        const prhts_variable *v = &c->M->variables[i];
        if (v->role == ROLE_PARAMETER)
            c->values[v->index] = v->start;
        else if (v->role == ROLE_INPUT)
            c->inputs[3 * v->index] = v->start;
    }
}

PRHTS_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
PRHTS_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

PRHTS_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                           fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                           const fmi2CallbackFunctions *functions,
                                           fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fmi2CallbackLogger logger = functions != NULL ? functions->logger : NULL;
    void *env = functions != NULL ? functions->componentEnvironment : NULL;
    const char *name = instanceName != NULL ? instanceName : "?";
    (void)visible;
    Instance tmp; /* (for the log until the instance exists) */
    memset(&tmp, 0, sizeof tmp);
    tmp.logger = logger;
    tmp.env = env;
    tmp.name = (char *)name;
    tmp.logging_on = loggingOn != 0;
    tmp.log_all = 1;
    if (instanceName == NULL || instanceName[0] == '\0') {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: " NEEDS_A_NAME);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: this FMU is for Co-Simulation only");
        return NULL;
    }
    char msg[2048] = "";
    int fatal = 0;
    const prhts_model *model = NULL;
    void *ctx = B->open(fmuResourceLocation, fmuGUID, &model, &fatal, msg, sizeof msg);
    if (ctx == NULL) {
        logf_(&tmp, fatal ? fmi2Fatal : fmi2Error, "fmi2Instantiate: %s", msg);
        return NULL;
    }
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    char *copy = (char *)malloc(strlen(instanceName) + 1);
    if (c == NULL || copy == NULL) {
        free(c);
        free(copy);
        B->close(ctx);
        logf_(&tmp, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(copy, instanceName);
    c->name = copy;
    c->M = model;
    c->ctx = ctx;
    c->logger = logger;
    c->env = env;
    c->logging_on = loggingOn != 0;
    c->log_all = 1;
    defaults(c);
    c->mode = MODE_INSTANTIATED;
    logf_(c, fmi2OK, "fmi2Instantiate: %s: %s", model->identifier, msg);
    return c;
}

static void free_states(Instance *c)
{
    while (c->states != NULL) {
        State *next = c->states->next;
        free(c->states->bytes);
        free(c->states);
        c->states = next;
    }
}

PRHTS_EXPORT void fmi2FreeInstance(fmi2Component component)
{
    Instance *c = (Instance *)component;
    if (c == NULL)
        return;
    free_states(c);
    B->close(c->ctx);
    free(c->name);
    free(c);
}

PRHTS_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                                            size_t nCategories, const fmi2String categories[])
{
    ENTER(fmi2SetDebugLogging)
    if (nCategories > 0 && categories == NULL)
        return fail(c, "fmi2SetDebugLogging", "%zu categories but no array", nCategories);
    const char *unknown = NULL;
    if (!log_categories_known(categories, nCategories, &unknown))
        return fail(c, "fmi2SetDebugLogging", "unknown log category %s (known: %s)", unknown,
                    LOG_CATEGORIES_LISTED);
    c->logging_on = loggingOn != 0;
    c->log_all = nCategories == 0;
    for (size_t i = 0; i < nCategories; i++)
        c->log_all |= strcmp(categories[i], "logAll") == 0;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                                            fmi2Real tolerance, fmi2Real startTime,
                                            fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(fmi2SetupExperiment)
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime))
        return fail(c, "fmi2SetupExperiment", "start time must be finite (got %.17g)", startTime);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return fail(c, "fmi2SetupExperiment",
                    "stop time must be finite and >= the start time (got %.17g)", stopTime);
    c->start_time = startTime;
    c->time = startTime;
    c->start_ready = 0;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    ENTER(fmi2EnterInitializationMode)
    c->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    ENTER(fmi2ExitInitializationMode)
    if (!initialize(c, "fmi2ExitInitializationMode")) {
        c->mode = MODE_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2Terminate(fmi2Component component)
{
    ENTER(fmi2Terminate)
    c->mode = MODE_TERMINATED;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2Reset(fmi2Component component)
{
    ENTER(fmi2Reset)
    State *states = c->states;
    char *name = c->name;
    fmi2CallbackLogger logger = c->logger;
    void *env = c->env;
    int logging_on = c->logging_on, log_all = c->log_all;
    const prhts_model *model = c->M;
    void *ctx = c->ctx;
    memset(c, 0, sizeof *c);
    c->states = states; /* (a host may still free or restore them) */
    c->name = name;
    c->logger = logger;
    c->env = env;
    c->logging_on = logging_on;
    c->log_all = log_all;
    c->M = model;
    c->ctx = ctx;
    defaults(c);
    c->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

/* --- getters and setters ---------------------------------------------------------------------- */
static const prhts_variable *variable(Instance *c, const char *function, unsigned int vr,
                                      prhts_type type)
{
    const prhts_variable *v = find(c, vr);
    if (v == NULL) {
        fail(c, function, "unknown value reference %u", vr);
        return NULL;
    }
    if (v->type != type) {
        fail(c, function, "%s (value reference %u) is of type %s, not %s", v->name, vr,
             type_name(v->type), type_name(type));
        return NULL;
    }
    return v;
}

static fmi2Status get_values(Instance *c, const char *function, const fmi2ValueReference vr[],
                             size_t nvr, prhts_type type, double *out)
{
    int outputs_ready = 0;
    if (nvr > 0 && (vr == NULL || out == NULL))
        return fail(c, function, "%zu value references but no array", nvr);
    for (size_t i = 0; i < nvr; i++) {
        const prhts_variable *v = variable(c, function, vr[i], type);
        double x;
        if (v == NULL)
            return fmi2Error;
        switch (v->role) {
        case ROLE_PARAMETER: x = c->values[v->index]; break;
        case ROLE_INPUT: x = c->inputs[3 * v->index]; break;
        case ROLE_OUTPUT:
            if (!outputs_ready && !evaluate_outputs(c, function, v->name))
                return fmi2Error;
            outputs_ready = 1; /* once per call */
            x = c->out[v->index];
            break;
        default:
            if (!calculated(c, function, v->name, v->index, &x))
                return fmi2Error;
            break;
        }
        if (type == VAR_REAL && !isfinite(x))
            return fail(c, function, "%s is not finite (%.17g) at t = %.17g s", v->name, x,
                        c->time);
        out[i] = x;
    }
    return fmi2OK;
}

/* Whether values may be set now (checked here, not by ENTER: the refusal names them). */
static int settable(Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr)
{
    if (c->mode & MODE_SETTABLE)
        return 1;
    char why[300];
    mode_refusal(c->mode, MODE_SETTABLE, vr, nvr, why, sizeof why);
    fail(c, function, "%s", why);
    return 0;
}

static fmi2Status set_values(Instance *c, const char *function, const fmi2ValueReference vr[],
                             size_t nvr, prhts_type type, const double *values)
{
    if (nvr > 0 && (vr == NULL || values == NULL))
        return fail(c, function, "%zu value references but no array", nvr);
    if (!settable(c, function, vr, nvr))
        return fmi2Error;
    c->start_ready = 0; /* (a set may stop part-way: what is set stays set) */
    for (size_t i = 0; i < nvr; i++) {
        const prhts_variable *v = variable(c, function, vr[i], type);
        double x = values[i];
        if (v == NULL)
            return fmi2Error;
        if (v->role == ROLE_OUTPUT || v->role == ROLE_CALCULATED)
            return fail(c, function, "%s is %s: it cannot be set", v->name,
                        v->role == ROLE_OUTPUT ? "an output" : "a calculated parameter");
        if (v->role == ROLE_PARAMETER && !(c->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION)))
            return fail(c, function,
                        "%s is a fixed parameter: it can be set only before "
                        "fmi2ExitInitializationMode (the instance is in %s)",
                        v->name, mode_name(c->mode));
        if (v->role == ROLE_PARAMETER && v->index == c->M->substeps_slot &&
            !(x >= 1 && x <= c->M->max_substeps))
            return fail(c, function,
                        "substeps must be in [1, %d] (got %.0f): each sub-step costs four model "
                        "evaluations; use a smaller communication step instead",
                        c->M->max_substeps, x);
        if (!check_value(c, function, v, x))
            return fmi2Error;
        if (v->role == ROLE_PARAMETER) {
            c->values[v->index] = x;
        } else {
            c->inputs[3 * v->index] = x;
            c->inputs[3 * v->index + 2] = c->time;
        }
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[],
                                    size_t nvr, fmi2Real value[])
{
    ENTER(fmi2GetReal)
    return get_values(c, "fmi2GetReal", vr, nvr, VAR_REAL, value);
}

PRHTS_EXPORT fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, fmi2Integer value[])
{
    ENTER(fmi2GetInteger)
    for (size_t i = 0; i < nvr; i++) {
        double x;
        if (vr == NULL || value == NULL)
            return fail(c, "fmi2GetInteger", "%zu value references but no array", nvr);
        if (get_values(c, "fmi2GetInteger", &vr[i], 1, VAR_INTEGER, &x) != fmi2OK)
            return fmi2Error;
        value[i] = (fmi2Integer)x;
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, fmi2Boolean value[])
{
    ENTER(fmi2GetBoolean)
    for (size_t i = 0; i < nvr; i++) {
        double x;
        if (vr == NULL || value == NULL)
            return fail(c, "fmi2GetBoolean", "%zu value references but no array", nvr);
        if (get_values(c, "fmi2GetBoolean", &vr[i], 1, VAR_BOOLEAN, &x) != fmi2OK)
            return fmi2Error;
        value[i] = x != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2String value[])
{
    ENTER(fmi2GetString)
    (void)value;
    if (nvr > 0 && vr == NULL)
        return fail(c, "fmi2GetString", "%zu value references but no array", nvr);
    for (size_t i = 0; i < nvr; i++) {
        const prhts_variable *v = find(c, vr[i]);
        return v == NULL ? fail(c, "fmi2GetString", "unknown value reference %u", vr[i])
                         : fail(c, "fmi2GetString", "%s (value reference %u) is of type %s, not String",
                                v->name, vr[i], type_name(v->type));
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[],
                                    size_t nvr, const fmi2Real value[])
{
    ENTER(fmi2SetReal) /* (the mode: settable, in set_values) */
    return set_values(c, "fmi2SetReal", vr, nvr, VAR_REAL, value);
}

PRHTS_EXPORT fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer value[])
{
    ENTER(fmi2SetInteger) /* (the mode: settable, below) */
    if (nvr > 0 && (vr == NULL || value == NULL))
        return fail(c, "fmi2SetInteger", "%zu value references but no array", nvr);
    if (!settable(c, "fmi2SetInteger", vr, nvr)) /* (before substeps' own range) */
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        double x = (double)value[i];
        if (set_values(c, "fmi2SetInteger", &vr[i], 1, VAR_INTEGER, &x) != fmi2OK)
            return fmi2Error;
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Boolean value[])
{
    ENTER(fmi2SetBoolean) /* (the mode: settable, in set_values) */
    if (nvr > 0 && (vr == NULL || value == NULL))
        return fail(c, "fmi2SetBoolean", "%zu value references but no array", nvr);
    for (size_t i = 0; i < nvr; i++) {
        double x = value[i] != fmi2False ? 1.0 : 0.0;
        if (set_values(c, "fmi2SetBoolean", &vr[i], 1, VAR_BOOLEAN, &x) != fmi2OK)
            return fmi2Error;
    }
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2String value[])
{
    ENTER(fmi2SetString) /* (refused whatever the mode: no String variables) */
    (void)value;
    if (nvr > 0 && vr == NULL)
        return fail(c, "fmi2SetString", "%zu value references but no array", nvr);
    for (size_t i = 0; i < nvr; i++) {
        const prhts_variable *v = find(c, vr[i]);
        return v == NULL ? fail(c, "fmi2SetString", "unknown value reference %u", vr[i])
                         : fail(c, "fmi2SetString", "%s (value reference %u) is of type %s, not String",
                                v->name, vr[i], type_name(v->type));
    }
    return fmi2OK;
}

/* --- co-simulation ------------------------------------------------------------------------------ */
PRHTS_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component component,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[],
                                                    const fmi2Real value[])
{
    ENTER(fmi2SetRealInputDerivatives) /* (the mode: settable, below) */
    const char *f = "fmi2SetRealInputDerivatives";
    int index[PRHTS_MAX_INPUTS];
    if (nvr > 0 && (vr == NULL || order == NULL || value == NULL))
        return fail(c, f, "%zu value references but no array", nvr);
    if (!settable(c, f, vr, nvr))
        return fmi2Error;
    if (nvr > (size_t)c->M->n_inputs)
        return fail(c, f, MORE_THAN_THE_INPUTS, nvr, c->M->n_inputs);
    for (size_t i = 0; i < nvr; i++) { /* all or nothing */
        const prhts_variable *v = find(c, vr[i]);
        if (v == NULL || v->role != ROLE_INPUT)
            return fail(c, f, "value reference %u is not a Real input", vr[i]);
        if (order[i] != 1)
            return fail(c, f,
                        "%s: derivative of order %d: the inputs are interpolated to first order "
                        "only (order 1)",
                        v->name, order[i]);
        if (!isfinite(value[i]))
            return fail(c, f, "the derivative of %s must be finite (got %.17g)", v->name,
                        value[i]);
        index[i] = v->index;
    }
    for (size_t i = 0; i < nvr; i++)
        c->inputs[3 * index[i] + 1] = value[i];
    c->start_ready = 0;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component,
                                                     const fmi2ValueReference vr[], size_t nvr,
                                                     const fmi2Integer order[], fmi2Real value[])
{
    ENTER(fmi2GetRealOutputDerivatives)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(c, "fmi2GetRealOutputDerivatives",
                "not provided (maxOutputDerivativeOrder is 0)");
}

PRHTS_EXPORT fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                                   fmi2Real communicationStepSize,
                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ENTER(fmi2DoStep)
    const char *f = "fmi2DoStep";
    double t = currentCommunicationPoint, step = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    char shown[2][40]; /* numbers in a refusal, as Python writes them (only then: costly) */
    if (!(isfinite(step) && step > 0)) {
        repr_double(shown[0], sizeof shown[0], step);
        return fail(c, f, "communication step size must be finite and > 0 (got %s)", shown[0]);
    }
    if (!isfinite(t)) {
        repr_double(shown[0], sizeof shown[0], t);
        return fail(c, f, "communication point must be finite (got %s)", shown[0]);
    }
    double gap = t - c->time;
    if (fabs(gap) > time_tolerance(c->M->time_tolerance, c->time, step)) {
        repr_double(shown[0], sizeof shown[0], t);
        repr_double(shown[1], sizeof shown[1], c->time);
        return fail(c, f,
                    "communication point t = %s s is not the instance's time %s s (the "
                    "end of the last step, or the time of the restored FMU state)",
                    shown[0], shown[1]);
    }
    char why[300];
    if (bad_input(c, why, sizeof why))
        return fail(c, f, "%s", why);
    int64_t substeps = (int64_t)c->values[c->M->substeps_slot];
    double now = c->time;
    if (gap != 0.0) { /* the host's time, within round-off: each input hold stays put */
        for (int i = 0; i < c->M->n_inputs; i++)
            c->inputs[3 * i + 2] += gap;
        c->time = t;
    }
    memcpy(c->y_next, c->y, sizeof(double) * (size_t)c->n_y);
    int64_t code = B->advance(c->ctx, c->M->ode_model, t, c->y_next, c->n_y, step, substeps,
                              c->h_max, c->inputs, 3 * c->M->n_inputs, c->p, c->n_p, c->work,
                              c->fault);
    if (code == PRHTS_TOO_MANY_STEPS && c->fault[0] == '\0') { /* refused: nothing changed */
        for (int i = 0; gap != 0.0 && i < c->M->n_inputs; i++)
            c->inputs[3 * i + 2] -= gap;
        c->time = now;
        double n = B->internal_steps(c->ctx, step, substeps, c->h_max, c->fault);
        return fail(c, f,
                    "a step of %.17g s needs %.3g internal RK4 steps of at most %.3g s "
                    "(max_internal_step), more than the %.0f one fmi2DoStep may take: use "
                    "shorter communication steps",
                    step, n, c->h_max, c->step_limit);
    }
    if (c->fault[0] != '\0') { /* as Python words an exception of the step */
        c->mode = MODE_ERROR;
        return fail(c, f, "step from t = %.17g s failed: %s", t, c->fault);
    }
    if (code != 0) {
        c->mode = MODE_ERROR;
        return fail(c, f, "step from t = %.17g s failed (code %d)", t, (int)code);
    }
    for (int64_t j = 0; j < c->n_y; j++)
        if (!isfinite(c->y_next[j])) {
            c->mode = MODE_ERROR;
            return fail(c, f, "state became non-finite at t = %.17g s", t + step);
        }
    memcpy(c->y, c->y_next, sizeof(double) * (size_t)c->n_y);
    c->time = t + step;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2CancelStep(fmi2Component component)
{
    ENTER(fmi2CancelStep)
    return fail(c, "fmi2CancelStep", NO_CANCEL);
}

/* a status inquiry the FMU has no answer to: fmi2Discard (see NO_STATUS) */
static fmi2Status no_status(Instance *c, const char *function, const char *why)
{
    logf_(c, fmi2Discard, "%s: %s", function, why);
    return fmi2Discard;
}

PRHTS_EXPORT fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s,
                                      fmi2Status *value)
{
    ENTER(fmi2GetStatus)
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus", NO_STATUS);
}

PRHTS_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s,
                                          fmi2Real *value)
{
    ENTER(fmi2GetRealStatus)
    if (s != fmi2LastSuccessfulTime || value == NULL)
        return no_status(c, "fmi2GetRealStatus", ONLY_REAL_STATUS);
    *value = c->time;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                             fmi2Integer *value)
{
    ENTER(fmi2GetIntegerStatus)
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus", NO_INTEGER_STATUS);
}

PRHTS_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                             fmi2Boolean *value)
{
    ENTER(fmi2GetBooleanStatus)
    if (s != fmi2Terminated || value == NULL)
        return no_status(c, "fmi2GetBooleanStatus", ONLY_BOOLEAN_STATUS);
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                                            fmi2String *value)
{
    ENTER(fmi2GetStringStatus)
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus", NO_STATUS);
}

PRHTS_EXPORT fmi2Status fmi2GetDirectionalDerivative(
    fmi2Component component, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
    const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
    fmi2Real dvUnknown[])
{
    ENTER(fmi2GetDirectionalDerivative)
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail(c, "fmi2GetDirectionalDerivative",
                "not provided (providesDirectionalDerivative is false)");
}

/* --- FMU states ---------------------------------------------------------------------------------- */
/* A state pointer a host hands back is checked against the instance's own live states by
 * its value, never read through first (it may be freed, or not a state at all). */
static State *live_state(Instance *c, fmi2FMUstate s)
{
    for (State *k = c->states; k != NULL; k = k->next)
        if ((void *)k == s)
            return k;
    return NULL;
}

/* The live state at *slot, or a new one (FMI: a state given back is overwritten), with
 * room for size bytes; NULL after logging why. */
static State *state_slot(Instance *c, const char *function, fmi2FMUstate *slot, size_t size)
{
    State *s = live_state(c, *slot);
    if (s == NULL) {
        s = (State *)calloc(1, sizeof(State));
        if (s == NULL) {
            fail(c, function, "out of memory");
            return NULL;
        }
        s->next = c->states;
        c->states = s;
    }
    if (s->size != size) {
        unsigned char *bytes = (unsigned char *)realloc(s->bytes, size);
        if (bytes == NULL) {
            fail(c, function, "out of memory");
            return NULL;
        }
        s->bytes = bytes;
        s->size = size;
    }
    *slot = s;
    return s;
}

PRHTS_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2GetFMUstate)
    if (FMUstate == NULL)
        return fail(c, "fmi2GetFMUstate", "no place for the state (NULL)");
    state_content content = {
        state_mode(c->mode, c->initialized), c->M->n_inputs, c->initialized ? (int32_t)c->n_y : 0,
        c->M->n_values, c->time, c->start_time, c->initialized ? c->h_max : 0.0, c->inputs, c->y,
        c->values};
    size_t size = state_size(content.n_inputs, content.n_y, content.n_values);
    State *s = state_slot(c, "fmi2GetFMUstate", FMUstate, size);
    if (s == NULL)
        return fmi2Error;
    state_write(s->bytes, &content, c->M->identifier, c->M->guid);
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate)
{
    ENTER(fmi2SetFMUstate)
    const char *f = "fmi2SetFMUstate";
    State *s = live_state(c, FMUstate);
    if (s == NULL)
        return fail(c, f, NOT_LIVE);
    state_content st = state_view(s->bytes);
    if (c->initialized && st.n_y == 0)
        return fail(c, f, STATE_BEFORE_INIT);
    if (c->initialized && st.n_y != c->n_y)
        return fail(c, f, "the FMU state has %d states, this instance %d", (int)st.n_y,
                    (int)c->n_y);
    /* FMI 2.0 (2.1.8): the state includes the parameters.  Its packed parameters follow
     * from them; its step bound (of the start state it was initialised on) it carries. */
    double values[PRHTS_MAX_VALUES], p[PRHTS_MAX_P], y[PRHTS_MAX_Y];
    int64_t n_p = c->n_p, n_y = st.n_y;
    char msg[800];
    size_t n_bytes = sizeof(double) * (size_t)st.n_values; /* (<= PRHTS_MAX_VALUES: checked) */
    memcpy(values, st.values, n_bytes);
    /* (the instance's own parameters, as a rollback restores them: p is theirs already) */
    int repack = st.n_y > 0 && !(c->initialized && memcmp(c->values, values, n_bytes) == 0);
    if (repack && B->start(c->ctx, values, p, &n_p, y, &n_y, &c->step_limit, msg, sizeof msg) < 0)
        return fail(c, f, "the FMU state's parameters: %s", msg);
    if (n_y != st.n_y)
        return fail(c, f, "the FMU state has %d states, its parameters %d", (int)st.n_y,
                    (int)n_y);
    memcpy(c->values, values, n_bytes);
    memcpy(c->inputs, st.inputs, sizeof(double) * 3 * (size_t)st.n_inputs);
    c->time = st.time;
    c->start_time = st.start_time;
    if (repack) {
        memcpy(c->p, p, sizeof(double) * (size_t)n_p);
        c->n_p = n_p;
    }
    if (st.n_y > 0) { /* (a fresh instance too: the state initialises it) */
        memcpy(c->y, st.y, sizeof(double) * (size_t)st.n_y);
        c->n_y = st.n_y;
        c->h_max = st.h_max;
        c->initialized = 1;
    }
    c->mode = restored_mode(c->mode, st.mode);
    c->start_ready = 0;
    return fmi2OK;
}

/* Unlink and free one of c's live states. */
static void free_state(Instance *c, fmi2FMUstate s)
{
    for (State **k = &c->states; *k != NULL; k = &(*k)->next)
        if ((void *)*k == s) {
            State *dead = *k;
            *k = dead->next;
            free(dead->bytes);
            free(dead);
            return;
        }
}

PRHTS_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2FreeFMUstate)
    if (FMUstate == NULL)
        return fmi2OK;
    if (live_state(c, (fmi2FMUstate)FMUstate) != NULL) { /* see STATE_NOT_ITS_ADDRESS */
        logf_(c, fmi2Warning, "fmi2FreeFMUstate: %s", STATE_NOT_ITS_ADDRESS);
        free_state(c, (fmi2FMUstate)FMUstate);
        return fmi2OK;
    }
    if (*FMUstate == NULL)
        return fmi2OK;
    if (live_state(c, *FMUstate) == NULL)
        return fail(c, "fmi2FreeFMUstate", NOT_LIVE);
    free_state(c, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate,
                                                   size_t *size)
{
    ENTER(fmi2SerializedFMUstateSize)
    State *s = live_state(c, FMUstate);
    if (s == NULL)
        return fail(c, "fmi2SerializedFMUstateSize", NOT_LIVE);
    if (size == NULL)
        return fail(c, "fmi2SerializedFMUstateSize", NO_SIZE_POINTER);
    *size = s->size;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate,
                                              fmi2Byte serializedState[], size_t size)
{
    ENTER(fmi2SerializeFMUstate)
    State *s = live_state(c, FMUstate);
    if (s == NULL)
        return fail(c, "fmi2SerializeFMUstate", NOT_LIVE);
    if (serializedState == NULL || size < s->size)
        return fail(c, "fmi2SerializeFMUstate", "%zu bytes given, %zu needed", size, s->size);
    memcpy(serializedState, s->bytes, s->size);
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component component,
                                                const fmi2Byte serializedState[], size_t size,
                                                fmi2FMUstate *FMUstate)
{
    ENTER(fmi2DeSerializeFMUstate)
    const char *f = "fmi2DeSerializeFMUstate";
    char why[400];
    if (serializedState == NULL || FMUstate == NULL)
        return fail(c, f, "no bytes or no place for the state (NULL)");
    if (state_check((const unsigned char *)serializedState, size, c->M->identifier, c->M->guid,
                    c->M->n_inputs, c->M->n_values, PRHTS_MAX_Y, why, sizeof why) != 0)
        return fail(c, f, "%s", why);
    State *s = state_slot(c, f, FMUstate, size); /* a live state handed in is reused */
    if (s == NULL)
        return fmi2Error;
    memcpy(s->bytes, serializedState, size);
    return fmi2OK;
}

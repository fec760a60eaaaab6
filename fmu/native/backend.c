/* backend.c -- the native back end (model.h): the equations are the C generated from
 * prhts/ (equations.c, fmu/native/generate.py), the variable table and the start state
 * this FMU's generated model.c.  No Python anywhere. */
#include <stdio.h>
#include <string.h>

#include "equations.h"
#include "fmi2_modes.h" /* (its messages) */
#include "model.h"

/* model.c: the variable table, and the start state from the parameter values (0, or -1
 * with the reason in msg) */
extern const prhts_model prhts_model_info;
int prhts_model_start(const double *values, double *p, int64_t *n_p, double *y, int64_t *n_y,
                      char *msg, size_t len);
double prhts_model_calculated(int index, const double *p, double h_max);

static int ctx_token; /* the context of every instance: the equations keep no state */

static void *native_open(const char *resource_uri, const char *guid, const prhts_model **model,
                         int *fatal, char *msg, size_t len)
{
    (void)resource_uri; /* (the FMU needs no resources) */
    *fatal = 0;
    if (guid == NULL || strcmp(guid, prhts_model_info.guid) != 0) {
        snprintf(msg, len, GUID_MISMATCH, guid != NULL ? guid : "(none)", prhts_model_info.guid);
        return NULL;
    }
    *model = &prhts_model_info;
    snprintf(msg, len, "native C, generated from the prhts equations");
    return &ctx_token;
}

static void native_close(void *ctx) { (void)ctx; }

static int native_start(void *ctx, const double *values, double *p, int64_t *n_p, double *y,
                        int64_t *n_y, double *step_limit, char *msg, size_t len)
{
    (void)ctx;
    *step_limit = prhts_model_info.max_internal_steps;
    if (prhts_model_start(values, p, n_p, y, n_y, msg, len) != 0)
        return -1;
    msg[0] = '\0';
    return 0;
}

static double native_max_step(void *ctx, int64_t model, double t, double *y, int64_t n_y,
                              double *u, int64_t n_u, double *p, int64_t n_p, double *work,
                              char *fault)
{
    (void)ctx;
    return prhts_max_step(model, t, y, n_y, u, n_u, p, n_p, work, PRHTS_WORK_ROWS, n_y, fault);
}

static double native_internal_steps(void *ctx, double step, int64_t substeps, double h_max,
                                    char *fault)
{
    (void)ctx;
    return prhts_internal_steps(step, substeps, h_max, fault);
}

static int64_t native_advance(void *ctx, int64_t model, double t, double *y, int64_t n_y,
                              double step, int64_t substeps, double h_max, double *u, int64_t n_u,
                              double *p, int64_t n_p, double *work, char *fault)
{
    (void)ctx;
    return prhts_advance(model, t, y, n_y, step, substeps, h_max, u, n_u, p, n_p, work,
                         PRHTS_WORK_ROWS, n_y, fault);
}

static void native_outputs(void *ctx, int64_t model, double t, double *y, int64_t n_y, double *u,
                           int64_t n_u, double *p, int64_t n_p, double *out, int64_t n_out,
                           double *scratch, char *fault)
{
    (void)ctx;
    prhts_outputs(model, t, y, n_y, u, n_u, p, n_p, out, n_out, scratch, n_y, fault);
}

static double native_calculated(void *ctx, int index, const double *p, double h_max)
{
    (void)ctx;
    return prhts_model_calculated(index, p, h_max);
}

static void native_logged(void *ctx) { (void)ctx; }

const prhts_backend prhts_equations = {
    native_open,    native_close,      native_start,  native_max_step,
    native_internal_steps, native_advance, native_outputs, native_calculated,
    native_logged,
};

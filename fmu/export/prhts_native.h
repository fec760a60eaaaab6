/* The native path's contract between the export library (prhts_fmi2.c) and the FMU's
 * Python slave: the slave fills one prhts_native (fmu/runtime/compiled.py, class Native, whose
 * ctypes mirror is the only other copy of this layout) and hands over its address; the
 * library then steps the FMU and serves its Real inputs and outputs in C, calling the
 * slave's compiled equations (numba cfuncs of fmu_ode.advance and fmu_ode.outputs).
 * Bump PRHTS_NATIVE_VERSION with any change of layout or meaning. */
#ifndef PRHTS_NATIVE_H
#define PRHTS_NATIVE_H

#include <stdint.h>

#define PRHTS_NATIVE_VERSION 2

/* both return 0; 1 if the equations raised (a division by zero); advance returns 2 if the
 * step needs more internal steps than it may take (y untouched) */
typedef int64_t (*prhts_advance_fn)(int64_t model, double t, double *y, int64_t m, double step,
                                    int64_t substeps, double h_max, double *u, int64_t nu,
                                    double *p, int64_t np, double *work);
typedef int64_t (*prhts_outputs_fn)(int64_t model, double t, double *y, int64_t m, double *u,
                                    int64_t nu, double *p, int64_t np, double *out, int64_t nout,
                                    double *scratch);

typedef struct {
    int64_t version; /* PRHTS_NATIVE_VERSION */
    prhts_advance_fn advance;
    prhts_outputs_fn outputs;
    int64_t model;     /* fmu_ode.GEAR_TRAIN or TORQUE_CONVERTER */
    int64_t substeps;  /* the least internal steps per communication step */
    int64_t m;         /* state size */
    int64_t n_inputs;  /* Real inputs; u holds (value, derivative, time set) of each */
    int64_t np, nout;  /* parameters, outputs */
    double h_max;      /* the longest internal step, s */
    double time_tolerance; /* |t - time| <= this * max(|time|, step): t is the time */
    double *y, *trial; /* state, and the trial state of a step (m each) */
    double *u, *p, *work, *out;
    double *clock; /* clock[0]: the FMU's time */
    const uint32_t *in_vr;  /* value reference of each input, in fmu_ode's order */
    const uint32_t *out_vr; /* of each output, in fmu_ode.OUTPUTS order */
} prhts_native;

#endif

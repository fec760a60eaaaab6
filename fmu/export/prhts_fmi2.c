/* prhts_fmi2.c -- the FMI 2.0 Co-Simulation export library of the prhts FMUs.
 *
 * Built by fmu/build.py (with python_runtime.c; against no Python's headers) and shipped
 * in each FMU as binaries/linux64/<modelIdentifier>.so and binaries/win64/...dll.  It runs
 * the FMU's Python slave (a pythonfmu.Fmi2Slave subclass, fmu/runtime/slave.py) inside
 * the host process:
 *
 *  - Python: a Python host's interpreter is used as it is (never finalized).  In a host
 *    without one (a C/C++ program) a libpython >= 3.10 is found on the machine and
 *    started (python_runtime.c).  Every Python C-API function is looked up at run time,
 *    so the library names no libpython: it loads in any process, and a Python host never
 *    gets a second interpreter.  Every entry point holds the GIL (PyGILState_Ensure /
 *    Release) while it touches Python; the native path (see Native) touches none, and
 *    runs without it.
 *  - The slave: resources/slavemodule.txt names the FMU's own package (its name carries
 *    a hash of the build, resources/<package>/), which is imported from its folder under
 *    that name, without touching sys.path; its module `model` holds the class named like
 *    this library file (the model identifier).  A second build of the same model runs its
 *    own code, and the host's imports stay as they were.  One slave instance per
 *    fmi2Instantiate, Class(instance_name=..., resources=..., visible=...).
 *  - The FMI mode lives here, not in Python: one mode per instance and per function a
 *    mask of the modes it is allowed in, checked before the slave is called
 *    (fmi2_modes.h, shared with the native pair's layer).  The library moves the instance
 *    from mode to mode when a call succeeds; a call that fails with the slave's
 *    InstanceError (a failed step or initialisation) leaves it in Error.  FMU states
 *    record their mode here too.
 *  - Errors: a Python exception is an fmi2Error, logged through the FMI logger (unless the
 *    slave has logged an error-level reason itself during the call); the instance stays
 *    usable.  A KeyboardInterrupt or SystemExit in a Python host is raised in the host
 *    again when the call has returned (hand_back_to_host).  fmi2Fatal only for an
 *    instance that is broken (fmi2Reset could not construct its slave again);
 *    fmi2Instantiate returns NULL, with a log line, when the slave cannot be constructed.
 *  - Log messages the slave queues (Fmi2Slave.log -> log_queue) are forwarded after every
 *    call: warnings and errors always, OK-level messages when logging is on (loggingOn or
 *    fmi2SetDebugLogging, optionally restricted to categories).
 *  - Every reference taken is released, once; fmi2FreeInstance frees everything it holds.
 */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_modes.h" /* the state machine: modes and allowed-mode masks */
#include "fmu_state.h"  /* the serialized FMU-state format, shared with the native pair */
#include "prhts_fmi2.h"
#include "prhts_native.h"
#include "python_api.h" /* api: the Python C API, found at run time (python_runtime.c) */

static void xdecref(PyObject *o)
{
    if (o != NULL)
        api.Py_DecRef(o);
}

static PyObject *incref(PyObject *o)
{
    api.Py_IncRef(o);
    return o;
}

/* --- the component -------------------------------------------------------------------- */
/* An FMU state: its serialized bytes (fmu_state.h: what the slave's _get_fmu_state
 * returned, with the mode it restores, fmi2_modes.h: state_mode), so that serializing is
 * a copy and a deserialized state is the one that was checked.  Each instance keeps a
 * list of its live states, and a pointer a host hands back is checked against that list
 * by its value: never read through (it may be freed, or not a state at all). */
typedef struct State {
    unsigned char *bytes; /* malloc'd: 8-aligned for state_view */
    size_t size;
    struct State *next;
} State;

/* The native path: in Step Complete, with the slave's compiled RK4, fmi2SetReal of Real
 * inputs, fmi2GetReal of Real outputs and fmi2DoStep are served here, in C, without
 * Python: the step and the outputs are numba-compiled functions of the slave's bundled
 * equations (compiled.py), called on buffers the slave owns (compiled.Native).  The slave
 * hands them over (_native_enter) after every call into Python that leaves it in Step
 * Complete and takes them back (_native_leave) before the next call into Python.  What
 * the native path cannot serve (another variable, a non-finite value or result) goes to
 * Python, which handles it or reports why it fails. */
typedef struct {
    PyObject *handle; /* what _native_enter returned (keeps the buffers alive); NULL: off */
    prhts_native k;   /* a copy of the slave's prhts_native (prhts_native.h) */
    int fresh;        /* k.out holds the outputs of the current state and inputs */
} Native;

typedef struct {
    char *name;
    char *resources;  /* a path, from the resource URI */
    char *identifier; /* the model identifier and GUID, which a state records */
    char *guid;
    int n_inputs, n_values; /* the slave's (_state_shape): a state's counts */
    fmi2CallbackFunctions cb;
    int visible;
    int logging_on;
    char **categories; /* enabled by fmi2SetDebugLogging (none: all) */
    size_t n_categories;
    PyObject *cls;      /* the slave class */
    PyObject *instance_error; /* its InstanceError: a failure that leaves the mode Error */
    PyObject *instance; /* the slave */
    PyObject *queue;    /* its log queue (a list of pythonfmu LogMsg) */
    char **strings;     /* what the last fmi2GetString returned */
    size_t n_strings;
    int mode;             /* the FMI mode (fmi2_modes.h) */
    int initialized;      /* the slave has its start state (ExitInitializationMode, a state) */
    fmi2Real last_time;   /* end of the last successful step */
    int wants_terminate;  /* do_step returned False */
    int broken;           /* no slave: every call is fmi2Fatal */
    int reported;         /* an error-level message was logged in this call */
    int no_native;        /* the slave has no native path (no _native_enter) */
    int native_warned;    /* _native_enter failed once: said so (once per slave) */
    State *states;        /* its live FMU states */
    Native native;
} Component;

static void drop_state(Component *c, State *state);

static const char *category_of(fmi2Status s)
{
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int enabled(const Component *c, fmi2Status s, const char *category)
{
    if (s != fmi2OK)
        return 1; /* warnings and errors are not debug logging: always reported */
    if (!c->logging_on)
        return 0;
    if (c->n_categories == 0)
        return 1;
    for (size_t i = 0; i < c->n_categories; i++)
        if (strcmp(c->categories[i], category) == 0 || strcmp(c->categories[i], "logAll") == 0)
            return 1;
    return 0;
}

static void emit(Component *c, fmi2Status s, const char *category, const char *msg)
{
    if (s >= fmi2Error)
        c->reported = 1;
    if (c->cb.logger == NULL || !enabled(c, s, category))
        return;
    /* The logger takes the message as a printf format: C hosts (libcosim, ecos) format
     * it, FMPy passes it on as it is.  A message without '%' reads right in both; in one
     * with '%' each is doubled, which C hosts print as one. */
    const char *name = c->name ? c->name : "";
    if (strchr(msg, '%') == NULL) {
        c->cb.logger(c->cb.componentEnvironment, name, s, category, msg);
        return;
    }
    size_t n = strlen(msg);
    char *escaped = malloc(2 * n + 1);
    if (escaped == NULL)
        return;
    char *q = escaped;
    for (const char *p = msg; *p; p++) {
        *q++ = *p;
        if (*p == '%')
            *q++ = '%';
    }
    *q = '\0';
    c->cb.logger(c->cb.componentEnvironment, name, s, category, escaped);
    free(escaped);
}

#ifdef _WIN32 /* (built with __USE_MINGW_ANSI_STDIO: C99 formats such as %zu) */
#define PRINTF_LIKE(f, a) __attribute__((format(gnu_printf, f, a)))
#else
#define PRINTF_LIKE(f, a) __attribute__((format(printf, f, a)))
#endif
static void logf_(Component *c, fmi2Status s, const char *fmt, ...) PRINTF_LIKE(3, 4);

static void logf_(Component *c, fmi2Status s, const char *fmt, ...)
{
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    emit(c, s, category_of(s), buf);
}

/* A malloc'd UTF-8 copy of str(o) (NULL if that fails; the error is cleared). */
static char *text_of(PyObject *o)
{
    if (o == NULL)
        return NULL;
    PyObject *s = api.PyObject_Str(o);
    char *out = NULL;
    if (s != NULL) {
        Py_ssize_t n;
        const char *u = api.PyUnicode_AsUTF8AndSize(s, &n);
        if (u != NULL)
            out = strdup(u);
        api.Py_DecRef(s);
    }
    if (out == NULL)
        api.PyErr_Clear();
    return out;
}

/* Forward the messages the slave queued, then empty the queue.  No exception may be
 * pending; none is left. */
static void drain(Component *c)
{
    if (c->queue == NULL)
        return;
    Py_ssize_t n = api.PySequence_Size(c->queue);
    if (n <= 0) {
        api.PyErr_Clear();
        return;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = api.PySequence_GetItem(c->queue, i);
        if (item == NULL) {
            api.PyErr_Clear();
            continue;
        }
        PyObject *status = api.PyObject_GetAttrString(item, "status");
        long s = status ? api.PyLong_AsLong(status) : -1;
        if (s < fmi2OK || s > fmi2Pending)
            s = fmi2OK;
        api.PyErr_Clear();
        xdecref(status);
        PyObject *cat = api.PyObject_GetAttrString(item, "category");
        char *category = (cat != NULL && cat != api.None) ? text_of(cat) : NULL;
        api.PyErr_Clear();
        xdecref(cat);
        PyObject *msg = api.PyObject_GetAttrString(item, "msg");
        char *text = text_of(msg);
        xdecref(msg);
        api.Py_DecRef(item);
        emit(c, (fmi2Status)s, category ? category : category_of((fmi2Status)s),
             text ? text : "(a log message that is not text)");
        free(category);
        free(text);
    }
    if (api.PySequence_DelSlice(c->queue, 0, n) < 0)
        api.PyErr_Clear();
}

/* A KeyboardInterrupt or SystemExit (a BaseException that is no Exception) raised in a
 * Python host's own interpreter is the host's: it is kept (`handed`, under the GIL) and
 * raised there again once the FMI call has returned (a pending call, scheduled as the call
 * lets go of the GIL: the host's Python logger may still run before; the interpreter runs
 * it in its main thread, where its signal handlers run too).  The call itself fails as with
 * any other error.  An interpreter started here has no host to hand it to. */
static PyObject **handed; /* type, value, traceback */

static int raise_again(void *arg)
{
    PyObject **e = arg;
    api.PyErr_Restore(e[0], e[1], e[2]);
    free(e);
    return -1;
}

static void drop_handed(void)
{
    for (int i = 0; i < 3; i++)
        xdecref(handed[i]);
    free(handed);
    handed = NULL;
}

static void hand_back_to_host(void)
{
    if (api.embedded || handed != NULL || api.PyErr_Occurred() == NULL ||
        api.PyErr_ExceptionMatches(api.Exception))
        return;
    handed = malloc(3 * sizeof *handed);
    if (handed == NULL)
        return;
    api.PyErr_Fetch(&handed[0], &handed[1], &handed[2]);
    api.PyErr_NormalizeException(&handed[0], &handed[1], &handed[2]);
    for (int i = 0; i < 3; i++)
        if (handed[i] != NULL)
            api.Py_IncRef(handed[i]);
    api.PyErr_Restore(handed[0], handed[1], handed[2]); /* (pending still: its text is logged) */
}

/* An entry point's GIL section: PyGILState_Ensure, and a call under way for a fork to
 * wait for (python_api.h: calls_enter). */
static PyGILState_STATE take_gil(void)
{
    calls_enter();
    return api.PyGILState_Ensure();
}

/* The end of an entry point's GIL section (PyGILState_Release), with what is handed back. */
static void release_gil(PyGILState_STATE gil)
{
    if (handed != NULL && api.Py_AddPendingCall(raise_again, handed) != 0)
        drop_handed(); /* (the queue is full) */
    handed = NULL;
    api.PyGILState_Release(gil);
    calls_leave();
}

/* The pending Python exception as "Type: text" (malloc'd), and clear it (handed back to a
 * Python host first if it is the host's: hand_back_to_host). */
static char *exception_text(void)
{
    hand_back_to_host();
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    api.PyErr_Fetch(&type, &value, &tb);
    if (type == NULL)
        return strdup("no exception set");
    api.PyErr_NormalizeException(&type, &value, &tb);
    PyObject *tname = api.PyObject_GetAttrString(type, "__name__");
    api.PyErr_Clear();
    char *name = text_of(tname);
    char *text = text_of(value);
    xdecref(tname);
    xdecref(type);
    xdecref(value);
    xdecref(tb);
    size_t n = (name ? strlen(name) : 9) + (text ? strlen(text) : 0) + 3;
    char *out = malloc(n);
    if (out != NULL)
        snprintf(out, n, "%s: %s", name ? name : "Exception", text ? text : "");
    free(name);
    free(text);
    return out;
}

/* A Python call of `fmi` failed (exception pending): forward the slave's messages, and
 * log the exception unless the slave has logged an error-level reason itself. */
static void python_failed(Component *c, const char *fmi)
{
    char *text = exception_text();
    drain(c);
    if (!c->reported)
        logf_(c, fmi2Error, "%s: %s", fmi, text ? text : "a Python error");
    free(text);
}

/* A tuple of n new references (stolen; NULL entries: an allocation failed, error set). */
static PyObject *pack(int n, ...)
{
    va_list ap;
    PyObject *t = api.PyTuple_New(n);
    int bad = (t == NULL);
    va_start(ap, n);
    for (int i = 0; i < n; i++) {
        PyObject *o = va_arg(ap, PyObject *);
        if (o == NULL || bad) {
            bad = 1;
            xdecref(o);
            continue;
        }
        api.PyTuple_SetItem(t, i, o);
    }
    va_end(ap);
    if (bad) {
        xdecref(t);
        return NULL;
    }
    return t;
}

/* instance.method(*args): the new result, or NULL after the failure was logged.  args is
 * stolen; NULL means that building them failed (a Python error is pending).  On success
 * the instance moves to mode `next` (0: it stays); a failure with the slave's
 * InstanceError leaves it in Error, any other failure where it was. */
static void native_leave(Component *c);
static void native_enter(Component *c);

static PyObject *invoke(Component *c, const char *fmi, const char *method, PyObject *args,
                        int next)
{
    PyObject *result = NULL;
    c->reported = 0;
    if (args == NULL) { /* not called: say why (the native path, if any, stays as it is) */
        python_failed(c, fmi);
        return NULL;
    }
    native_leave(c);
    if (c->broken) { /* (logged by native_leave) */
        xdecref(args);
        return NULL;
    }
    PyObject *m = api.PyObject_GetAttrString(c->instance, method);
    if (m != NULL) {
        result = api.PyObject_Call(m, args, NULL);
        api.Py_DecRef(m);
    }
    api.Py_DecRef(args);
    if (result == NULL) {
        if (c->instance_error != NULL && api.PyErr_ExceptionMatches(c->instance_error))
            c->mode = MODE_ERROR;
        python_failed(c, fmi);
        native_enter(c);
        return NULL;
    }
    if (next != 0)
        c->mode = next;
    drain(c);
    native_enter(c);
    return result;
}

/* Call a method whose result is only a success; returns the FMI status. */
static fmi2Status invoke_status(Component *c, const char *fmi, const char *method, PyObject *args,
                                int next)
{
    PyObject *r = invoke(c, fmi, method, args, next);
    if (r == NULL)
        return fmi2Error;
    api.Py_DecRef(r);
    return fmi2OK;
}

/* Whether c can be called in its mode (`allowed`: a mask of modes); logs why not, with
 * the value references of a set (nvr > 0).  Python must be usable too. */
static fmi2Status usable_for(Component *c, const char *fmi, int allowed,
                             const fmi2ValueReference *vr, size_t nvr)
{
    if (c == NULL)
        return fmi2Error;
    c->reported = 0;
    if (c->broken) {
        logf_(c, fmi2Fatal, "%s: the instance has no slave (its construction failed)", fmi);
        return fmi2Fatal;
    }
    if (!api.Py_IsInitialized()) {
        logf_(c, fmi2Error, "%s: the Python interpreter has been finalized", fmi);
        return fmi2Error;
    }
    if (!(c->mode & allowed)) {
        char why[300];
        mode_refusal(c->mode, allowed, vr, nvr, why, sizeof why);
        logf_(c, fmi2Error, "%s: %s", fmi, why);
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status usable(Component *c, const char *fmi, int allowed)
{
    return usable_for(c, fmi, allowed, NULL, 0);
}

/* --- the native path (see Native) ------------------------------------------------------ */
static void native_drop(Component *c)
{
    xdecref(c->native.handle);
    memset(&c->native, 0, sizeof c->native);
}

/* A method of the slave without arguments; the new result or NULL (error pending). */
static PyObject *call_method(Component *c, const char *method)
{
    PyObject *m = api.PyObject_GetAttrString(c->instance, method);
    if (m == NULL)
        return NULL;
    PyObject *none = api.PyTuple_New(0);
    PyObject *r = none ? api.PyObject_Call(m, none, NULL) : NULL;
    xdecref(none);
    api.Py_DecRef(m);
    return r;
}

/* Hand the state back to Python (GIL held) before any call into it. */
static void native_leave(Component *c)
{
    if (c->native.handle == NULL)
        return;
    PyObject *r = call_method(c, "_native_leave");
    if (r == NULL) { /* Python would go on from a stale state: the instance is done */
        char *text = exception_text();
        c->broken = 1;
        logf_(c, fmi2Fatal, "native path: the state could not be handed back to Python: %s",
              text ? text : "?");
        free(text);
    }
    xdecref(r);
    native_drop(c);
}

/* Take the state from Python (GIL held) after a call into it, in Step Complete, if the
 * slave allows. */
static void native_enter(Component *c)
{
    if (c->mode != MODE_STEP_COMPLETE || c->no_native || c->instance == NULL ||
        c->native.handle != NULL)
        return;
    if (api.PyErr_Occurred())
        api.PyErr_Clear();
    if (!api.PyObject_HasAttrString(c->instance, "_native_enter")) {
        c->no_native = 1; /* a slave without the native path (another PythonFMU slave) */
        return;
    }
    PyObject *h = call_method(c, "_native_enter");
    if (h == NULL) { /* the Python path serves every call; say why once */
        char *text = exception_text();
        drain(c);
        if (!c->native_warned)
            logf_(c, fmi2Warning, "native path: not taken (%s)", text ? text : "?");
        c->native_warned = 1;
        free(text);
        return;
    }
    drain(c);
    if (h == api.None) {
        api.Py_DecRef(h);
        return;
    }
    /* the slave's Native: its address attribute is that of a prhts_native */
    PyObject *address = api.PyObject_GetAttrString(h, "address");
    const prhts_native *k = address ? api.PyLong_AsVoidPtr(address) : NULL;
    xdecref(address);
    const char *bad = NULL;
    if (k == NULL)
        bad = "the slave's handle has no address";
    else if (k->version != PRHTS_NATIVE_VERSION)
        bad = "the slave's handle is of another version";
    else if (!k->advance || !k->outputs || !k->y || !k->trial || !k->u || !k->p || !k->work ||
             !k->out || !k->clock || !k->in_vr || !k->out_vr || k->substeps < 1 || k->m < 1 ||
             k->n_inputs < 0 || k->np < 0 || k->nout < 0 || !(k->h_max > 0.0))
        bad = "the slave's handle is malformed";
    if (bad != NULL) {
        api.PyErr_Clear();
        logf_(c, fmi2Warning, "native path: not taken (%s)", bad);
        api.Py_DecRef(h);
        return;
    }
    c->native.k = *k;
    c->native.fresh = 0;
    c->native.handle = h;
}

/* The slot of input vr's hold in u (value; derivative at +1, time set at +2), or -1. */
static long native_input(const prhts_native *k, fmi2ValueReference vr)
{
    for (int64_t i = 0; i < k->n_inputs; i++)
        if (k->in_vr[i] == vr)
            return (long)(3 * i);
    return -1;
}

static long native_output(const prhts_native *k, fmi2ValueReference vr)
{
    for (int64_t i = 0; i < k->nout; i++)
        if (k->out_vr[i] == vr)
            return (long)i;
    return -1;
}

/* fmi2SetReal natively: 1 if done, 0 if Python must (nothing was set). */
static int native_set(Component *c, const fmi2ValueReference vr[], size_t nvr,
                      const fmi2Real value[])
{
    prhts_native *k = &c->native.k;
    for (size_t i = 0; i < nvr; i++)
        if (!isfinite(value[i]) || native_input(k, vr[i]) < 0)
            return 0;
    for (size_t i = 0; i < nvr; i++) {
        long slot = native_input(k, vr[i]);
        k->u[slot] = value[i];
        k->u[slot + 2] = k->clock[0]; /* the hold starts now */
    }
    c->native.fresh = 0;
    return 1;
}

/* fmi2SetRealInputDerivatives natively (order 1): 1 if done, 0 if Python must. */
static int native_set_derivatives(Component *c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Integer order[], const fmi2Real value[])
{
    prhts_native *k = &c->native.k;
    for (size_t i = 0; i < nvr; i++)
        if (order[i] != 1 || !isfinite(value[i]) || native_input(k, vr[i]) < 0)
            return 0;
    for (size_t i = 0; i < nvr; i++)
        k->u[native_input(k, vr[i]) + 1] = value[i];
    c->native.fresh = 0;
    return 1;
}

/* fmi2GetReal natively: 1 if done, 0 if Python must. */
static int native_get(Component *c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    prhts_native *k = &c->native.k;
    for (size_t i = 0; i < nvr; i++)
        if (native_output(k, vr[i]) < 0)
            return 0;
    if (!c->native.fresh) {
        if (k->outputs(k->model, k->clock[0], k->y, k->m, k->u, 3 * k->n_inputs, k->p, k->np,
                       k->out, k->nout, k->work) != 0)
            return 0; /* Python says what raised */
        c->native.fresh = 1;
    }
    for (size_t i = 0; i < nvr; i++) { /* (on 0, Python fills value[] or says why not) */
        value[i] = k->out[native_output(k, vr[i])];
        if (!isfinite(value[i]))
            return 0; /* Python says which output and why */
    }
    return 1;
}

/* fmi2DoStep natively: 1 if done, 0 if Python must (the state is untouched): a step
 * that is not from the instance's time, that raised, that needs too many internal steps
 * or whose result is not finite goes to Python, which refuses it with the reason. */
static int native_step(Component *c, fmi2Real t, fmi2Real h)
{
    prhts_native *k = &c->native.k;
    double now = k->clock[0];
    if (!(isfinite(t) && isfinite(h) && h > 0.0))
        return 0;
    if (fabs(t - now) > time_tolerance(k->time_tolerance, now, h)) /* (fabs: a builtin) */
        return 0;
    if (t != now) { /* the host's time, within round-off: each input hold stays put */
        for (int64_t i = 0; i < k->n_inputs; i++)
            k->u[3 * i + 2] += t - now;
        k->clock[0] = t;
    }
    memcpy(k->trial, k->y, (size_t)k->m * sizeof *k->y);
    if (k->advance(k->model, t, k->trial, k->m, h, k->substeps, k->h_max, k->u, 3 * k->n_inputs,
                   k->p, k->np, k->work) != 0)
        return 0;
    for (int64_t j = 0; j < k->m; j++)
        if (!isfinite(k->trial[j]))
            return 0;
    memcpy(k->y, k->trial, (size_t)k->m * sizeof *k->y);
    k->clock[0] = t + h;
    c->native.fresh = 0;
    c->last_time = t + h;
    return 1;
}

/* --- construction ------------------------------------------------------------------------ */
static int hex_digit(char ch)
{
    if (ch >= '0' && ch <= '9')
        return ch - '0';
    if (ch >= 'a' && ch <= 'f')
        return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F')
        return ch - 'A' + 10;
    return -1;
}

/* The local path of a resource URI (file:///path, file://host/path, file:/path, or a
 * plain path), percent-decoded, without a trailing slash; malloc'd. */
static char *resource_path(const char *uri)
{
    if (uri == NULL)
        return NULL;
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (*p != '/') { /* file://host/path */
            p = strchr(p, '/');
            if (p == NULL)
                return NULL;
        }
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] != '\0' && p[2] == ':') /* file:///C:/dir: the path is C:/dir */
        p++;
#endif
    size_t n = strlen(p);
    char *out = malloc(n + 1), *q = out;
    if (out == NULL)
        return NULL;
    for (size_t i = 0; i < n; i++) {
        int hi = i + 2 < n ? hex_digit(p[i + 1]) : -1;
        int lo = i + 2 < n ? hex_digit(p[i + 2]) : -1;
        if (p[i] == '%' && hi >= 0 && lo >= 0) { /* percent-encoded byte */
            *q++ = (char)(hi * 16 + lo);
            i += 2;
        } else {
            *q++ = p[i];
        }
    }
    *q = '\0';
    while (q > out + 1 && q[-1] == '/')
        *--q = '\0';
    return out;
}

/* The first line of resources/slavemodule.txt (malloc'd), or NULL. */
static char *slave_module(const char *resources)
{
    size_t n = strlen(resources) + 32;
    char *path = malloc(n);
    if (path == NULL)
        return NULL;
    snprintf(path, n, "%s/slavemodule.txt", resources);
    FILE *f = fopen(path, "r");
    free(path);
    if (f == NULL)
        return NULL;
    char line[512];
    char *out = NULL;
    if (fgets(line, sizeof line, f) != NULL) {
        line[strcspn(line, "\r\n \t")] = '\0';
        if (line[0] != '\0')
            out = strdup(line);
    }
    fclose(f);
    return out;
}

/* The model identifier: this library's file name without ".so" or ".dll". */
static char *model_identifier(void)
{
    char *path = own_library_path();
    if (path == NULL)
        return NULL;
    const char *slash = strrchr(path, '/'), *backslash = strrchr(path, '\\');
    const char *base = slash > backslash ? slash + 1 : backslash ? backslash + 1 : path;
    char *out = strdup(base);
    free(path);
    if (out != NULL) {
        char *dot = strrchr(out, '.');
        if (dot != NULL && (strcmp(dot, ".so") == 0 || strcmp(dot, ".dll") == 0))
            *dot = '\0';
    }
    return out;
}

/* The value of the XML attribute `name` (given as ` name="`) in `text`, and its length in
 * *len; NULL if there is none. */
static const char *xml_attribute(const char *text, const char *name, size_t *len)
{
    const char *a = strstr(text, name);
    const char *end = a != NULL ? strchr(a + strlen(name), '"') : NULL;
    if (end == NULL)
        return NULL;
    a += strlen(name);
    *len = (size_t)(end - a);
    return a;
}

/* Whether the string s is the len characters at value. */
static int is_value(const char *s, const char *value, size_t len)
{
    return s != NULL && strlen(s) == len && strncmp(s, value, len) == 0;
}

/* 0 if guid matches modelDescription.xml next to the resources (or it cannot be read),
 * else -1 with the expected GUID in `expected`, or, if the resources are those of
 * another FMU than `identifier`, its model identifier in `other`. */
static int check_guid(const char *resources, const char *guid, char *expected, size_t n,
                      const char *identifier, char *other, size_t n_other)
{
    /* no GUID never matches; an unreadable model description (a host that unpacked only
     * binaries and resources) cannot be compared with, and is let pass */
    int missing = guid == NULL ? -1 : 0;
    snprintf(expected, n, "(no readable model description)");
    other[0] = '\0';
    size_t len = strlen(resources) + 32;
    char *path = malloc(len);
    if (path == NULL)
        return missing;
    snprintf(path, len, "%s/../modelDescription.xml", resources);
    FILE *f = fopen(path, "rb");
    free(path);
    if (f == NULL)
        return missing;
    char head[8192];
    size_t got = fread(head, 1, sizeof head - 1, f);
    fclose(f);
    head[got] = '\0';
    /* resources of another FMU (the host's resource location is the fault, not the GUID) */
    size_t m_len, g_len;
    const char *m = xml_attribute(head, " modelIdentifier=\"", &m_len);
    if (m != NULL && identifier != NULL && !is_value(identifier, m, m_len)) {
        snprintf(other, n_other, "%.*s", (int)m_len, m);
        return -1;
    }
    const char *g = xml_attribute(head, " guid=\"", &g_len);
    if (g == NULL)
        return missing;
    snprintf(expected, n, "%.*s", (int)g_len, g);
    return is_value(guid, g, g_len) ? 0 : -1;
}

static PyObject *call_attr(PyObject *obj, const char *name, PyObject *args, PyObject *kwargs);

/* Make the slave instance (and take its log queue and state shape).  -1 with a Python
 * error pending. */
static int construct(Component *c)
{
    PyObject *kwargs = api.PyDict_New();
    if (kwargs == NULL)
        return -1;
    PyObject *name = api.PyUnicode_FromString(c->name);
    PyObject *res = api.PyUnicode_DecodeFSDefault(c->resources);
    PyObject *vis = api.PyBool_FromLong(c->visible);
    int bad = name == NULL || res == NULL || vis == NULL ||
              api.PyDict_SetItemString(kwargs, "instance_name", name) < 0 ||
              api.PyDict_SetItemString(kwargs, "resources", res) < 0 ||
              api.PyDict_SetItemString(kwargs, "visible", vis) < 0;
    xdecref(name);
    xdecref(res);
    xdecref(vis);
    PyObject *args = bad ? NULL : api.PyTuple_New(0);
    PyObject *instance = args ? api.PyObject_Call(c->cls, args, kwargs) : NULL;
    xdecref(args);
    api.Py_DecRef(kwargs);
    if (instance == NULL)
        return -1;
    PyObject *get_queue = api.PyObject_GetAttrString(instance, "_get_log_queue");
    PyObject *none = get_queue ? api.PyTuple_New(0) : NULL;
    PyObject *queue = none ? api.PyObject_Call(get_queue, none, NULL) : NULL;
    xdecref(none);
    xdecref(get_queue);
    /* a slave of PythonFMU's API without ours (no _state_shape) runs, without FMU states:
     * its counts stay -1, and a state of it is refused as one of another FMU */
    int ours = queue != NULL && api.PyObject_HasAttrString(instance, "_state_shape");
    PyObject *shape = ours ? call_attr(instance, "_state_shape", api.PyTuple_New(0), NULL)
                           : NULL;
    PyObject *n_in = shape ? api.PySequence_GetItem(shape, 0) : NULL;
    PyObject *n_val = n_in ? api.PySequence_GetItem(shape, 1) : NULL;
    c->n_inputs = n_in ? (int)api.PyLong_AsLong(n_in) : -1;
    c->n_values = n_val ? (int)api.PyLong_AsLong(n_val) : -1;
    xdecref(n_val);
    xdecref(n_in);
    xdecref(shape);
    if (queue == NULL || (ours && n_val == NULL) || api.PyErr_Occurred()) {
        xdecref(queue);
        api.Py_DecRef(instance);
        return -1;
    }
    c->instance = instance;
    c->queue = queue;
    return 0;
}

/* func(*args, **kwargs) for a callable attribute of obj; args and kwargs stolen (either
 * may be NULL: then the call fails, an error pending).  A new reference or NULL. */
static PyObject *call_attr(PyObject *obj, const char *name, PyObject *args, PyObject *kwargs)
{
    PyObject *f = obj && args ? api.PyObject_GetAttrString(obj, name) : NULL;
    PyObject *r = f ? api.PyObject_Call(f, args, kwargs) : NULL;
    xdecref(f);
    xdecref(args);
    xdecref(kwargs);
    return r;
}

/* The FMU's package, resources/<name>/, imported from its folder under its own name
 * (importlib, as `import name` would if the folder were on sys.path, but without it);
 * Python caches it in sys.modules, so it runs once per process.  NULL, error pending. */
static PyObject *import_package(const char *resources, const char *name)
{
    PyObject *modules = api.PySys_GetObject("modules"); /* borrowed */
    PyObject *cached = modules ? api.PyDict_GetItemString(modules, name) : NULL; /* borrowed */
    if (cached != NULL)
        return incref(cached);
    size_t n = strlen(resources) + 2 * strlen(name) + 32;
    char *dir = malloc(n), *init = malloc(n);
    PyObject *util = NULL, *spec = NULL, *module = NULL, *loaded = NULL;
    if (dir && init && modules) {
        snprintf(dir, n, "%s/%s", resources, name);
        snprintf(init, n, "%s/%s/__init__.py", resources, name);
        util = api.PyImport_ImportModule("importlib.util");
        PyObject *kwargs = api.PyDict_New(), *where = api.PyList_New(1);
        PyObject *entry = api.PyUnicode_DecodeFSDefault(dir);
        if (where && entry)
            api.PyList_SetItem(where, 0, incref(entry));
        if (kwargs && where && entry &&
            api.PyDict_SetItemString(kwargs, "submodule_search_locations", where) == 0) {
            spec = call_attr(util, "spec_from_file_location",
                             pack(2, api.PyUnicode_FromString(name),
                                  api.PyUnicode_DecodeFSDefault(init)),
                             incref(kwargs));
        }
        xdecref(entry);
        xdecref(where);
        xdecref(kwargs);
    }
    if (spec != NULL && spec != api.None) {
        module = call_attr(util, "module_from_spec", pack(1, incref(spec)), NULL);
        if (module && api.PyDict_SetItemString(modules, name, module) == 0) {
            PyObject *loader = api.PyObject_GetAttrString(spec, "loader");
            loaded = call_attr(loader, "exec_module", pack(1, incref(module)), NULL);
            xdecref(loader);
            if (loaded == NULL) { /* as a failed import: no half-run module stays cached */
                PyObject *type, *value, *tb;
                api.PyErr_Fetch(&type, &value, &tb);
                if (api.PyDict_DelItemString(modules, name) != 0)
                    api.PyErr_Clear();
                api.PyErr_Restore(type, value, tb); /* the import's own error */
                xdecref(module);
                module = NULL;
            }
        }
    }
    xdecref(loaded);
    xdecref(spec);
    xdecref(util);
    free(dir);
    free(init);
    return module;
}

/* Import the FMU's package (named in resources/slavemodule.txt), take the class.  -1
 * with a message in `why` (a Python error, if any, has been turned into text). */
static int find_class(Component *c, char *why, size_t n)
{
    char *package = slave_module(c->resources);
    char *class_name = model_identifier();
    if (package == NULL || class_name == NULL) {
        snprintf(why, n, "cannot read %s/slavemodule.txt (or this library's own name)",
                 c->resources);
        free(package);
        free(class_name);
        return -1;
    }
    int rc = -1;
    char *model_name = malloc(strlen(package) + 8);
    PyObject *module = NULL, *cls = NULL;
    PyObject *pkg = model_name ? import_package(c->resources, package) : NULL;
    if (pkg != NULL) {
        snprintf(model_name, strlen(package) + 8, "%s.model", package);
        module = api.PyImport_ImportModule(model_name);
    }
    if (module != NULL)
        cls = api.PyObject_GetAttrString(module, class_name);
    if (cls != NULL && !api.PyCallable_Check(cls)) {
        snprintf(why, n, "%s.%s is not a class", model_name, class_name);
    } else if (cls != NULL) {
        c->cls = incref(cls);
        /* (a slave without one: no failure of its moves the instance to Error) */
        c->instance_error = api.PyObject_GetAttrString(cls, "InstanceError");
        if (c->instance_error == NULL)
            api.PyErr_Clear();
        rc = 0;
    } else {
        char *text = exception_text();
        snprintf(why, n, "cannot load the slave class %s from package %s: %s", class_name,
                 package, text ? text : "?");
        free(text);
    }
    xdecref(cls);
    xdecref(module);
    xdecref(pkg);
    free(model_name);
    free(package);
    free(class_name);
    return rc;
}

static void release_slave(Component *c)
{
    native_drop(c);
    c->no_native = c->native_warned = 0;
    xdecref(c->queue);
    xdecref(c->instance);
    c->queue = NULL;
    c->instance = NULL;
}

static void free_strings(Component *c)
{
    for (size_t i = 0; i < c->n_strings; i++)
        free(c->strings[i]);
    free(c->strings);
    c->strings = NULL;
    c->n_strings = 0;
}

static void free_categories(Component *c)
{
    for (size_t i = 0; i < c->n_categories; i++)
        free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
}

static void free_component(Component *c)
{
    free_strings(c);
    free_categories(c);
    free(c->name);
    free(c->resources);
    free(c->identifier);
    free(c->guid);
    free(c);
}

/* --- inquire, logging -------------------------------------------------------------------- */
PRHTS_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

PRHTS_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

PRHTS_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn,
                                             size_t nCategories, const fmi2String categories[])
{
    Component *c = comp;
    if (c == NULL)
        return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        logf_(c, fmi2Error, "fmi2SetDebugLogging: %zu categories but no array", nCategories);
        return fmi2Error;
    }
    const char *unknown = NULL;
    if (!log_categories_known(categories, nCategories, &unknown)) {
        logf_(c, fmi2Error, "fmi2SetDebugLogging: unknown log category %s (known: %s)", unknown,
              LOG_CATEGORIES_LISTED);
        return fmi2Error;
    }
    free_categories(c);
    c->logging_on = loggingOn != fmi2False;
    if (nCategories > 0) {
        c->categories = calloc(nCategories, sizeof *c->categories);
        if (c->categories == NULL)
            return fmi2Error;
        for (size_t i = 0; i < nCategories; i++) {
            char *copy = categories[i] ? strdup(categories[i]) : NULL;
            if (copy != NULL)
                c->categories[c->n_categories++] = copy;
        }
    }
    return fmi2OK;
}

/* --- life cycle ------------------------------------------------------------------------- */
PRHTS_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                           fmi2String guid, fmi2String resourceLocation,
                                           const fmi2CallbackFunctions *functions,
                                           fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Component *c = calloc(1, sizeof *c);
    if (c == NULL)
        return NULL;
    if (functions != NULL)
        c->cb = *functions;
    c->name = strdup(instanceName ? instanceName : "");
    c->visible = visible != fmi2False;
    c->logging_on = loggingOn != fmi2False;
    char why[2048] = "";
    char expected[128];
    if (c->name == NULL) {
        free_component(c);
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') {
        logf_(c, fmi2Error, "fmi2Instantiate: " NEEDS_A_NAME);
        free_component(c);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        logf_(c, fmi2Error, "fmi2Instantiate: this FMU is for co-simulation only");
        free_component(c);
        return NULL;
    }
    c->resources = resource_path(resourceLocation);
    if (c->resources == NULL) {
        logf_(c, fmi2Error, "fmi2Instantiate: no usable resource location (got %s)",
              resourceLocation ? resourceLocation : "NULL");
        free_component(c);
        return NULL;
    }
    c->identifier = model_identifier();
    char other[128];
    if (check_guid(c->resources, guid, expected, sizeof expected, c->identifier, other,
                   sizeof other) != 0) {
        if (other[0] != '\0')
            logf_(c, fmi2Error, "fmi2Instantiate: " RESOURCES_OF_ANOTHER, resourceLocation,
                  other, c->identifier);
        else
            logf_(c, fmi2Error, "fmi2Instantiate: " GUID_MISMATCH, guid ? guid : "(none)",
                  expected);
        free_component(c);
        return NULL;
    }
    c->guid = strdup(guid);
    if (c->identifier == NULL || c->guid == NULL) {
        logf_(c, fmi2Error, "fmi2Instantiate: out of memory");
        free_component(c);
        return NULL;
    }
    if (python_ready(why, sizeof why) != 0) {
        logf_(c, fmi2Fatal, "fmi2Instantiate: %s", why);
        free_component(c);
        return NULL;
    }
    PyGILState_STATE gil = take_gil();
    int ok = find_class(c, why, sizeof why) == 0;
    if (ok && construct(c) != 0) {
        char *text = exception_text();
        drain(c);
        snprintf(why, sizeof why, "the slave could not be constructed: %s", text ? text : "?");
        free(text);
        ok = 0;
    }
    if (ok) {
        drain(c);
        logf_(c, fmi2OK, "fmi2Instantiate: the slave runs in %s", python_origin());
    } else {
        logf_(c, fmi2Fatal, "fmi2Instantiate: %s", why);
        release_slave(c);
        xdecref(c->cls);
        xdecref(c->instance_error);
    }
    release_gil(gil);
    if (!ok) {
        free_component(c);
        return NULL;
    }
    c->mode = MODE_INSTANTIATED;
    return c;
}

PRHTS_EXPORT void fmi2FreeInstance(fmi2Component comp)
{
    Component *c = comp;
    if (c == NULL)
        return;
    if (api.ready && api.Py_IsInitialized()) {
        PyGILState_STATE gil = take_gil();
        drain(c);
        release_slave(c);
        xdecref(c->cls);
        xdecref(c->instance_error);
        c->cls = c->instance_error = NULL;
        release_gil(gil);
    } /* else the interpreter is gone, and with it what the slave held */
    while (c->states != NULL) /* states the host did not free end with the instance */
        drop_state(c, c->states);
    free_component(c);
}

PRHTS_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                                            fmi2Real tolerance, fmi2Real startTime,
                                            fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2SetupExperiment));
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    PyObject *stop = stopTimeDefined ? api.PyFloat_FromDouble(stopTime) : incref(api.None);
    PyObject *tol = toleranceDefined ? api.PyFloat_FromDouble(tolerance) : incref(api.None);
    st = invoke_status(c, "fmi2SetupExperiment", "setup_experiment",
                       pack(3, api.PyFloat_FromDouble(startTime), stop, tol), 0);
    if (st == fmi2OK)
        c->last_time = startTime;
    release_gil(gil);
    return st;
}

/* A call without arguments, allowed in the modes `allowed`, that moves the instance to
 * `next` when it succeeds. */
static fmi2Status transition(fmi2Component comp, const char *fmi, int allowed,
                             const char *method, int next)
{
    Component *c = comp;
    fmi2Status st = usable(c, fmi, allowed);
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    st = invoke_status(c, fmi, method, api.PyTuple_New(0), next);
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return transition(c, MODES(fmi2EnterInitializationMode), "enter_initialization_mode",
                      MODE_INITIALIZATION);
}

PRHTS_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Component *c = comp;
    fmi2Status st = transition(c, MODES(fmi2ExitInitializationMode), "exit_initialization_mode",
                               MODE_STEP_COMPLETE);
    if (st == fmi2OK)
        c->initialized = 1;
    return st;
}

PRHTS_EXPORT fmi2Status fmi2Terminate(fmi2Component comp)
{
    Component *c = comp;
    if (c != NULL && !c->broken && api.ready && !api.Py_IsInitialized()) {
        /* a host that terminates from a finalizer at interpreter exit (libcosimpy's
         * execution object): the slave ends with the interpreter, nothing is left to do */
        logf_(c, fmi2OK, "fmi2Terminate: the Python interpreter has ended, and the slave with it");
        return fmi2OK;
    }
    return transition(c, MODES(fmi2Terminate), "terminate", MODE_TERMINATED);
}

PRHTS_EXPORT fmi2Status fmi2Reset(fmi2Component comp)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2Reset));
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    drain(c);
    release_slave(c);
    c->mode = MODE_INSTANTIATED;
    c->initialized = 0;
    c->last_time = 0.0;
    c->wants_terminate = 0;
    if (construct(c) != 0) {
        char *text = exception_text();
        c->broken = 1;
        logf_(c, fmi2Fatal, "fmi2Reset: the slave could not be constructed again: %s",
              text ? text : "?");
        free(text);
        st = fmi2Fatal;
    } else {
        drain(c);
    }
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint,
                                   fmi2Real communicationStepSize,
                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Component *c = comp;
    if (c != NULL && c->native.handle != NULL && api.Py_IsInitialized() &&
        native_step(c, currentCommunicationPoint, communicationStepSize))
        return fmi2OK;
    fmi2Status st = usable(c, MODES(fmi2DoStep));
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    PyObject *r = invoke(c, "fmi2DoStep", "do_step",
                         pack(2, api.PyFloat_FromDouble(currentCommunicationPoint),
                              api.PyFloat_FromDouble(communicationStepSize)),
                         0);
    if (r == NULL) {
        st = fmi2Error;
    } else {
        int done = api.PyObject_IsTrue(r);
        api.Py_DecRef(r);
        if (done < 0) {
            python_failed(c, "fmi2DoStep");
            st = fmi2Error;
        } else if (done) {
            c->last_time = currentCommunicationPoint + communicationStepSize;
        } else {
            c->wants_terminate = 1;
            logf_(c, fmi2Discard, "fmi2DoStep: the step from t = %.17g s was not completed",
                  currentCommunicationPoint);
            st = fmi2Discard;
        }
    }
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2CancelStep(fmi2Component comp)
{
    Component *c = comp;
    if (c == NULL)
        return fmi2Error;
    logf_(c, fmi2Error, "fmi2CancelStep: %s", NO_CANCEL);
    return fmi2Error;
}

/* --- values ------------------------------------------------------------------------------- */
static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = api.PyList_New((Py_ssize_t)nvr);
    if (list == NULL)
        return NULL;
    for (size_t i = 0; i < nvr; i++) {
        PyObject *o = api.PyLong_FromUnsignedLong(vr[i]);
        if (o == NULL) {
            api.Py_DecRef(list);
            return NULL;
        }
        api.PyList_SetItem(list, (Py_ssize_t)i, o);
    }
    return list;
}

static fmi2Status arrays_ok(Component *c, const char *fmi, size_t nvr, const void *vr,
                            const void *values)
{
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        logf_(c, fmi2Error, "%s: %zu value references but a NULL array", fmi, nvr);
        return fmi2Error;
    }
    return fmi2OK;
}

enum kind { REAL, INTEGER, BOOLEAN, STRING };
static const char *const GETTERS[] = {"get_real", "get_integer", "get_boolean", "get_string"};
static const char *const SETTERS[] = {"set_real", "set_integer", "set_boolean", "set_string"};

/* Store item (the i-th value a getter returned) in out[i]; 0, or -1 with an error set. */
static int store(Component *c, enum kind k, PyObject *item, size_t i, void *out)
{
    switch (k) {
    case REAL: {
        double d = api.PyFloat_AsDouble(item);
        if (d == -1.0 && api.PyErr_Occurred())
            return -1;
        ((fmi2Real *)out)[i] = d;
        return 0;
    }
    case INTEGER: {
        long v = api.PyLong_AsLong(item);
        if (v == -1 && api.PyErr_Occurred())
            return -1;
        if (v < INT_MIN || v > INT_MAX) {
            logf_(c, fmi2Error, "fmi2GetInteger: value %ld does not fit an fmi2Integer", v);
            return -2;
        }
        ((fmi2Integer *)out)[i] = (fmi2Integer)v;
        return 0;
    }
    case BOOLEAN: {
        int b = api.PyObject_IsTrue(item);
        if (b < 0)
            return -1;
        ((fmi2Boolean *)out)[i] = b ? fmi2True : fmi2False;
        return 0;
    }
    case STRING: {
        Py_ssize_t n;
        const char *u = api.PyUnicode_AsUTF8AndSize(item, &n);
        if (u == NULL)
            return -1;
        c->strings[i] = strdup(u);
        if (c->strings[i] == NULL)
            return -2;
        c->n_strings = i + 1;
        ((fmi2String *)out)[i] = c->strings[i];
        return 0;
    }
    }
    return -2;
}

static const char *const GET_NAMES[] = {"fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean",
                                        "fmi2GetString"};
static const char *const SET_NAMES[] = {"fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
                                        "fmi2SetString"};

static fmi2Status get_values(fmi2Component comp, enum kind k, const fmi2ValueReference vr[],
                             size_t nvr, void *out)
{
    Component *c = comp;
    const char *fmi = GET_NAMES[k];
    fmi2Status st = usable(c, fmi, MODE_READABLE); /* (MODES_fmi2Get*: all alike) */
    if (st == fmi2OK)
        st = arrays_ok(c, fmi, nvr, vr, out);
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    if (k == STRING) {
        free_strings(c);
        c->strings = calloc(nvr ? nvr : 1, sizeof *c->strings);
    }
    PyObject *r = (k == STRING && c->strings == NULL)
                      ? NULL
                      : invoke(c, fmi, GETTERS[k], pack(1, vr_list(vr, nvr)), 0);
    if (r == NULL) {
        st = fmi2Error;
    } else {
        Py_ssize_t n = api.PySequence_Size(r);
        if (n != (Py_ssize_t)nvr) {
            api.PyErr_Clear();
            logf_(c, fmi2Error, "%s: %s returned %zd values for %zu value references", fmi,
                  GETTERS[k], n, nvr);
            st = fmi2Error;
        }
        for (size_t i = 0; st == fmi2OK && i < nvr; i++) {
            PyObject *item = api.PySequence_GetItem(r, (Py_ssize_t)i);
            int rc = item ? store(c, k, item, i, out) : -1;
            xdecref(item);
            if (rc == -1)
                python_failed(c, fmi);
            if (rc != 0)
                st = fmi2Error;
        }
        api.Py_DecRef(r);
    }
    release_gil(gil);
    return st;
}

static PyObject *value_list(Component *c, enum kind k, const void *values, size_t nvr)
{
    PyObject *list = api.PyList_New((Py_ssize_t)nvr);
    if (list == NULL)
        return NULL;
    for (size_t i = 0; i < nvr; i++) {
        PyObject *o = NULL;
        switch (k) {
        case REAL: o = api.PyFloat_FromDouble(((const fmi2Real *)values)[i]); break;
        case INTEGER: o = api.PyLong_FromLong(((const fmi2Integer *)values)[i]); break;
        case BOOLEAN: o = api.PyBool_FromLong(((const fmi2Boolean *)values)[i]); break;
        case STRING: {
            fmi2String s = ((const fmi2String *)values)[i];
            o = s ? api.PyUnicode_FromString(s) : NULL;
            if (o == NULL) { /* nothing reaches the slave: the instance stays as it was */
                api.PyErr_Clear();
                logf_(c, fmi2Error, "fmi2SetString: value %zu is %s", i,
                      s ? "not UTF-8 text" : "NULL");
                api.Py_DecRef(list);
                return NULL;
            }
            break;
        }
        }
        if (o == NULL) {
            api.Py_DecRef(list);
            return NULL;
        }
        api.PyList_SetItem(list, (Py_ssize_t)i, o);
    }
    return list;
}

static fmi2Status set_values(fmi2Component comp, enum kind k, const fmi2ValueReference vr[],
                             size_t nvr, const void *values)
{
    Component *c = comp;
    const char *fmi = SET_NAMES[k];
    fmi2Status st = usable_for(c, fmi, MODE_SETTABLE, vr, nvr);
    if (st == fmi2OK)
        st = arrays_ok(c, fmi, nvr, vr, values);
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    PyObject *list = value_list(c, k, values, nvr);
    if (list == NULL && !api.PyErr_Occurred()) {
        st = fmi2Error; /* logged by value_list */
    } else {
        st = invoke_status(c, fmi, SETTERS[k], pack(2, vr_list(vr, nvr), list), 0);
    }
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                    fmi2Real value[])
{
    Component *comp = c;
    if (comp != NULL && comp->native.handle != NULL && (nvr == 0 || (vr && value)) &&
        api.Py_IsInitialized() && native_get(comp, vr, nvr, value))
        return fmi2OK;
    return get_values(c, REAL, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, fmi2Integer value[])
{
    return get_values(c, INTEGER, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, fmi2Boolean value[])
{
    return get_values(c, BOOLEAN, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2String value[])
{
    return get_values(c, STRING, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                    const fmi2Real value[])
{
    Component *comp = c;
    if (comp != NULL && comp->native.handle != NULL && (nvr == 0 || (vr && value)) &&
        api.Py_IsInitialized() && native_set(comp, vr, nvr, value))
        return fmi2OK;
    return set_values(c, REAL, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer value[])
{
    return set_values(c, INTEGER, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, BOOLEAN, vr, nvr, value);
}

PRHTS_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2String value[])
{
    return set_values(c, STRING, vr, nvr, value);
}

/* --- FMU states ------------------------------------------------------------------------- */
/* The live state of c that s points to, or NULL (then logged): s is compared, not read. */
static State *live_state(Component *c, fmi2FMUstate s)
{
    for (State *state = c->states; state != NULL; state = state->next)
        if (state == s)
            return state;
    return NULL;
}

static State *valid_state(Component *c, const char *fmi, fmi2FMUstate s)
{
    State *state = live_state(c, s);
    if (state != NULL)
        return state;
    logf_(c, fmi2Error, "%s: " NOT_LIVE, fmi);
    return NULL;
}

/* The live state at *slot, or a new one (FMI: a state given back is overwritten), with
 * room for size bytes; NULL after logging why. */
static State *state_slot(Component *c, const char *fmi, fmi2FMUstate *slot, size_t size)
{
    State *state = live_state(c, *slot);
    if (state == NULL) {
        state = calloc(1, sizeof *state);
        if (state == NULL) {
            logf_(c, fmi2Error, "%s: out of memory", fmi);
            return NULL;
        }
        state->next = c->states;
        c->states = state;
    }
    if (state->size != size) {
        unsigned char *bytes = realloc(state->bytes, size);
        if (bytes == NULL) {
            logf_(c, fmi2Error, "%s: out of memory", fmi);
            return NULL;
        }
        state->bytes = bytes;
        state->size = size;
    }
    *slot = state;
    return state;
}

/* Unlink and free a state of c. */
static void drop_state(Component *c, State *state)
{
    for (State **at = &c->states; *at != NULL; at = &(*at)->next) {
        if (*at == state) {
            *at = state->next;
            break;
        }
    }
    free(state->bytes);
    free(state);
}

/* The n floats of a Python sequence (GIL held) into a new array (n = 0: a non-NULL one);
 * NULL with a Python error pending. */
static double *doubles_of(PyObject *seq, Py_ssize_t *n)
{
    *n = seq ? api.PySequence_Size(seq) : -1;
    double *out = *n >= 0 ? malloc(sizeof(double) * (size_t)(*n + 1)) : NULL;
    for (Py_ssize_t i = 0; out != NULL && i < *n; i++) {
        PyObject *item = api.PySequence_GetItem(seq, i);
        out[i] = item ? api.PyFloat_AsDouble(item) : -1.0;
        xdecref(item);
        if (api.PyErr_Occurred()) {
            free(out);
            out = NULL;
        }
    }
    return out;
}

/* A list of n floats (a new reference), NULL with a Python error pending. */
static PyObject *list_of(const double *x, int32_t n)
{
    PyObject *list = api.PyList_New(n);
    for (int32_t i = 0; list != NULL && i < n; i++) {
        double v;
        memcpy(&v, x + i, sizeof v); /* (x points into a state's bytes) */
        PyObject *o = api.PyFloat_FromDouble(v);
        if (o == NULL) {
            api.Py_DecRef(list);
            return NULL;
        }
        api.PyList_SetItem(list, i, o);
    }
    return list;
}

/* What _get_fmu_state returned (time, start time, step bound, holds, y, parameter
 * values), a state of `mode`, written into the state at *slot (GIL held). */
static fmi2Status put_state(Component *c, const char *fmi, fmi2FMUstate *slot, PyObject *r,
                            int mode)
{
    PyObject *item[6] = {NULL};
    double head[3] = {0.0};
    double *arrays[3] = {NULL};
    Py_ssize_t n[3] = {-1, -1, -1};
    int ok = api.PySequence_Size(r) == 6;
    for (int i = 0; ok && i < 6; i++)
        ok = (item[i] = api.PySequence_GetItem(r, i)) != NULL;
    for (int i = 0; ok && i < 3; i++) {
        head[i] = api.PyFloat_AsDouble(item[i]);
        ok = api.PyErr_Occurred() == NULL;
    }
    for (int i = 0; ok && i < 3; i++)
        ok = (arrays[i] = doubles_of(item[3 + i], &n[i])) != NULL;
    fmi2Status st = fmi2Error;
    if (!ok) {
        python_failed(c, fmi);
    } else {
        state_content content = {mode, (int32_t)(n[0] / 3), (int32_t)n[1], (int32_t)n[2],
                                 head[0], head[1], head[2], arrays[0], arrays[1], arrays[2]};
        size_t size = state_size(content.n_inputs, content.n_y, content.n_values);
        State *state = state_slot(c, fmi, slot, size);
        if (state != NULL) {
            state_write(state->bytes, &content, c->identifier, c->guid);
            st = fmi2OK;
        }
    }
    for (int i = 0; i < 3; i++)
        free(arrays[i]);
    for (int i = 0; i < 6; i++)
        xdecref(item[i]);
    api.Py_DecRef(r);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2GetFMUstate));
    if (st != fmi2OK)
        return st;
    if (FMUstate == NULL) {
        logf_(c, fmi2Error, "fmi2GetFMUstate: NULL pointer to the state");
        return fmi2Error;
    }
    PyGILState_STATE gil = take_gil();
    int mode = state_mode(c->mode, c->initialized); /* (taken first: invoke may move it) */
    PyObject *r = invoke(c, "fmi2GetFMUstate", "_get_fmu_state", api.PyTuple_New(0), 0);
    st = r ? put_state(c, "fmi2GetFMUstate", FMUstate, r, mode) : fmi2Error;
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2SetFMUstate));
    if (st != fmi2OK)
        return st;
    State *state = valid_state(c, "fmi2SetFMUstate", FMUstate);
    if (state == NULL)
        return fmi2Error;
    state_content s = state_view(state->bytes);
    int taken_initialized = s.mode != MODE_INSTANTIATED;
    if (c->initialized && !taken_initialized) {
        logf_(c, fmi2Error, "fmi2SetFMUstate: " STATE_BEFORE_INIT);
        return fmi2Error;
    }
    /* the slave restores the content (and, in an instance not yet initialised, first its
     * start state from the state's parameters), the library the mode */
    PyGILState_STATE gil = take_gil();
    PyObject *content = pack(6, api.PyFloat_FromDouble(s.time),
                             api.PyFloat_FromDouble(s.start_time), api.PyFloat_FromDouble(s.h_max),
                             list_of(s.inputs, 3 * s.n_inputs), list_of(s.y, s.n_y),
                             list_of(s.values, s.n_values));
    st = invoke_status(c, "fmi2SetFMUstate", "_set_fmu_state",
                       content ? pack(2, content, api.PyBool_FromLong(taken_initialized)) : NULL,
                       restored_mode(c->mode, s.mode));
    if (st == fmi2OK) {
        c->initialized |= taken_initialized;
        c->last_time = s.time; /* fmi2LastSuccessfulTime: the restored state's */
    }
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Component *c = comp;
    if (c == NULL)
        return fmi2Error;
    if (FMUstate == NULL)
        return fmi2OK;
    State *given = live_state(c, (fmi2FMUstate)FMUstate);
    if (given != NULL) { /* see STATE_NOT_ITS_ADDRESS */
        logf_(c, fmi2Warning, "fmi2FreeFMUstate: %s", STATE_NOT_ITS_ADDRESS);
        drop_state(c, given);
        return fmi2OK;
    }
    if (*FMUstate == NULL)
        return fmi2OK;
    State *state = valid_state(c, "fmi2FreeFMUstate", *FMUstate);
    if (state == NULL)
        return fmi2Error;
    drop_state(c, state);
    *FMUstate = NULL;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate,
                                                   size_t *size)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2SerializedFMUstateSize));
    if (st != fmi2OK)
        return st;
    State *state = valid_state(c, "fmi2SerializedFMUstateSize", FMUstate);
    if (state == NULL)
        return fmi2Error;
    if (size == NULL) {
        logf_(c, fmi2Error, "fmi2SerializedFMUstateSize: " NO_SIZE_POINTER);
        return fmi2Error;
    }
    *size = state->size;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                              fmi2Byte serializedState[], size_t size)
{
    Component *c = comp;
    fmi2Status st = usable(c, MODES(fmi2SerializeFMUstate));
    if (st != fmi2OK)
        return st;
    State *state = valid_state(c, "fmi2SerializeFMUstate", FMUstate);
    if (state == NULL)
        return fmi2Error;
    if (serializedState == NULL && size > 0) {
        logf_(c, fmi2Error, "fmi2SerializeFMUstate: NULL buffer");
        return fmi2Error;
    }
    if (state->size > size) {
        logf_(c, fmi2Error,
              "fmi2SerializeFMUstate: the state needs %zu bytes, the buffer has %zu "
              "(ask fmi2SerializedFMUstateSize)",
              state->size, size);
        return fmi2Error;
    }
    memcpy(serializedState, state->bytes, state->size);
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp,
                                                const fmi2Byte serializedState[], size_t size,
                                                fmi2FMUstate *FMUstate)
{
    static const char *fmi = "fmi2DeSerializeFMUstate";
    Component *c = comp;
    fmi2Status st = usable(c, fmi, MODES_fmi2DeSerializeFMUstate);
    if (st != fmi2OK)
        return st;
    if (FMUstate == NULL || (serializedState == NULL && size > 0)) {
        logf_(c, fmi2Error, "%s: NULL pointer", fmi);
        return fmi2Error;
    }
    char why[400];
    if (state_check((const unsigned char *)(size ? serializedState : ""), size, c->identifier,
                    c->guid, c->n_inputs, c->n_values, INT32_MAX / 16, why, sizeof why) != 0) {
        logf_(c, fmi2Error, "%s: %s", fmi, why);
        return fmi2Error;
    }
    State *state = state_slot(c, fmi, FMUstate, size); /* a live state handed in is reused */
    if (state == NULL)
        return fmi2Error;
    memcpy(state->bytes, serializedState, size);
    return fmi2OK;
}

/* --- not provided (the model description says so) ----------------------------------------- */
static fmi2Status unsupported(fmi2Component comp, const char *fmi, const char *why)
{
    Component *c = comp;
    if (c == NULL)
        return fmi2Error;
    logf_(c, fmi2Error, "%s: %s", fmi, why);
    return fmi2Error;
}

PRHTS_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                     const fmi2ValueReference vUnknown_ref[],
                                                     size_t nUnknown,
                                                     const fmi2ValueReference vKnown_ref[],
                                                     size_t nKnown, const fmi2Real dvKnown[],
                                                     fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative",
                       "not provided (providesDirectionalDerivative is false)");
}

/* The slope of each input's first-order hold (canInterpolateInputs, order 1). */
PRHTS_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[],
                                                    const fmi2Real value[])
{
    static const char *fmi = "fmi2SetRealInputDerivatives";
    Component *c = comp;
    int arrays = nvr == 0 || (vr && order && value);
    int too_many = c != NULL && nvr > (size_t)c->n_inputs;
    if (c != NULL && c->native.handle != NULL && arrays && !too_many && api.Py_IsInitialized() &&
        native_set_derivatives(c, vr, nvr, order, value))
        return fmi2OK;
    fmi2Status st = usable_for(c, fmi, MODE_SETTABLE, arrays ? vr : NULL, nvr);
    if (st == fmi2OK && !arrays) {
        logf_(c, fmi2Error, "%s: %zu value references but a NULL array", fmi, nvr);
        st = fmi2Error;
    }
    if (st == fmi2OK && too_many) {
        logf_(c, fmi2Error, "%s: " MORE_THAN_THE_INPUTS, fmi, nvr, c->n_inputs);
        st = fmi2Error;
    }
    if (st != fmi2OK)
        return st;
    PyGILState_STATE gil = take_gil();
    PyObject *orders = api.PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; orders != NULL && i < nvr; i++) {
        PyObject *o = api.PyLong_FromLong(order[i]);
        if (o == NULL) {
            api.Py_DecRef(orders);
            orders = NULL;
        } else {
            api.PyList_SetItem(orders, (Py_ssize_t)i, o);
        }
    }
    PyObject *args = orders ? pack(3, vr_list(vr, nvr), orders, value_list(c, REAL, value, nvr))
                            : NULL;
    st = invoke_status(c, fmi, "set_real_input_derivatives", args, 0);
    release_gil(gil);
    return st;
}

PRHTS_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                     const fmi2ValueReference vr[], size_t nvr,
                                                     const fmi2Integer order[],
                                                     fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives",
                       "not provided (maxOutputDerivativeOrder is 0)");
}

/* --- status inquiry ------------------------------------------------------------------------- */
/* A status inquiry with nothing to report: fmi2Discard, with why. */
static fmi2Status no_status(fmi2Component comp, const char *fmi, const char *why)
{
    Component *c = comp;
    if (c == NULL)
        return fmi2Error;
    logf_(c, fmi2Discard, "%s: %s", fmi, why);
    return fmi2Discard;
}

PRHTS_EXPORT fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s,
                                      fmi2Status *value)
{
    (void)s, (void)value;
    return no_status(comp, "fmi2GetStatus", NO_STATUS);
}

PRHTS_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s,
                                          fmi2Real *value)
{
    Component *c = comp;
    if (c == NULL || s != fmi2LastSuccessfulTime || value == NULL)
        return no_status(comp, "fmi2GetRealStatus", ONLY_REAL_STATUS);
    *value = c->last_time;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s,
                                             fmi2Integer *value)
{
    (void)s, (void)value;
    return no_status(comp, "fmi2GetIntegerStatus", NO_INTEGER_STATUS);
}

PRHTS_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s,
                                             fmi2Boolean *value)
{
    Component *c = comp;
    if (c == NULL || s != fmi2Terminated || value == NULL)
        return no_status(comp, "fmi2GetBooleanStatus", ONLY_BOOLEAN_STATUS);
    *value = c->wants_terminate ? fmi2True : fmi2False;
    return fmi2OK;
}

PRHTS_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s,
                                            fmi2String *value)
{
    (void)s, (void)value;
    return no_status(comp, "fmi2GetStringStatus", NO_STATUS);
}

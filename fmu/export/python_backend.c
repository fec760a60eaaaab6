/* python_backend.c -- the Python back end of the one FMI front end (model.h), for the
 * PythonFMU pair: the FMU's equations are its bundled Python package (resources/<package>/,
 * named in resources/slavemodule.txt; its name carries a hash of the build), whose
 * equations.Equations gives the variable table at fmi2Instantiate, the start state, and
 * the addresses of the step and the outputs (numba cfuncs, or ctypes callbacks of the
 * plain-Python equations: fmu/runtime/equations.py).  The front end calls those directly
 * on its buffers; Python is entered (GIL held) only on the cold paths.
 *
 *  - Python: a Python host's interpreter is used as it is (never finalized).  In a host
 *    without one (a C/C++ program) a libpython >= 3.10 is found on the machine and
 *    started (python_runtime.c).  Every Python C-API function is looked up at run time,
 *    so the library names no libpython: it loads in any process, and a Python host never
 *    gets a second interpreter.
 *  - The package is imported from its folder under its own name, without touching
 *    sys.path: a second build of the same model runs its own code, and the host's imports
 *    stay as they were.
 *  - A KeyboardInterrupt or SystemExit raised in a Python host during a call is raised in
 *    the host again when the call has returned (hand_back_to_host); the call fails.
 *  - The model identifier is this library's file name; the GUID is checked against the
 *    modelDescription.xml next to the resources.
 */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_modes.h" /* (its messages) */
#include "model.h"
#include "prhts_fmi2.h"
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
    api.PyGILState_Release(gil);
    calls_leave();
}

/* What is handed back is raised in the host once the front end has logged the failure
 * (prhts_backend.logged): a pending call, which the host's interpreter runs in its main
 * thread as the FMI call has returned. */
static void py_logged(void *ctx)
{
    (void)ctx;
    if (handed == NULL || !api.Py_IsInitialized())
        return;
    PyGILState_STATE gil = take_gil();
    if (handed != NULL && api.Py_AddPendingCall(raise_again, handed) != 0)
        drop_handed(); /* (the queue is full) */
    handed = NULL;
    release_gil(gil);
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

/* The pending Python exception's text ("Type: text", malloc'd) into buf, and clear it. */
static void exception_into(char *buf, size_t n)
{
    char *text = exception_text();
    snprintf(buf, n, "%s", text ? text : "a Python error");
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

/* The file `name` of the resources folder, opened with `mode` (NULL if it cannot be). */
static FILE *open_in(const char *resources, const char *name, const char *mode)
{
    size_t n = strlen(resources) + strlen(name) + 2;
    char *path = malloc(n);
    if (path == NULL)
        return NULL;
    snprintf(path, n, "%s/%s", resources, name);
    FILE *f = fopen(path, mode);
    free(path);
    return f;
}

/* The first line of resources/slavemodule.txt (malloc'd), or NULL. */
static char *slave_module(const char *resources)
{
    FILE *f = open_in(resources, "slavemodule.txt", "r");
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
    FILE *f = open_in(resources, "../modelDescription.xml", "rb");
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

/* --- the back end ------------------------------------------------------------------------- */
/* the signatures of the step and outputs entry points (compiled.py, equations.py) */
typedef int64_t (*step_fn)(int64_t model, double t, double *y, int64_t m, double step,
                           int64_t substeps, double h_max, double *u, int64_t nu, double *p,
                           int64_t np, double *work);
typedef int64_t (*outputs_fn)(int64_t model, double t, double *y, int64_t m, double *u,
                              int64_t nu, double *p, int64_t np, double *out, int64_t nout,
                              double *scratch);

typedef struct {
    prhts_model model;          /* the table equations.Equations.table gave */
    prhts_variable *variables;  /* (its names and labels malloc'd) */
    PyObject *equations;        /* the instance's equations.Equations */
    step_fn step;               /* from the last start: compiled or plain */
    outputs_fn outputs;
    double y0[PRHTS_MAX_Y];     /* the state before a step (a failed step's reason) */
} Python;

static void free_python(Python *py)
{
    if (py == NULL)
        return;
    for (int i = 0; py->variables != NULL && i < py->model.n_variables; i++) {
        free((char *)py->variables[i].name);
        free((char *)py->variables[i].label);
    }
    free(py->variables);
    free((char *)py->model.identifier);
    free((char *)py->model.guid);
    free(py);
}

/* item i of seq as a long / double / malloc'd text (a Python error pending on failure) */
static long item_long(PyObject *seq, Py_ssize_t i)
{
    PyObject *o = api.PySequence_GetItem(seq, i);
    long v = o ? api.PyLong_AsLong(o) : -1;
    xdecref(o);
    return v;
}

static double item_double(PyObject *seq, Py_ssize_t i)
{
    PyObject *o = api.PySequence_GetItem(seq, i);
    double v = o ? api.PyFloat_AsDouble(o) : NAN;
    xdecref(o);
    return v;
}

static char *item_text(PyObject *seq, Py_ssize_t i)
{
    PyObject *o = api.PySequence_GetItem(seq, i);
    char *v = text_of(o);
    xdecref(o);
    return v;
}

/* the index of name among names (n of them), or -1 */
static int named(const char *name, const char *const *names, int n)
{
    for (int i = 0; name != NULL && i < n; i++)
        if (strcmp(name, names[i]) == 0)
            return i;
    return -1;
}

static const char *const TYPES[] = {"VAR_REAL", "VAR_INTEGER", "VAR_BOOLEAN"};
static const char *const ROLES[] = {"ROLE_PARAMETER", "ROLE_INPUT", "ROLE_OUTPUT",
                                    "ROLE_CALCULATED"};
static const char *const CHECKS[] = {"CHECK_NONE",     "CHECK_POSITIVE", "CHECK_NONNEGATIVE",
                                     "CHECK_INTEGER",  "CHECK_RANGE",    "CHECK_FINITE",
                                     "CHECK_MIN"};
static const prhts_check CHECK_OF[] = {CHECK_NONE,    CHECK_POSITIVE, CHECK_NONNEGATIVE,
                                       CHECK_INTEGER, CHECK_RANGE,    CHECK_FINITE,
                                       CHECK_MIN};

/* The model of equations.Equations.table() (GIL held): 0, or -1 with why in msg. */
static int read_table(Python *py, PyObject *table, char *msg, size_t len)
{
    PyObject *rows = api.PySequence_Size(table) == 9 ? api.PySequence_GetItem(table, 1) : NULL;
    Py_ssize_t n = rows ? api.PySequence_Size(rows) : -1;
    prhts_model *m = &py->model;
    m->ode_model = item_long(table, 0);
    m->n_values = (int)item_long(table, 2);
    m->n_inputs = (int)item_long(table, 3);
    m->n_outputs = (int)item_long(table, 4);
    m->substeps_slot = (int)item_long(table, 5);
    m->max_substeps = (int)item_long(table, 6);
    m->time_tolerance = item_double(table, 7);
    m->max_internal_steps = item_double(table, 8);
    int ok = n > 0 && api.PyErr_Occurred() == NULL && m->n_values > 0 &&
             m->n_values <= PRHTS_MAX_VALUES && m->n_inputs >= 0 &&
             m->n_inputs <= PRHTS_MAX_INPUTS && m->n_outputs >= 0 &&
             m->n_outputs <= PRHTS_MAX_OUTPUTS && m->substeps_slot >= 0 &&
             m->substeps_slot < m->n_values;
    py->variables = ok ? calloc((size_t)n, sizeof *py->variables) : NULL;
    ok = py->variables != NULL;
    for (Py_ssize_t i = 0; ok && i < n; i++) {
        PyObject *row = api.PySequence_GetItem(rows, i);
        prhts_variable *v = &py->variables[i];
        m->n_variables = (int)i + 1; /* (what free_python frees) */
        char *type = row ? item_text(row, 2) : NULL, *role = row ? item_text(row, 3) : NULL;
        char *check = row ? item_text(row, 6) : NULL;
        int t = named(type, TYPES, 3), r = named(role, ROLES, 4), k = named(check, CHECKS, 7);
        v->vr = row ? (unsigned int)item_long(row, 0) : 0;
        v->name = row ? item_text(row, 1) : NULL;
        v->index = row ? (int)item_long(row, 4) : -1;
        v->start = row ? item_double(row, 5) : NAN;
        v->lo = row ? item_double(row, 7) : NAN;
        v->hi = row ? item_double(row, 8) : NAN;
        v->integer_bounds = row ? (int)item_long(row, 9) : 0;
        v->label = row ? item_text(row, 10) : NULL;
        free(type);
        free(role);
        free(check);
        xdecref(row);
        ok = row != NULL && t >= 0 && r >= 0 && k >= 0 && v->name && v->label &&
             api.PyErr_Occurred() == NULL && v->index >= 0;
        if (ok) {
            v->type = (prhts_type)t;
            v->role = (prhts_role)r;
            v->check = CHECK_OF[k];
            int bound = r == ROLE_PARAMETER ? m->n_values
                        : r == ROLE_INPUT   ? m->n_inputs
                        : r == ROLE_OUTPUT  ? m->n_outputs
                                            : INT_MAX;
            ok = v->index < bound;
        }
    }
    xdecref(rows);
    m->variables = py->variables;
    if (!ok) {
        if (api.PyErr_Occurred())
            exception_into(msg, len);
        else
            snprintf(msg, len, "the equations' variable table is malformed");
        return -1;
    }
    return 0;
}

static void *py_open(const char *resource_uri, const char *guid, const prhts_model **model,
                     int *fatal, char *msg, size_t len)
{
    *fatal = 0;
    char *resources = resource_path(resource_uri);
    if (resources == NULL) {
        snprintf(msg, len, "no usable resource location (got %s)",
                 resource_uri ? resource_uri : "NULL");
        return NULL;
    }
    char *identifier = model_identifier();
    char expected[128], other[128];
    Python *py = calloc(1, sizeof *py);
    if (identifier == NULL || py == NULL || guid == NULL) {
        snprintf(msg, len, guid == NULL ? "no GUID given" : "out of memory");
        free(resources);
        free(identifier);
        free(py);
        return NULL;
    }
    if (check_guid(resources, guid, expected, sizeof expected, identifier, other,
                   sizeof other) != 0) {
        if (other[0] != '\0')
            snprintf(msg, len, RESOURCES_OF_ANOTHER, resource_uri, other, identifier);
        else
            snprintf(msg, len, GUID_MISMATCH, guid, expected);
        free(resources);
        free(identifier);
        free(py);
        return NULL;
    }
    py->model.identifier = identifier;
    py->model.guid = strdup(guid);
    char why[1024];
    if (py->model.guid == NULL || python_ready(why, sizeof why) != 0) {
        *fatal = 1;
        snprintf(msg, len, "%s", py->model.guid == NULL ? "out of memory" : why);
        free(resources);
        free_python(py);
        return NULL;
    }
    char *package = slave_module(resources);
    PyGILState_STATE gil = take_gil();
    PyObject *pkg = package ? import_package(resources, package) : NULL;
    size_t n = package ? strlen(package) + 16 : 0;
    char *module_name = package ? malloc(n) : NULL;
    if (module_name != NULL)
        snprintf(module_name, n, "%s.equations", package);
    PyObject *module = pkg && module_name ? api.PyImport_ImportModule(module_name) : NULL;
    PyObject *equations =
        module ? call_attr(module, "Equations", pack(1, api.PyUnicode_FromString(identifier)),
                           NULL)
               : NULL;
    PyObject *table = equations ? call_attr(equations, "table", api.PyTuple_New(0), NULL) : NULL;
    int ok = table != NULL && read_table(py, table, why, sizeof why) == 0;
    if (package == NULL)
        snprintf(why, sizeof why, "cannot read %s/slavemodule.txt", resources);
    else if (table == NULL)
        exception_into(why, sizeof why);
    if (!ok)
        snprintf(msg, len, "cannot load the equations of %s from package %s: %s", identifier,
                 package ? package : "?", why);
    xdecref(table);
    xdecref(module);
    xdecref(pkg);
    if (ok)
        py->equations = equations;
    else
        xdecref(equations);
    release_gil(gil);
    free(module_name);
    free(package);
    free(resources);
    if (!ok) {
        *fatal = 1;
        free_python(py);
        return NULL;
    }
    *model = &py->model;
    snprintf(msg, len, "the equations run in %s", python_origin());
    return py;
}

static void py_close(void *ctx)
{
    Python *py = ctx;
    if (py == NULL)
        return;
    if (api.ready && api.Py_IsInitialized()) {
        PyGILState_STATE gil = take_gil();
        xdecref(py->equations);
        release_gil(gil);
    } /* else the interpreter is gone, and with it what the equations held */
    free_python(py);
}

/* Whether Python can be called; else the reason in fault. */
static int alive(char *fault)
{
    if (api.Py_IsInitialized())
        return 1;
    snprintf(fault, PRHTS_FAULT_LEN, "the Python interpreter has been finalized");
    return 0;
}

static int py_start(void *ctx, const double *values, double *p, int64_t *n_p, double *y,
                    int64_t *n_y, double *step_limit, char *msg, size_t len)
{
    Python *py = ctx;
    if (!alive(msg))
        return -1;
    PyGILState_STATE gil = take_gil();
    PyObject *r = call_attr(py->equations, "start",
                            pack(1, list_of(values, py->model.n_values)), NULL);
    int rc = -1;
    Py_ssize_t size = r ? api.PySequence_Size(r) : -1;
    if (size == 2) { /* (None, why): the parameters define no start state */
        char *why = item_text(r, 1);
        snprintf(msg, len, "%s", why ? why : "?");
        free(why);
    } else if (size == 7) {
        PyObject *ps = api.PySequence_GetItem(r, 0), *ys = api.PySequence_GetItem(r, 1);
        PyObject *step = api.PySequence_GetItem(r, 3), *outputs = api.PySequence_GetItem(r, 4);
        Py_ssize_t np = -1, ny = -1;
        double *pv = doubles_of(ps, &np), *yv = doubles_of(ys, &ny);
        double limit = item_double(r, 2);
        void *step_at = step ? api.PyLong_AsVoidPtr(step) : NULL;
        void *outputs_at = outputs ? api.PyLong_AsVoidPtr(outputs) : NULL;
        char *note = item_text(r, 5);
        long warn = item_long(r, 6);
        if (api.PyErr_Occurred()) {
            exception_into(msg, len);
        } else if (pv == NULL || yv == NULL || np > PRHTS_MAX_P || ny > PRHTS_MAX_Y ||
                   step_at == NULL || outputs_at == NULL) {
            snprintf(msg, len, "a start state of %zd parameters and %zd states: more than this "
                     "FMU has room for", np, ny);
        } else {
            memcpy(p, pv, sizeof(double) * (size_t)np);
            memcpy(y, yv, sizeof(double) * (size_t)ny);
            *n_p = np;
            *n_y = ny;
            *step_limit = limit;
            py->step = (step_fn)step_at;
            py->outputs = (outputs_fn)outputs_at;
            snprintf(msg, len, "%s", note ? note : "");
            rc = warn ? 1 : 0;
        }
        free(pv);
        free(yv);
        free(note);
        xdecref(ps);
        xdecref(ys);
        xdecref(step);
        xdecref(outputs);
    } else {
        exception_into(msg, len);
    }
    xdecref(r);
    release_gil(gil);
    return rc;
}

/* A float result of equations.<name>(*args) (GIL taken here), or NaN with why in fault. */
static double py_float(Python *py, const char *name, PyObject *(*args)(void *), void *arg,
                       char *fault)
{
    if (!alive(fault))
        return NAN;
    PyGILState_STATE gil = take_gil();
    PyObject *r = call_attr(py->equations, name, args(arg), NULL);
    double v = r ? api.PyFloat_AsDouble(r) : NAN;
    if (api.PyErr_Occurred()) {
        exception_into(fault, PRHTS_FAULT_LEN);
        v = NAN;
    }
    xdecref(r);
    release_gil(gil);
    return v;
}

typedef struct {
    double t;
    double *y, *u, *p;
    int64_t n_y, n_u, n_p;
} state_args;

static PyObject *max_step_args(void *arg)
{
    state_args *a = arg;
    return pack(4, api.PyFloat_FromDouble(a->t), list_of(a->y, (int32_t)a->n_y),
                list_of(a->u, (int32_t)a->n_u), list_of(a->p, (int32_t)a->n_p));
}

static double py_max_step(void *ctx, int64_t model, double t, double *y, int64_t n_y, double *u,
                          int64_t n_u, double *p, int64_t n_p, double *work, char *fault)
{
    (void)model;
    (void)work;
    fault[0] = '\0';
    state_args a = {t, y, u, p, n_y, n_u, n_p};
    return py_float(ctx, "max_step", max_step_args, &a, fault);
}

typedef struct {
    double step, h_max;
    int64_t substeps;
} steps_args;

static PyObject *internal_steps_args(void *arg)
{
    steps_args *a = arg;
    return pack(3, api.PyFloat_FromDouble(a->step), api.PyLong_FromLong((long)a->substeps),
                api.PyFloat_FromDouble(a->h_max));
}

static double py_internal_steps(void *ctx, double step, int64_t substeps, double h_max,
                                char *fault)
{
    fault[0] = '\0';
    steps_args a = {step, h_max, substeps};
    return py_float(ctx, "internal_steps", internal_steps_args, &a, fault);
}

/* Why the step or the outputs just failed (equations.failure; GIL taken here) into fault;
 * a KeyboardInterrupt or SystemExit is handed back to a Python host. */
static void failure(Python *py, PyObject *what_args, char *fault)
{
    PyObject *r = call_attr(py->equations, "failure", what_args, NULL);
    char *text = r ? text_of(r) : NULL;
    if (r == NULL)
        exception_into(fault, PRHTS_FAULT_LEN);
    else
        snprintf(fault, PRHTS_FAULT_LEN, "%s", text ? text : "?");
    free(text);
    xdecref(r);
}

static int64_t py_advance(void *ctx, int64_t model, double t, double *y, int64_t n_y, double step,
                          int64_t substeps, double h_max, double *u, int64_t n_u, double *p,
                          int64_t n_p, double *work, char *fault)
{
    Python *py = ctx;
    fault[0] = '\0';
    if (py->step == NULL || !alive(fault)) {
        if (fault[0] == '\0')
            snprintf(fault, PRHTS_FAULT_LEN, "no start state");
        return 1;
    }
    memcpy(py->y0, y, sizeof(double) * (size_t)n_y);
    int64_t code = py->step(model, t, y, n_y, step, substeps, h_max, u, n_u, p, n_p, work);
    if (code == 0 || code == PRHTS_TOO_MANY_STEPS)
        return code;
    PyGILState_STATE gil = take_gil();
    PyObject *args = pack(8, api.PyLong_FromLong((long)model), api.PyFloat_FromDouble(t),
                          list_of(py->y0, (int32_t)n_y), api.PyFloat_FromDouble(step),
                          api.PyLong_FromLong((long)substeps), api.PyFloat_FromDouble(h_max),
                          list_of(u, (int32_t)n_u), list_of(p, (int32_t)n_p));
    failure(py, pack(2, api.PyUnicode_FromString("step"), args), fault);
    release_gil(gil);
    return code;
}

static void py_outputs(void *ctx, int64_t model, double t, double *y, int64_t n_y, double *u,
                       int64_t n_u, double *p, int64_t n_p, double *out, int64_t n_out,
                       double *scratch, char *fault)
{
    Python *py = ctx;
    fault[0] = '\0';
    if (py->outputs == NULL || !alive(fault)) {
        if (fault[0] == '\0')
            snprintf(fault, PRHTS_FAULT_LEN, "no start state");
        return;
    }
    if (py->outputs(model, t, y, n_y, u, n_u, p, n_p, out, n_out, scratch) == 0)
        return;
    PyGILState_STATE gil = take_gil();
    PyObject *args = pack(6, api.PyLong_FromLong((long)model), api.PyFloat_FromDouble(t),
                          list_of(y, (int32_t)n_y), list_of(u, (int32_t)n_u),
                          list_of(p, (int32_t)n_p), api.PyLong_FromLong((long)n_out));
    failure(py, pack(2, api.PyUnicode_FromString("outputs"), args), fault);
    release_gil(gil);
}

typedef struct {
    int index;
    const double *p;
    int64_t n_p;
    double h_max;
} calculated_args;

static PyObject *calculated_args_of(void *arg)
{
    calculated_args *a = arg;
    return pack(3, api.PyLong_FromLong(a->index), list_of(a->p, (int32_t)a->n_p),
                api.PyFloat_FromDouble(a->h_max));
}

static double py_calculated(void *ctx, int index, const double *p, double h_max)
{
    char fault[PRHTS_FAULT_LEN];
    calculated_args a = {index, p, PRHTS_MAX_P, h_max}; /* (a kernel reads p[i] only) */
    return py_float(ctx, "calculated", calculated_args_of, &a, fault);
}

const prhts_backend prhts_equations = {
    py_open,    py_close,   py_start,      py_max_step, py_internal_steps,
    py_advance, py_outputs, py_calculated, py_logged,
};

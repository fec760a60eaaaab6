/* The part of the Python C API the export library calls, declared here rather than taken
 * from a Python.h: the library is built against no particular Python and runs with any
 * libpython >= 3.10 it finds at run time (python_runtime.c).  Only opaque pointers and
 * plain C types cross the boundary (no struct layouts, no macros that read object
 * fields), and every function is looked up by name at run time, so one binary serves
 * every minor version.  Windows and Linux alike. */
#ifndef PRHTS_PYTHON_API_H
#define PRHTS_PYTHON_API_H

#include <stddef.h>
#include <stdint.h>
#include <wchar.h>

typedef struct _object PyObject;
typedef intptr_t Py_ssize_t; /* ssize_t on Linux, __int64 on win64: both intptr_t */
typedef int PyGILState_STATE; /* an enum in CPython: passed as an int */
enum { PyGILState_LOCKED, PyGILState_UNLOCKED }; /* (its values, stable since 2.3) */
#define PY_SSIZE_T_MAX INTPTR_MAX

/* X(return type, name, parameter list) of every function called through `api` */
#define PY_API(X)                                                                           \
    X(int, Py_IsInitialized, (void))                                                        \
    X(void, Py_InitializeEx, (int))                                                         \
    X(const char *, Py_GetVersion, (void))                                                  \
    X(wchar_t *, Py_DecodeLocale, (const char *, size_t *))                                 \
    X(void *, PyEval_SaveThread, (void))                                                    \
    X(PyGILState_STATE, PyGILState_Ensure, (void))                                          \
    X(void, PyGILState_Release, (PyGILState_STATE))                                         \
    X(void, Py_IncRef, (PyObject *))                                                        \
    X(void, Py_DecRef, (PyObject *))                                                        \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                           \
    X(void, PyErr_NormalizeException, (PyObject **, PyObject **, PyObject **))              \
    X(void, PyErr_Restore, (PyObject *, PyObject *, PyObject *))                            \
    X(PyObject *, PyErr_Occurred, (void))                                                   \
    X(int, Py_AddPendingCall, (int (*)(void *), void *))                                    \
    X(int, PyErr_ExceptionMatches, (PyObject *))                                            \
    X(void, PyErr_Clear, (void))                                                            \
    X(PyObject *, PyObject_Str, (PyObject *))                                               \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                       \
    X(int, PyObject_HasAttrString, (PyObject *, const char *))                              \
    X(PyObject *, PyObject_Call, (PyObject *, PyObject *, PyObject *))                      \
    X(int, PyObject_IsTrue, (PyObject *))                                                   \
    X(int, PyCallable_Check, (PyObject *))                                                  \
    X(PyObject *, PyTuple_New, (Py_ssize_t))                                                \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *))                           \
    X(PyObject *, PyDict_New, (void))                                                       \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))                    \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *))                         \
    X(int, PyDict_DelItemString, (PyObject *, const char *))                                \
    X(PyObject *, PyList_New, (Py_ssize_t))                                                 \
    X(int, PyList_SetItem, (PyObject *, Py_ssize_t, PyObject *))                            \
    X(Py_ssize_t, PySequence_Size, (PyObject *))                                            \
    X(PyObject *, PySequence_GetItem, (PyObject *, Py_ssize_t))                             \
    X(int, PySequence_DelSlice, (PyObject *, Py_ssize_t, Py_ssize_t))                       \
    X(PyObject *, PySys_GetObject, (const char *))                                          \
    X(int, PySys_SetObject, (const char *, PyObject *))                                     \
    X(PyObject *, PyImport_ImportModule, (const char *))                                    \
    X(PyObject *, PyUnicode_FromString, (const char *))                                     \
    X(PyObject *, PyUnicode_DecodeFSDefault, (const char *))                                \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *))                    \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                                 \
    X(PyObject *, PyLong_FromLong, (long))                                                  \
    X(long, PyLong_AsLong, (PyObject *))                                                    \
    X(void *, PyLong_AsVoidPtr, (PyObject *))                                               \
    X(PyObject *, PyFloat_FromDouble, (double))                                             \
    X(double, PyFloat_AsDouble, (PyObject *))                                               \
    X(PyObject *, PyBool_FromLong, (long))                                                  \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t))                    \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, Py_ssize_t *))

struct python_api {
#define X(ret, name, args) ret(*name) args;
    PY_API(X)
#undef X
    void (*Py_SetPythonHome)(const wchar_t *); /* optional: deprecated since 3.11 */
    int *Py_IgnoreEnvironmentFlag;              /* optional: deprecated since 3.12 */
    void (*PyOS_BeforeFork)(void);              /* (none on Windows: no fork) */
    void (*PyOS_AfterFork_Parent)(void);
    void (*PyOS_AfterFork_Child)(void);
    PyObject *None;
    PyObject *Exception; /* PyExc_Exception */
    int minor; /* 3.<minor> */
    int ready; /* every function above is bound (python_ready succeeded once) */
    int embedded; /* the interpreter was started by this library (a copy of it): no host's */
};

extern struct python_api api;

/* Load the API (the process's own Python, else a libpython found here) and start the
 * interpreter if the process has none.  0: ready; -1 with the reason in `why`. */
int python_ready(char *why, size_t n);

/* Around every call into Python (before PyGILState_Ensure, after PyGILState_Release): a
 * native host's fork waits for the calls under way to end (python_runtime.c). */
void calls_enter(void);
void calls_leave(void);

/* Which Python runs the slaves (after python_ready succeeded), for the log. */
const char *python_origin(void);

/* This library's own file path (malloc'd), or NULL. */
char *own_library_path(void);

#endif

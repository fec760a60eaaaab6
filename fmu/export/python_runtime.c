/* python_runtime.c -- find, load and start the Python the FMUs' slaves run in.
 *
 *  - A Python host (FMPy, libcosimpy, ...): its interpreter's symbols are already in the
 *    process; they are used as they are, and the interpreter is never started or ended
 *    here.
 *  - A host without Python (a C/C++ program): a libpython >= 3.10 is found on this
 *    machine, in this order: the path in PRHTS_FMU_LIBPYTHON (then nothing else: a
 *    named library that cannot be used is an error that says why); the dynamic loader's
 *    search path, from the newest minor version down; the python3 on PATH (asked for its
 *    library).  Windows: PRHTS_FMU_LIBPYTHON, python3<minor>.dll on the DLL search path
 *    (PATH), then the Pythons registered under Software\Python\PythonCore.  A library of
 *    Python < 3.10, or one that lacks a function, is passed over (and named in the
 *    error if none is usable).
 *  - Its home (the standard library) is PYTHONHOME if set, else derived from the library's
 *    own location: <prefix>/lib/python3.<minor> above it (Linux), or its folder with Lib\
 *    (Windows).  Either is checked to hold that minor version's standard library before
 *    the interpreter starts, as Py_InitializeEx ends the process without one.
 *  - The interpreter is started with Py_InitializeEx(0) (no signal handlers: the host's
 *    signals stay the host's), which depends on no struct layout of any minor version,
 *    and the GIL is released: every entry point takes it.  It ignores the host's PYTHON*
 *    variables (Py_IgnoreEnvironmentFlag, python -E: a PYTHONPATH meant for another
 *    program or Python must not shadow the standard library or the FMU's imports); the
 *    home is told with Py_SetPythonHome.
 *  - Each FMU's binary is a copy of this library, with statics of its own: finding and
 *    starting Python is done under a lock every copy in the process shares (lock_init),
 *    and a native host's fork() waits for the calls into Python under way (handle_forks).
 */
#ifndef _WIN32
#define _GNU_SOURCE /* dladdr */
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "python_api.h"

struct python_api api;

#ifdef _WIN32
#define NONE_FOUND "none on the DLL search path (PATH) or in the registry"
#else
#define NONE_FOUND "none on the library search path or as the python3 on PATH"
#endif

#define MIN_MINOR 10 /* (its messages say 3.10) */
#define MAX_MINOR 20 /* newest minor version looked for by name */

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN /* (SRW locks, RegGetValue: Windows 7 and newer) */
#include <windows.h>
typedef HMODULE lib_t;
#define SEP '\\'
static lib_t lib_open(const char *path)
{
    /* a path: its folder is searched for its own dependencies (vcruntime140.dll) */
    if (strchr(path, '\\') != NULL || strchr(path, '/') != NULL)
        return LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    return LoadLibraryA(path);
}
static void *lib_sym(lib_t lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void lib_close(lib_t lib) { FreeLibrary(lib); }
static const char *lib_error(void)
{
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
static char *lib_path(void *address)
{
    HMODULE module;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)address, &module))
        return NULL;
    char buffer[MAX_PATH * 4];
    DWORD n = GetModuleFileNameA(module, buffer, sizeof buffer);
    return n == 0 || n >= sizeof buffer ? NULL : _strdup(buffer);
}
static int is_file(const char *path)
{
    DWORD a = GetFileAttributesA(path);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}
static SRWLOCK lock = SRWLOCK_INIT;
static HANDLE shared; /* see lock_init */
static void lock_init(void)
{
    AcquireSRWLockExclusive(&lock);
    char name[64];
    snprintf(name, sizeof name, "Local\\prhts-python-%lu", (unsigned long)GetCurrentProcessId());
    shared = CreateMutexA(NULL, FALSE, name);
    if (shared != NULL)
        WaitForSingleObject(shared, INFINITE); /* (abandoned: ours too) */
}
static void unlock_init(void)
{
    if (shared != NULL) {
        ReleaseMutex(shared);
        CloseHandle(shared);
    }
    shared = NULL;
    ReleaseSRWLockExclusive(&lock);
}
static void watch_forks(void) {} /* (no fork) */
static const int forked_while_held = 0;
#else
#include <dlfcn.h>
#if defined(__GLIBC__) && defined(__x86_64__)
/* manylinux2014 (glibc 2.17): glibc 2.34 moved the dl* and pthread functions into libc
 * under a new version; the original one, which every glibc since 2.2.5 has (libdl.so.2 and
 * libpthread.so.0 before 2.34, libc's compatibility symbols since), is bound instead
 * (tests/test_export_library.py lists what is left above 2.17). */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dlclose,dlclose@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver pthread_mutex_trylock,pthread_mutex_trylock@GLIBC_2.2.5");
__asm__(".symver pthread_rwlock_init,pthread_rwlock_init@GLIBC_2.2.5");
__asm__(".symver pthread_rwlock_rdlock,pthread_rwlock_rdlock@GLIBC_2.2.5");
__asm__(".symver pthread_rwlock_wrlock,pthread_rwlock_wrlock@GLIBC_2.2.5");
__asm__(".symver pthread_rwlock_unlock,pthread_rwlock_unlock@GLIBC_2.2.5");
#endif
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>
typedef void *lib_t;
#define SEP '/'
static lib_t lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_GLOBAL); }
static void *lib_sym(lib_t lib, const char *name) { return dlsym(lib, name); }
static void lib_close(lib_t lib) { dlclose(lib); }
static const char *lib_error(void)
{
    const char *e = dlerror();
    return e ? e : "?";
}
static char *lib_path(void *address)
{
    Dl_info info;
    if (dladdr(address, &info) == 0 || info.dli_fname == NULL)
        return NULL;
    char *real = realpath(info.dli_fname, NULL); /* (a symlink's target: the real prefix) */
    return real ? real : strdup(info.dli_fname);
}
static int is_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f != NULL)
        fclose(f);
    return f != NULL;
}
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int shared = -1; /* see lock_init */
static void lock_init(void)
{
    pthread_mutex_lock(&lock);
    /* an abstract Unix socket named after the process, bound by the holder: the kernel
     * makes the bind atomic, and drops the name with the socket or the process (nothing
     * is left behind, whatever happens); waiters poll every millisecond */
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    int n = snprintf(a.sun_path + 1, sizeof a.sun_path - 1, "prhts-python-%ld", (long)getpid());
    socklen_t size = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
    shared = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    while (shared >= 0 && bind(shared, (struct sockaddr *)&a, size) != 0) {
        if (errno != EADDRINUSE) { /* (no sockets here: this copy's mutex only) */
            close(shared);
            shared = -1;
            break;
        }
        struct timespec pause = {0, 1000 * 1000};
        nanosleep(&pause, NULL);
    }
}
static void unlock_init(void)
{
    if (shared >= 0)
        close(shared);
    shared = -1;
    pthread_mutex_unlock(&lock);
}
/* A child forked while another thread held the lock would find it held for ever (that
 * thread is not in the child), and the parent's name bound while the child lives: the
 * child starts with the lock free and closes its copy of the socket (and python_ready
 * refuses to go on from a start that thread left half done). */
static int forked_while_held;
static void free_lock_in_child(void)
{
    if (pthread_mutex_trylock(&lock) != 0)
        forked_while_held = 1;
    pthread_mutex_init(&lock, NULL);
    if (shared >= 0)
        close(shared);
    shared = -1;
}
static void watch_forks(void) { pthread_atfork(NULL, NULL, free_lock_in_child); }
#endif

static char problem[2048];
static char home[4096]; /* the standard library's prefix of a libpython loaded here */
static char origin[4096 + 256]; /* which Python runs the slaves, for the log */

const char *python_origin(void) { return origin; }

char *own_library_path(void) { return lib_path((void *)&api); }

/* The bound Python's version number ("3.11.7" of "3.11.7 (main, ...)"). */
static const char *version(void)
{
    static char v[32];
    const char *full = api.Py_GetVersion();
    snprintf(v, sizeof v, "%.*s", (int)strcspn(full, " "), full);
    return v;
}

/* 3.<minor> of a version string such as "3.11.7 (main, ...)", or -1 */
static int minor_of(const char *version)
{
    int major = 0, minor = -1;
    if (version == NULL || sscanf(version, "%d.%d", &major, &minor) != 2 || major != 3)
        return -1;
    return minor;
}

/* Take every function from lib; NULL, or what is wrong with it. */
static const char *bind_api(lib_t lib)
{
    static char why[256];
    /* the version first: an old Python lacks functions, and its version is the reason */
    *(void **)(&api.Py_GetVersion) = lib_sym(lib, "Py_GetVersion");
    if (api.Py_GetVersion == NULL)
        return "it lacks Py_GetVersion (not a libpython?)";
    if (minor_of(api.Py_GetVersion()) < MIN_MINOR) {
        snprintf(why, sizeof why, "it is Python %s, the FMU needs 3.%d or newer", version(),
                 MIN_MINOR);
        return why;
    }
#define X(ret, name, args)                                                                  \
    *(void **)(&api.name) = lib_sym(lib, #name);                                            \
    if (api.name == NULL) {                                                                 \
        snprintf(why, sizeof why, "it lacks %s", #name);                                   \
        return why;                                                                         \
    }
    PY_API(X)
#undef X
    *(void **)(&api.Py_SetPythonHome) = lib_sym(lib, "Py_SetPythonHome");
    api.Py_IgnoreEnvironmentFlag = (int *)lib_sym(lib, "Py_IgnoreEnvironmentFlag");
    *(void **)(&api.PyOS_BeforeFork) = lib_sym(lib, "PyOS_BeforeFork");
    *(void **)(&api.PyOS_AfterFork_Parent) = lib_sym(lib, "PyOS_AfterFork_Parent");
    *(void **)(&api.PyOS_AfterFork_Child) = lib_sym(lib, "PyOS_AfterFork_Child");
    api.None = (PyObject *)lib_sym(lib, "_Py_NoneStruct");
    if (api.None == NULL)
        return "it lacks _Py_NoneStruct";
    PyObject **exception = (PyObject **)lib_sym(lib, "PyExc_Exception");
    if (exception == NULL)
        return "it lacks PyExc_Exception";
    api.Exception = *exception;
    api.minor = minor_of(api.Py_GetVersion());
    return NULL;
}

/* where a prefix holds the standard library (STDLIB_WHERE: with the minor version) */
#ifdef _WIN32
#define STDLIB_ZIP "python3%d.zip" /* (python.org's embeddable distribution: beside the DLL) */
#define STDLIB_DIR "Lib\\encodings"
#define STDLIB_WHERE STDLIB_DIR " or " STDLIB_ZIP
#define HOME_LIST "" /* (PYTHONHOME is one folder) */
#else
#define STDLIB_DIR "lib/python3.%d/encodings"
#define STDLIB_WHERE STDLIB_DIR
#define HOME_LIST ":" /* prefix:exec_prefix */
#endif

/* Whether dir holds the standard library of the bound minor version (STDLIB_WHERE). */
static int has_stdlib(const char *dir)
{
    char probe[sizeof home + 64];
#ifdef _WIN32
    snprintf(probe, sizeof probe, "%s\\" STDLIB_ZIP, dir, api.minor);
    if (is_file(probe))
        return 1;
    snprintf(probe, sizeof probe, "%s\\" STDLIB_DIR "\\__init__.py", dir);
#else
    snprintf(probe, sizeof probe, "%s/" STDLIB_DIR "/__init__.py", dir, api.minor);
#endif
    return is_file(probe);
}

/* The standard library's prefix of the libpython at lib_file (minor version known), into
 * `home`: PYTHONHOME if set, else the first folder above the library's that holds it.
 * NULL, or why there is none. */
static const char *find_home(const char *lib_file)
{
    static char why[sizeof home + 256];
    const char *given = getenv("PYTHONHOME");
    if (given != NULL && *given != '\0') {
        char prefix[sizeof home];
        snprintf(prefix, sizeof prefix, "%.*s", (int)strcspn(given, HOME_LIST), given);
        if (!has_stdlib(prefix)) {
            char probe[64];
            snprintf(probe, sizeof probe, STDLIB_WHERE, api.minor);
            snprintf(why, sizeof why,
                     "PYTHONHOME=%.2048s holds no standard library of Python 3.%d (no %s "
                     "there); unset it, or set it to that Python's prefix",
                     given, api.minor, probe);
            return why;
        }
        snprintf(home, sizeof home, "%s", given);
        return NULL;
    }
    char dir[sizeof home];
    snprintf(dir, sizeof dir, "%s", lib_file);
    for (char *cut = strrchr(dir, SEP); cut != NULL && cut != dir; cut = strrchr(dir, SEP)) {
        *cut = '\0'; /* one folder up */
        if (has_stdlib(dir)) {
            snprintf(home, sizeof home, "%s", dir);
            return NULL;
        }
    }
    return "its standard library (encodings) was not found above it; set PYTHONHOME";
}

/* Try one candidate; 1: loaded and bound (and its home found), 0: passed over (why
 * appended to `problem`). */
static int try_library(const char *name)
{
    lib_t lib = lib_open(name);
    if (lib == NULL) {
        return 0; /* (not there: not worth a line, except when named explicitly) */
    }
    const char *why = bind_api(lib);
    char *file = why ? NULL : lib_path((void *)api.Py_GetVersion);
    if (why == NULL)
        why = find_home(file ? file : name);
    if (why != NULL) {
        size_t used = strlen(problem);
        snprintf(problem + used, sizeof problem - used, "%s%s: %s", used ? "; " : "",
                 file ? file : name, why);
        free(file);
        lib_close(lib);
        return 0;
    }
    snprintf(origin, sizeof origin, "Python %s from %.2048s (home %.1800s)", version(),
             file ? file : name, home);
    free(file);
    return 1;
}

#ifdef _WIN32
/* The DLLs of the Pythons registered for this user and machine (PEP 514). */
static int try_registered(void)
{
    HKEY roots[2] = {HKEY_CURRENT_USER, HKEY_LOCAL_MACHINE};
    for (int minor = MAX_MINOR; minor >= MIN_MINOR; minor--) {
        for (int r = 0; r < 2; r++) {
            char key[128], dir[MAX_PATH], dll[MAX_PATH + 32];
            DWORD size = sizeof dir;
            snprintf(key, sizeof key, "Software\\Python\\PythonCore\\3.%d\\InstallPath", minor);
            if (RegGetValueA(roots[r], key, NULL, RRF_RT_REG_SZ, NULL, dir, &size) != ERROR_SUCCESS)
                continue;
            size_t n = strlen(dir);
            snprintf(dll, sizeof dll, "%s%spython3%d.dll", dir,
                     n && dir[n - 1] == '\\' ? "" : "\\", minor);
            if (try_library(dll))
                return 1;
        }
    }
    return 0;
}

static int find_python(void)
{
    char name[32];
    for (int minor = MAX_MINOR; minor >= MIN_MINOR; minor--) {
        snprintf(name, sizeof name, "python3%d.dll", minor);
        if (try_library(name))
            return 1;
    }
    return try_registered();
}

/* The process's own Python: a python3<minor>.dll already loaded. */
static lib_t loaded_python(void)
{
    char name[32];
    for (int minor = MAX_MINOR; minor >= 0; minor--) {
        snprintf(name, sizeof name, "python3%d.dll", minor);
        HMODULE m = GetModuleHandleA(name);
        if (m != NULL)
            return m;
    }
    return NULL;
}
#else
/* The libpython of the python3 on PATH, as it reports it (shims, venvs and prefixes
 * resolved by the interpreter itself). */
static int try_path_python(void)
{
    FILE *p = popen("python3 -I -S -c \"import sysconfig as s, os; "
                    "print(os.path.join(s.get_config_var('LIBDIR') or '', "
                    "s.get_config_var('INSTSONAME') or ''))\" 2>/dev/null",
                    "r");
    if (p == NULL)
        return 0;
    char line[4096] = "";
    char *got = fgets(line, sizeof line, p);
    pclose(p);
    if (got == NULL)
        return 0;
    line[strcspn(line, "\r\n")] = '\0';
    return line[0] != '\0' && try_library(line);
}

static int find_python(void)
{
    char name[64];
    for (int minor = MAX_MINOR; minor >= MIN_MINOR; minor--) {
        snprintf(name, sizeof name, "libpython3.%d.so.1.0", minor);
        if (try_library(name))
            return 1;
        snprintf(name, sizeof name, "libpython3.%d.so", minor);
        if (try_library(name))
            return 1;
    }
    return try_path_python();
}

/* The process's own Python: its symbols in the global scope (a handle of the program,
 * not RTLD_DEFAULT, which is NULL: it could not be told from "none"). */
static lib_t loaded_python(void)
{
    lib_t self = dlopen(NULL, RTLD_NOW);
    if (self != NULL && dlsym(self, "Py_IsInitialized") != NULL)
        return self;
    if (self != NULL)
        dlclose(self);
    return NULL;
}
#endif

/* problem = before + problem + after */
static void wrap_problem(const char *before, const char *after)
{
    char copy[sizeof problem];
    snprintf(copy, sizeof copy, "%s", problem);
    snprintf(problem, sizeof problem, "%s%.1900s%s", before, copy, after);
}

static void load_api(void)
{
    lib_t own = loaded_python();
    if (own != NULL) { /* a Python process */
        const char *why = bind_api(own);
        if (why != NULL)
            snprintf(problem, sizeof problem, "the host's Python cannot run the FMU: %s", why);
        api.ready = why == NULL;
        snprintf(origin, sizeof origin, "the host's Python %s", version());
        return;
    }
    const char *named = getenv("PRHTS_FMU_LIBPYTHON");
    if (named != NULL && *named != '\0') {
        if (try_library(named))
            api.ready = 1;
        else if (problem[0] == '\0')
            snprintf(problem, sizeof problem, "cannot load PRHTS_FMU_LIBPYTHON=%s: %s", named,
                     lib_error());
        else
            wrap_problem("cannot use PRHTS_FMU_LIBPYTHON: ", "");
        return;
    }
    if (find_python()) {
        api.ready = 1;
        return;
    }
    if (problem[0] == '\0')
        snprintf(problem, sizeof problem, "%s", NONE_FOUND);
    wrap_problem("no usable Python 3.10 or newer found (",
                 "); install one, or set PRHTS_FMU_LIBPYTHON to its shared library");
}

/* The attribute of sys by which the copy of this library that started Python tells the
 * other copies in the process (each FMU's binary is one, with statics of its own) that it
 * did, and which Python it is. */
#define STARTED_HERE "_prhts_started"

/* Python started here: tell the other copies (GIL held; an error is only cleared). */
static void mark_started(void)
{
    PyObject *text = api.PyUnicode_FromString(origin);
    if (text == NULL || api.PySys_SetObject(STARTED_HERE, text) != 0)
        api.PyErr_Clear();
    if (text != NULL)
        api.Py_DecRef(text);
}

/* Python was running already: started by another copy (then its origin is taken), or the
 * host's own. */
static void ask_who_started(void)
{
    PyGILState_STATE gil = api.PyGILState_Ensure();
    PyObject *mark = api.PySys_GetObject(STARTED_HERE); /* borrowed */
    Py_ssize_t size;
    const char *text = mark ? api.PyUnicode_AsUTF8AndSize(mark, &size) : NULL;
    if (text != NULL) {
        api.embedded = 1;
        snprintf(origin, sizeof origin, "%s", text);
    }
    api.PyErr_Clear();
    api.PyGILState_Release(gil);
}

#ifndef _WIN32
/* A native host that forks (fork(), which Python is not told of, unlike os.fork) while
 * another of its threads is in a call into Python would leave the child a GIL that no
 * thread of the child ever releases, and whatever that call held half done (an import's
 * module lock: the child's next import of it waits for ever).  So a fork waits for the calls
 * under way (`calls`: each holds it for reading, the fork for writing), then takes the GIL
 * and tells Python of the fork, as os.fork does; the child goes on from a state no call is
 * in.  A fork from within a call (the host's logger) cannot wait for itself: it goes on.
 * Only in a process whose interpreter was started here (by any copy): a Python host forks
 * holding the GIL, which a call under way may be waiting for; its forks are its own. */
static pthread_rwlock_t calls = PTHREAD_RWLOCK_INITIALIZER;
static __thread int in_call; /* this thread's calls under way (nested: a logger's) */
void calls_enter(void)
{
    if (in_call++ == 0)
        pthread_rwlock_rdlock(&calls);
}
void calls_leave(void)
{
    if (--in_call == 0)
        pthread_rwlock_unlock(&calls);
}
static int started_here; /* this copy started Python: it tells Python of forks */
static int fork_waited;  /* the fork took `calls` */
static PyGILState_STATE fork_gil;
static void before_fork(void)
{
    fork_waited = in_call == 0 && pthread_rwlock_wrlock(&calls) == 0;
    if (started_here) { /* (its handler is the first registered: it runs after the others') */
        fork_gil = api.PyGILState_Ensure();
        api.PyOS_BeforeFork();
    }
}
static void after_fork(int child)
{
    if (started_here && child) {
        api.PyOS_AfterFork_Child(); /* (this thread holds the GIL, the others are gone) */
        /* this thread's state stays (the child's main thread's): a release could delete
         * the last one left, and 3.11 cannot make a first one again ("init_threadstate:
         * thread state already initialized") */
        if (fork_gil == PyGILState_LOCKED)
            api.PyGILState_Release(fork_gil);
        else
            api.PyEval_SaveThread();
    } else if (started_here) {
        api.PyOS_AfterFork_Parent();
        api.PyGILState_Release(fork_gil);
    }
    if (fork_waited && child) /* (glibc's unlock goes by thread id, which the child's differs) */
        pthread_rwlock_init(&calls, NULL);
    else if (fork_waited)
        pthread_rwlock_unlock(&calls);
}
static void after_fork_parent(void) { after_fork(0); }
static void after_fork_child(void) { after_fork(1); }
/* Python runs in a process without a Python of its own (started: by this copy). */
static void handle_forks(int started)
{
    started_here = started && api.PyOS_BeforeFork && api.PyOS_AfterFork_Parent &&
                   api.PyOS_AfterFork_Child;
    pthread_atfork(before_fork, after_fork_parent, after_fork_child);
}
#else
void calls_enter(void) {}
void calls_leave(void) {}
static void handle_forks(int started) { (void)started; }
#endif

int python_ready(char *why, size_t n)
{
    static int loaded, complete; /* (complete: this copy's start, all of it) */
    int rc = 0;
    lock_init(); /* (every copy's: one at a time finds, binds and starts Python) */
    if (forked_while_held && !complete) {
        snprintf(why, n, "this process was forked while another of its threads was starting "
                         "Python: it cannot be started in the child (instantiate an FMU before "
                         "forking, or in the child only)");
        unlock_init();
        return -1;
    }
    if (!loaded) {
        watch_forks();
        load_api();
        loaded = 1;
    }
    if (!api.ready) {
        snprintf(why, n, "%s", problem);
        rc = -1;
    } else if (!api.Py_IsInitialized()) {
        if (home[0] != '\0') { /* (checked by find_home) */
            static wchar_t *whome; /* (Python keeps the pointer) */
            if (whome == NULL)
                whome = api.Py_DecodeLocale(home, NULL);
            if (whome != NULL && api.Py_SetPythonHome != NULL) {
                api.Py_SetPythonHome(whome);
                if (api.Py_IgnoreEnvironmentFlag != NULL) /* (see the top) */
                    *api.Py_IgnoreEnvironmentFlag = 1;
            } else {
#ifdef _WIN32
                _putenv_s("PYTHONHOME", home);
#else
                setenv("PYTHONHOME", home, 1);
#endif
            }
        }
        api.Py_InitializeEx(0);
        if (api.Py_IsInitialized()) {
            api.embedded = 1;
            mark_started();
            handle_forks(1);
            api.PyEval_SaveThread(); /* release the GIL: every call takes it */
            complete = 1;
        } else {
            snprintf(why, n, "cannot initialise Python %s", version());
            rc = -1;
        }
    } else if (!complete) {
        ask_who_started();
        if (api.embedded)
            handle_forks(0);
        complete = 1;
    }
    unlock_init();
    return rc;
}

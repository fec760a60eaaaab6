/* A native FMI 2.0 host for the tests (Linux; no libpython in this process) that uses the
 * FMUs from several threads, as tests/c_host.c does from one.  Each FMU is given as its
 * unpacked binary, resource URI, GUID and the value reference of its Boolean parameter
 * `compiled` (set false: the plain-Python path, and no numba to import).
 *
 *   c_threads_host two <binary> <uri> <guid> <vr> <binary> <uri> <guid> <vr>
 *       both FMUs instantiated at the same moment from two threads (a barrier), then each
 *       initialised, stepped and freed; prints "thread <i> ok" per thread.
 *   c_threads_host forkstart <binary> <uri> <guid> <vr>
 *       the main thread forks C_HOST_FORK_DELAY_US (default 2000) after a second thread
 *       has begun to instantiate, initialise and step the FMU (starting Python); the child
 *       instantiates it: "child ok", or "child refused" with the log line.
 *   c_threads_host fork <binary> <uri> <guid> <vr>
 *       a second thread runs a long fmi2DoStep (in Python) while the main thread forks; the
 *       child makes, steps and frees an instance of its own and prints "child ok" (an alarm
 *       ends it after 20 s, should it hang), the parent then "parent ok".
 */
#ifdef _WIN32 /* (the "two" mode only; threads from mingw-w64's winpthreads, linked static) */
#include <windows.h>
#define dlopen(path, flags) ((void *)LoadLibraryA(path))
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#define dlerror() "LoadLibrary failed"
#else
#include <dlfcn.h>
#include <sys/wait.h>
#include <unistd.h>
#endif
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host_logger.h"
#include "prhts_fmi2.h"

typedef struct {
    const char *binary, *uri, *guid;
    fmi2ValueReference compiled;
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    fmi2Status (*setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*set_boolean)(fmi2Component, const fmi2ValueReference *, size_t,
                              const fmi2Boolean *);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit)(fmi2Component);
    fmi2Status (*step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*free_instance)(fmi2Component);
} Fmu;

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static pthread_barrier_t barrier;

static int load(Fmu *f, char **arg)
{
    f->binary = arg[0], f->uri = arg[1], f->guid = arg[2];
    f->compiled = (fmi2ValueReference)strtoul(arg[3], NULL, 10);
    void *lib = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return -1;
    }
    *(void **)&f->instantiate = dlsym(lib, "fmi2Instantiate");
    *(void **)&f->setup = dlsym(lib, "fmi2SetupExperiment");
    *(void **)&f->set_boolean = dlsym(lib, "fmi2SetBoolean");
    *(void **)&f->enter = dlsym(lib, "fmi2EnterInitializationMode");
    *(void **)&f->exit = dlsym(lib, "fmi2ExitInitializationMode");
    *(void **)&f->step = dlsym(lib, "fmi2DoStep");
    *(void **)&f->free_instance = dlsym(lib, "fmi2FreeInstance");
    return f->instantiate && f->setup && f->set_boolean && f->enter && f->exit && f->step &&
                   f->free_instance
               ? 0
               : -1;
}

/* An instance of f, initialised on the plain-Python path; NULL on any failure. */
static fmi2Component start(Fmu *f, const char *name)
{
    fmi2Component c = f->instantiate(name, fmi2CoSimulation, f->guid, f->uri, &callbacks,
                                     fmi2False, fmi2False);
    fmi2Boolean off = fmi2False;
    if (c == NULL || f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        f->set_boolean(c, &f->compiled, 1, &off) != fmi2OK || f->enter(c) != fmi2OK ||
        f->exit(c) != fmi2OK)
        return NULL;
    return c;
}

/* Instantiate, initialise, 5 steps, free; 0 if all succeeded. */
static int run(Fmu *f, const char *name, int wait)
{
    if (wait)
        pthread_barrier_wait(&barrier);
    fmi2Component c = start(f, name);
    if (c == NULL)
        return -1;
    for (int i = 0; i < 5; i++)
        if (f->step(c, i * 1.5e-5, 1.5e-5, fmi2True) != fmi2OK)
            return -1;
    f->free_instance(c);
    return 0;
}

static Fmu fmus[2];

static void *two_thread(void *arg)
{
    intptr_t i = (intptr_t)arg;
    int rc = run(&fmus[i], i ? "second" : "first", 1);
    printf("thread %d %s\n", (int)i, rc == 0 ? "ok" : "failed");
    fflush(stdout);
    return (void *)(intptr_t)rc;
}

#ifndef _WIN32
static fmi2Component busy;
static volatile int stepping;

static void *long_step(void *arg)
{
    (void)arg;
    stepping = 1;
    fmi2Status st = fmus[0].step(busy, 0.0, 0.02, fmi2True); /* (about a second in Python) */
    printf("long step: status %d\n", (int)st);
    fflush(stdout);
    return NULL;
}

#endif

int main(int argc, char **argv)
{
    pthread_barrier_init(&barrier, NULL, 2);
    if (argc == 10 && strcmp(argv[1], "two") == 0) {
        if (load(&fmus[0], argv + 2) != 0 || load(&fmus[1], argv + 6) != 0)
            return 2;
        pthread_t t[2];
        void *rc[2];
        for (intptr_t i = 0; i < 2; i++)
            pthread_create(&t[i], NULL, two_thread, (void *)i);
        for (int i = 0; i < 2; i++)
            pthread_join(t[i], &rc[i]);
        return rc[0] == NULL && rc[1] == NULL ? 0 : 1;
    }
#ifndef _WIN32
    if (argc == 6 && strcmp(argv[1], "forkstart") == 0) {
        if (load(&fmus[0], argv + 2) != 0)
            return 2;
        pthread_t t;
        pthread_create(&t, NULL, two_thread, (void *)0); /* (its barrier: this thread) */
        pthread_barrier_wait(&barrier);
        const char *delay = getenv("C_HOST_FORK_DELAY_US"); /* (Python starts in ~10 ms) */
        struct timespec pause = {0, 1000 * (delay ? strtol(delay, NULL, 10) : 2000)};
        nanosleep(&pause, NULL);
        pid_t pid = fork();
        if (pid == 0) {
            alarm(20);
            fmi2Component c = fmus[0].instantiate("child", fmi2CoSimulation, fmus[0].guid,
                                                  fmus[0].uri, &callbacks, fmi2False, fmi2False);
            printf("child %s\n", c != NULL ? "ok" : "refused");
            fflush(stdout);
            _exit(0);
        }
        int status = 0;
        waitpid(pid, &status, 0);
        pthread_join(t, NULL);
        printf("child status %d\nparent ok\n", status);
        return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
    }
    if (argc == 6 && strcmp(argv[1], "fork") == 0) {
        if (load(&fmus[0], argv + 2) != 0)
            return 2;
        busy = start(&fmus[0], "busy"); /* (the main thread starts Python) */
        if (busy == NULL)
            return 1;
        pthread_t t;
        pthread_create(&t, NULL, long_step, NULL);
        struct timespec tick = {0, 1000 * 1000}, pause = {0, 300 * 1000 * 1000};
        while (!stepping)
            nanosleep(&tick, NULL);
        nanosleep(&pause, NULL); /* well inside the long step */
        printf("forking\n");
        fflush(stdout);
        pid_t pid = fork();
        if (pid == 0) {
            alarm(20);
            int rc = run(&fmus[0], "child", 0);
            printf("child %s\n", rc == 0 ? "ok" : "failed");
            fflush(stdout);
            _exit(rc == 0 ? 0 : 1);
        }
        int status = 0;
        waitpid(pid, &status, 0);
        pthread_join(t, NULL);
        printf("child status %d\nparent ok\n", status);
        return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
    }
#endif
    fprintf(stderr, "usage: see the comment at the top of c_threads_host.c\n");
    return 2;
}

/* A minimal native FMI 2.0 host for the tests: loads an unpacked FMU's binary (dlopen, or
 * LoadLibrary when built for Windows; no libpython in this process), instantiates it,
 * initialises it, steps it, provokes one refused call, and frees it.  Prints every log
 * line and the last values of value references 0..2, or of the comma-separated value
 * references given.  C_HOST_LOGGING set: loggingOn.
 *
 *   c_host <binary> <resource URI> <guid> <steps> [vr,vr,...]
 */
#ifdef _WIN32
#include <windows.h>
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#else
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "host_logger.h"
#include "prhts_fmi2.h"

typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*call_t)(fmi2Component);
typedef fmi2Status (*step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*get_real_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef void (*free_t)(fmi2Component);

#define LOAD(type, name)                                                                    \
    type name;                                                                              \
    *(void **)(&name) = dlsym(lib, #name);                                                  \
    if (name == NULL) {                                                                     \
        fprintf(stderr, "missing %s\n", #name);                                             \
        return 2;                                                                           \
    }

int main(int argc, char **argv)
{
    if (argc != 5 && argc != 6) {
        fprintf(stderr, "usage: c_host <binary.so> <resource URI> <guid> <steps> [vr,...]\n");
        return 2;
    }
#ifdef _WIN32
    void *lib = LoadLibraryA(argv[1]);
    if (lib == NULL) {
        fprintf(stderr, "LoadLibrary: Windows error %lu\n", (unsigned long)GetLastError());
        return 2;
    }
#else
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
#endif
    LOAD(instantiate_t, fmi2Instantiate)
    LOAD(setup_t, fmi2SetupExperiment)
    LOAD(call_t, fmi2EnterInitializationMode)
    LOAD(call_t, fmi2ExitInitializationMode)
    LOAD(step_t, fmi2DoStep)
    LOAD(get_real_t, fmi2GetReal)
    LOAD(call_t, fmi2Terminate)
    LOAD(free_t, fmi2FreeInstance)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("native", fmi2CoSimulation, argv[3], argv[2], &cb,
                                      fmi2False, getenv("C_HOST_LOGGING") != NULL);
    if (c == NULL) {
        printf("instantiate failed\n");
        fflush(stdout);
        return 1;
    }
    int steps = atoi(argv[4]);
    double h = 1.5e-5;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK)
        return 1;
    for (int i = 0; i < steps; i++)
        if (fmi2DoStep(c, i * h, h, fmi2True) != fmi2OK)
            return 1;
    fmi2ValueReference vr[64] = {0, 1, 2}, bad = 4000000000u;
    fmi2Real values[64];
    size_t n = 3;
    if (argc == 6) {
        char *p = argv[5];
        for (n = 0; n < 64 && *p;) {
            vr[n++] = (fmi2ValueReference)strtoul(p, &p, 10);
            if (*p == ',')
                p++;
        }
    }
    if (fmi2GetReal(c, vr, n, values) != fmi2OK)
        return 1;
    printf("values");
    for (size_t i = 0; i < n; i++)
        printf(" %.17g", values[i]);
    printf("\n");
    printf("bad reference: status %d\n", (int)fmi2GetReal(c, &bad, 1, values));
    printf("terminate: status %d\n", (int)fmi2Terminate(c));
    fmi2FreeInstance(c);
    printf("done\n");
    return 0;
}

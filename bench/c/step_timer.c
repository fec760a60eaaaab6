/* Time fmi2DoStep of one FMU in a plain C host (no Python of its own): instantiate,
 * initialise at the start values, take <warm> steps, then time <steps> steps of <h> s.
 * Prints "us_per_step <value>".
 *
 *   step_timer <binary> <resource URI> <guid> <h> <warm> <steps>
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "prhts_fmi2.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    if (status >= fmi2Warning)
        fprintf(stderr, "%s: %s\n", name, message);
}

typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*call_t)(fmi2Component);
typedef fmi2Status (*step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*free_t)(fmi2Component);

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: step_timer <binary> <uri> <guid> <h> <warm> <steps>\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    instantiate_t inst = (instantiate_t)dlsym(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)dlsym(lib, "fmi2SetupExperiment");
    call_t enter = (call_t)dlsym(lib, "fmi2EnterInitializationMode");
    call_t leave = (call_t)dlsym(lib, "fmi2ExitInitializationMode");
    step_t step = (step_t)dlsym(lib, "fmi2DoStep");
    free_t release = (free_t)dlsym(lib, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("timer", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2False);
    if (c == NULL || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        enter(c) != fmi2OK || leave(c) != fmi2OK)
        return 1;
    double h = atof(argv[4]);
    long warm = atol(argv[5]), steps = atol(argv[6]), k = 0;
    for (; k < warm; k++)
        if (step(c, k * h, h, fmi2True) != fmi2OK)
            return 1;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long i = 0; i < steps; i++, k++)
        if (step(c, k * h, h, fmi2True) != fmi2OK)
            return 1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double us = ((double)(t1.tv_sec - t0.tv_sec) * 1e6 + (double)(t1.tv_nsec - t0.tv_nsec) / 1e3);
    printf("us_per_step %.3f\n", us / (double)steps);
    release(c);
    return 0;
}

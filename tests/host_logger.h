/* The FMI 2.0 logger of the tests' C hosts (c_host.c, c_threads_host.c): every log line
 * on stdout as "log <instance> <status> <category>: <message>". */
#ifndef PRHTS_TESTS_HOST_LOGGER_H
#define PRHTS_TESTS_HOST_LOGGER_H

#include <stdarg.h>
#include <stdio.h>

#include "prhts_fmi2.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    char text[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    printf("log %s %d %s: %s\n", name, (int)status, category, text);
    fflush(stdout);
}

#endif

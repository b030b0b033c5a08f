/* host_util.h - the logger and the clock of the native C hosts in bench/. */
#ifndef FIVEBAR_HOST_UTIL_H
#define FIVEBAR_HOST_UTIL_H

#include <stdio.h>
#include <time.h>

#include "fmi2Functions.h"

static void bench_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                         fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)category;
    if (status > fmi2Warning)
        fprintf(stderr, "FMU error: %s\n", message);
}

static double bench_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#endif

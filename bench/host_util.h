/* host_util.h - the logger, the clock and the wiring arguments of the native C hosts
 * (bench/ and tests/native/). */
#ifndef FIVEBAR_HOST_UTIL_H
#define FIVEBAR_HOST_UTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static inline void bench_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                         fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)category;
    if (status > fmi2Warning)
        fprintf(stderr, "FMU error: %s\n", message);
}

#ifdef _WIN32
#include <windows.h>
static inline double bench_now(void)
{
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
}
#else
static inline double bench_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
#endif

/* The connections of a closed loop, by value reference: the measured outputs of the
 * plant and the matching controller inputs, the controller's commands and the matching
 * plant inputs (orchestration.bench.native_host_args writes them from the wiring). */
#define HOST_MAX_VRS 16
typedef struct {
    fmi2ValueReference meas_plant[HOST_MAX_VRS], cmd_plant[HOST_MAX_VRS];
    fmi2ValueReference meas_ctrl[HOST_MAX_VRS], cmd_ctrl[HOST_MAX_VRS];
    size_t n_meas, n_cmd;
} host_wiring;

/* "3,7,12" into out; the count, or 0 for an empty, malformed or too long list. */
static inline size_t host_parse_vrs(const char *s, fmi2ValueReference *out)
{
    size_t n = 0;
    while (*s) {
        char *end;
        const unsigned long v = strtoul(s, &end, 10);
        if (end == s || n == HOST_MAX_VRS || (*end && *end != ','))
            return 0;
        out[n++] = (fmi2ValueReference)v;
        s = *end ? end + 1 : end;
    }
    return n;
}

/* The four lists VR_MEAS_PLANT VR_CMD_PLANT VR_MEAS_CTRL VR_CMD_CTRL; 0 when they parse
 * and pair up. */
static inline int host_parse_wiring(char *const lists[4], host_wiring *w)
{
    w->n_meas = host_parse_vrs(lists[0], w->meas_plant);
    w->n_cmd = host_parse_vrs(lists[1], w->cmd_plant);
    if (!w->n_meas || !w->n_cmd || host_parse_vrs(lists[2], w->meas_ctrl) != w->n_meas ||
        host_parse_vrs(lists[3], w->cmd_ctrl) != w->n_cmd) {
        fprintf(stderr, "bad value references: four comma-separated lists, the measured "
                "ones of equal length, the commands too (at most %d each)\n", HOST_MAX_VRS);
        return 1;
    }
    return 0;
}

#endif

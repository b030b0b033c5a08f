/* bench_util.h - helpers shared by the native C benchmark loops. */
#ifndef FIVEBAR_BENCH_UTIL_H
#define FIVEBAR_BENCH_UTIL_H

#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "fmu.h"
#include "host_util.h"

/* The value reference of the linked model's variable NAME, which must be of TYPE (a Real
 * read with fmi2GetInteger, or the reverse, is refused by the FMU: the bench stops here
 * with the reason instead). */
static fmi2ValueReference bench_vr_typed(const char *name, fmu_type type)
{
    for (int i = 0; i < fmu_model_definition.nvars; ++i)
        if (fmu_model_definition.vars[i].name &&
            strcmp(fmu_model_definition.vars[i].name, name) == 0) {
            if (fmu_model_definition.vars[i].type != type) {
                fprintf(stderr, "variable %s is not %s\n", name,
                        type == FMU_REAL ? "a Real" : "an Integer");
                exit(1);
            }
            return (fmi2ValueReference)i;
        }
    fprintf(stderr, "no variable %s\n", name);
    exit(1);
}

static fmi2ValueReference bench_vr(const char *name)
{
    return bench_vr_typed(name, FMU_REAL);
}

static fmi2ValueReference bench_vr_int(const char *name)
{
    return bench_vr_typed(name, FMU_INTEGER);
}

/* Instantiates the linked model with plain calloc/free callbacks. */
static fmi2Component bench_instantiate(void)
{
    static const fmi2CallbackFunctions cb = {bench_logger, calloc, free, NULL, NULL};
    char guid[FMU_GUID_SIZE];
    fmu_guid(&fmu_model_definition, guid);
    fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, guid, "", &cb, fmi2False,
                                      fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) {
        fprintf(stderr, "instantiation failed\n");
        exit(1);
    }
    return c;
}

#endif

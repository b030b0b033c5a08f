/* fmu_dlopen.h - loads an FMU's shared library and its fmi2 functions, for the native C
 * hosts of the project (bench/closed_loop.c, tests/native/fmu_check.c). */
#ifndef FIVEBAR_FMU_DLOPEN_H
#define FIVEBAR_FMU_DLOPEN_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serial_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} fmu_api;

static void *fmu_symbol(void *lib, const char *name)
{
    void *s = dlsym(lib, name);
    if (!s) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(1);
    }
    return s;
}

/* dlopen()s the library and resolves the functions above; exits with a message on failure. */
static fmu_api fmu_load(const char *path)
{
    fmu_api a;
    a.lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!a.lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        exit(1);
    }
#define FMU_SYM(field, name) *(void **)&a.field = fmu_symbol(a.lib, name)
    FMU_SYM(instantiate, "fmi2Instantiate");
    FMU_SYM(free_instance, "fmi2FreeInstance");
    FMU_SYM(setup, "fmi2SetupExperiment");
    FMU_SYM(enter_init, "fmi2EnterInitializationMode");
    FMU_SYM(exit_init, "fmi2ExitInitializationMode");
    FMU_SYM(reset, "fmi2Reset");
    FMU_SYM(get_real, "fmi2GetReal");
    FMU_SYM(set_real, "fmi2SetReal");
    FMU_SYM(do_step, "fmi2DoStep");
    FMU_SYM(get_state, "fmi2GetFMUstate");
    FMU_SYM(set_state, "fmi2SetFMUstate");
    FMU_SYM(free_state, "fmi2FreeFMUstate");
    FMU_SYM(serial_size, "fmi2SerializedFMUstateSize");
    FMU_SYM(serialize, "fmi2SerializeFMUstate");
    FMU_SYM(deserialize, "fmi2DeSerializeFMUstate");
#undef FMU_SYM
    return a;
}

#endif

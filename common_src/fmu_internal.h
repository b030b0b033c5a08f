/*
 * fmu_internal.h - what the parts of the generic FMI layer share (fmu.c: the common and
 * co-simulation functions; fmu_me.c: Model Exchange).  Not for models: they use fmu.h.
 */
#ifndef FIVEBAR_FMU_INTERNAL_H
#define FIVEBAR_FMU_INTERNAL_H

#include "fmu.h"

#if defined(__GNUC__) && !defined(FIVEBAR_EXPORT_INTERNALS)
#pragma GCC visibility push(hidden)
#endif

/* States of the FMI 2.0 state machine, as bits so that the states a function is allowed
 * in form a mask.  A Model Exchange instance uses ST_STEP_COMPLETE for both Event Mode
 * and Continuous-Time Mode (me_continuous tells which): every function of fmu.c that is
 * allowed after initialization is allowed in both. */
enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_FATAL = 1 << 6
};
#define ST_ANY_ALIVE \
    (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define ST_READABLE (ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)

#define MSG_SIZE 512

struct fmu_instance {
    const fmu_model *model;
    fmi2CallbackFunctions cb;
    char *name;
    int state;
    int logging_on;
    unsigned categories;      /* bit i: kCategories[i] enabled            */
    double time;
    double stop_time;
    int stop_defined;
    int started;              /* start() has run since the last parameter change */
    int outputs_dirty;        /* an input changed since the outputs were computed */
    int strict_vr;            /* value reference of the model's strict_warnings, or -1 */
    double *v;                /* variable values                          */
    void *data;               /* the model's plain-data state             */
    unsigned char *states;    /* FMU states it allocated and not yet freed: a list
                                 through their headers, freed by fmi2FreeInstance */
    char last_message[MSG_SIZE];
    fmi2Type type;            /* the interface it was instantiated for     */
    int me_continuous;        /* Model Exchange: 1 in Continuous-Time Mode, 0 in Event Mode */
};

/* Brings the outputs up to date with the state and the inputs (in Initialization Mode,
 * computes the start state first); fmu.c. */
fmi2Status fmu_refresh_outputs(fmu_instance *inst);

/* Model Exchange models: if any of the nvr value references is a derivative variable
 * der(...), computes the derivatives into those variables (checked finite); fmu_me.c. */
fmi2Status fmu_me_derivative_variables(fmu_instance *inst, const fmi2ValueReference vr[],
                                       size_t nvr);

#if defined(__GNUC__) && !defined(FIVEBAR_EXPORT_INTERNALS)
#pragma GCC visibility pop
#endif

#endif

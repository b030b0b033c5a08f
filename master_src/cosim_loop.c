/*
 * cosim_loop.c - the master's native inner loop (the fast path of orchestration.master).
 *
 * The Python master loads both FMUs with fmpy, instantiates and initializes them, makes the
 * exchange of t = 0 and leaves Initialization Mode; then it hands this loop the fmi2
 * function pointers and component handles of the two instances and preallocated arrays.
 * The loop makes the same calls in the same order as the Python loop (so the records are
 * bit-identical): at each t_k > 0 plant outputs -> controller inputs -> controller outputs
 * -> plant inputs; the record at every `every`-th step; then fmi2DoStep of both.  It checks
 * every status and every exchanged value, and stops at the first failure, saying where.
 * Its arguments are checked first (arguments_valid): a bad one makes no call and returns
 * COSIM_BAD_ARGUMENT.  The buffers must hold n / every + 1 rows (the caller's duty).
 */
#include <math.h>
#include <stddef.h>

#include "fmi2FunctionTypes.h"

#if defined(_WIN32)
#define COSIM_EXPORT __declspec(dllexport)
#else
#define COSIM_EXPORT __attribute__((visibility("default")))
#endif

typedef struct {
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2Component component;
} cosim_fmu;

#define COSIM_MAX_EXCHANGED 16

typedef struct {
    const fmi2ValueReference *meas_plant, *meas_ctrl; /* n_meas each: plant -> controller */
    const fmi2ValueReference *cur_ctrl, *cur_plant;   /* n_cmd each: controller -> plant */
    size_t n_meas, n_cmd;                             /* <= COSIM_MAX_EXCHANGED */
    const fmi2ValueReference *rec_plant, *rec_ctrl;
    size_t n_rec_plant, n_rec_ctrl;
    const int *col_plant, *col_ctrl; /* column of each recorded value in a row */
    size_t n_cols;
} cosim_vrs;

/* Where and why the loop stopped. */
enum { COSIM_OK = 0, COSIM_STATUS = 1, COSIM_NOT_FINITE = 2, COSIM_BAD_ARGUMENT = 3 };

typedef struct {
    int code;       /* COSIM_OK, COSIM_STATUS, COSIM_NOT_FINITE or COSIM_BAD_ARGUMENT */
    int fmu;        /* 0 plant, 1 controller */
    int call;       /* 0 fmi2GetReal, 1 fmi2SetReal, 2 fmi2DoStep */
    int status;     /* the fmi2Status returned */
    long step;      /* k of the failure */
    long rows;      /* rows written */
    long warnings[2];
} cosim_result;

#define CALL(fmu_index, call_index, expr)                                               \
    do {                                                                                \
        const fmi2Status st_ = (expr);                                                  \
        if (st_ == fmi2Warning) {                                                       \
            if (call_index == 2) /* as the Python loop: warnings of fmi2DoStep */       \
                res->warnings[fmu_index]++;                                             \
        } else if (st_ != fmi2OK) {                                                     \
            res->code = COSIM_STATUS;                                                   \
            res->fmu = fmu_index;                                                       \
            res->call = call_index;                                                     \
            res->status = (int)st_;                                                     \
            res->step = k;                                                              \
            return res->code;                                                           \
        }                                                                               \
    } while (0)

COSIM_EXPORT int cosim_run(const cosim_fmu *plant, const cosim_fmu *ctrl, const cosim_vrs *v,
                           double h, long n, long every, double *times, double *rows,
                           double *rec_plant, double *rec_ctrl, cosim_result *res);

static int all_finite(const fmi2Real *x, size_t n)
{
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

static int fmu_valid(const cosim_fmu *f)
{
    return f && f->get_real && f->set_real && f->do_step && f->component;
}

/* Every pointer the loop uses is set, h > 0 and finite, n >= 0 with n h finite,
 * every >= 1, the exchanged counts within COSIM_MAX_EXCHANGED, the recorded columns within
 * the row; else the loop makes no call at all (COSIM_BAD_ARGUMENT). */
static int arguments_valid(const cosim_fmu *plant, const cosim_fmu *ctrl, const cosim_vrs *v,
                           double h, long n, long every, const double *times,
                           const double *rows, const double *rec_plant, const double *rec_ctrl)
{
    if (!fmu_valid(plant) || !fmu_valid(ctrl) || !v || !times || !rows)
        return 0;
    if (!(h > 0.0) || !isfinite(h) || n < 0 || !isfinite((double)n * h) || every < 1)
        return 0;
    if (v->n_meas > COSIM_MAX_EXCHANGED || v->n_cmd > COSIM_MAX_EXCHANGED)
        return 0;
    if ((v->n_meas && (!v->meas_plant || !v->meas_ctrl)) ||
        (v->n_cmd && (!v->cur_ctrl || !v->cur_plant)))
        return 0;
    if ((v->n_rec_plant && (!v->rec_plant || !v->col_plant || !rec_plant)) ||
        (v->n_rec_ctrl && (!v->rec_ctrl || !v->col_ctrl || !rec_ctrl)) ||
        v->n_rec_plant + v->n_rec_ctrl > v->n_cols)
        return 0;
    for (size_t i = 0; i < v->n_rec_plant; ++i)
        if (v->col_plant[i] < 0 || (size_t)v->col_plant[i] >= v->n_cols)
            return 0;
    for (size_t i = 0; i < v->n_rec_ctrl; ++i)
        if (v->col_ctrl[i] < 0 || (size_t)v->col_ctrl[i] >= v->n_cols)
            return 0;
    return 1;
}

/* Runs communication steps k = 0..n (the exchange of k = 0 is already made), recording
 * row r = k / every into rows[r * n_cols ...] and times[r]. */
COSIM_EXPORT int cosim_run(const cosim_fmu *plant, const cosim_fmu *ctrl, const cosim_vrs *v,
                           double h, long n, long every, double *times, double *rows,
                           double *rec_plant, double *rec_ctrl, cosim_result *res)
{
    fmi2Real meas[COSIM_MAX_EXCHANGED], cur[COSIM_MAX_EXCHANGED];
    if (!res)
        return COSIM_BAD_ARGUMENT;
    res->code = COSIM_OK;
    res->fmu = res->call = res->status = 0;
    res->step = 0;
    res->rows = 0;
    res->warnings[0] = res->warnings[1] = 0;
    if (!arguments_valid(plant, ctrl, v, h, n, every, times, rows, rec_plant, rec_ctrl)) {
        res->code = COSIM_BAD_ARGUMENT;
        return res->code;
    }
    for (long k = 0; k <= n; ++k) {
        const double t = (double)k * h;
        if (k > 0) {
            CALL(0, 0, plant->get_real(plant->component, v->meas_plant, v->n_meas, meas));
            if (!all_finite(meas, v->n_meas)) {
                res->code = COSIM_NOT_FINITE;
                res->fmu = 0;
                res->step = k;
                return res->code;
            }
            CALL(1, 1, ctrl->set_real(ctrl->component, v->meas_ctrl, v->n_meas, meas));
            CALL(1, 0, ctrl->get_real(ctrl->component, v->cur_ctrl, v->n_cmd, cur));
            if (!all_finite(cur, v->n_cmd)) {
                res->code = COSIM_NOT_FINITE;
                res->fmu = 1;
                res->step = k;
                return res->code;
            }
            CALL(0, 1, plant->set_real(plant->component, v->cur_plant, v->n_cmd, cur));
        }
        if (k % every == 0) {
            CALL(0, 0, plant->get_real(plant->component, v->rec_plant, v->n_rec_plant,
                                       rec_plant));
            CALL(1, 0, ctrl->get_real(ctrl->component, v->rec_ctrl, v->n_rec_ctrl, rec_ctrl));
            double *row = rows + (size_t)res->rows * v->n_cols;
            for (size_t i = 0; i < v->n_rec_plant; ++i)
                row[v->col_plant[i]] = rec_plant[i];
            for (size_t i = 0; i < v->n_rec_ctrl; ++i)
                row[v->col_ctrl[i]] = rec_ctrl[i];
            times[res->rows++] = t;
        }
        if (k == n)
            break;
        CALL(0, 2, plant->do_step(plant->component, t, h, fmi2True));
        CALL(1, 2, ctrl->do_step(ctrl->component, t, h, fmi2True));
    }
    return COSIM_OK;
}

/*
 * controller_step.c - native C loop over the controller's FMI functions: per
 * communication step, set the four measured inputs, read the two currents, step.
 * The measurements follow the reference with a small offset, so that the feedback
 * paths are exercised.  Both model sources (measured state / precomputed table).
 */
#include "bench_util.h"

#include <math.h>

static double run(int model_source, int steps, double h, double *i_peak)
{
    fmi2Component c = bench_instantiate();
    const fmi2ValueReference vr_ms = bench_vr_int("model_source");
    const fmi2Integer ms = model_source;
    const fmi2ValueReference in[4] = {bench_vr("theta11"), bench_vr("theta21"),
                                      bench_vr("omega11"), bench_vr("omega21")};
    const fmi2ValueReference out[4] = {bench_vr("i1"), bench_vr("i2"), bench_vr("theta11_ref"),
                                       bench_vr("theta21_ref")};
    if (fmi2SetInteger(c, &vr_ms, 1, &ms) != fmi2OK || fmi2EnterInitializationMode(c) != fmi2OK ||
        fmi2ExitInitializationMode(c) != fmi2OK)
        exit(1);
    fmi2Real y[4] = {0};
    fmi2GetReal(c, out, 4, y);
    double peak = 0.0;
    const double t0 = bench_now();
    for (int k = 0; k < steps; ++k) {
        const fmi2Real u[4] = {y[2] - 0.01, y[3] + 0.01, 0.1, -0.1};
        if (fmi2SetReal(c, in, 4, u) != fmi2OK || fmi2GetReal(c, out, 4, y) != fmi2OK ||
            fmi2DoStep(c, k * h, h, fmi2True) != fmi2OK)
            exit(1);
        peak = fmax(peak, fmax(fabs(y[0]), fabs(y[1])));
    }
    const double dt = bench_now() - t0;
    fmi2FreeInstance(c);
    *i_peak = peak;
    return dt;
}

int main(int argc, char **argv)
{
    const int repeats = argc > 1 ? atoi(argv[1]) : 20;
    const int steps = 2000;
    printf("controller, native C loop (set 4 inputs, get 4 outputs, fmi2DoStep; best of %d)\n",
           repeats);
    for (int ms = 1; ms <= 2; ++ms) {
        double best = 1e300, peak = 0.0;
        for (int r = 0; r < repeats; ++r)
            best = fmin(best, run(ms, steps, 1e-3, &peak));
        printf("  model_source %d: %.3f us per communication step, peak |i| %.6f A\n", ms,
               1e6 * best / steps, peak);
    }
    return 0;
}

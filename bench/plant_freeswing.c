/*
 * plant_freeswing.c - native C loop over the plant's FMI functions (no master, no
 * Python): the floor against which the per-step cost of a master is measured.
 *
 * One simulated second of free swing (from rest at the start pose, zero current) at a
 * 1 ms communication step, repeated; prints the wall time per simulated second, per
 * communication step and per right-hand-side evaluation.
 *
 * usage: plant_freeswing [repeats (20)] [steps of 1 ms (1000)]
 */
#include "bench_util.h"

int main(int argc, char **argv)
{
    const int repeats = argc > 1 ? atoi(argv[1]) : 20;
    const double h = 1e-3;
    const int steps = argc > 2 ? atoi(argv[2]) : 1000;
    if (repeats < 1 || steps < 1) {
        fprintf(stderr, "usage: %s [repeats >= 1] [steps >= 1]\n", argv[0]);
        return 2;
    }
    const fmi2ValueReference vr_vx = bench_vr("vx_start");
    const fmi2ValueReference vr_n_rhs = bench_vr_int("n_rhs"), vr_theta = bench_vr("theta11");
    double best = 1e300, theta = 0.0;
    fmi2Integer n_rhs = 0;
    for (int r = 0; r < repeats; ++r) {
        fmi2Component c = bench_instantiate();
        const fmi2Real zero = 0.0;
        if (fmi2SetReal(c, &vr_vx, 1, &zero) != fmi2OK ||
            fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) > fmi2Warning)
            return 1;
        const double t0 = bench_now();
        for (int k = 0; k < steps; ++k)
            if (fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning)
                return 1;
        const double dt = bench_now() - t0;
        if (dt < best)
            best = dt;
        if (fmi2GetInteger(c, &vr_n_rhs, 1, &n_rhs) != fmi2OK ||
            fmi2GetReal(c, &vr_theta, 1, &theta) != fmi2OK || n_rhs <= 0) {
            fprintf(stderr, "reading n_rhs and theta11 failed\n");
            return 1;
        }
        fmi2FreeInstance(c);
    }
    printf("plant free swing, native C loop over fmi2DoStep (best of %d)\n", repeats);
    printf("  wall time per simulated second : %.3f ms\n", 1e3 * best / (steps * h));
    printf("  per 1 ms communication step    : %.2f us\n", 1e6 * best / steps);
    printf("  right-hand-side evaluations    : %d (%.2f us each)\n", (int)n_rhs,
           1e6 * best / n_rhs);
    printf("  theta11(%g s) = %.15f rad\n", steps * h, theta);
    return 0;
}

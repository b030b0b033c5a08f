/*
 * plant_rhs.c - the cost of one right-hand side of the plant (fb_forward_dynamics, eq. 2.42
 * with Baumgarte stabilisation) alone, without integrator or FMI layer: the closed-form
 * null space the plant uses against the Householder QR one, paired (one after the other
 * on the same states, five rounds, the median reported).
 *
 * The states are consistent ones on a grid over the reference circle's neighbourhood
 * (IK elbows out) with random joint rates and torques.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <time.h>

#include "mechanism.h"

#define NSTATES 256

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Seconds per call over `reps` passes over the states; the checksum keeps the calls live. */
static double time_rhs(const fb_params *p, double (*q)[6], double (*dq)[6], double (*tau)[2],
                       fb_nullspace how, int reps, double *checksum)
{
    double ddq[6];
    const double t0 = now();
    for (int r = 0; r < reps; ++r)
        for (int i = 0; i < NSTATES; ++i) {
            if (fb_forward_dynamics_by(p, 100.0, q[i], dq[i], tau[i][0], tau[i][1], how, ddq) !=
                FB_OK)
                exit(1);
            *checksum += ddq[2];
        }
    return (now() - t0) / ((double)reps * NSTATES);
}

int main(int argc, char **argv)
{
    const int reps = argc > 1 ? atoi(argv[1]) : 2000;
    fb_params p;
    fb_params_nominal(&p);
    static double q[NSTATES][6], dq[NSTATES][6], tau[NSTATES][2];
    srand(1);
    for (int i = 0; i < NSTATES; ++i) {
        const double x = -0.06 + 0.12 * (i % 16) / 15.0, y = 0.10 + 0.12 * (i / 16) / 15.0;
        if (fb_ik(&p, x, y, q[i]) != FB_OK ||
            fb_ik_velocity(&p, q[i], rand() / (double)RAND_MAX - 0.5,
                           rand() / (double)RAND_MAX - 0.5, dq[i]) != FB_OK) {
            fprintf(stderr, "state %d (%g, %g) not reachable\n", i, x, y);
            return 1;
        }
        tau[i][0] = rand() / (double)RAND_MAX - 0.5;
        tau[i][1] = rand() / (double)RAND_MAX - 0.5;
    }
    /* the two null spaces give the same accelerations (up to rounding) */
    double diff = 0.0;
    for (int i = 0; i < NSTATES; ++i) {
        double a[6], b[6];
        if (fb_forward_dynamics_by(&p, 100.0, q[i], dq[i], tau[i][0], tau[i][1],
                                   FB_NULLSPACE_AUTO, a) != FB_OK ||
            fb_forward_dynamics_by(&p, 100.0, q[i], dq[i], tau[i][0], tau[i][1],
                                   FB_NULLSPACE_QR, b) != FB_OK)
            return 1;
        for (int j = 0; j < 6; ++j)
            diff = fmax(diff, fabs(a[j] - b[j]) / fmax(1.0, fabs(b[j])));
    }
    double closed[5], qr[5], ratio[5], sum = 0.0;
    for (int k = 0; k < 5; ++k) {
        closed[k] = time_rhs(&p, q, dq, tau, FB_NULLSPACE_AUTO, reps, &sum);
        qr[k] = time_rhs(&p, q, dq, tau, FB_NULLSPACE_QR, reps, &sum);
        ratio[k] = qr[k] / closed[k];
    }
    qsort(closed, 5, sizeof closed[0], cmp);
    qsort(qr, 5, sizeof qr[0], cmp);
    qsort(ratio, 5, sizeof ratio[0], cmp);
    printf("plant right-hand side alone (fb_forward_dynamics, %d states x %d, median of 5 pairs)\n",
           NSTATES, reps);
    printf("  closed-form null space (the plant's) : %.3f us\n", 1e6 * closed[2]);
    printf("  Householder QR null space            : %.3f us  (%.2fx)\n", 1e6 * qr[2], ratio[2]);
    printf("  closed form - QR, largest relative difference of ddq : %.3g\n", diff);
    printf("  (checksum %.6g)\n", sum);
    return 0;
}

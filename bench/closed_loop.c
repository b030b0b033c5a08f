/*
 * closed_loop.c - the closed loop of the two shipped FMU binaries, stepped by a minimal
 * native C master (dlopen, the master's ordering, no recording): the limit of this design,
 * against which the Python master's per-step cost is measured.
 *
 * usage: closed_loop PLANT.so PLANT_GUID CONTROLLER.so CONTROLLER_GUID
 *        VR_MEAS_PLANT VR_CMD_PLANT VR_MEAS_CTRL VR_CMD_CTRL [repeats]
 * (comma-separated value references: measured outputs and commands, either mechanism)
 * prints: "<microseconds per communication step> <first measured output at the end>
 *          <microseconds per step including the run's set-up>" (set-up: fmi2Reset from the
 *          second run on, fmi2SetupExperiment, Initialization Mode, the exchange of t = 0, as
 *          the master makes it per run over its two instances; the best loop plus the best
 *          set-up of the repeats, each timed on its own)
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#include "fmu_dlopen.h"
#include "host_util.h"

/* The value references come from the command line (orchestration.bench reads them from
 * the FMUs' modelDescription.xml). */
int main(int argc, char **argv)
{
    if (argc < 9) {
        fprintf(stderr, "usage: %s PLANT.so PLANT_GUID CTRL.so CTRL_GUID "
                "VR_MEAS_PLANT VR_CMD_PLANT VR_MEAS_CTRL VR_CMD_CTRL [repeats]\n", argv[0]);
        return 2;
    }
    host_wiring w;
    if (host_parse_wiring(argv + 5, &w))
        return 2;
    const fmi2ValueReference *mp = w.meas_plant, *ip = w.cmd_plant, *mc = w.meas_ctrl,
                             *ic = w.cmd_ctrl;
    const size_t nm = w.n_meas, nu = w.n_cmd;
    const int repeats = argc > 9 ? atoi(argv[9]) : 10;
    fmu_api P = fmu_load(argv[1]), C = fmu_load(argv[3]);
    const fmi2CallbackFunctions cb = {bench_logger, calloc, free, NULL, NULL};
    const int steps = 2000;
    const double h = 1e-3;
    double best = 1e300, best_setup = 1e300;
    fmi2Real meas[HOST_MAX_VRS] = {0}, cur[HOST_MAX_VRS];
    fmi2Component p = P.instantiate("plant", fmi2CoSimulation, argv[2], "", &cb, 0, 0);
    fmi2Component c = C.instantiate("controller", fmi2CoSimulation, argv[4], "", &cb, 0, 0);
    if (!p || !c)
        return 1;
    for (int r = 0; r < repeats; ++r) {
        const double t_run = bench_now(); /* the run's set-up as the master makes it */
        if ((r > 0 && (P.reset(p) || C.reset(c))) ||
            P.setup(p, 0, 0, 0, 0, 0) || C.setup(c, 0, 0, 0, 0, 0) ||
            P.enter_init(p) || C.enter_init(c))
            return 1;
        P.get_real(p, mp, nm, meas);
        C.set_real(c, mc, nm, meas);
        C.get_real(c, ic, nu, cur);
        P.set_real(p, ip, nu, cur);
        if (P.exit_init(p) > fmi2Warning || C.exit_init(c) > fmi2Warning)
            return 1;
        const double t0 = bench_now();
        for (int k = 0; k < steps; ++k) {
            P.get_real(p, mp, nm, meas);
            C.set_real(c, mc, nm, meas);
            C.get_real(c, ic, nu, cur);
            P.set_real(p, ip, nu, cur);
            if (P.do_step(p, k * h, h, fmi2True) > fmi2Warning ||
                C.do_step(c, k * h, h, fmi2True) > fmi2Warning)
                return 1;
        }
        best = fmin(best, bench_now() - t0);
        best_setup = fmin(best_setup, t0 - t_run);
        P.get_real(p, mp, nm, meas);
    }
    P.free_instance(p);
    C.free_instance(c);
    printf("%.4f %.17g %.4f\n", 1e6 * best / steps, meas[0], 1e6 * (best + best_setup) / steps);
    return 0;
}

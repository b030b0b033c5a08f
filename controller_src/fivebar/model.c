/*
 * model.c - FiveBarController: reference trajectory, outer loop K(s) and feedback
 * linearization of the five-bar (thesis Figures 3, 4 and 8; SPEC section 3).
 *
 * At every communication point t_k the controller samples its inputs (measured
 * qa = [theta11, theta21], dqa = [omega11, omega21]) and its outputs for t_k follow from
 * them at once (direct feedthrough):
 *   qref(t_k)            circle of eq. 4.12 through inverse kinematics (nominal lengths)
 *   e, uR, v             the outer loop of common_src/outer_loop.h (modes 0-4): e.g.
 *                        uR = K(s) e, v = -2 lambda dqa - lambda^2 (qa - uR) (mode 2)
 *   i   = (Ha v + ha) / Kt, limited to +/- i_max  (eq. 3.1-3.3)
 * with Ha, ha (eq. 2.55-2.56) at the measured state (model_source 1, Fig. 3) or
 * looked up in a table computed at initialization along one period of the reference
 * (model_source 2, Fig. 4).  fmi2DoStep(t_k, h) advances K's state over [t_k, t_k + h]
 * (Tustin on the samples of e); the reference is analytic.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu.h"
#include "mechanism.h"
#include "outer_loop.h"

#define FF_MAX_NODES 4096
#define PI 3.14159265358979323846

enum {
    VR_m1, VR_m2, VR_l0, VR_l1, VR_l2, VR_lg1, VR_lg2, VR_Jz1, VR_Jz2, VR_Kt, VR_g,
    VR_lambda, VR_model_source, VR_outer_loop,
    VR_Kb0, VR_Kb1, VR_Kb2, VR_Kb3, VR_Kb4, VR_Kb5, VR_Kb6, VR_Kb7, VR_Kb8,
    VR_Ka0, VR_Ka1, VR_Ka2, VR_Ka3, VR_Ka4, VR_Ka5, VR_Ka6, VR_Ka7, VR_Ka8,
    VR_f_ref, VR_r_ref, VR_xc_ref, VR_yc_ref, VR_i_max, VR_ff_nodes,
    VR_theta11, VR_theta21, VR_omega11, VR_omega21,
    VR_i1, VR_i2, VR_theta11_ref, VR_theta21_ref, VR_x_ref, VR_y_ref, VR_uR1, VR_uR2,
    VR_e1, VR_e2, VR_saturated,
    N_VARS
};

#define PAR(name, start, min, max, unit, desc) \
    FMU_PAR(VR_##name, #name, start, min, max, unit, desc)
#define KB(i, start) OL_KB(VR_Kb##i, i, start)
#define KA(i, start) OL_KA(VR_Ka##i, i, start)
#define IN(name, start, unit, desc) FMU_IN(VR_##name, #name, start, unit, desc)
#define OUT(name, unit, deps, desc) FMU_OUT(VR_##name, #name, unit, deps, desc)

#define ALL_INPUTS "theta11 theta21 omega11 omega21"

static const fmu_variable kVars[N_VARS] = {
    PAR(m1, 0.0620, 0.0, 1e4, "kg", "nominal model: mass of the proximal links"),
    PAR(m2, 0.1105, 0.0, 1e4, "kg", "nominal model: mass of the distal links"),
    PAR(l0, 0.0500, 0.0, 1e4, "m", "nominal model: half the distance between the motors"),
    PAR(l1, 0.1200, 0.0, 1e4, "m", "nominal model: length of the proximal links"),
    PAR(l2, 0.1600, 0.0, 1e4, "m", "nominal model: length of the distal links"),
    PAR(lg1, 0.0600, 0.0, 1e4, "m", "nominal model: centre of mass of a proximal link"),
    PAR(lg2, 0.0680, 0.0, 1e4, "m", "nominal model: centre of mass of a distal link"),
    PAR(Jz1, 0.00027510, 0.0, 1e4, "kg.m2", "nominal model: inertia of a proximal link"),
    PAR(Jz2, 0.00045380, 0.0, 1e4, "kg.m2", "nominal model: inertia of a distal link"),
    PAR(Kt, 0.05632, 0.0, 1e4, "N.m/A", "nominal motor torque constant"),
    PAR(g, 9.81, 0.0, 100.0, "m/s2", "nominal gravitational acceleration"),
    PAR(lambda, 40.0, 0.0, 1e4, "1/s",
        "feedback linearization: double pole of qa/uR = lambda^2/(s+lambda)^2"),
    FMU_PAR_INT(VR_model_source, "model_source", 2, 1, 2,
                "Ha, ha at the measured state (1, Fig. 3) or precomputed along the "
                "reference (2, Fig. 4)"),
    OL_MODE_PAR(VR_outer_loop, OL_ROBUST),
    KB(0, 0.0), KB(1, 0.0), KB(2, 0.0), KB(3, 0.0), KB(4, 0.0), KB(5, 0.0), KB(6, 0.0),
    KB(7, 1.7), KB(8, 40.8),
    KA(0, 0.0), KA(1, 0.0), KA(2, 0.0), KA(3, 0.0), KA(4, 0.0), KA(5, 0.0), KA(6, 0.0),
    KA(7, 1.0), KA(8, 0.025),
    PAR(f_ref, 2.0, 0.0, 1e3, "Hz", "frequency of the reference circle (eq. 4.12)"),
    PAR(r_ref, 0.05, 0.0, 1e4, "m", "radius of the reference circle"),
    PAR(xc_ref, 0.0, -1e4, 1e4, "m", "x of the centre of the reference circle"),
    PAR(yc_ref, 0.158, -1e4, 1e4, "m", "y of the centre of the reference circle"),
    PAR(i_max, 0.0, 0.0, 1e6, "A", "current limit: abs(i) <= i_max (0: no limit)"),
    FMU_PAR_INT(VR_ff_nodes, "ff_nodes", 1024, 16, FF_MAX_NODES,
                "model_source 2: table nodes per period of the reference"),
    /* Start values: the plant's default start state (SPEC section 2, item 7), so that
     * the outputs are valid in Initialization Mode before a master connects. */
    IN(theta11, 0.5375391526183004, "rad", "measured right actuated joint angle"),
    IN(theta21, 0.5375391526183004, "rad", "measured left actuated joint angle"),
    IN(omega11, 3.385597615561486, "rad/s", "measured rate of theta11"),
    IN(omega21, -3.385597615561486, "rad/s", "measured rate of theta21"),
    OUT(i1, "A", ALL_INPUTS, "current command of the right motor"),
    OUT(i2, "A", ALL_INPUTS, "current command of the left motor"),
    OUT(theta11_ref, "rad", "", "reference of theta11"),
    OUT(theta21_ref, "rad", "", "reference of theta21"),
    OUT(x_ref, "m", "", "reference end-effector x"),
    OUT(y_ref, "m", "", "reference end-effector y"),
    OUT(uR1, "rad", "theta11", "outer-loop output (input of the linearized joint 1)"),
    OUT(uR2, "rad", "theta21", "outer-loop output (input of the linearized joint 2)"),
    OUT(e1, "rad", "theta11", "tracking error theta11_ref - theta11"),
    OUT(e2, "rad", "theta21", "tracking error theta21_ref - theta21"),
    FMU_OUT_INT(VR_saturated, "saturated", ALL_INPUTS,
                "1 while a current command is limited by i_max, else 0"),
};

typedef struct {
    fb_params p;
    double Kt, f, r, xc, yc, i_max;
    int model_source;
    outer_loop ol;
    int sat_active;
    int nodes;
    double table[FF_MAX_NODES][6]; /* Ha (row-major 2x2), ha along one period */
} controller;

/* ------------------------------------------------------------ reference */

typedef struct {
    double x, y;
    double q[6], dq[6], ddq[6];
} ref_state;

/* The reference at t: pose, joint angles and rates; the joint accelerations too when
 * `accelerations` (the outer loop feeds them forward). */
static fb_status reference(const controller *c, double t, int accelerations, ref_state *ref)
{
    const double w = 2.0 * PI * c->f, ph = w * t;
    const double s = sin(ph), co = cos(ph);
    ref->x = c->xc - c->r * s;
    ref->y = c->yc - c->r * co;
    fb_status st = fb_ik(&c->p, ref->x, ref->y, ref->q);
    if (st == FB_OK)
        st = fb_ik_velocity(&c->p, ref->q, -c->r * w * co, c->r * w * s, ref->dq);
    if (st == FB_OK && accelerations)
        st = fb_ik_acceleration(&c->p, ref->q, ref->dq, c->r * w * w * s, c->r * w * w * co,
                                ref->ddq);
    return st;
}

/* ------------------------------------------------------- feedforward table */

static fb_status desired_model(const controller *c, double t, double Ha[4], double ha[2])
{
    ref_state ref;
    fb_status st = reference(c, t, 0, &ref);
    if (st != FB_OK)
        return st;
    return fb_inverse_dynamics(&c->p, ref.q, ref.dq, Ha, ha);
}

/* Cubic Hermite interpolation of the periodic table at time t, the node derivatives
 * from fourth-order central differences: exact at the nodes, O(node spacing^4) between. */
static void table_lookup(const controller *c, double t, double Ha[4], double ha[2])
{
    const int N = c->nodes;
    if (N == 1) {
        memcpy(Ha, c->table[0], 4 * sizeof Ha[0]);
        memcpy(ha, c->table[0] + 4, 2 * sizeof ha[0]);
        return;
    }
    double u = c->f * t;
    u = (u - floor(u)) * N;
    int i = (int)floor(u);
    double s = u - i;
    if (i >= N) { /* rounding at the end of a period */
        i = 0;
        s = 0.0;
    }
#define T(k, m) (c->table[(((k) % N) + N) % N][m])
    const double h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s), h10 = s * (1.0 - s) * (1.0 - s);
    const double h01 = s * s * (3.0 - 2.0 * s), h11 = s * s * (s - 1.0);
    double out[6];
    for (int m = 0; m < 6; ++m) {
        const double d0 = (T(i - 2, m) - 8.0 * T(i - 1, m) + 8.0 * T(i + 1, m) - T(i + 2, m)) / 12.0;
        const double d1 = (T(i - 1, m) - 8.0 * T(i, m) + 8.0 * T(i + 2, m) - T(i + 3, m)) / 12.0;
        out[m] = h00 * T(i, m) + h10 * d0 + h01 * T(i + 1, m) + h11 * d1;
    }
#undef T
    memcpy(Ha, out, 4 * sizeof Ha[0]);
    memcpy(ha, out + 4, 2 * sizeof ha[0]);
}

/* -------------------------------------------------------------- callbacks */

static fmi2Status controller_start(fmu_instance *inst)
{
    const double *v = fmu_values(inst);
    controller *c = fmu_data(inst);
    char msg[256];
    memset(c, 0, sizeof *c);
    c->p.m1 = v[VR_m1];
    c->p.m2 = v[VR_m2];
    c->p.l0 = v[VR_l0];
    c->p.l1 = v[VR_l1];
    c->p.l2 = v[VR_l2];
    c->p.lg1 = v[VR_lg1];
    c->p.lg2 = v[VR_lg2];
    c->p.Jz1 = v[VR_Jz1];
    c->p.Jz2 = v[VR_Jz2];
    c->p.g = v[VR_g];
    c->Kt = v[VR_Kt];
    c->model_source = (int)v[VR_model_source];
    c->f = v[VR_f_ref];
    c->r = v[VR_r_ref];
    c->xc = v[VR_xc_ref];
    c->yc = v[VR_yc_ref];
    c->i_max = v[VR_i_max];
    if (fb_params_check(&c->p, msg, sizeof msg) != FB_OK) {
        fmu_log(inst, fmi2Error, "logStatusError", "nominal model: %s", msg);
        return fmi2Error;
    }
    if (!(c->Kt > 0.0)) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "parameter Kt = %g is not physical: allowed range (0, 1e4]", c->Kt);
        return fmi2Error;
    }
    if (ol_setup(inst, &c->ol, (int)v[VR_outer_loop], 2, v[VR_lambda], v + VR_Kb0,
                 v + VR_Ka0) != fmi2OK)
        return fmi2Error;
    /* The whole reference circle must be reachable and away from singularities; in
     * model_source 2 the table is filled on the way. */
    c->nodes = c->f > 0.0 ? (int)v[VR_ff_nodes] : 1;
    for (int j = 0; j < c->nodes; ++j) {
        const double t = c->f > 0.0 ? j / (c->nodes * c->f) : 0.0;
        double Ha[4], ha[2];
        const fb_status st = desired_model(c, t, Ha, ha);
        if (st != FB_OK) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "reference circle (xc_ref, yc_ref) = (%g, %g) m, r_ref = %g m: at phase "
                    "t = %g s (x, y) = (%g, %g) m is %s", c->xc, c->yc, c->r, t,
                    c->xc - c->r * sin(2.0 * PI * c->f * t),
                    c->yc - c->r * cos(2.0 * PI * c->f * t),
                    st == FB_UNREACHABLE ? "outside the workspace of the nominal model"
                                         : "at a singularity of the nominal model");
            return fmi2Error;
        }
        memcpy(c->table[j], Ha, sizeof Ha);
        memcpy(c->table[j] + 4, ha, sizeof ha);
    }
    return fmi2OK;
}

static fmi2Status controller_outputs(fmu_instance *inst)
{
    double *v = fmu_values(inst);
    controller *c = fmu_data(inst);
    const double t = fmu_time(inst);
    ref_state ref;
    fb_status st = reference(c, t, ol_feeds_forward(&c->ol), &ref);
    if (st != FB_OK) {
        fmu_log(inst, fmi2Error, "logStatusError", "reference at t = %.17g: %s", t,
                fb_status_string(st));
        return fmi2Error;
    }
    const double qa[2] = {v[VR_theta11], v[VR_theta21]};
    const double dqa[2] = {v[VR_omega11], v[VR_omega21]};
    const double qref[2] = {ref.q[2], ref.q[4]};
    const double dqref[2] = {ref.dq[2], ref.dq[4]};
    const double ddqref[2] = {ref.ddq[2], ref.ddq[4]};
    double e[2], uR[2], vfl[2];
    ol_command(&c->ol, t, qa, dqa, qref, dqref, ddqref, e, uR, vfl);
    double Ha[4], ha[2];
    if (c->model_source == 2) {
        table_lookup(c, t, Ha, ha);
    } else {
        double q[6], dq[6], C[12];
        st = fb_fk_actuated(&c->p, qa[0], qa[1], q);
        if (st == FB_OK)
            st = fb_C(&c->p, q, C);
        if (st == FB_OK) {
            for (int r = 0; r < 6; ++r)
                dq[r] = C[r * 2] * dqa[0] + C[r * 2 + 1] * dqa[1];
            st = fb_inverse_dynamics(&c->p, q, dq, Ha, ha);
        }
        if (st != FB_OK) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "measured state (theta11, theta21) = (%g, %g) rad at t = %.17g s: %s for "
                    "the nominal model (model_source = 1 evaluates Ha, ha there)", qa[0], qa[1],
                    t, st == FB_UNREACHABLE ? "the linkage cannot be assembled"
                                            : fb_status_string(st));
            return fmi2Error;
        }
    }
    double cur[2];
    int sat = 0;
    for (int j = 0; j < 2; ++j) {
        cur[j] = (Ha[j * 2] * vfl[0] + Ha[j * 2 + 1] * vfl[1] + ha[j]) / c->Kt;
        if (c->i_max > 0.0 && fabs(cur[j]) > c->i_max) {
            cur[j] = cur[j] > 0.0 ? c->i_max : -c->i_max;
            sat = 1;
        }
    }
    if (sat && !c->sat_active)
        fmu_log(inst, fmi2OK, "logEvents", "current limit i_max = %g A reached at t = %.17g s",
                c->i_max, t);
    c->sat_active = sat;
    v[VR_i1] = cur[0];
    v[VR_i2] = cur[1];
    v[VR_theta11_ref] = qref[0];
    v[VR_theta21_ref] = qref[1];
    v[VR_x_ref] = ref.x;
    v[VR_y_ref] = ref.y;
    v[VR_uR1] = uR[0];
    v[VR_uR2] = uR[1];
    v[VR_e1] = e[0];
    v[VR_e2] = e[1];
    v[VR_saturated] = sat;
    return fmi2OK;
}

static fmi2Status controller_do_step(fmu_instance *inst, double t, double h)
{
    const double *v = fmu_values(inst);
    controller *c = fmu_data(inst);
    double e[2] = {0.0, 0.0};
    if (ol_has_state(&c->ol) && !ol_sampled_error(&c->ol, inst, t, e)) {
        ref_state ref;
        const fb_status st = reference(c, t, 0, &ref);
        if (st != FB_OK) {
            fmu_log(inst, fmi2Error, "logStatusError", "reference at t = %.17g: %s", t,
                    fb_status_string(st));
            return fmi2Error;
        }
        e[0] = ref.q[2] - v[VR_theta11];
        e[1] = ref.q[4] - v[VR_theta21];
    }
    ol_advance(&c->ol, e, h);
    return fmi2OK;
}

/* An FMU state's controller data against the one start() makes from the same parameters. */
static int controller_check_state(const void *data, const void *fresh, char *msg,
                                  size_t msg_size)
{
    const controller *c = data, *fr = fresh;
    if (memcmp(&c->p, &fr->p, sizeof c->p) != 0 || c->Kt != fr->Kt || c->f != fr->f ||
        c->r != fr->r || c->xc != fr->xc || c->yc != fr->yc || c->i_max != fr->i_max ||
        c->model_source != fr->model_source)
        snprintf(msg, msg_size, "the controller's parameters are not those of the variables");
    else if (c->nodes != fr->nodes ||
             memcmp(c->table, fr->table, (size_t)fr->nodes * sizeof c->table[0]) != 0)
        snprintf(msg, msg_size, "the feedforward table (%d nodes) is not that of the "
                 "parameters (%d nodes)", c->nodes, fr->nodes);
    else if (c->sat_active != 0 && c->sat_active != 1)
        snprintf(msg, msg_size, "flag sat_active = %d is not 0 or 1", c->sat_active);
    else
        return ol_check_state(&c->ol, &fr->ol, msg, msg_size);
    return 1;
}

const fmu_model fmu_model_definition = {
    .identifier = "FiveBarController",
    .version = "0.1.0",
    .description = "Five-bar controller: reference circle, outer loop K(s) and feedback "
                   "linearization with model matrices at the measured state or precomputed "
                   "along the reference",
    .vars = kVars,
    .nvars = N_VARS,
    .data_size = sizeof(controller),
    .default_stop = 2.0,
    .default_step = 1e-3,
    .default_tolerance = 1e-9,
    .start = controller_start,
    .do_step = controller_do_step,
    .outputs = controller_outputs,
    .check_state = controller_check_state,
};

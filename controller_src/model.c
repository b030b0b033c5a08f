/*
 * model.c - FiveBarController: reference trajectory, outer loop K(s) and feedback
 * linearization of the five-bar (thesis Figures 3, 4 and 8; SPEC section 3).
 *
 * At every communication point t_k the controller samples its inputs (measured
 * qa = [theta11, theta21], dqa = [omega11, omega21]) and its outputs for t_k follow from
 * them at once (direct feedthrough):
 *   qref(t_k)            circle of eq. 4.12 through inverse kinematics (nominal lengths)
 *   e   = qref - qa
 *   uR  = qref | e | K(s) e                      (outer_loop 0 | 1 | 2)
 *   v   = -2 lambda dqa - lambda^2 (qa - uR)
 *   i   = (Ha v + ha) / Kt, limited to +/- i_max  (eq. 3.1-3.3)
 * with Ha, ha (eq. 2.55-2.56) at the measured state (model_source 1, Fig. 3) or
 * looked up in a table computed at initialization along one period of the reference
 * (model_source 2, Fig. 4).  fmi2DoStep(t_k, h) advances K's state over [t_k, t_k + h]
 * by the trapezoidal rule (Tustin) with e held at its sample; the reference is analytic.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu.h"
#include "mechanism.h"

#define K_COEFFS 9          /* K.b[0..8], K.a[0..8] */
#define K_MAX_ORDER (K_COEFFS - 1)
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
#define KB(i, start) FMU_PAR(VR_Kb##i, "K.b[" #i "]", start, -1e12, 1e12, NULL, \
                             "numerator of K(s), coefficient of s^(8-" #i ")")
#define KA(i, start) FMU_PAR(VR_Ka##i, "K.a[" #i "]", start, -1e12, 1e12, NULL, \
                             "denominator of K(s), coefficient of s^(8-" #i ")")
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
    FMU_PAR_INT(VR_outer_loop, "outer_loop", 2, 0, 2,
                "outer loop: 0 uR = qref, 1 uR = qref - qa, 2 uR = K(s)(qref - qa)"),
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

/* K(s) = C (sI - A)^-1 B + D in controllable canonical form, diagonally scaled. */
typedef struct {
    int n;
    double A[K_MAX_ORDER][K_MAX_ORDER], B[K_MAX_ORDER], C[K_MAX_ORDER], D;
} k_realization;

typedef struct {
    fb_params p;
    double Kt, lambda, f, r, xc, yc, i_max;
    int model_source, outer_loop;
    k_realization k;
    /* Trapezoidal state of K per joint: w = (I + A h/2) x_k + (h/2) B e_k after a step
     * of size h = h_last; x = M (w + (h/2) B e) with M = (I - A h/2)^-1. */
    double w[2][K_MAX_ORDER];
    double M[K_MAX_ORDER][K_MAX_ORDER];
    double h_last;             /* 0 before the first step: then w holds x itself */
    int k_started;             /* the bumpless initial state is fixed */
    int sat_active;
    double e_sample[2];        /* tracking error of the last output evaluation ... */
    double e_time;             /* ... and its time */
    int nodes;
    double table[FF_MAX_NODES][6]; /* Ha (row-major 2x2), ha along one period */
} controller;

/* ------------------------------------------------------------ reference */

typedef struct {
    double x, y;
    double q[6], dq[6];
} ref_state;

static fb_status reference(const controller *c, double t, ref_state *ref)
{
    const double w = 2.0 * PI * c->f, ph = w * t;
    const double s = sin(ph), co = cos(ph);
    ref->x = c->xc - c->r * s;
    ref->y = c->yc - c->r * co;
    fb_status st = fb_ik(&c->p, ref->x, ref->y, ref->q);
    if (st != FB_OK)
        return st;
    return fb_ik_velocity(&c->p, ref->q, -c->r * w * co, c->r * w * s, ref->dq);
}

/* ------------------------------------------------------------------ K(s) */

/* Routh-Hurwitz: number of roots of the polynomial (descending coefficients, p[0] != 0)
 * in the open right half-plane; -1 if the array is degenerate (a zero in the first
 * column: roots on the imaginary axis or pairs symmetric about the origin). */
static int rhp_roots(const double *p, int deg)
{
    double row[2][K_COEFFS];
    int changes = 0;
    if (deg == 0)
        return 0;
    memset(row, 0, sizeof row);
    for (int i = 0; i <= deg; ++i)
        row[i % 2][i / 2] = p[i];
    double scale = 0.0;
    for (int i = 0; i <= deg; ++i)
        scale = fmax(scale, fabs(p[i]));
    double prev = row[0][0];
    for (int k = 1; k <= deg; ++k) {
        double *a = row[(k - 1) % 2], *b = row[k % 2];
        if (fabs(b[0]) <= 1e-12 * scale)
            return -1;
        if ((b[0] > 0.0) != (prev > 0.0))
            ++changes;
        prev = b[0];
        /* next row into a: a[j] = (b0 a[j+1] - a0 b[j+1]) / b0 */
        const double a0 = a[0], b0 = b[0];
        for (int j = 0; j + 1 < K_COEFFS; ++j)
            a[j] = (b0 * a[j + 1] - a0 * b[j + 1]) / b0;
        a[K_COEFFS - 1] = 0.0;
    }
    return changes;
}

/* "K.b = [b0 ... b8], K.a = [a0 ... a8]", for the messages that refuse a K(s). */
static const char *k_coefficients(const double *b, const double *a, char *out, size_t size)
{
    size_t len = 0;
    for (int p = 0; p < 2; ++p) {
        const double *x = p ? a : b;
        int n = snprintf(out + len, size - len, "%sK.%c = [", p ? ", " : "", p ? 'a' : 'b');
        for (int i = 0; i < K_COEFFS && n >= 0 && len + (size_t)n < size; ++i) {
            len += (size_t)n;
            n = snprintf(out + len, size - len, i ? " %g" : "%g", x[i]);
        }
        if (n < 0 || len + (size_t)n >= size)
            return out;
        len += (size_t)n;
        n = snprintf(out + len, size - len, "]");
        if (n < 0 || len + (size_t)n >= size)
            return out;
        len += (size_t)n;
    }
    return out;
}

static fmi2Status build_k(fmu_instance *inst, controller *c)
{
    const double *v = fmu_values(inst);
    const double *b = v + VR_Kb0, *a = v + VR_Ka0;
    char coeffs[320];
    k_coefficients(b, a, coeffs, sizeof coeffs);
    int lead = 0;
    while (lead < K_COEFFS && a[lead] == 0.0)
        ++lead;
    if (lead == K_COEFFS) {
        fmu_log(inst, fmi2Error, "logStatusError", "K.a: the denominator of K(s) is all zero (%s)", coeffs);
        return fmi2Error;
    }
    for (int i = 0; i < lead; ++i)
        if (b[i] != 0.0) {
            fmu_log(inst, fmi2Error, "logStatusError",
                    "K(s) is improper: K.b[%d] = %g multiplies s^%d but the denominator has "
                    "degree %d (right-align both, K.a[%d] is its leading coefficient; %s)", i,
                    b[i], K_MAX_ORDER - i, K_MAX_ORDER - lead, lead, coeffs);
            return fmi2Error;
        }
    const int n = K_MAX_ORDER - lead;
    double alpha[K_COEFFS], beta[K_COEFFS]; /* monic: alpha[0] = 1 */
    for (int i = 0; i <= n; ++i) {
        alpha[i] = a[lead + i] / a[lead];
        beta[i] = b[lead + i] / a[lead];
    }
    /* Poles: s = 0 at most once, the others in the open left half-plane. */
    int zeros = 0;
    while (zeros < n && alpha[n - zeros] == 0.0)
        ++zeros;
    if (zeros > 1) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "K(s) has %d poles at s = 0: at most one integrator is allowed (%s)", zeros,
                coeffs);
        return fmi2Error;
    }
    const int rhp = rhp_roots(alpha, n - zeros);
    if (rhp != 0) {
        if (rhp > 0)
            fmu_log(inst, fmi2Error, "logStatusError",
                    "K(s) is unstable: its denominator K.a has %d root(s) in the open right "
                    "half-plane (%s)", rhp, coeffs);
        else
            fmu_log(inst, fmi2Error, "logStatusError",
                    "K(s): the denominator K.a has roots on the imaginary axis other than "
                    "s = 0, or in the right half-plane (Routh array degenerate); not "
                    "supported (%s)", coeffs);
        return fmi2Error;
    }
    /* Controllable canonical form, states scaled by w0^-i so that the entries are of
     * the order of the pole magnitudes rather than of their products. */
    double w0 = 1.0;
    for (int i = n; i >= 1; --i)
        if (alpha[i] != 0.0) {
            w0 = pow(fabs(alpha[i]), 1.0 / i);
            break;
        }
    k_realization *k = &c->k;
    memset(k, 0, sizeof *k);
    k->n = n;
    k->D = beta[0];
    for (int j = 0; j < n; ++j) {
        k->A[0][j] = -alpha[j + 1] * pow(w0, -(double)j);
        k->C[j] = (beta[j + 1] - beta[0] * alpha[j + 1]) * pow(w0, -(double)j);
        if (j > 0)
            k->A[j][j - 1] = w0;
    }
    if (n > 0)
        k->B[0] = 1.0;
    return fmi2OK;
}

/* M = (I - A h/2)^-1 for the step size h. */
static void k_discretize(controller *c, double h)
{
    const int n = c->k.n;
    double lhs[K_MAX_ORDER * K_MAX_ORDER], inv[K_MAX_ORDER * K_MAX_ORDER];
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            lhs[i * n + j] = (i == j) - 0.5 * h * c->k.A[i][j];
            inv[i * n + j] = (i == j);
        }
    /* No pole in the open right half-plane: I - A h/2 is never singular. */
    fb_solve(n, lhs, inv, n, 1e-300);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            c->M[i][j] = inv[i * n + j];
    c->h_last = h;
}

/* K's state x at the current sample, given the sampled error e of that joint. */
static void k_state(const controller *c, int joint, double e, double x[K_MAX_ORDER])
{
    const int n = c->k.n;
    const double h = c->h_last;
    if (h == 0.0) {
        memcpy(x, c->w[joint], (size_t)n * sizeof x[0]);
        return;
    }
    double z[K_MAX_ORDER];
    for (int i = 0; i < n; ++i)
        z[i] = c->w[joint][i] + 0.5 * h * c->k.B[i] * e;
    for (int i = 0; i < n; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j)
            s += c->M[i][j] * z[j];
        x[i] = s;
    }
}

static double k_output(const controller *c, const double x[K_MAX_ORDER], double e)
{
    double y = c->k.D * e;
    for (int i = 0; i < c->k.n; ++i)
        y += c->k.C[i] * x[i];
    return y;
}

/* Bumpless start: the smallest initial state with uR(t0) = qref(t0). */
static void k_bumpless(controller *c, int joint, double qref, double e)
{
    const int n = c->k.n;
    double cc = 0.0;
    for (int i = 0; i < n; ++i)
        cc += c->k.C[i] * c->k.C[i];
    for (int i = 0; i < n; ++i)
        c->w[joint][i] = cc > 0.0 ? c->k.C[i] * (qref - c->k.D * e) / cc : 0.0;
}

/* ------------------------------------------------------- feedforward table */

static fb_status desired_model(const controller *c, double t, double Ha[4], double ha[2])
{
    ref_state ref;
    fb_status st = reference(c, t, &ref);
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
    c->lambda = v[VR_lambda];
    c->model_source = (int)v[VR_model_source];
    c->outer_loop = (int)v[VR_outer_loop];
    c->f = v[VR_f_ref];
    c->r = v[VR_r_ref];
    c->xc = v[VR_xc_ref];
    c->yc = v[VR_yc_ref];
    c->i_max = v[VR_i_max];
    if (fb_params_check(&c->p, msg, sizeof msg) != FB_OK) {
        fmu_log(inst, fmi2Error, "logStatusError", "nominal model: %s", msg);
        return fmi2Error;
    }
    if (!(c->Kt > 0.0) || !(c->lambda > 0.0)) {
        fmu_log(inst, fmi2Error, "logStatusError",
                "parameter %s = %g is not physical: allowed range (0, 1e4]",
                c->Kt > 0.0 ? "lambda" : "Kt", c->Kt > 0.0 ? c->lambda : c->Kt);
        return fmi2Error;
    }
    if (build_k(inst, c) != fmi2OK)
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
    if (c->outer_loop == 2 && c->k.n == 0)
        fmu_log(inst, fmi2OK, "logEvents",
                "K(s) is a static gain: uR(0) = K e(0), a bumpless start is not possible");
    return fmi2OK;
}

static fmi2Status controller_outputs(fmu_instance *inst)
{
    double *v = fmu_values(inst);
    controller *c = fmu_data(inst);
    const double t = fmu_time(inst);
    ref_state ref;
    fb_status st = reference(c, t, &ref);
    if (st != FB_OK) {
        fmu_log(inst, fmi2Error, "logStatusError", "reference at t = %.17g: %s", t,
                fb_status_string(st));
        return fmi2Error;
    }
    const double qa[2] = {v[VR_theta11], v[VR_theta21]};
    const double dqa[2] = {v[VR_omega11], v[VR_omega21]};
    const double qref[2] = {ref.q[2], ref.q[4]};
    double e[2], uR[2];
    for (int j = 0; j < 2; ++j) {
        e[j] = qref[j] - qa[j];
        if (c->outer_loop == 0) {
            uR[j] = qref[j];
        } else if (c->outer_loop == 1) {
            uR[j] = e[j];
        } else {
            if (!c->k_started)
                k_bumpless(c, j, qref[j], e[j]);
            double x[K_MAX_ORDER];
            k_state(c, j, e[j], x);
            uR[j] = k_output(c, x, e[j]);
        }
    }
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
    const double l = c->lambda;
    const double vfl[2] = {-2.0 * l * dqa[0] - l * l * (qa[0] - uR[0]),
                           -2.0 * l * dqa[1] - l * l * (qa[1] - uR[1])};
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
    c->e_sample[0] = e[0];
    c->e_sample[1] = e[1];
    c->e_time = t;
    v[VR_saturated] = sat;
    return fmi2OK;
}

static fmi2Status controller_do_step(fmu_instance *inst, double t, double h)
{
    const double *v = fmu_values(inst);
    controller *c = fmu_data(inst);
    if (c->outer_loop != 2 || c->k.n == 0) {
        c->k_started = 1;
        return fmi2OK;
    }
    /* The sampled error of this instant, from the inputs held over the step: the one the
     * outputs were computed with when they are current (no second evaluation). */
    double e[2] = {c->e_sample[0], c->e_sample[1]};
    if (!fmu_outputs_current(inst) || c->e_time != t) {
        ref_state ref;
        const fb_status st = reference(c, t, &ref);
        if (st != FB_OK) {
            fmu_log(inst, fmi2Error, "logStatusError", "reference at t = %.17g: %s", t,
                    fb_status_string(st));
            return fmi2Error;
        }
        e[0] = ref.q[2] - v[VR_theta11];
        e[1] = ref.q[4] - v[VR_theta21];
    }
    const int n = c->k.n;
    for (int j = 0; j < 2; ++j) {
        double x[K_MAX_ORDER];
        k_state(c, j, e[j], x);
        for (int i = 0; i < n; ++i) {
            double s = x[i];
            for (int m = 0; m < n; ++m)
                s += 0.5 * h * c->k.A[i][m] * x[m];
            c->w[j][i] = s + 0.5 * h * c->k.B[i] * e[j];
        }
    }
    c->k_started = 1;
    if (h != c->h_last)
        k_discretize(c, h);
    return fmi2OK;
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
};

/* The kinematic cart (3.1) with the wheel-gain error of 3.4.3, exact zero-order-hold step (models/unicycle.py). */
#include "cosim.h"
#include "nh_math.h"
#include "params.h"

/* The parameter checks are generated from the plant's Param table (params.h). */
int model_validate(Instance *m) { return params_validate(m); }

void model_start(Instance *m) {
    int j;
    for (j = 0; j < N_Q; j++) m->v[VR_Q + (unsigned int)j] = m->v[VR_Q_START + (unsigned int)j];
}

Status model_outputs(Instance *m) {
    (void)m;
    return NH_OK;
}

/* The applied input M Lambda M^-1 (a, b) with M of (3.3): M^-1 = [[1, c], [1, -c]]. */
static void applied_input(const double *v, double a, double b, double u[2]) {
    double c = v[VR_axle_half_length], g1 = v[VR_wheel_gains_1], g2 = v[VR_wheel_gains_2];
    double e00 = 0.5 * g1 + 0.5 * g2, e01 = 0.5 * g1 * c - 0.5 * g2 * c;
    double e10 = 0.5 / c * g1 - 0.5 / c * g2, e11 = 0.5 / c * g1 * c + 0.5 / c * g2 * c;
    u[0] = a * e00 + b * e01;
    u[1] = a * e10 + b * e11;
}

#ifdef NH_WITH_RHS
/* The right-hand side f of (3.1) with the applied input (Unicycle.f), for the Euler and RK4 steps of a diagram's
 * plant block (the exact step does not need it). */
static void rhs(const void *ctx, const double *q, const double *u, double *dq) {
    double ua[2];
    applied_input(ctx, u[0], u[1], ua);
    dq[0] = cos(q[2]) * ua[0];
    dq[1] = sin(q[2]) * ua[0];
    dq[2] = ua[1];
}
#endif

/* x+ = x + v h sinc(omega h / 2) cos(theta + omega h / 2), likewise y with sin, theta+ = theta + omega h. */
Status model_step(Instance *m, double t, double h) {
    double u[2], half, chord, mid;
    (void)t;
    applied_input(m->v, m->v[VR_v], m->v[VR_omega], u);
    half = 0.5 * u[1] * h;
    chord = u[0] * h * nh_sinc(half);
    mid = m->v[VR_theta] + half;
    m->v[VR_x] = m->v[VR_x] + chord * cos(mid);
    m->v[VR_y] = m->v[VR_y] + chord * sin(mid);
    m->v[VR_theta] = m->v[VR_theta] + u[1] * h;
    return NH_OK;
}

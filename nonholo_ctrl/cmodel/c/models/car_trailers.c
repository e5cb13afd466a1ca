/* A car with TRAILER_N trailers, model (5.1) at the rear trailer's axle, RK4 in SUBSTEPS pieces
 * (models/car_trailers.py). State (x, y, theta_0..theta_n); input (v_0, omega). */
#include "cosim.h"
#include "nh_math.h"
#include "nh_rk4.h"
#include "params.h"

/* The parameter checks are generated from the plant's Param table (params.h; the lengths are constants). */
int model_validate(Instance *m) { return params_validate(m); }

void model_start(Instance *m) {
    int j;
    for (j = 0; j < N_Q; j++) m->v[VR_Q + (unsigned int)j] = m->v[VR_Q_START + (unsigned int)j];
}

Status model_outputs(Instance *m) {
    (void)m;
    return NH_OK;
}

/* (5.1)-(5.2): v_i = cos(theta_{i-1} - theta_i) v_{i-1}; theta_i' = sin(theta_{i-1} - theta_i) v_{i-1} / d_i. */
static void rhs(const void *ctx, const double *q, const double *u, double *dq) {
    const double *v = ctx, *th = q + 2;
    double speed[TRAILER_N + 1], cum = 1.0;
    int i;
    speed[0] = u[0];
    for (i = 1; i <= TRAILER_N; i++) {
        cum = cum * cos(th[i - 1] - th[i]);
        speed[i] = u[0] * cum;
    }
    dq[2] = u[1];
    for (i = 1; i <= TRAILER_N; i++)
        dq[2 + i] = sin(th[i - 1] - th[i]) * speed[i - 1] / v[VR_lengths_1 + (unsigned int)(i - 1)];
    dq[0] = cos(th[TRAILER_N]) * speed[TRAILER_N];
    dq[1] = sin(th[TRAILER_N]) * speed[TRAILER_N];
}

Status model_step(Instance *m, double t, double h) {
    double u[2];
    (void)t;
    u[0] = m->v[VR_v0];
    u[1] = m->v[VR_omega];
    nh_rk4(rhs, m->v, N_Q, m->v + VR_Q, u, h, SUBSTEPS);
    return NH_OK;
}

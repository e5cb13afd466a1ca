/* The torque-input cart of section 3.4.4 with the velocity loop (3.46)-(3.47), RK4 in SUBSTEPS pieces
 * (models/unicycle.py DynamicUnicycle). State (x, y, theta, v_r, omega_r); input the desired (v, omega). */
#include "cosim.h"
#include "nh_math.h"
#include "nh_rk4.h"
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

static void rhs(const void *ctx, const double *q, const double *u, double *dq) {
    const double *v = ctx;
    dq[0] = cos(q[2]) * q[3];
    dq[1] = sin(q[2]) * q[3];
    dq[2] = q[4];
    dq[3] = -v[VR_k1] * (q[3] - u[0]);
    dq[4] = -v[VR_k2] * (q[4] - u[1]);
}

Status model_step(Instance *m, double t, double h) {
    double u[2];
    (void)t;
    u[0] = m->v[VR_v];
    u[1] = m->v[VR_omega];
    nh_rk4(rhs, m->v, N_Q, m->v + VR_Q, u, h, SUBSTEPS);
    return NH_OK;
}

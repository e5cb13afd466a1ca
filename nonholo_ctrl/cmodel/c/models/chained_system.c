/* The chained system (6.10) of dimension CHAINED_N with its exact zero-order-hold step (models/chained.py):
 * x_j(h) = sum_{m=0}^{j-2} x_{j-m} (u1 h)^m / m! + u2 u1^(j-2) h^(j-1) / (j-1)!. */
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

static double factorial(int k) {
    double f = 1.0;
    int i;
    for (i = 2; i <= k; i++) f *= i;
    return f;
}

Status model_step(Instance *m, double t, double h) {
    double *x = m->v + VR_Q, u1 = m->v[VR_u1], u2 = m->v[VR_u2], a = u1 * h, out[CHAINED_N];
    int j, k;
    (void)t;
    out[0] = x[0] + a;
    for (j = 2; j <= CHAINED_N; j++) {
        double xj = u2 * pow(u1, (double)(j - 2)) * pow(h, (double)(j - 1)) / factorial(j - 1);
        for (k = 0; k < j - 1; k++) xj = xj + x[j - 1 - k] * pow(a, (double)k) / factorial(k);
        out[j - 1] = xj;
    }
    for (j = 0; j < CHAINED_N; j++) x[j] = out[j];
    return NH_OK;
}

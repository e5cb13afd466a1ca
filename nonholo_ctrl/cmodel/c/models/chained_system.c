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

#ifdef NH_WITH_RHS
/* The right-hand side f of (6.10) (ChainedSystem.f): x1' = u1, x2' = u2, x_j' = x_{j-1} u1, for the Euler and RK4
 * steps of a diagram's plant block (the exact step does not need it). */
static void rhs(const void *ctx, const double *q, const double *u, double *dq) {
    int j;
    (void)ctx;
    dq[0] = u[0];
    dq[1] = u[1];
    for (j = 2; j < CHAINED_N; j++) dq[j] = q[j - 1] * u[0];
}
#endif

static double factorial(int k) {
    double f = 1.0;
    int i;
    for (i = 2; i <= k; i++) f *= i;
    return f;
}

/* x**k for an integer k >= 0 as numpy evaluates it: 1 and x exactly, x * x for an array x (`square`: numpy squares
 * arrays), else libm's pow (numpy and Python raise a scalar, the step h, with pow). */
static double power(double x, int k, int square) {
    return k == 0 ? 1.0 : k == 1 ? x : (k == 2 && square) ? x * x : pow(x, (double)k);
}

Status model_step(Instance *m, double t, double h) {
    double *x = m->v + VR_Q, u1 = m->v[VR_u1], u2 = m->v[VR_u2], a = u1 * h, out[CHAINED_N];
    double u1_k[CHAINED_N], a_k[CHAINED_N]; /* u1^k and a^k, k = 0..n-2, once per step */
    int j, k;
    (void)t;
    for (k = 0; k <= CHAINED_N - 2; k++) u1_k[k] = power(u1, k, 1), a_k[k] = power(a, k, 1);
    out[0] = x[0] + a;
    for (j = 2; j <= CHAINED_N; j++) {
        double xj = u2 * u1_k[j - 2] * power(h, j - 1, 0) / factorial(j - 1);
        for (k = 0; k < j - 1; k++) xj = xj + x[j - 1 - k] * a_k[k] / factorial(k);
        out[j - 1] = xj;
    }
    for (j = 0; j < CHAINED_N; j++) x[j] = out[j];
    return NH_OK;
}

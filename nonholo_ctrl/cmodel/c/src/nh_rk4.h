/* Classical RK4 with the input held, in substeps, as models/integrators.py rk4_step evaluates it. */
#ifndef NH_RK4_H
#define NH_RK4_H

#define NH_RK4_MAX 40

typedef void (*NhRhs)(const void *ctx, const double *q, const double *u, double *dq);

static inline void nh_rk4(NhRhs f, const void *ctx, int n, double *q, const double *u, double dt, int substeps) {
    double k1[NH_RK4_MAX], k2[NH_RK4_MAX], k3[NH_RK4_MAX], k4[NH_RK4_MAX], tmp[NH_RK4_MAX];
    double h = dt / substeps;
    int i, j;
    for (i = 0; i < substeps; i++) {
        f(ctx, q, u, k1);
        for (j = 0; j < n; j++) tmp[j] = q[j] + 0.5 * h * k1[j];
        f(ctx, tmp, u, k2);
        for (j = 0; j < n; j++) tmp[j] = q[j] + 0.5 * h * k2[j];
        f(ctx, tmp, u, k3);
        for (j = 0; j < n; j++) tmp[j] = q[j] + h * k3[j];
        f(ctx, tmp, u, k4);
        for (j = 0; j < n; j++) q[j] = q[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

#endif

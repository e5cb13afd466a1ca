/* The chained-form stabiliser (6.32)-(6.33) with the latched k of (6.57)-(6.59) (laws/chained.py), shared by
 * the chained and trailer FMUs. Needs chained_gamma() generated for the model's dimension and, from config.h,
 * the law's constants K_FLOOR and SWITCH_TOLERANCE and the state indices XC_k, XC_t_next. Header-only. */
#ifndef NH_CHAINED_H
#define NH_CHAINED_H

#include "nh_math.h"

#define NH_MAX_N 32

typedef struct {
    int n;             /* chained dimension */
    const double *lam; /* lambda_2..lambda_n */
    double K, kappa, period;
    int norm; /* 1 or 2: the norm of (6.58) */
} NhChained;

/* f^(m)(t) of (6.12): f = (1 - cos w t) / 2, f^(m) = -w^m cos(w t + m pi / 2) / 2. */
static inline double nh_f(const NhChained *c, int m, double t) {
    double w = NH_TWO_PI / c->period;
    if (m == 0) return 0.5 * (1.0 - cos(w * t));
    return -0.5 * (m == 1 ? w : pow(w, (double)m)) * cos(w * t + 0.5 * NH_PI * (double)m); /* pow(w, 1) is w */
}

/* f, f', ..., f^(n-2) at t into fd: (6.12), or with NH_CUSTOM_F the generated chained_f (the law's f given as an
 * expression in t at export, ChainedStabilizer.f_program). */
static inline void nh_f_values(const NhChained *c, double t, double *fd) {
#ifdef NH_CUSTOM_F
    (void)c;
    chained_f(&t, fd);
#else
    int j;
    for (j = 0; j < c->n - 1; j++) fd[j] = nh_f(c, j, t);
#endif
}

/* beta of (6.59): 1 / int_0^T f; 2 / T for (6.12), the exported quadrature NH_BETA for a custom f. */
static inline double nh_beta(const NhChained *c) {
#ifdef NH_CUSTOM_F
    (void)c;
    return NH_BETA;
#else
    return 2.0 / c->period;
#endif
}

/* k(x(t_i)) of (6.57)-(6.59): sat(-[x_1 + sgn(x_1) kappa ||z||^(1/(2(n-2)))] beta, K). */
static inline double nh_switching_parameter(const NhChained *c, const double *x) {
    double z = 0.0, g, k;
    int j;
    for (j = 1; j < c->n; j++) z += c->norm == 1 ? fabs(x[j]) : x[j] * x[j];
    if (c->norm == 2) z = sqrt(z);
    g = c->kappa * pow(z, 1.0 / (2.0 * (c->n - 2)));
    k = -(x[0] + (x[0] >= 0.0 ? 1.0 : -1.0) * g) * nh_beta(c);
    return fmin(fmax(k, -c->K), c->K);
}

/* The controller state (k, t_next) after the sample (t, x): switched when t reached t_next. */
static inline void nh_chained_switch(const NhChained *c, double t, const double *xc, const double *x,
                                     double *out) {
    double tol = SWITCH_TOLERANCE * fmax(1.0, fabs(t));
    if (t >= xc[XC_t_next] - tol) {
        out[XC_k] = nh_switching_parameter(c, x);
        out[XC_t_next] = (floor((t + tol) / c->period) + 1.0) * c->period;
    } else {
        out[XC_k] = xc[XC_k];
        out[XC_t_next] = xc[XC_t_next];
    }
}

/* (u1, u2) of (6.32)-(6.33): u1 = k f(t), u2 = sum_j Gamma~_j x_j / k^(j-2) by repeated division. */
static inline void nh_chained_output(const NhChained *c, double t, const double *xc, const double *x, double *u) {
    double sw[N_XC], fd[NH_MAX_N], gam[NH_MAX_N], k, k_safe, u2, s;
    int zero, j, r;
    nh_chained_switch(c, t, xc, x, sw);
    k = sw[XC_k];
    zero = fabs(k) < K_FLOOR;
    k_safe = zero ? 1.0 : k;
    nh_f_values(c, t, fd);
    chained_gamma(fd, c->lam, gam);
    u2 = gam[0] * x[1];
    for (j = 3; j <= c->n; j++) {
        s = x[j - 1];
        for (r = 0; r < j - 2; r++) s = s / k_safe;
        u2 = u2 + gam[j - 2] * s;
    }
    u[1] = zero ? -c->lam[0] * x[1] : u2;
    u[0] = (zero ? 0.0 : k) * fd[0];
}

#endif

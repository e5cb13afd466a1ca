/* Parking a car with TRAILER_N trailers (laws/trailer.py): goal frame (4.2), chained form xi = F(z) of
 * Theorem 5.1 (generated), the chained law (6.32)-(6.33) in dimension n + 3, nu = G^-1(z) u (5.22)-(5.23).
 * At or below the margin guard nu = 0 (G^-1 is singular at the domain's boundary); (v0, omega) is scaled by one
 * factor <= 1 (the curvature kept) to meet max_speed and max_turn_rate. */
#include "cosim.h"
#include "generated.h"
#include "nh_chained.h"
#include "params.h"

#define NQ N_IN /* (x, y, theta_0..theta_n) */

static NhChained gains(const Instance *m) {
    NhChained c = {NQ, m->v + VR_lambdas_1, m->v[VR_K], m->v[VR_kappa], m->v[VR_period], (int)m->v[VR_norm]};
    return c;
}

/* The bounds of the Param table (params.h) and the period a custom f was checked with. */
int model_validate(Instance *m) {
    int bad = params_validate(m);
#ifdef NH_CUSTOM_F /* P3 and beta were checked and computed for this period */
    bad += cs_check(m, m->v[VR_period] == NH_F_PERIOD, VR_period, "is fixed at export with the custom f");
#endif
    return bad;
}

void model_start(Instance *m) {
    m->v[VR_k] = 0.0;
    m->v[VR_t_next] = 0.0;
}

/* q_safe (the goal-frame q, or 0 at or below the margin guard), xi = F(q_safe) and map = (1/p_0, tau_1, J_22)
 * from the generated kernel; tan a = sin a / cos a as in chained_form._relative. Returns whether the sample lies
 * above the guard. */
static int chained_point(const Instance *m, double *xi, double *map) {
    const double *v = m->v, *q = v + VR_IN;
    double gth = v[VR_goal_theta], c = cos(gth), s = sin(gth), dx = q[0] - v[VR_goal_x], dy = q[1] - v[VR_goal_y];
    double qs[NQ], th[TRAILER_N + 2], margin, T[TRAILER_N + 1], R[TRAILER_N + 1], e[TRAILER_N], out[TRAILER_N + 4];
    int i, inside;
    qs[0] = c * dx + s * dy;
    qs[1] = -s * dx + c * dy;
    for (i = 0; i <= TRAILER_N; i++) qs[2 + i] = nh_wrap(q[2 + i] - gth);
    margin = cos(qs[2 + TRAILER_N]);
    for (i = 1; i <= TRAILER_N; i++) margin = fmin(margin, cos(qs[1 + i] - qs[2 + i]));
    inside = margin > v[VR_margin_guard];
    if (!inside)
        for (i = 0; i < NQ; i++) qs[i] = 0.0;
    for (i = 0; i <= TRAILER_N; i++) th[i] = qs[2 + i];
    th[TRAILER_N + 1] = 0.0;
    for (i = 0; i <= TRAILER_N; i++) {
        double a = th[i] - th[i + 1], ca = cos(a);
        T[i] = sin(a) / ca;
        R[i] = 1.0 / ca;
    }
    for (i = 0; i < TRAILER_N; i++) e[i] = 1.0 / v[VR_lengths_1 + (unsigned int)i];
    trailer_terms(T, R, e, out);
    xi[0] = qs[0];
    for (i = 0; i <= TRAILER_N; i++) xi[1 + i] = out[i];
    xi[NQ - 1] = qs[1];
    for (i = 0; i < 3; i++) map[i] = out[TRAILER_N + 1 + i];
    return inside;
}

Status model_outputs(Instance *m) {
    NhChained c = gains(m);
    double xi[NQ], u[2], map[3], v0, omega; /* map: 1/p_0, tau_1, J_22 */
    int inside = chained_point(m, xi, map);
    nh_chained_output(&c, cs_time(m), m->v + VR_XC, xi, u);
    v0 = u[0] / (1.0 / map[0]);
    omega = (u[1] - map[1] * u[0]) / map[2];
    nh_bound_commands(&v0, &omega, m->v[VR_max_speed], m->v[VR_max_turn_rate]);
    m->v[VR_v0] = inside ? v0 : 0.0;
    m->v[VR_omega] = inside ? omega : 0.0;
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
    NhChained c = gains(m);
    double xi[NQ], map[3], next[N_XC];
    (void)h;
    chained_point(m, xi, map);
    nh_chained_switch(&c, t, m->v + VR_XC, xi, next);
    m->v[VR_k] = next[XC_k];
    m->v[VR_t_next] = next[XC_t_next];
    return NH_OK;
}

/* The path follower of section 4.3, (4.13)-(4.22), with its switching state (laws/path_follower.py).
 * The per-point tables (kind, eps, v_a, v_b, d, dwell, tau_f), the points, the kinds (APPROACH, PROFILE, STOP,
 * TERMINAL) and EPS_T are constants of config.h written from the law's description at export; the controller state
 * xc (index, t_switch, t_start, t_correction, a_correction and, when TERMINAL_TOL > 0, the terminal mode at p_n:
 * terminal, t_inside) is addressed through the generated indices XC_<name>. */
#include "cosim.h"
#include "nh_math.h"
#include "nh_terminal.h"
#include "params.h"

/* The parameter checks are generated from the law's Param table (params.h). */
int model_validate(Instance *m) { return params_validate(m); }

void model_start(Instance *m) {
    double t0 = m->t_base;
    m->v[VR_index] = 0.0;
    m->v[VR_t_switch] = t0;
    m->v[VR_t_start] = t0;
    m->v[VR_t_correction] = t0;
    m->v[VR_a_correction] = 0.0;
#if HAS_TERMINAL
    m->v[VR_terminal] = 0.0;
    m->v[VR_t_inside] = 0.0;
#endif
}

/* The current point's index from xc[XC_index], clamped to [0, PF_N - 1]; a NaN (never written by this FMU, but a
 * restored state is checked only for finiteness by cs_set_state) counts as 0: it never indexes out of bounds. */
static int point_index(const double *xc) {
    double i = rint(xc[XC_index]);
    if (!(i >= 0.0)) return 0;
    return i > PF_N - 1 ? PF_N - 1 : (int)i;
}

static GoalTerms terms_at(const Instance *m, int i) {
    return nh_goal_terms(m->v[VR_x], m->v[VR_y], m->v[VR_theta], PF_POINTS[3 * i], PF_POINTS[3 * i + 1],
                         PF_POINTS[3 * i + 2]);
}

/* The state after the switch the sample (t, q) triggers (PathFollower._switched). */
static void switched(const Instance *m, double t, const double *xc, double *out) {
    int i = point_index(xc), kind = PF_KIND[i], sw, correct, inside, passed, no_corr, ready;
    GoalTerms g = terms_at(m, i);
    double a = g.a, d_prev = PF_D[i], taup = t - xc[XC_t_switch] - PF_DWELL[i];
    inside = fabs(a) <= PF_EPS[i];
    passed = (a * d_prev < 0.0) && (fabs(a) <= 0.5 * fabs(d_prev));
    no_corr = (xc[XC_a_correction] == 0.0) || (t - xc[XC_t_correction] >= m->v[VR_hold_time] - EPS_T);
    ready = (taup >= PF_TAUF[i] - EPS_T) && no_corr;
    sw = kind == APPROACH ? inside : (kind == PROFILE ? (inside || passed) : (kind == STOP ? ready && inside : 0));
    correct = kind == STOP && ready && !inside;
    out[XC_index] = sw ? i + 1 : i;
    out[XC_t_switch] = sw ? t : xc[XC_t_switch];
    out[XC_t_start] = xc[XC_t_start];
    out[XC_t_correction] = correct ? t : xc[XC_t_correction];
    out[XC_a_correction] = sw ? 0.0 : (correct ? a : xc[XC_a_correction]);
}

/* (v, omega) for the switched state (PathFollower._law): (4.13), (4.15)-(4.20), the stop correction; at_goal:
 * v = 0 and the heading alone is regulated; then scaled to |omega| <= max_turn_rate. */
static void law(const Instance *m, double t, const double *xc, const GoalTerms *gp, int at_goal, double *u) {
    const double *p = m->v;
    int i = point_index(xc), kind = PF_KIND[i], feedback, late;
    GoalTerms g = *gp;
    double gam = p[VR_gamma], k = p[VR_k], lam = p[VR_lam], T = p[VR_hold_time];
    double b1 = nh_b1(g.alpha, g.h), b2a = nh_b2a(g.the, g.h, g.sinc_h), b2 = nh_b2(&g);
    double tau = t - xc[XC_t_switch], taup = tau - PF_DWELL[i], va = PF_VA[i], vb = PF_VB[i], tauf = PF_TAUF[i];
    double f_app = 1.0 - exp(-lam * fmax(t - xc[XC_t_start], 0.0)), f_term, r, cubic, s, sc, bump, f_fb, v_open, v, b2v;
    if (PF_V_LAST != 0.0) { /* (4.20) with delta, lambda_n of the current gamma */
        double delta = 1.0 + PF_V_LAST / (PF_D_LAST * gam);
        double lambda_n = (PF_V_LAST * PF_V_LAST) / ((PF_D_LAST * gam + PF_V_LAST) * PF_D_LAST);
        f_term = 1.0 - delta * exp(-lambda_n * fmax(tau, 0.0));
    } else {
        f_term = 1.0 - exp(-lam * fmax(taup, 0.0));
    }
    r = fmin(fmax(taup / tauf, 0.0), 1.0);
    cubic = va + (vb - va) * r * r * (3.0 - 2.0 * r); /* (4.15) */
    s = t - xc[XC_t_correction];
    sc = fmin(fmax(s, 0.0), T);
    bump = (xc[XC_a_correction] != 0.0 && s < T) ? -xc[XC_a_correction] * 6.0 * sc * (T - sc) / pow(T, 3.0) : 0.0;
    late = taup > tauf + T;
    feedback = kind == APPROACH || kind == TERMINAL || (kind == PROFILE && late);
    f_fb = kind == APPROACH ? f_app : (kind == TERMINAL ? f_term : ((kind == PROFILE && late) ? 1.0 : 0.0));
    v_open = kind == STOP ? (taup <= tauf ? cubic : bump) : (taup <= tauf ? cubic : vb);
    v = feedback ? -gam * b1 * g.a * f_fb : v_open;
    b2v = feedback ? -gam * b1 * f_fb * b2a : b2 * v_open;
    u[1] = -b2v - k * g.alpha; /* (4.13) */
    u[0] = v;
    /* arrived at a zero-speed point while the profile runs out: the heading alone is regulated (as at p_n) */
    if (at_goal || (kind == STOP && fabs(g.a) <= PF_EPS[i])) u[1] = -k * nh_wrap(g.the);
    if (at_goal) u[0] = 0.0;
    nh_bound_commands(&u[0], &u[1], INFINITY, p[VR_max_turn_rate]); /* the curvature kept */
}

/* The switched state and, at p_n, the terminal mode after the sample; returns at_goal. */
static int advance(const Instance *m, double t, double *xc, GoalTerms *g) {
    int i, kind, at_goal;
    switched(m, t, m->v + VR_XC, xc);
    i = point_index(xc);
    kind = PF_KIND[i];
    *g = terms_at(m, i);
    at_goal = kind == TERMINAL && g->r < m->v[VR_deadband];
#if HAS_TERMINAL
    {
        double flag, t_inside;
        nh_terminal_mode(m->v[VR_terminal], m->v[VR_t_inside], t, g->r, TERMINAL_TOL, m->v[VR_terminal_exit_time],
                         &flag, &t_inside);
        xc[XC_terminal] = kind == TERMINAL ? flag : 0.0;
        xc[XC_t_inside] = t_inside;
    }
    at_goal = at_goal || xc[XC_terminal] != 0.0;
#endif
    return at_goal;
}

Status model_outputs(Instance *m) {
    double xc[N_XC], u[2], t = cs_time(m);
    GoalTerms g;
    int at_goal = advance(m, t, xc, &g);
    law(m, t, xc, &g, at_goal, u);
    m->v[VR_v] = u[0];
    m->v[VR_omega] = u[1];
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
    double xc[N_XC];
    GoalTerms g;
    int j;
    (void)h;
    advance(m, t, xc, &g);
    for (j = 0; j < N_XC; j++) m->v[VR_XC + (unsigned int)j] = xc[j];
    return NH_OK;
}

/* The circle-based posture stabiliser (3.22)-(3.23) in the goal's frame, (4.10)-(4.11) (laws/circle.py), with the
 * position deadband and, when TERMINAL_TOL > 0 (structural), the terminal mode with hysteresis: its state is the
 * local variables "terminal" and "t_inside", advanced by doStep. */
#include "cosim.h"
#include "nh_math.h"
#include "nh_terminal.h"
#include "params.h"

/* The parameter checks are generated from the law's Param table (params.h). */
int model_validate(Instance *m) { return params_validate(m); }

void model_start(Instance *m) {
#if HAS_TERMINAL
    m->v[VR_terminal] = 0.0;
    m->v[VR_t_inside] = 0.0;
#else
    (void)m;
#endif
}

static GoalTerms terms_of(const Instance *m) {
    const double *v = m->v;
    return nh_goal_terms(v[VR_x], v[VR_y], v[VR_theta], v[VR_goal_x], v[VR_goal_y], v[VR_goal_theta]);
}

/* The terminal mode (flag, t_inside) after the sample at time t. */
static void terminal_after(const Instance *m, double t, const GoalTerms *g, double *flag, double *t_inside) {
#if HAS_TERMINAL
    nh_terminal_mode(m->v[VR_terminal], m->v[VR_t_inside], t, g->r, TERMINAL_TOL, m->v[VR_terminal_exit_time], flag,
                     t_inside);
#else
    (void)m, (void)t, (void)g;
    *flag = 0.0;
    *t_inside = 0.0;
#endif
}

/* The position counts as reached: inside the deadband, or in the terminal mode after this sample. */
static int reached(const Instance *m, double t, const GoalTerms *g) {
    double flag, t_inside;
    terminal_after(m, t, g, &flag, &t_inside);
    return flag > 0.5 || g->r < m->v[VR_deadband];
}

/* v = -gamma b1 a, omega = gamma b1 (b2 a) - k alpha (4.10)-(4.11); where the position is reached v = 0 and
 * omega = -k wrap(theta_e). */
Status model_outputs(Instance *m) {
    const double *v = m->v;
    double gamma = v[VR_gamma], k = v[VR_k], b1;
    GoalTerms g = terms_of(m);
    b1 = nh_b1(g.alpha, g.h);
    if (reached(m, cs_time(m), &g)) {
        m->v[VR_v] = 0.0;
        m->v[VR_omega] = -k * nh_wrap(g.the);
    } else {
        m->v[VR_v] = -gamma * b1 * g.a;
        m->v[VR_omega] = gamma * b1 * nh_b2a(g.the, g.h, g.sinc_h) - k * g.alpha;
    }
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
#if HAS_TERMINAL
    GoalTerms g = terms_of(m);
    double flag, t_inside;
    terminal_after(m, t, &g, &flag, &t_inside);
    m->v[VR_terminal] = flag;
    m->v[VR_t_inside] = t_inside;
#else
    (void)m;
    (void)t;
#endif
    (void)h;
    return NH_OK;
}

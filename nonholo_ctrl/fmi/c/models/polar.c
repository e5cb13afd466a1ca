/* The polar-coordinate posture law (Astolfi 1996) as in laws/baselines.py: v = k_rho rho,
 * omega = k_alpha alpha + k_beta beta, reversed when |alpha| > pi/2 (REVERSE_REFLECT chooses the branch). */
#include "cosim.h"
#include "nh_math.h"

int model_validate(Instance *m) {
    const double *v = m->v;
    int bad = cs_check_positive(m, VR_k_rho) + cs_check_positive(m, VR_k_alpha);
    bad += cs_check(m, isfinite(v[VR_k_beta]) && v[VR_k_beta] < 0.0, VR_k_beta, "must be negative");
    if (!bad) bad += cs_check(m, v[VR_k_alpha] > v[VR_k_rho], VR_k_alpha, "must exceed k_rho");
    bad += cs_check(m, isfinite(v[VR_goal_x]), VR_goal_x, "must be finite");
    bad += cs_check(m, isfinite(v[VR_goal_y]), VR_goal_y, "must be finite");
    bad += cs_check(m, isfinite(v[VR_goal_theta]), VR_goal_theta, "must be finite");
    return bad;
}

NH_STATELESS_LAW

Status model_outputs(Instance *m) {
    const double *v = m->v;
    double dx = v[VR_goal_x] - v[VR_x], dy = v[VR_goal_y] - v[VR_y], th = v[VR_theta];
    double rho = hypot(dx, dy), alpha = nh_wrap(atan2(dy, dx) - th), beta;
    int backwards = fabs(alpha) > 0.5 * NH_PI;
    if (REVERSE_REFLECT && backwards) alpha = nh_wrap(alpha - NH_PI);
    beta = nh_wrap(v[VR_goal_theta] - th - alpha);
    m->v[VR_v] = (backwards ? -1.0 : 1.0) * v[VR_k_rho] * rho;
    m->v[VR_omega] = v[VR_k_alpha] * alpha + v[VR_k_beta] * beta;
    return NH_OK;
}

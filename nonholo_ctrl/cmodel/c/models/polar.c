/* The polar-coordinate posture law (Astolfi 1996) as in laws/baselines.py: v = k_rho rho,
 * omega = k_alpha alpha + k_beta beta, reversed when |alpha| > pi/2 (REVERSE_REFLECT chooses the branch). */
#include "cosim.h"
#include "nh_math.h"
#include "params.h"

int model_validate(Instance *m) {
    const double *v = m->v;
    int bad = params_validate(m); /* the bounds of the Param table */
    if (!bad) bad += cs_check(m, v[VR_k_alpha] > v[VR_k_rho], VR_k_alpha, "must exceed k_rho");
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

/* Pomet's smooth time-varying law as printed in section 3.4.5 (laws/baselines.py), at the FMU's time t, with
 * (x, y, theta) those of the goal frame (4.2) (the heading error not wrapped):
 * u1 = -y sin(theta) - x cos(theta),
 * u2 = -a cos(theta/a) sin(theta/a) + a lam cos^2(theta/a) [-y (sin t - cos t) - (y sin + x cos) cos t sin]. */
#include "cosim.h"
#include "nh_math.h"

int model_validate(Instance *m) {
    int bad = cs_check_positive(m, VR_lam);
    bad += cs_check(m, isfinite(m->v[VR_a]) && m->v[VR_a] > 2.0, VR_a, "must exceed 2 (section 3.4.5)");
    bad += cs_check(m, isfinite(m->v[VR_goal_x]), VR_goal_x, "must be finite");
    bad += cs_check(m, isfinite(m->v[VR_goal_y]), VR_goal_y, "must be finite");
    bad += cs_check(m, isfinite(m->v[VR_goal_theta]), VR_goal_theta, "must be finite");
    return bad;
}

NH_STATELESS_LAW

Status model_outputs(Instance *m) {
    const double *v = m->v;
    double gc = cos(v[VR_goal_theta]), gs = sin(v[VR_goal_theta]);
    double dx = v[VR_x] - v[VR_goal_x], dy = v[VR_y] - v[VR_goal_y];
    double x = gc * dx + gs * dy, y = -gs * dx + gc * dy, th = v[VR_theta] - v[VR_goal_theta];
    double a = v[VR_a], lam = v[VR_lam], t = cs_time(m);
    double s = sin(th), c = cos(th), ca = cos(th / a), sa = sin(th / a), bracket;
    m->v[VR_v] = -y * s - x * c;
    bracket = -y * (sin(t) - cos(t)) - (y * s + x * c) * cos(t) * s;
    m->v[VR_omega] = -a * ca * sa + a * lam * (ca * ca) * bracket;
    return NH_OK;
}

/* Pomet's smooth time-varying law as printed in section 3.4.5 (laws/baselines.py), at the FMU's time t, with
 * (x, y, theta) those of the goal frame (4.2) (the heading error not wrapped):
 * u1 = -y sin(theta) - x cos(theta),
 * u2 = -a cos(theta/a) sin(theta/a) + a lam cos^2(theta/a) [-y (sin t - cos t) - (y sin + x cos) cos t sin]. */
#include "cosim.h"
#include "nh_math.h"
#include "params.h"

/* The parameter checks (a > 2, lam > 0) are generated from the law's Param table (params.h). */
int model_validate(Instance *m) { return params_validate(m); }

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

/* The smooth time-varying law of Teel, Murray & Walsh (6.86)-(6.87), chained dimension 4
 * (laws/teel_murray_walsh.py). */
#include "cosim.h"
#include "nh_math.h"
#include "params.h"

static double sat(double q, double limit) { return fmin(fmax(q, -limit), limit); } /* (6.57) */

/* The parameter checks are generated from the law's Param table (params.h). */
int model_validate(Instance *m) { return params_validate(m); }

NH_STATELESS_LAW

Status model_outputs(Instance *m) {
    const double *v = m->v;
    double x1 = v[VR_x1], x2 = v[VR_x2], x3 = v[VR_x3], x4 = v[VR_x4], eps = v[VR_eps], t = cs_time(m), s;
    double xi3 = -x3 + x1 * x2, xi4 = x4 - x1 * x3 + 0.5 * (x1 * x1) * x2;
    s = sat(hypot(xi3, xi4), eps);
    m->v[VR_u1] = -x1 - (s * s) * (sin(t) - cos(t));
    m->v[VR_u2] = -x2 - v[VR_c1] * sat(xi3, eps) * cos(t) - v[VR_c2] * sat(xi4, eps) * cos(2.0 * t);
    return NH_OK;
}

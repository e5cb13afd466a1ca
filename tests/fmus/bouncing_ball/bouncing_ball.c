/* A test FMU with event-like behaviour on the shared FMI layer: a ball dropped from h_start, flying on exact
 * parabolas h(t) = h + v t - g t^2 / 2, its velocity reversed and scaled by e at every impact (inside doStep, at the
 * exact impact time), at rest once the rebound speed is below v_min. Outputs: h, v (Real), contact (Boolean: an
 * impact in the last step) and bounces (Integer: impacts so far). */
#include "cosim.h"

#include <math.h>

#define MAX_IMPACTS_PER_STEP 1000

int model_validate(Instance *m) {
    int bad = cs_check_positive(m, VR_g);
    bad += cs_check(m, m->v[VR_e] >= 0.0 && m->v[VR_e] <= 1.0, VR_e, "must lie in [0, 1]");
    bad += cs_check(m, m->v[VR_v_min] >= 0.0, VR_v_min, "must be non-negative");
    bad += cs_check(m, m->v[VR_h_start] >= 0.0, VR_h_start, "must be non-negative (above the floor)");
    return bad;
}

void model_start(Instance *m) {
    m->v[VR_h] = m->v[VR_h_start];
    m->v[VR_v] = m->v[VR_v_start];
    m->v[VR_contact] = 0.0;
    m->v[VR_bounces] = 0.0;
}

Status model_outputs(Instance *m) {
    (void)m;
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
    double g = m->v[VR_g], e = m->v[VR_e], left = h, y = m->v[VR_h], v = m->v[VR_v];
    int impacts = 0;
    (void)t;
    m->v[VR_contact] = 0.0;
    while (impacts < MAX_IMPACTS_PER_STEP) {
        double tau;
        if (y <= 0.0 && v <= 0.0 && fabs(v) <= m->v[VR_v_min]) { /* at rest on the floor */
            y = 0.0;
            v = 0.0;
            break;
        }
        tau = (v + sqrt(v * v + 2.0 * g * fmax(y, 0.0))) / g; /* the next impact: y + v tau - g tau^2 / 2 = 0 */
        if (tau >= left) {
            y = y + v * left - 0.5 * g * left * left;
            v = v - g * left;
            break;
        }
        v = -e * (v - g * tau);
        y = 0.0;
        left -= tau;
        impacts += 1;
        if (v <= m->v[VR_v_min]) v = 0.0;
    }
    m->v[VR_h] = y;
    m->v[VR_v] = v;
    m->v[VR_contact] = impacts > 0 ? 1.0 : 0.0;
    m->v[VR_bounces] += impacts;
    return NH_OK;
}

/* The chained-form stabiliser (6.32)-(6.33) for dimension CHAINED_N (laws/chained.py); Gamma~ is generated. */
#include "cosim.h"
#include "generated.h"
#include "nh_chained.h"

static NhChained gains(const Instance *m) {
    NhChained c = {CHAINED_N, m->v + VR_lambdas_1, m->v[VR_K], m->v[VR_kappa], m->v[VR_period], (int)m->v[VR_norm]};
    return c;
}

int model_validate(Instance *m) {
    int bad = cs_check_positive(m, VR_K) + cs_check_positive(m, VR_kappa), j;
    for (j = 0; j < CHAINED_N - 1; j++) bad += cs_check_positive(m, VR_lambdas_1 + (unsigned int)j);
    bad += cs_check_positive(m, VR_period);
    bad += cs_check(m, m->v[VR_norm] == 1.0 || m->v[VR_norm] == 2.0, VR_norm, "must be 1 or 2");
#ifdef NH_CUSTOM_F /* P3 and beta were checked and computed for this period */
    bad += cs_check(m, m->v[VR_period] == NH_F_PERIOD, VR_period, "is fixed at export with the custom f");
#endif
    return bad;
}

void model_start(Instance *m) {
    m->v[VR_k] = 0.0; /* the first sample latches k */
    m->v[VR_t_next] = 0.0;
}

Status model_outputs(Instance *m) {
    NhChained c = gains(m);
    double u[2];
    nh_chained_output(&c, cs_time(m), m->v + VR_k, m->v + VR_x1, u);
    m->v[VR_u1] = u[0];
    m->v[VR_u2] = u[1];
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
    NhChained c = gains(m);
    double next[2];
    (void)h;
    nh_chained_switch(&c, t, m->v + VR_k, m->v + VR_x1, next);
    m->v[VR_k] = next[0];
    m->v[VR_t_next] = next[1];
    return NH_OK;
}

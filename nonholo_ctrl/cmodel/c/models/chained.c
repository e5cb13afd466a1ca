/* The chained-form stabiliser (6.32)-(6.33) for dimension CHAINED_N (laws/chained.py); Gamma~ is generated. */
#include "cosim.h"
#include "generated.h"
#include "nh_chained.h"
#include "params.h"

static NhChained gains(const Instance *m) {
    NhChained c = {CHAINED_N, m->v + VR_lambdas_1, m->v[VR_K], m->v[VR_kappa], m->v[VR_period], (int)m->v[VR_norm]};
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
    m->v[VR_k] = 0.0; /* the first sample latches k */
    m->v[VR_t_next] = 0.0;
}

Status model_outputs(Instance *m) {
    NhChained c = gains(m);
    double u[2];
    nh_chained_output(&c, cs_time(m), m->v + VR_XC, m->v + VR_IN, u);
    m->v[VR_u1] = u[0];
    m->v[VR_u2] = u[1];
    return NH_OK;
}

Status model_step(Instance *m, double t, double h) {
    NhChained c = gains(m);
    double next[N_XC];
    (void)h;
    nh_chained_switch(&c, t, m->v + VR_XC, m->v + VR_IN, next);
    m->v[VR_k] = next[XC_k];
    m->v[VR_t_next] = next[XC_t_next];
    return NH_OK;
}

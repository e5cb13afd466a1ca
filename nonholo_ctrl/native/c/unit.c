/* One FMU model (fmu/models/<name>.c with its own config.h) as a translation unit of a native closed-loop kernel.
 *
 * Compiled once for the law and once for the plant, with -DNH_UNIT=law or plant and -DNH_MODEL_FILE="<name>.c":
 * every external symbol of the unit (the model's functions, the few co-simulation layer functions a model calls)
 * gets the unit's prefix, so the two config.h (clashing VR_ macros, NV) never meet. The host (host.c) reaches the
 * unit only through the NH_UNIT_<fn> functions below, on instances it owns as opaque memory. */
#define NH_GLUE2(a, b) a##_##b
#define NH_GLUE(a, b) NH_GLUE2(a, b)
#define model_validate NH_GLUE(NH_UNIT, model_validate)
#define model_start NH_GLUE(NH_UNIT, model_start)
#define model_outputs NH_GLUE(NH_UNIT, model_outputs)
#define model_step NH_GLUE(NH_UNIT, model_step)
#define cs_time NH_GLUE(NH_UNIT, cs_time)
#define cs_log NH_GLUE(NH_UNIT, cs_log)
#define cs_check NH_GLUE(NH_UNIT, cs_check)
#define cs_check_positive NH_GLUE(NH_UNIT, cs_check_positive)

#include <math.h>
#include <string.h>

#include "cosim.h"

/* The layer functions a model calls: time from the sample the host set (t_base, steps = 0), silent checks (the
 * Python front end validated every parameter and reports errors itself). */
double cs_time(const Instance *m) { return m->t_base + (double)m->steps * m->h; }

void cs_log(const Instance *m, Status status, const char *category, const char *fmt, ...) {
    (void)m, (void)status, (void)category, (void)fmt;
}

int cs_check(const Instance *m, int ok, unsigned int vr, const char *what) {
    (void)m, (void)vr, (void)what;
    return !ok;
}

int cs_check_positive(const Instance *m, unsigned int vr) { return cs_check(m, isfinite(m->v[vr]) && m->v[vr] > 0.0, vr, ""); }

#include NH_MODEL_FILE

/* ---- what the host calls ---- */
#define NH_API __attribute__((visibility("hidden")))

NH_API size_t NH_GLUE(NH_UNIT, size)(void) { return sizeof(Instance); }

/* A fresh instance with the variables v0 (NV values by value reference); nonzero if model_validate refuses them. */
NH_API int NH_GLUE(NH_UNIT, init)(void *inst, const double *v0) {
    Instance *m = inst;
    memset(m, 0, sizeof *m);
    memcpy(m->v, v0, sizeof m->v);
    m->h = MODEL_DT;
    m->state = ST_STEP;
    return model_validate(m);
}

NH_API double *NH_GLUE(NH_UNIT, vars)(void *inst) { return ((Instance *)inst)->v; }

/* The outputs at the sample time t (cs_time(m) == t exactly). */
NH_API int NH_GLUE(NH_UNIT, outputs)(void *inst, double t) {
    Instance *m = inst;
    m->t_base = t;
    m->steps = 0;
    m->v[0] = t;
    return (int)model_outputs(m);
}

/* Advance over [t, t + h) with the inputs held. */
NH_API int NH_GLUE(NH_UNIT, step)(void *inst, double t, double h) { return (int)model_step((Instance *)inst, t, h); }

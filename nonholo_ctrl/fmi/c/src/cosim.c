/* The shared co-simulation layer (see cosim.h): life cycle, checked get/set, doStep, FMU state. */
#include "cosim.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    ModelState state;
    double t_base;
    double h;
    long long steps;
    int dirty;
    double v[NV];
} Snapshot;

static const char *const KIND_NAMES[] = {"the independent variable", "an input", "an output", "a tunable parameter",
                                         "a fixed parameter", "a local variable", "a structural constant"};

double cs_time(const Instance *m) { return m->t_base + (double)m->steps * m->h; }

void cs_log(const Instance *m, Status status, const char *category, const char *fmt, ...) {
    char raw[512], escaped[1024];
    va_list ap;
    size_t i, j = 0;
    if (m == NULL || m->emit == NULL || m->callback == NULL || (!m->logging_on && status < NH_WARNING)) return;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    for (i = 0; raw[i] != '\0' && j + 2 < sizeof escaped; i++) { /* FMI 2.0 loggers take a format string */
        if (raw[i] == '%') escaped[j++] = '%';
        escaped[j++] = raw[i];
    }
    escaped[j] = '\0';
    m->emit(m, status, category, escaped);
}

Instance *cs_instantiate(const char *name, const char *token, int logging_on, EmitFn emit, void (*callback)(void),
                         void *env) {
    Instance tmp = {0};
    Instance *m;
    tmp.name = (char *)(name ? name : "?");
    tmp.emit = emit;
    tmp.callback = callback;
    tmp.env = env;
    tmp.logging_on = 1;
    if (token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        cs_log(&tmp, NH_ERROR, "logStatusError", "instantiation token %s does not match this FMU's %s",
               token ? token : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    m = calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    m->name = malloc(strlen(tmp.name) + 1);
    if (m->name == NULL) {
        free(m);
        return NULL;
    }
    strcpy(m->name, tmp.name);
    m->emit = emit;
    m->callback = callback;
    m->env = env;
    m->logging_on = logging_on;
    cs_reset(m);
    return m;
}

void cs_free(Instance *m) {
    if (m == NULL) return;
    free(m->name);
    free(m);
}

Status cs_reset(Instance *m) {
    memcpy(m->v, VAR_START, sizeof m->v);
    m->state = ST_INSTANTIATED;
    m->t_base = 0.0;
    m->h = MODEL_DT;
    m->steps = 0;
    m->dirty = 1;
    return NH_OK;
}

Status cs_fail(Instance *m, const char *function) {
    if (m != NULL) {
        cs_log(m, NH_ERROR, "logStatusError", "%s is not supported by this co-simulation FMU", function);
        m->state = ST_ERROR;
    }
    return NH_ERROR;
}

/* Log an error (printf-style), put the instance into the error state and return Error. */
static Status error(Instance *m, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static Status error(Instance *m, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    cs_log(m, NH_ERROR, "logStatusError", "%s", msg);
    m->state = ST_ERROR;
    return NH_ERROR;
}

Status cs_enter_initialization(Instance *m, double start_time) {
    if (m->state != ST_INSTANTIATED) return error(m, "enterInitializationMode only after instantiate");
    if (!isfinite(start_time)) return error(m, "the start time must be finite");
    m->t_base = start_time;
    m->steps = 0;
    m->v[0] = start_time;
    m->state = ST_INIT;
    m->dirty = 1;
    return NH_OK;
}

Status cs_exit_initialization(Instance *m) {
    if (m->state != ST_INIT) return error(m, "exitInitializationMode only in initialization mode");
    if (model_validate(m) != 0) {
        m->state = ST_ERROR;
        return NH_ERROR;
    }
    model_start(m);
    m->state = ST_STEP;
    m->dirty = 1;
    return NH_OK;
}

Status cs_terminate(Instance *m) {
    m->state = ST_TERMINATED;
    return NH_OK;
}

static Status check_inputs(Instance *m) {
    unsigned int vr;
    for (vr = 0; vr < NV; vr++)
        if (VAR_KINDS[vr] == K_INPUT && !isfinite(m->v[vr]))
            return error(m, "input %s is not finite (%g)", VAR_NAMES[vr], m->v[vr]);
    return NH_OK;
}

static Status refresh(Instance *m) {
    Status s;
    if (!m->dirty) return NH_OK;
    if (check_inputs(m) != NH_OK) return NH_ERROR;
    if (m->state == ST_INIT || m->state == ST_INSTANTIATED) model_start(m);
    s = model_outputs(m);
    if (s >= NH_ERROR) {
        m->state = ST_ERROR;
        return s;
    }
    m->dirty = 0;
    return s;
}

Status cs_get(Instance *m, const unsigned int vr[], size_t n, double values[]) {
    size_t i;
    int need = 0;
    if (m->state == ST_ERROR) return NH_ERROR;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return error(m, "value reference %u out of range in get (NV = %u)", vr[i], NV);
        if (VAR_KINDS[vr[i]] == K_OUTPUT) need = 1;
    }
    if (need && refresh(m) != NH_OK) return NH_ERROR;
    for (i = 0; i < n; i++) values[i] = m->v[vr[i]];
    return NH_OK;
}

Status cs_set(Instance *m, const unsigned int vr[], size_t n, const double values[]) {
    size_t i;
    int tuned = 0;
    if (m->state == ST_ERROR || m->state == ST_TERMINATED) return NH_ERROR;
    for (i = 0; i < n; i++) {
        int kind;
        if (vr[i] >= NV) return error(m, "value reference %u out of range in set (NV = %u)", vr[i], NV);
        kind = VAR_KINDS[vr[i]];
        if (kind == K_INPUT || kind == K_TUNABLE || (kind == K_FIXED && m->state != ST_STEP)) continue;
        return error(m, "%s cannot be set: it is %s", VAR_NAMES[vr[i]],
                     kind == K_FIXED ? "a fixed parameter (initialization only)" : KIND_NAMES[kind]);
    }
    for (i = 0; i < n; i++) {
        m->v[vr[i]] = values[i];
        if (VAR_KINDS[vr[i]] == K_TUNABLE) tuned = 1;
    }
    m->dirty = 1;
    if (tuned && m->state == ST_STEP && model_validate(m) != 0) {
        m->state = ST_ERROR;
        return NH_ERROR;
    }
    return NH_OK;
}

Status cs_do_step(Instance *m, double t, double h) {
    double now = cs_time(m), tol = 1e-9 * fmax(1.0, fabs(now));
    Status s;
    if (m->state != ST_STEP) return error(m, "doStep only after exitInitializationMode");
    if (!(h > 0.0) || !isfinite(h)) return error(m, "communication step size %g must be positive and finite", h);
    if (fabs(t - now) > tol) return error(m, "doStep at t = %.17g but the FMU is at t = %.17g", t, now);
    if (check_inputs(m) != NH_OK) return NH_ERROR;
    s = model_step(m, now, h);
    if (s >= NH_ERROR) {
        m->state = ST_ERROR;
        return s;
    }
    if (fabs(h - m->h) > 1e-12 * m->h) { /* a new step size: restart the count at the current time */
        m->t_base = now;
        m->steps = 0;
        m->h = h;
    }
    m->steps += 1;
    m->v[0] = cs_time(m);
    m->dirty = 1;
    return s;
}

Status cs_get_state(Instance *m, void **state) {
    Snapshot *s = *state ? (Snapshot *)*state : malloc(sizeof *s);
    if (s == NULL) return error(m, "out of memory");
    s->state = m->state;
    s->t_base = m->t_base;
    s->h = m->h;
    s->steps = m->steps;
    s->dirty = m->dirty;
    memcpy(s->v, m->v, sizeof m->v);
    *state = s;
    return NH_OK;
}

Status cs_set_state(Instance *m, const void *state) {
    const Snapshot *s = state;
    if (s == NULL) return error(m, "setFMUState with a null state");
    m->state = s->state;
    m->t_base = s->t_base;
    m->h = s->h;
    m->steps = s->steps;
    m->dirty = 1;
    memcpy(m->v, s->v, sizeof m->v);
    return NH_OK;
}

void cs_free_state(void *state) { free(state); }

size_t cs_state_size(void) { return sizeof(Snapshot); }

Status cs_serialize(Instance *m, const void *state, unsigned char *buffer, size_t size) {
    if (state == NULL || size < sizeof(Snapshot)) return error(m, "serialization buffer too small");
    memcpy(buffer, state, sizeof(Snapshot));
    return NH_OK;
}

Status cs_deserialize(Instance *m, const unsigned char *buffer, size_t size, void **state) {
    void *s;
    if (size != sizeof(Snapshot)) return error(m, "serialized state has the wrong size");
    s = *state ? *state : malloc(sizeof(Snapshot));
    if (s == NULL) return error(m, "out of memory");
    memcpy(s, buffer, sizeof(Snapshot));
    *state = s;
    return NH_OK;
}

int cs_check(const Instance *m, int ok, unsigned int vr, const char *what) {
    if (ok) return 0;
    cs_log(m, NH_ERROR, "logStatusError", "invalid parameter %s = %.17g: %s", VAR_NAMES[vr], m->v[vr], what);
    return 1;
}

int cs_check_positive(const Instance *m, unsigned int vr) {
    return cs_check(m, isfinite(m->v[vr]) && m->v[vr] > 0.0, vr, "must be positive and finite");
}

/* The shared co-simulation layer (see cosim.h): life cycle, checked get/set, doStep, FMU state. */
#include "cosim.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SNAPSHOT_MAGIC 0x4e485354u /* "NHST": a snapshot written by cs_get_state of this FMU */

typedef struct {
    unsigned int magic;
    unsigned int nv; /* NV of the FMU that wrote it */
    ModelState state;
    double t_base;
    double h;
    long long steps;
    int dirty;
    double v[NV];
} Snapshot;

static const char *const KIND_NAMES[] = {"the independent variable", "an input", "an output", "a tunable parameter",
                                         "a fixed parameter", "a local variable", "a structural constant"};
static const char *const TYPE_NAMES[] = {"Real (Float64)", "Integer (Int32)", "Boolean"};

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

int cs_alive(const Instance *m) { return m != NULL && m->magic == NH_MAGIC; }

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
    if (m == NULL) {
        cs_log(&tmp, NH_ERROR, "logStatusError", "out of memory");
        return NULL;
    }
    m->name = malloc(strlen(tmp.name) + 1);
    if (m->name == NULL) {
        free(m);
        cs_log(&tmp, NH_ERROR, "logStatusError", "out of memory");
        return NULL;
    }
    strcpy(m->name, tmp.name);
    m->magic = NH_MAGIC;
    m->emit = emit;
    m->callback = callback;
    m->env = env;
    m->logging_on = logging_on;
    cs_reset(m);
    return m;
}

void cs_free(Instance *m) {
    if (!cs_alive(m)) return; /* NULL, freed before (while the memory is not reused), or not ours */
    m->magic = 0;
    free(m->name);
    m->name = NULL;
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

Status cs_refuse(Instance *m, const char *function, const char *what) {
    cs_log(m, NH_ERROR, "logStatusError", "%s: %s", function, what);
    return NH_ERROR;
}

Status cs_fail(Instance *m, const char *function) {
    if (m != NULL) {
        cs_log(m, NH_ERROR, "logStatusError", "%s is not supported by this co-simulation FMU", function);
        m->state = ST_ERROR;
    }
    return NH_ERROR;
}

Status cs_check_arrays(Instance *m, const char *function, const void *vr, size_t n, const void *values) {
    if (n == 0 || (vr != NULL && values != NULL)) return NH_OK;
    cs_log(m, NH_ERROR, "logStatusError", "%s: %s is NULL with %zu value reference(s)", function,
           vr == NULL ? "the value reference array" : "the value array", n);
    return NH_ERROR;
}

Status cs_check_pointer(Instance *m, const char *function, const void *pointer, const char *what) {
    if (pointer != NULL) return NH_OK;
    cs_log(m, NH_ERROR, "logStatusError", "%s: %s is NULL", function, what);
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

/* Error (logged, state unchanged) for any call on an instance that failed before. */
static Status failed_before(Instance *m, const char *function) {
    cs_log(m, NH_ERROR, "logStatusError", "%s: the instance is in the error state (an earlier call failed); only "
           "reset or free it", function);
    return NH_ERROR;
}

/* Every parameter finite and within [VAR_MIN, VAR_MAX] (the XML's min and max); logs the first offender. */
static int check_parameters(const Instance *m) {
    unsigned int vr;
    int bad = 0;
    for (vr = 0; vr < NV; vr++) {
        if (VAR_KINDS[vr] != K_TUNABLE && VAR_KINDS[vr] != K_FIXED) continue;
        bad += cs_check(m, isfinite(m->v[vr]), vr, "must be finite");
        if (isfinite(m->v[vr]) && (m->v[vr] < VAR_MIN[vr] || m->v[vr] > VAR_MAX[vr])) {
            cs_log(m, NH_ERROR, "logStatusError", "invalid parameter %s = %.17g: outside [%.17g, %.17g]",
                   VAR_NAMES[vr], m->v[vr], VAR_MIN[vr], VAR_MAX[vr]);
            bad += 1;
        }
    }
    return bad;
}

static int parameters_valid(Instance *m) { return check_parameters(m) == 0 && model_validate(m) == 0; }

Status cs_enter_initialization(Instance *m, double start_time) {
    if (m->state == ST_ERROR) return failed_before(m, "enterInitializationMode");
    if (m->state != ST_INSTANTIATED) return error(m, "enterInitializationMode only after instantiate");
    if (!isfinite(start_time)) return error(m, "the start time must be finite, got %g", start_time);
    m->t_base = start_time;
    m->steps = 0;
    m->v[0] = start_time;
    m->state = ST_INIT;
    m->dirty = 1;
    return NH_OK;
}

Status cs_exit_initialization(Instance *m) {
    if (m->state == ST_ERROR) return failed_before(m, "exitInitializationMode");
    if (m->state != ST_INIT) return error(m, "exitInitializationMode only in initialization mode");
    if (!parameters_valid(m)) {
        m->state = ST_ERROR;
        return NH_ERROR;
    }
    model_start(m);
    m->state = ST_STEP;
    m->dirty = 1;
    return NH_OK;
}

Status cs_terminate(Instance *m) {
    if (m->state == ST_ERROR) return failed_before(m, "terminate");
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

/* The first variable of kind `kind` that is not finite, or NV. */
static unsigned int first_non_finite(const Instance *m, int kind) {
    unsigned int vr;
    for (vr = 0; vr < NV; vr++)
        if (VAR_KINDS[vr] == kind && !isfinite(m->v[vr])) return vr;
    return NV;
}

static Status refresh(Instance *m) {
    Status s;
    unsigned int bad;
    if (!m->dirty) return NH_OK;
    if (check_inputs(m) != NH_OK) return NH_ERROR;
    if (m->state == ST_INIT) model_start(m);
    s = model_outputs(m);
    if (s >= NH_ERROR) {
        m->state = ST_ERROR;
        return s;
    }
    bad = first_non_finite(m, K_OUTPUT);
    if (bad < NV)
        return error(m, "output %s = %g is not finite at t = %.17g: an input or parameter is too large for this "
                     "FMU (overflow)", VAR_NAMES[bad], m->v[bad], cs_time(m));
    m->dirty = 0;
    return s;
}

/* The checks shared by get and set: a live state, the arrays, every value reference in range and of `type`. */
static Status check_access(Instance *m, const char *function, int type, const unsigned int vr[], size_t n,
                           const void *values) {
    size_t i;
    if (m->state == ST_ERROR) return failed_before(m, function);
    if (cs_check_arrays(m, function, vr, n, values) != NH_OK) return NH_ERROR;
    for (i = 0; i < n; i++) {
        char what[256];
        if (vr[i] >= NV) {
            snprintf(what, sizeof what, "value reference %u out of range (NV = %u)", vr[i], NV);
            return cs_refuse(m, function, what);
        }
        if (VAR_TYPES[vr[i]] != type) {
            snprintf(what, sizeof what, "%s (value reference %u) is %s, not %s", VAR_NAMES[vr[i]], vr[i],
                     TYPE_NAMES[VAR_TYPES[vr[i]]], TYPE_NAMES[type]);
            return cs_refuse(m, function, what);
        }
    }
    return NH_OK;
}

Status cs_get(Instance *m, const char *function, int type, const unsigned int vr[], size_t n, double values[]) {
    size_t i;
    int need = 0;
    if (check_access(m, function, type, vr, n, values) != NH_OK) return NH_ERROR;
    if (n > 0 && m->state == ST_INSTANTIATED)
        return cs_refuse(m, function, "no value before enterInitializationMode (FMI: get only from "
                                      "initialization mode on)");
    for (i = 0; i < n; i++)
        if (VAR_KINDS[vr[i]] == K_OUTPUT) need = 1;
    if (need && refresh(m) != NH_OK) return NH_ERROR;
    for (i = 0; i < n; i++) values[i] = m->v[vr[i]];
    return NH_OK;
}

Status cs_set(Instance *m, const char *function, int type, const unsigned int vr[], size_t n, const double values[]) {
    size_t i;
    int tuned = 0;
    if (check_access(m, function, type, vr, n, values) != NH_OK) return NH_ERROR;
    if (m->state == ST_TERMINATED) return cs_refuse(m, function, "no set after terminate (reset first)");
    for (i = 0; i < n; i++) {
        int kind = VAR_KINDS[vr[i]];
        if (kind == K_INPUT || kind == K_TUNABLE || (kind == K_FIXED && m->state != ST_STEP)) continue;
        return error(m, "%s cannot be set: it is %s", VAR_NAMES[vr[i]],
                     kind == K_FIXED ? "a fixed parameter (initialization only)" : KIND_NAMES[kind]);
    }
    for (i = 0; i < n; i++) {
        m->v[vr[i]] = values[i];
        if (VAR_KINDS[vr[i]] == K_TUNABLE) tuned = 1;
    }
    m->dirty = 1;
    if (tuned && m->state == ST_STEP && !parameters_valid(m)) {
        m->state = ST_ERROR;
        return NH_ERROR;
    }
    return NH_OK;
}

Status cs_do_step(Instance *m, double t, double h) {
    double now = cs_time(m), tol = 1e-9 * fmax(1.0, fabs(now)), before[NV];
    unsigned int bad;
    Status s;
    if (m->state == ST_ERROR) return failed_before(m, "doStep");
    if (m->state != ST_STEP) return error(m, "doStep only after exitInitializationMode");
    if (!isfinite(t)) return error(m, "doStep: the communication point %g is not finite", t);
    if (!(h > 0.0) || !isfinite(h)) return error(m, "doStep: communication step size %g must be positive and finite", h);
    /* canHandleVariableCommunicationStepSize = false: every step is the FMU's (to 1e-9 relative) */
    if (fabs(h - m->h) > 1e-9 * m->h)
        return error(m, "doStep: communication step size %.17g differs from this FMU's fixed step %.17g", h, m->h);
    if (fabs(t - now) > tol) return error(m, "doStep at t = %.17g but the FMU is at t = %.17g", t, now);
    if (check_inputs(m) != NH_OK) return NH_ERROR;
    memcpy(before, m->v, sizeof before);
    s = model_step(m, now, m->h);
    if (s >= NH_ERROR) {
        m->state = ST_ERROR;
        return s;
    }
    bad = first_non_finite(m, K_LOCAL);
    if (bad == NV) bad = first_non_finite(m, K_OUTPUT);
    if (bad < NV) { /* the step overflowed: discard it (the state stays at t, lastSuccessfulTime = t) */
        cs_log(m, NH_DISCARD, "logStatusDiscard", "doStep discarded at t = %.17g: %s would be %g (overflow from "
               "an input, parameter or state too large for this FMU); the state stays at t", now, VAR_NAMES[bad],
               m->v[bad]);
        memcpy(m->v, before, sizeof before);
        return NH_DISCARD;
    }
    m->steps += 1;
    m->v[0] = cs_time(m);
    m->dirty = 1;
    return s;
}

Status cs_get_state(Instance *m, void **state) {
    Snapshot *s;
    if (m->state == ST_ERROR) return failed_before(m, "getFMUState");
    if (cs_check_pointer(m, "getFMUState", state, "the FMU state pointer") != NH_OK) return NH_ERROR;
    s = *state ? (Snapshot *)*state : malloc(sizeof *s);
    if (s == NULL) return error(m, "out of memory");
    if (*state != NULL && s->magic != SNAPSHOT_MAGIC)
        return cs_refuse(m, "getFMUState", "the given FMU state was not made by this FMU's getFMUState");
    s->magic = SNAPSHOT_MAGIC;
    s->nv = NV;
    s->state = m->state;
    s->t_base = m->t_base;
    s->h = m->h;
    s->steps = m->steps;
    s->dirty = m->dirty;
    memcpy(s->v, m->v, sizeof m->v);
    *state = s;
    return NH_OK;
}

/* A snapshot this FMU can resume from: its own, a known mode, the FMU's step, finite values, valid parameters. */
static Status check_snapshot(Instance *m, const char *function, const Snapshot *s) {
    unsigned int vr;
    char what[256];
    if (s->magic != SNAPSHOT_MAGIC || s->nv != NV)
        return cs_refuse(m, function, "the FMU state was not made by this FMU (wrong marker or size)");
    if (s->state < ST_INSTANTIATED || s->state > ST_TERMINATED)
        return cs_refuse(m, function, "the FMU state has an invalid mode");
    if (!isfinite(s->t_base) || s->h != MODEL_DT || s->steps < 0 || s->steps > (1LL << 52))
        return cs_refuse(m, function, "the FMU state has an invalid time, step size or step count");
    for (vr = 1; vr < NV; vr++) {
        if (!isfinite(s->v[vr])) {
            snprintf(what, sizeof what, "the FMU state has %s = %g (not finite)", VAR_NAMES[vr], s->v[vr]);
            return cs_refuse(m, function, what);
        }
        if (VAR_KINDS[vr] == K_CONSTANT && s->v[vr] != VAR_START[vr]) {
            snprintf(what, sizeof what, "the FMU state changes the structural constant %s", VAR_NAMES[vr]);
            return cs_refuse(m, function, what);
        }
    }
    return NH_OK;
}

Status cs_set_state(Instance *m, const void *state) {
    const Snapshot *s = state;
    double saved[NV];
    if (m->state == ST_ERROR) return failed_before(m, "setFMUState");
    if (cs_check_pointer(m, "setFMUState", s, "the FMU state") != NH_OK) return NH_ERROR;
    if (check_snapshot(m, "setFMUState", s) != NH_OK) return NH_ERROR;
    memcpy(saved, m->v, sizeof saved);
    memcpy(m->v, s->v, sizeof m->v);
    if (!parameters_valid(m)) { /* logged by the checks */
        memcpy(m->v, saved, sizeof saved);
        return cs_refuse(m, "setFMUState", "the FMU state has invalid parameters");
    }
    m->state = s->state;
    m->t_base = s->t_base;
    m->h = s->h;
    m->steps = s->steps;
    m->dirty = 1;
    return NH_OK;
}

void cs_free_state(void *state) {
    Snapshot *s = state;
    if (s == NULL || s->magic != SNAPSHOT_MAGIC) return;
    s->magic = 0;
    free(s);
}

size_t cs_state_size(void) { return sizeof(Snapshot); }

Status cs_serialize(Instance *m, const void *state, unsigned char *buffer, size_t size) {
    if (cs_check_pointer(m, "serializeFMUState", state, "the FMU state") != NH_OK ||
        cs_check_pointer(m, "serializeFMUState", buffer, "the buffer") != NH_OK)
        return NH_ERROR;
    if (((const Snapshot *)state)->magic != SNAPSHOT_MAGIC)
        return cs_refuse(m, "serializeFMUState", "the FMU state was not made by this FMU");
    if (size < sizeof(Snapshot)) return cs_refuse(m, "serializeFMUState", "the buffer is too small");
    memcpy(buffer, state, sizeof(Snapshot));
    return NH_OK;
}

Status cs_deserialize(Instance *m, const unsigned char *buffer, size_t size, void **state) {
    Snapshot tmp;
    void *s;
    if (cs_check_pointer(m, "deserializeFMUState", buffer, "the serialized state") != NH_OK ||
        cs_check_pointer(m, "deserializeFMUState", state, "the FMU state pointer") != NH_OK)
        return NH_ERROR;
    if (size != sizeof(Snapshot)) return cs_refuse(m, "deserializeFMUState", "the serialized state has the wrong size");
    memcpy(&tmp, buffer, sizeof tmp);
    if (check_snapshot(m, "deserializeFMUState", &tmp) != NH_OK) return NH_ERROR;
    if (*state != NULL && ((Snapshot *)*state)->magic != SNAPSHOT_MAGIC)
        return cs_refuse(m, "deserializeFMUState", "the given FMU state was not made by this FMU");
    s = *state ? *state : malloc(sizeof(Snapshot));
    if (s == NULL) return error(m, "out of memory");
    memcpy(s, &tmp, sizeof(Snapshot));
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

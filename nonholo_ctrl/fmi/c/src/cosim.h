/* The shared co-simulation layer: one instance type for FMI 2.0 and FMI 3.0 (no global state).
 *
 * Every variable is a float64 addressed by its value reference: m->v[vr]. The per-FMU config.h (written at
 * export) defines NV, the VR_<name> macros, and the tables VAR_NAMES, VAR_KINDS and VAR_START. A model
 * implements the four functions declared at the end; it never touches FMI plumbing.
 */
#ifndef NH_COSIM_H
#define NH_COSIM_H

#include <stddef.h>

#include "config.h"

typedef enum { NH_OK = 0, NH_WARNING = 1, NH_DISCARD = 2, NH_ERROR = 3 } Status; /* = fmi2Status = fmi3Status */

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } ModelState;

/* kinds of VAR_KINDS */
enum { K_INDEPENDENT, K_INPUT, K_OUTPUT, K_TUNABLE, K_FIXED, K_LOCAL, K_CONSTANT };

struct Instance;
typedef void (*EmitFn)(const struct Instance *m, Status status, const char *category, const char *message);

typedef struct Instance {
    char *name;
    EmitFn emit;          /* version-specific logger adapter */
    void (*callback)(void); /* the master's logger (fmi2CallbackLogger or fmi3LogMessageCallback) */
    void *env;            /* the master's environment pointer */
    int logging_on;
    ModelState state;
    double t_base;        /* time = t_base + steps * h: steps are counted, time is never accumulated */
    double h;
    long long steps;
    int dirty;            /* outputs must be recomputed */
    double v[NV];
} Instance;

double cs_time(const Instance *m);
void cs_log(const Instance *m, Status status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

Instance *cs_instantiate(const char *name, const char *token, int logging_on, EmitFn emit, void (*callback)(void),
                         void *env);
void cs_free(Instance *m);
Status cs_enter_initialization(Instance *m, double start_time);
Status cs_exit_initialization(Instance *m);
Status cs_terminate(Instance *m);
Status cs_reset(Instance *m);
Status cs_get(Instance *m, const unsigned int vr[], size_t n, double values[]);
Status cs_set(Instance *m, const unsigned int vr[], size_t n, const double values[]);
Status cs_do_step(Instance *m, double t, double h);
Status cs_get_state(Instance *m, void **state);
Status cs_set_state(Instance *m, const void *state);
void cs_free_state(void *state);
size_t cs_state_size(void);
Status cs_serialize(Instance *m, const void *state, unsigned char *buffer, size_t size);
Status cs_deserialize(Instance *m, const unsigned char *buffer, size_t size, void **state);
Status cs_fail(Instance *m, const char *function);
/* Log "invalid parameter <name> = <value>: <what>" unless ok; returns 1 when not ok (for model_validate). */
int cs_check(const Instance *m, int ok, unsigned int vr, const char *what);
/* cs_check for a parameter that must be positive and finite. */
int cs_check_positive(const Instance *m, unsigned int vr);

/* ---- implemented by each model (fmu/models/<name>.c) ---- */
/* Check the parameters; log an error naming the parameter and return nonzero if one is invalid. */
int model_validate(Instance *m);
/* Set the internal (discrete or plant) state from the parameters at the start time. */
void model_start(Instance *m);
/* Compute the outputs from the inputs, the internal state and cs_time(m). */
Status model_outputs(Instance *m);
/* Advance the internal state over [t, t + h) with the inputs held. */
Status model_step(Instance *m, double t, double h);

/* model_start and model_step of a law without internal state (its outputs depend on the inputs and time only). */
#define NH_STATELESS_LAW                                                                                        \
    void model_start(Instance *m) { (void)m; }                                                                 \
    Status model_step(Instance *m, double t, double h) {                                                       \
        (void)m;                                                                                               \
        (void)t;                                                                                               \
        (void)h;                                                                                               \
        return NH_OK;                                                                                          \
    }

#endif

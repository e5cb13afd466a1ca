/* The shared co-simulation layer: one instance type for FMI 2.0 and FMI 3.0 (no global state).
 *
 * Every variable is stored as a float64 addressed by its value reference: m->v[vr] (Integer and Boolean variables
 * too, read and written through their own FMI functions). The per-FMU config.h (written at export) defines NV,
 * MODEL_DT, the VR_<name> macros, and the tables VAR_NAMES, VAR_KINDS, VAR_TYPES, VAR_START, VAR_MIN and
 * VAR_MAX. A model implements the four functions declared at the end; it never touches FMI plumbing.
 *
 * Every entry point checks its instance (cs_alive: not NULL and carrying NH_MAGIC, which cs_free clears before
 * freeing, so a second free or a call after free is refused while the memory has not been reused) and its array
 * arguments, and every Error it returns is logged (when the master gave a logger).
 */
#ifndef NH_COSIM_H
#define NH_COSIM_H

#include <stddef.h>

#include "config.h"

typedef enum { NH_OK = 0, NH_WARNING = 1, NH_DISCARD = 2, NH_ERROR = 3 } Status; /* = fmi2Status = fmi3Status */

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } ModelState;

/* kinds of VAR_KINDS */
enum { K_INDEPENDENT, K_INPUT, K_OUTPUT, K_TUNABLE, K_FIXED, K_LOCAL, K_CONSTANT };
/* types of VAR_TYPES: what the FMI functions call them (FMI 2.0 Real/Integer/Boolean; 3.0 Float64/Int32/Boolean) */
enum { T_REAL, T_INTEGER, T_BOOLEAN };

#define NH_MAGIC 0x4e48464du /* "NHFM": a live instance */

struct Instance;
typedef void (*EmitFn)(const struct Instance *m, Status status, const char *category, const char *message);

typedef struct Instance {
    unsigned int magic; /* NH_MAGIC while the instance lives, 0 after free */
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
/* Whether m is a live instance (see above); a NULL instance cannot be logged to. */
int cs_alive(const Instance *m);
/* Log and return Error unless n == 0 or both arrays are given (function: the FMI function's name). */
Status cs_check_arrays(Instance *m, const char *function, const void *vr, size_t n, const void *values);
/* Log and return Error unless pointer is given (an output argument of the FMI function). */
Status cs_check_pointer(Instance *m, const char *function, const void *pointer, const char *what);
Status cs_enter_initialization(Instance *m, double start_time);
Status cs_exit_initialization(Instance *m);
Status cs_terminate(Instance *m);
Status cs_reset(Instance *m);
/* Get/set variables of one type (T_REAL...) by value reference; function names the FMI function in the logs. */
Status cs_get(Instance *m, const char *function, int type, const unsigned int vr[], size_t n, double values[]);
Status cs_set(Instance *m, const char *function, int type, const unsigned int vr[], size_t n, const double values[]);
Status cs_do_step(Instance *m, double t, double h);
Status cs_get_state(Instance *m, void **state);
Status cs_set_state(Instance *m, const void *state);
void cs_free_state(void *state);
size_t cs_state_size(void);
Status cs_serialize(Instance *m, const void *state, unsigned char *buffer, size_t size);
Status cs_deserialize(Instance *m, const unsigned char *buffer, size_t size, void **state);
Status cs_fail(Instance *m, const char *function);
/* Log "<function>: <what>" as an error and return Error (the instance's state unchanged). */
Status cs_refuse(Instance *m, const char *function, const char *what);
/* Log "invalid parameter <name> = <value>: <what>" unless ok; returns 1 when not ok (for model_validate). */
int cs_check(const Instance *m, int ok, unsigned int vr, const char *what);
/* cs_check for a parameter that must be positive and finite. */
int cs_check_positive(const Instance *m, unsigned int vr);

/* Entry-point guards of the FMI adapters: return `err` (the version's Error) for a dead instance or a NULL pointer
 * (logged with the calling function's name). */
#define NH_REQUIRE_LIVE(m, err)                                                                                \
    do {                                                                                                       \
        if (!cs_alive(m)) return (err);                                                                        \
    } while (0)
#define NH_REQUIRE_POINTER(m, ptr, what, err)                                                                  \
    do {                                                                                                       \
        if (cs_check_pointer((m), __func__, (ptr), (what)) != NH_OK) return (err);                             \
    } while (0)
#define NH_UNSUPPORTED(m, fn, status_type, err)                                                                \
    do {                                                                                                       \
        NH_REQUIRE_LIVE(m, err);                                                                               \
        return (status_type)cs_fail((m), (fn));                                                                \
    } while (0)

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

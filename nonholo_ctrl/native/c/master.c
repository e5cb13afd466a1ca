/* The fixed-step co-simulation master of nonholo_ctrl.cosim.system.System in C, for systems of FMU instances (and
 * the seeded noise block): the Gauss-Seidel / Jacobi schedule of System.exchange / System.advance / the recording
 * of System.run and cosimulate, point for point and FMU call for FMU call, after System.initialize has run the
 * start-up in Python (nonholo_ctrl/native/master.py builds the plan below from the System).
 *
 * Values: one 8-byte slot per component output (the value read last) and per component input (the value applied
 * last, as System.applied), each a double (Float32 / Float64), a signed integer (Int8 ... Int64, Boolean as 0 / 1)
 * or a UInt64; connections copy a source's slot into the destination's input slot, which is converted to the
 * input's C type when it is set (the widenings System accepts keep every value).
 *
 * FMU functions are called through the pointers of the library fmpy loaded; every status is checked: Warning is
 * counted (the first one kept for the log), Discard / Error / Fatal stops the run with the component, function,
 * group (its variables) and time in nm_error; a non-finite Float output stops it naming the output. */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#define NM_EXPORT __attribute__((visibility("default")))

typedef union {
    double d;
    long long i;
    unsigned long long u;
} nm_slot;

enum { K_FLOAT, K_INT, K_UINT64 };                /* what a slot holds */
enum { T_F64, T_F32, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_I64, T_U64, T_BOOL3, T_BOOL2 }; /* buffer types */
enum { W_SET = 1, W_GET, W_STEP, W_LOCALS, W_NONFINITE, W_NOISE };                            /* nm_error.what */

typedef int (*fmi2_io)(void *, const unsigned int *, size_t, void *);
typedef int (*fmi3_io)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*fmi2_step)(void *, double, double, int);
typedef int (*fmi3_step)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* The variables of one type among a component's inputs or outputs: one FMI get / set call. */
typedef struct {
    void *fn;
    int type;
    int n;
    const unsigned int *vr;
    void *buf;
    const int *pos; /* the input / output position of each element */
} nm_group;

typedef struct {
    void *inst;
    int version; /* 2 or 3: an FMU instance; 0: the noise block (outputs = inputs + sigma z) */
    int period;  /* in base steps */
    int feedthrough;
    int read_after; /* read the outputs after the step (System._after) */
    void *do_step;
    int n_in, in0;   /* inputs: slots in0 ... in0 + n_in - 1 */
    const int *src;  /* the slot each input takes */
    int n_out, out0; /* outputs: slots out0 ... */
    int n_in_groups, n_out_groups;
    nm_group *in_groups, *out_groups;
    void *loc_fn; /* the Float64 getter of the controller state (discrete locals) */
    int n_loc;
    const unsigned int *loc_vr;
    double *loc_buf;
    const double *sigma, *z; /* the noise block: sigma (n_out), draws (n_z, n_out) */
    long long n_z, k;        /* k: the sample (steps taken) */
    double t;                /* the component's time (for messages) */
    long long warnings;
    int warn_what, warn_group;
    double warn_t;
} nm_comp;

typedef struct {
    int comp, what, group, status;
    long long point;
    double t;
} nm_error;

static double as_double(nm_slot v, int kind) {
    return kind == K_FLOAT ? v.d : kind == K_INT ? (double)v.i : (double)v.u;
}

static long long as_int(nm_slot v, int kind) { return kind == K_UINT64 ? (long long)v.u : v.i; }

static void put(const nm_group *g, int e, nm_slot v, int kind) {
    void *b = g->buf;
    switch (g->type) {
    case T_F64: ((double *)b)[e] = as_double(v, kind); break;
    case T_F32: ((float *)b)[e] = (float)as_double(v, kind); break;
    case T_I8: ((signed char *)b)[e] = (signed char)as_int(v, kind); break;
    case T_U8: ((unsigned char *)b)[e] = (unsigned char)as_int(v, kind); break;
    case T_I16: ((short *)b)[e] = (short)as_int(v, kind); break;
    case T_U16: ((unsigned short *)b)[e] = (unsigned short)as_int(v, kind); break;
    case T_I32: ((int *)b)[e] = (int)as_int(v, kind); break;
    case T_U32: ((unsigned int *)b)[e] = (unsigned int)as_int(v, kind); break;
    case T_I64: ((long long *)b)[e] = as_int(v, kind); break;
    case T_U64: ((unsigned long long *)b)[e] = kind == K_UINT64 ? v.u : (unsigned long long)v.i; break;
    case T_BOOL3: ((bool *)b)[e] = as_int(v, kind) != 0; break;
    default: ((int *)b)[e] = as_int(v, kind) != 0; break; /* T_BOOL2: fmi2Boolean */
    }
}

static nm_slot take(const nm_group *g, int e) {
    const void *b = g->buf;
    nm_slot v;
    switch (g->type) {
    case T_F64: v.d = ((const double *)b)[e]; break;
    case T_F32: v.d = (double)((const float *)b)[e]; break;
    case T_I8: v.i = ((const signed char *)b)[e]; break;
    case T_U8: v.i = ((const unsigned char *)b)[e]; break;
    case T_I16: v.i = ((const short *)b)[e]; break;
    case T_U16: v.i = ((const unsigned short *)b)[e]; break;
    case T_I32: v.i = ((const int *)b)[e]; break;
    case T_U32: v.i = ((const unsigned int *)b)[e]; break;
    case T_I64: v.i = ((const long long *)b)[e]; break;
    case T_U64: v.u = ((const unsigned long long *)b)[e]; break;
    case T_BOOL3: v.i = ((const bool *)b)[e] ? 1 : 0; break;
    default: v.i = ((const int *)b)[e] != 0; break;
    }
    return v;
}

/* Whether component c is active at point i (its period divides i; no division for the usual period 1). */
static int active(const nm_comp *c, long long i) { return c->period == 1 || i % c->period == 0; }

static int io(const nm_comp *c, void *fn, const unsigned int *vr, int n, void *buf) {
    if (c->version == 2) return ((fmi2_io)fn)(c->inst, vr, (size_t)n, buf);
    return ((fmi3_io)fn)(c->inst, vr, (size_t)n, buf, (size_t)n);
}

/* A status: 0 OK, 1 Warning (counted), else stops with err filled. */
static int checked(nm_comp *c, int ci, int status, int what, int group, long long point, nm_error *err) {
    if (status == 0) return 0;
    if (status == 1) {
        if (c->warnings++ == 0) c->warn_what = what, c->warn_group = group, c->warn_t = c->t;
        return 0;
    }
    err->comp = ci, err->what = what, err->group = group, err->status = status, err->point = point, err->t = c->t;
    return 1;
}

static int read_outputs(nm_comp *c, int ci, nm_slot *slots, const int *kinds, long long point, nm_error *err) {
    int g, e;
    if (c->version == 0) {
        if (c->k >= c->n_z) {
            err->comp = ci, err->what = W_NOISE, err->group = -1, err->status = 3, err->point = point, err->t = c->t;
            return 1;
        }
        for (e = 0; e < c->n_out; e++) /* NoiseComponent.outputs: y + sigma * z, y as a float */
            slots[c->out0 + e].d = as_double(slots[c->in0 + e], kinds[c->in0 + e]) +
                                   c->sigma[e] * c->z[c->k * c->n_out + e];
    } else {
        for (g = 0; g < c->n_out_groups; g++) {
            const nm_group *gr = &c->out_groups[g];
            if (checked(c, ci, io(c, gr->fn, gr->vr, gr->n, gr->buf), W_GET, g, point, err)) return 1;
            if (gr->type == T_F64)
                for (e = 0; e < gr->n; e++) slots[c->out0 + gr->pos[e]].d = ((const double *)gr->buf)[e];
            else
                for (e = 0; e < gr->n; e++) slots[c->out0 + gr->pos[e]] = take(gr, e);
        }
    }
    for (e = 0; e < c->n_out; e++) {
        if (kinds[c->out0 + e] == K_FLOAT && !isfinite(slots[c->out0 + e].d)) {
            err->comp = ci, err->what = W_NONFINITE, err->group = -1, err->status = 0, err->point = point;
            err->t = c->t;
            return 1;
        }
    }
    return 0;
}

static void gather(const nm_comp *c, nm_slot *slots) {
    int p;
    for (p = 0; p < c->n_in; p++) slots[c->in0 + p] = slots[c->src[p]];
}

static int set_inputs(nm_comp *c, int ci, nm_slot *slots, const int *kinds, long long point, nm_error *err) {
    int g, e;
    if (c->version == 0) return 0; /* the noise block reads its input slots */
    for (g = 0; g < c->n_in_groups; g++) {
        const nm_group *gr = &c->in_groups[g];
        for (e = 0; e < gr->n; e++) {
            int s = c->in0 + gr->pos[e];
            if (gr->type == T_F64 && kinds[s] == K_FLOAT)
                ((double *)gr->buf)[e] = slots[s].d;
            else
                put(gr, e, slots[s], kinds[s]);
        }
        if (checked(c, ci, io(c, gr->fn, gr->vr, gr->n, gr->buf), W_SET, g, point, err)) return 1;
    }
    return 0;
}

static int do_step(nm_comp *c, int ci, double t, double h, long long point, nm_error *err) {
    int status;
    c->t = t;
    if (c->version == 0) {
        c->k++;
        status = 0;
    } else if (c->version == 2) {
        status = ((fmi2_step)c->do_step)(c->inst, t, h, 1);
    } else {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        status = ((fmi3_step)c->do_step)(c->inst, t, h, true, &event, &terminate, &early, &last);
    }
    if (checked(c, ci, status, W_STEP, -1, point, err)) return 1;
    c->t = t + h;
    return 0;
}

/* Points 0 ... steps from the state System.initialize left (point 0 exchanged): at each point the exchange (not at
 * 0), the recording (slots rec -> rec_out (steps + 1, n_rec); the controller state of component loc_comp, if >= 0,
 * -> loc_out (steps + 1, n_loc)), then the step to the next point and the reads after it. order 0: Gauss-Seidel,
 * 1: Jacobi. Returns 0, or 1 with err filled. */
NM_EXPORT int nm_run(int n_comp, nm_comp *comps, int order, long long steps, double t0, double dt, nm_slot *slots,
                     const int *kinds, int n_rec, const int *rec, nm_slot *rec_out, int loc_comp, double *loc_out,
                     nm_error *err) {
    long long i;
    int ci, r;
    for (i = 0; i <= steps; i++) {
        double t = t0 + (double)i * dt;
        if (i > 0) {
            for (ci = 0; ci < n_comp; ci++) {
                nm_comp *c = &comps[ci];
                if (!active(c, i) || (order == 1 && c->n_in == 0)) continue;
                if (c->n_in > 0) {
                    gather(c, slots);
                    if (set_inputs(c, ci, slots, kinds, i, err)) return 1;
                }
                if (order == 0 && c->feedthrough && read_outputs(c, ci, slots, kinds, i, err)) return 1;
            }
        }
        for (r = 0; r < n_rec; r++) rec_out[i * n_rec + r] = slots[rec[r]];
        if (loc_comp >= 0) {
            nm_comp *c = &comps[loc_comp];
            if (c->n_loc > 0) {
                if (checked(c, loc_comp, io(c, c->loc_fn, c->loc_vr, c->n_loc, c->loc_buf), W_LOCALS, -1, i, err))
                    return 1;
                for (r = 0; r < c->n_loc; r++) loc_out[i * c->n_loc + r] = c->loc_buf[r];
            }
        }
        if (i == steps) break;
        for (ci = 0; ci < n_comp; ci++) {
            nm_comp *c = &comps[ci];
            if (active(c, i) && do_step(c, ci, t, (double)c->period * dt, i, err)) return 1;
        }
        for (ci = 0; ci < n_comp; ci++) {
            nm_comp *c = &comps[ci];
            if (c->read_after && active(c, i + 1) && read_outputs(c, ci, slots, kinds, i + 1, err)) return 1;
        }
    }
    return 0;
}

/* The bare loop of two FMI 2 instances a (the law) and b (the plant), the baseline of `bench cosim`: per step
 * get b's outputs, set them on a, get a's outputs, set them on b, doStep a, doStep b; no master, no recording, only
 * the statuses checked; fns: those six functions in that order. Returns 0, or 1 + the step at which a call did not
 * return OK. */
NM_EXPORT long long nm_bare(void *a, void *b, void *const *fns, const unsigned int *q_out, const unsigned int *q_in,
                            int n_q, const unsigned int *u_out, const unsigned int *u_in, int n_u, long long steps,
                            double dt) {
    fmi2_io get_b = (fmi2_io)fns[0], set_a = (fmi2_io)fns[1], get_a = (fmi2_io)fns[2], set_b = (fmi2_io)fns[3];
    fmi2_step step_a = (fmi2_step)fns[4], step_b = (fmi2_step)fns[5];
    double q[64], u[64];
    long long i;
    if (n_q > 64 || n_u > 64) return 1;
    for (i = 0; i < steps; i++) {
        double t = (double)i * dt;
        if (get_b(b, q_out, (size_t)n_q, q) || set_a(a, q_in, (size_t)n_q, q) || get_a(a, u_out, (size_t)n_u, u) ||
            set_b(b, u_in, (size_t)n_u, u) || step_a(a, t, dt, 1) || step_b(b, t, dt, 1))
            return 1 + i;
    }
    return 0;
}

/* sizeof of the structures, checked against the ctypes declarations when the library is loaded */
NM_EXPORT int nm_layout(int *out) {
    out[0] = (int)sizeof(nm_slot), out[1] = (int)sizeof(nm_group), out[2] = (int)sizeof(nm_comp);
    out[3] = (int)sizeof(nm_error);
    return 4;
}

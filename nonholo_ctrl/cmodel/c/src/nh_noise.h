/* numpy's seeded normal draws in C, bit for bit: SeedSequence -> PCG64 -> Generator.standard_normal.
 *
 * Header-only C99, static functions, nothing from libc but math.h (log1p, exp) and stdint.h.
 *
 * - SeedSequence (numpy.random.SeedSequence, pool_size 4): the entropy as little-endian 32-bit words (a Python
 *   int: its words, at least one; a tuple of ints: their words one after the other), the hash-mix of the pool
 *   (hashmix: v ^= h, h *= MULT_A, v *= h, v ^= v >> 16; mix(x, y) = (L x - R y) ^ >> 16) and generate_state
 *   (the pool cycled through the second hash). With a spawn key the entropy is first padded with zero words to
 *   the pool size and the key's words follow.
 * - PCG64 (O'Neill 2014, the 128-bit LCG with the XSL-RR output): seeded from generate_state(4, uint64) as
 *   numpy does, words (s0, s1, s2, s3): initstate = s0 * 2^64 + s1, initseq = s2 * 2^64 + s3;
 *   state = 0, inc = 2 initseq + 1, step, state += initstate, step. A draw steps first and outputs the new state.
 *   A double is (draw >> 11) * 2^-53.
 * - standard_normal: the 256-layer ziggurat (Marsaglia & Tsang 2000) on one 64-bit draw: 8 bits of layer index,
 *   1 bit of sign, 52 bits of magnitude; the wedge test with one more uniform and exp; the tail of the base strip
 *   by Marsaglia's method with 1 - U (log1p). Tables: the generated nh_zig_tables.h (nonholo_ctrl/cmodel/_ziggurat.py
 *   reads them from the installed numpy's generator, so that the draws are that numpy's bit for bit).
 *
 * 128-bit arithmetic: unsigned __int128 where the compiler has it, 64-bit halves otherwise (or with
 * NH_NOISE_PORTABLE defined).
 */
#ifndef NH_NOISE_H
#define NH_NOISE_H

#include <math.h>
#include <stdint.h>

#if defined(__SIZEOF_INT128__) && !defined(NH_NOISE_PORTABLE)
__extension__ typedef unsigned __int128 nh_u128; /* gcc, clang */
static inline nh_u128 nh_u128_make(uint64_t hi, uint64_t lo) { return ((nh_u128)hi << 64) | lo; }
static inline nh_u128 nh_u128_add(nh_u128 a, nh_u128 b) { return a + b; }
static inline nh_u128 nh_u128_mul(nh_u128 a, nh_u128 b) { return a * b; }
static inline nh_u128 nh_u128_odd(nh_u128 a) { return (a << 1) | 1u; }
static inline uint64_t nh_u128_hi(nh_u128 a) { return (uint64_t)(a >> 64); }
static inline uint64_t nh_u128_lo(nh_u128 a) { return (uint64_t)a; }
#else
typedef struct { uint64_t hi, lo; } nh_u128;
static inline nh_u128 nh_u128_make(uint64_t hi, uint64_t lo) { nh_u128 r; r.hi = hi; r.lo = lo; return r; }
static inline nh_u128 nh_u128_add(nh_u128 a, nh_u128 b) {
    nh_u128 r;
    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (r.lo < a.lo);
    return r;
}
/* the full 128-bit product of two 64-bit words, from 32-bit halves */
static inline nh_u128 nh_u64_mul_full(uint64_t a, uint64_t b) {
    const uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    const uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    return nh_u128_make(p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32), (mid << 32) | (p00 & 0xffffffffu));
}
static inline nh_u128 nh_u128_mul(nh_u128 a, nh_u128 b) {
    nh_u128 r = nh_u64_mul_full(a.lo, b.lo);
    r.hi += a.hi * b.lo + a.lo * b.hi;
    return r;
}
static inline nh_u128 nh_u128_odd(nh_u128 a) { return nh_u128_make((a.hi << 1) | (a.lo >> 63), (a.lo << 1) | 1u); }
static inline uint64_t nh_u128_hi(nh_u128 a) { return a.hi; }
static inline uint64_t nh_u128_lo(nh_u128 a) { return a.lo; }
#endif

/* ---- SeedSequence ---- */

#define NH_SS_POOL 4u

static inline uint32_t nh_ss_hashmix(uint32_t value, uint32_t *hash_const) {
    value ^= *hash_const;
    *hash_const *= UINT32_C(0x931e8875);
    value *= *hash_const;
    return value ^ (value >> 16);
}

static inline uint32_t nh_ss_mix(uint32_t x, uint32_t y) {
    const uint32_t r = UINT32_C(0xca01f9dd) * x - UINT32_C(0x4973f715) * y;
    return r ^ (r >> 16);
}

/* The words of a non-negative integer n < 2^64 as numpy takes them (little-endian 32-bit, at least one); returns
 * how many (1 or 2). */
static inline uint32_t nh_ss_words(uint64_t n, uint32_t words[2]) {
    words[0] = (uint32_t)(n & 0xffffffffu);
    words[1] = (uint32_t)(n >> 32);
    return words[1] ? 2u : 1u;
}

/* The pool of SeedSequence(entropy) whose entropy words are a[0..na) followed by b[0..nb). */
static inline void nh_ss_pool(const uint32_t *a, uint32_t na, const uint32_t *b, uint32_t nb,
                              uint32_t pool[NH_SS_POOL]) {
    uint32_t hash_const = UINT32_C(0x43b0d7e5), i, j;
    const uint32_t n = na + nb;
    for (i = 0; i < NH_SS_POOL; i++)
        pool[i] = nh_ss_hashmix(i < na ? a[i] : (i < n ? b[i - na] : 0u), &hash_const);
    for (i = 0; i < NH_SS_POOL; i++)
        for (j = 0; j < NH_SS_POOL; j++)
            if (i != j) pool[j] = nh_ss_mix(pool[j], nh_ss_hashmix(pool[i], &hash_const));
    for (i = NH_SS_POOL; i < n; i++) {
        const uint32_t word = i < na ? a[i] : b[i - na];
        for (j = 0; j < NH_SS_POOL; j++) pool[j] = nh_ss_mix(pool[j], nh_ss_hashmix(word, &hash_const));
    }
}

/* SeedSequence.generate_state(n, uint32) of a pool. */
static inline void nh_ss_generate(const uint32_t pool[NH_SS_POOL], uint32_t *out, uint32_t n) {
    uint32_t hash_const = UINT32_C(0x8b51f9dd), i;
    for (i = 0; i < n; i++) {
        uint32_t v = pool[i % NH_SS_POOL] ^ hash_const;
        hash_const *= UINT32_C(0x58f38ded);
        v *= hash_const;
        out[i] = v ^ (v >> 16);
    }
}

/* ---- PCG64 ---- */

typedef struct { nh_u128 state, inc; } nh_pcg64;

static inline void nh_pcg64_step(nh_pcg64 *g) {
    g->state = nh_u128_add(nh_u128_mul(g->state, nh_u128_make(UINT64_C(2549297995355413924),
                                                                UINT64_C(4865540595714422341))), g->inc);
}

/* PCG64(SeedSequence) with the given pool. */
static inline void nh_pcg64_seed(nh_pcg64 *g, const uint32_t pool[NH_SS_POOL]) {
    uint32_t s[8];
    uint64_t w[4];
    int i;
    nh_ss_generate(pool, s, 8u);
    for (i = 0; i < 4; i++) w[i] = (uint64_t)s[2 * i] | ((uint64_t)s[2 * i + 1] << 32);
    g->state = nh_u128_make(0u, 0u);
    g->inc = nh_u128_odd(nh_u128_make(w[2], w[3]));
    nh_pcg64_step(g);
    g->state = nh_u128_add(g->state, nh_u128_make(w[0], w[1]));
    nh_pcg64_step(g);
}

static inline uint64_t nh_pcg64_next(nh_pcg64 *g) {
    uint64_t v;
    unsigned rot;
    nh_pcg64_step(g);
    v = nh_u128_hi(g->state) ^ nh_u128_lo(g->state);
    rot = (unsigned)(nh_u128_hi(g->state) >> 58);
    return (v >> rot) | (v << ((64u - rot) & 63u));
}

static inline double nh_pcg64_double(nh_pcg64 *g) {
    return (double)(nh_pcg64_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

/* ---- Generator.standard_normal ---- */

/* the tables of the installed numpy's ziggurat: NH_ZIG_R, NH_ZIG_INV_R, nh_zig_k, nh_zig_w, nh_zig_f, generated at
 * export by nonholo_ctrl.cmodel._ziggurat (read from numpy's Generator, not copied) */
#include "nh_zig_tables.h"

static inline double nh_standard_normal(nh_pcg64 *g) {
    for (;;) {
        const uint64_t r = nh_pcg64_next(g);
        const unsigned idx = (unsigned)(r & 0xffu);
        const uint64_t rabs = (r >> 9) & UINT64_C(0x000fffffffffffff);
        double x = (double)rabs * nh_zig_w[idx];
        if ((r >> 8) & 1u) x = -x;
        if (rabs < nh_zig_k[idx]) return x; /* inside the layer below: most draws */
        if (idx == 0u) { /* the tail x > r */
            for (;;) {
                const double xx = -NH_ZIG_INV_R * log1p(-nh_pcg64_double(g));
                const double yy = -log1p(-nh_pcg64_double(g));
                if (yy + yy > xx * xx) return ((rabs >> 8) & 1u) ? -(NH_ZIG_R + xx) : NH_ZIG_R + xx;
            }
        }
        if ((nh_zig_f[idx - 1u] - nh_zig_f[idx]) * nh_pcg64_double(g) + nh_zig_f[idx] < exp(-0.5 * x * x))
            return x; /* in the wedge under the density */
    }
}

/* ---- the two seedings of the toolbox ---- */

/* n draws of np.random.default_rng((seed, k)).standard_normal(n), the seed given by its words (nh_ss_words, or
 * more for a seed >= 2^64). */
static inline void nh_noise_sample(const uint32_t *seed_words, uint32_t n_seed, uint64_t k, double *z, uint32_t n) {
    uint32_t kw[2], pool[NH_SS_POOL], i;
    nh_pcg64 g;
    nh_ss_pool(seed_words, n_seed, kw, nh_ss_words(k, kw), pool);
    nh_pcg64_seed(&g, pool);
    for (i = 0; i < n; i++) z[i] = nh_standard_normal(&g);
}

/* n draws of Generator(PCG64(SeedSequence(entropy, spawn_key=(i,)))).standard_normal(n), the entropy by its words
 * (nonholo_ctrl.loop.measurement_noise). */
static inline void nh_noise_spawned(const uint32_t *entropy, uint32_t n_entropy, uint64_t i, double *z, uint32_t n) {
    uint32_t run[NH_SS_POOL] = {0u, 0u, 0u, 0u}, iw[2], pool[NH_SS_POOL], j;
    nh_pcg64 g;
    if (n_entropy < NH_SS_POOL) { /* padded to the pool size when a spawn key follows */
        for (j = 0; j < n_entropy; j++) run[j] = entropy[j];
        nh_ss_pool(run, NH_SS_POOL, iw, nh_ss_words(i, iw), pool);
    } else {
        nh_ss_pool(entropy, n_entropy, iw, nh_ss_words(i, iw), pool);
    }
    nh_pcg64_seed(&g, pool);
    for (j = 0; j < n; j++) z[j] = nh_standard_normal(&g);
}

#endif /* NH_NOISE_H */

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
 *   by Marsaglia's method with 1 - U (log1p). Tables: nonholo_ctrl/fmi/_ziggurat.py (mpmath), between the markers.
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

/* BEGIN ziggurat tables (generated by python -m nonholo_ctrl.fmi._ziggurat; do not edit) */
#define NH_ZIG_R 0x1.d3bb48209ad33p+1
#define NH_ZIG_INV_R 0x1.183aa6c20e8c1p-2
static const uint64_t nh_zig_k[256] = {
    UINT64_C(0xef33d8025ef6b), UINT64_C(0x0000000000000), UINT64_C(0xc08be98fbc6ba),
    UINT64_C(0xda354fabd8147), UINT64_C(0xe51f67ec1eeec), UINT64_C(0xeb255e9d3f780),
    UINT64_C(0xeef4b817ecab9), UINT64_C(0xf19470afa44ac), UINT64_C(0xf37ed61ffcb18),
    UINT64_C(0xf4f469561255b), UINT64_C(0xf61a5e41ba396), UINT64_C(0xf707a755396a3),
    UINT64_C(0xf7cb2ec28449b), UINT64_C(0xf86f10c6357d3), UINT64_C(0xf8fa6578325dd),
    UINT64_C(0xf9724c74dd0da), UINT64_C(0xf9da907dbf509), UINT64_C(0xfa360f581fa72),
    UINT64_C(0xfa86fde5b4bf8), UINT64_C(0xfacf160d354dc), UINT64_C(0xfb0fb6718b90f),
    UINT64_C(0xfb49f8d5374c6), UINT64_C(0xfb7ec2366fe77), UINT64_C(0xfbaece9a1e50c),
    UINT64_C(0xfbdab9d040bee), UINT64_C(0xfc03060ff6c57), UINT64_C(0xfc2821037a248),
    UINT64_C(0xfc4a67ae25bd1), UINT64_C(0xfc6a2977aee30), UINT64_C(0xfc87aa92896a4),
    UINT64_C(0xfca325e4bde85), UINT64_C(0xfcbcce9022319), UINT64_C(0xfcd4d12f839c4),
    UINT64_C(0xfceb54d8fec99), UINT64_C(0xfd007bf1dc930), UINT64_C(0xfd1464dd6c4e5),
    UINT64_C(0xfd272a8e2f450), UINT64_C(0xfd38e4ff0c91e), UINT64_C(0xfd49a9990b479),
    UINT64_C(0xfd598b8920f53), UINT64_C(0xfd689c08e99ec), UINT64_C(0xfd76ea9c8e831),
    UINT64_C(0xfd848547b08e8), UINT64_C(0xfd9178bad2c8c), UINT64_C(0xfd9dd07a7add2),
    UINT64_C(0xfda9970105e8c), UINT64_C(0xfdb4d5dc02e20), UINT64_C(0xfdbf95c5bfcd0),
    UINT64_C(0xfdc9debb99a7d), UINT64_C(0xfdd3b8118729d), UINT64_C(0xfddd288342f90),
    UINT64_C(0xfde6364369f63), UINT64_C(0xfdeee708d514e), UINT64_C(0xfdf7401a6b42e),
    UINT64_C(0xfdff46599ed3f), UINT64_C(0xfe06fe4bc24f2), UINT64_C(0xfe0e6c225a258),
    UINT64_C(0xfe1593c28b84b), UINT64_C(0xfe1c78cbc3f99), UINT64_C(0xfe231e9db1ca9),
    UINT64_C(0xfe29885da1b91), UINT64_C(0xfe2fb8fb54186), UINT64_C(0xfe35b33558d4a),
    UINT64_C(0xfe3b799d0002a), UINT64_C(0xfe410e99ead7f), UINT64_C(0xfe46746d47734),
    UINT64_C(0xfe4bad34c095c), UINT64_C(0xfe50baed29524), UINT64_C(0xfe559f74ebc78),
    UINT64_C(0xfe5a5c8e41211), UINT64_C(0xfe5ef3e138689), UINT64_C(0xfe6366fd91078),
    UINT64_C(0xfe67b75c6d577), UINT64_C(0xfe6be661e11aa), UINT64_C(0xfe6ff55e5f4f1),
    UINT64_C(0xfe73e5900a702), UINT64_C(0xfe77b823e9e39), UINT64_C(0xfe7b6e37070a2),
    UINT64_C(0xfe7f08d774243), UINT64_C(0xfe8289053f08c), UINT64_C(0xfe85efb35173a),
    UINT64_C(0xfe893dc840864), UINT64_C(0xfe8c741f0cebb), UINT64_C(0xfe8f9387d4ef6),
    UINT64_C(0xfe929cc879b1d), UINT64_C(0xfe95909d388eb), UINT64_C(0xfe986fb939aa1),
    UINT64_C(0xfe9b3ac714865), UINT64_C(0xfe9df2694b6d5), UINT64_C(0xfea0973abe67b),
    UINT64_C(0xfea329cf166a4), UINT64_C(0xfea5aab32952c), UINT64_C(0xfea81a6d57419),
    UINT64_C(0xfeaa797de1cef), UINT64_C(0xfeacc85f3d91f), UINT64_C(0xfeaf07865e63c),
    UINT64_C(0xfeb13762fec13), UINT64_C(0xfeb3585fe2a4a), UINT64_C(0xfeb56ae3162b4),
    UINT64_C(0xfeb76f4e284fa), UINT64_C(0xfeb965fe62013), UINT64_C(0xfebb4f4cf9d7c),
    UINT64_C(0xfebd2b8f449d0), UINT64_C(0xfebefb16e2e3d), UINT64_C(0xfec0be31ebde8),
    UINT64_C(0xfec2752b15a15), UINT64_C(0xfec42049dafd3), UINT64_C(0xfec5bfd29f196),
    UINT64_C(0xfec75406ceef4), UINT64_C(0xfec8dd2500cb4), UINT64_C(0xfeca5b6911f11),
    UINT64_C(0xfecbcf0c427fe), UINT64_C(0xfecd38454fb15), UINT64_C(0xfece97488c8b3),
    UINT64_C(0xfecfec47f91b7), UINT64_C(0xfed1377358528), UINT64_C(0xfed278f844903),
    UINT64_C(0xfed3b10242f4c), UINT64_C(0xfed4dfbad586e), UINT64_C(0xfed605498c3dd),
    UINT64_C(0xfed721d414fe8), UINT64_C(0xfed8357e4a982), UINT64_C(0xfed9406a42cc8),
    UINT64_C(0xfeda42b85b704), UINT64_C(0xfedb3c8746ab3), UINT64_C(0xfedc2df416652),
    UINT64_C(0xfedd171a46e52), UINT64_C(0xfeddf813c8ad2), UINT64_C(0xfeded0f90997f),
    UINT64_C(0xfedfa1e0fd414), UINT64_C(0xfee06ae124bc5), UINT64_C(0xfee12c0d95a06),
    UINT64_C(0xfee1e579006e0), UINT64_C(0xfee29734b6524), UINT64_C(0xfee34150ae4bb),
    UINT64_C(0xfee3e3db89b3c), UINT64_C(0xfee47ee2982f3), UINT64_C(0xfee51271db086),
    UINT64_C(0xfee59e9407f41), UINT64_C(0xfee623528b42d), UINT64_C(0xfee6a0b5897f1),
    UINT64_C(0xfee716c3e077a), UINT64_C(0xfee7858327b81), UINT64_C(0xfee7ecf7b06b9),
    UINT64_C(0xfee84d2484ab2), UINT64_C(0xfee8a60b66343), UINT64_C(0xfee8f7accc851),
    UINT64_C(0xfee94207e25da), UINT64_C(0xfee9851a829ea), UINT64_C(0xfee9c0e13485b),
    UINT64_C(0xfee9f557273f3), UINT64_C(0xfeea22762ccae), UINT64_C(0xfeea4836b42ab),
    UINT64_C(0xfeea668fc2d71), UINT64_C(0xfeea7d76ed6f9), UINT64_C(0xfeea8ce04fa0a),
    UINT64_C(0xfeea94be8333b), UINT64_C(0xfeea95029640f), UINT64_C(0xfeea8d9c0075d),
    UINT64_C(0xfeea7e7897654), UINT64_C(0xfeea678481d24), UINT64_C(0xfeea48aa29e83),
    UINT64_C(0xfeea21d22e4d9), UINT64_C(0xfee9f2e352024), UINT64_C(0xfee9bbc26af2e),
    UINT64_C(0xfee97c524f2e3), UINT64_C(0xfee93473c0a39), UINT64_C(0xfee8e40557515),
    UINT64_C(0xfee88ae369c79), UINT64_C(0xfee828e7f3dfd), UINT64_C(0xfee7bdea7b887),
    UINT64_C(0xfee749bff37ff), UINT64_C(0xfee6cc3a9bd5e), UINT64_C(0xfee64529e007e),
    UINT64_C(0xfee5b45a32888), UINT64_C(0xfee51994e57b6), UINT64_C(0xfee474a0006cf),
    UINT64_C(0xfee3c53e12c4f), UINT64_C(0xfee30b2e02ad7), UINT64_C(0xfee2462ad8205),
    UINT64_C(0xfee175eb83c5a), UINT64_C(0xfee09a22a1447), UINT64_C(0xfedfb27e349cc),
    UINT64_C(0xfedebea76216c), UINT64_C(0xfeddbe422047e), UINT64_C(0xfedcb0ece39d3),
    UINT64_C(0xfedb964042cf4), UINT64_C(0xfeda6dce938c9), UINT64_C(0xfed937237e98d),
    UINT64_C(0xfed7f1c38a836), UINT64_C(0xfed69d2b9c02b), UINT64_C(0xfed538d06adff),
    UINT64_C(0xfed3c41dea422), UINT64_C(0xfed23e76a2fd7), UINT64_C(0xfed0a732fe643),
    UINT64_C(0xfecefda07fe34), UINT64_C(0xfecd4100eb7b8), UINT64_C(0xfecb708956eb4),
    UINT64_C(0xfec98b61230c1), UINT64_C(0xfec790a0da978), UINT64_C(0xfec57f50f31fe),
    UINT64_C(0xfec356686c961), UINT64_C(0xfec114cb4b335), UINT64_C(0xfebeb948e6fd0),
    UINT64_C(0xfebc429a0b691), UINT64_C(0xfeb9af5ee0cdc), UINT64_C(0xfeb6fe1c98542),
    UINT64_C(0xfeb42d3ad1f9e), UINT64_C(0xfeb13b00b2d4b), UINT64_C(0xfeae2591a02e9),
    UINT64_C(0xfeaaeae992257), UINT64_C(0xfea788d8ee326), UINT64_C(0xfea3fcffd73e5),
    UINT64_C(0xfea044c8dd9f6), UINT64_C(0xfe9c5d62f563b), UINT64_C(0xfe9843ba947a3),
    UINT64_C(0xfe93f471d4728), UINT64_C(0xfe8f6bd76c5d6), UINT64_C(0xfe8aa5dc4e8e6),
    UINT64_C(0xfe859e07ab1ea), UINT64_C(0xfe804f690a940), UINT64_C(0xfe7ab488233bf),
    UINT64_C(0xfe74c751f6aa5), UINT64_C(0xfe6e8102aa201), UINT64_C(0xfe67da0b6abd8),
    UINT64_C(0xfe60c9f38307e), UINT64_C(0xfe5947338f742), UINT64_C(0xfe51470977280),
    UINT64_C(0xfe48bd436f458), UINT64_C(0xfe3f9bffd1e37), UINT64_C(0xfe35d35eeb19b),
    UINT64_C(0xfe2b5122fe4fd), UINT64_C(0xfe20003995557), UINT64_C(0xfe13c82788314),
    UINT64_C(0xfe068c4ee67af), UINT64_C(0xfdf82b02b71aa), UINT64_C(0xfde87c57efeaa),
    UINT64_C(0xfdd7509c63bfd), UINT64_C(0xfdc46e529bf13), UINT64_C(0xfdaf8f82e0282),
    UINT64_C(0xfd985e1b2ba75), UINT64_C(0xfd7e6ef48cf03), UINT64_C(0xfd613adbd650b),
    UINT64_C(0xfd40149e2f012), UINT64_C(0xfd1a1a7b4c7ac), UINT64_C(0xfcee204761f9e),
    UINT64_C(0xfcba8d85e11b1), UINT64_C(0xfc7d26ecd2d22), UINT64_C(0xfc32b2f1e22ed),
    UINT64_C(0xfbd6581c0b83a), UINT64_C(0xfb606c4005433), UINT64_C(0xfac40582a2873),
    UINT64_C(0xf9e971e014597), UINT64_C(0xf89fa48a41dfc), UINT64_C(0xf66c5f7f0302c),
    UINT64_C(0xf1a5a4b331c4a)
};
static const double nh_zig_w[256] = {
    0x1.f493b7815d976p-51, 0x1.b8d0be3fdf712p-55, 0x1.250af3c2c5bcap-54,
    0x1.57cb938443b74p-54, 0x1.801fce82fa71ep-54, 0x1.a230c2e4cd0cbp-54,
    0x1.c004d2f386206p-54, 0x1.dac2f5a74727ep-54, 0x1.f32482d4cd5ccp-54,
    0x1.04d32278ebbb2p-53, 0x1.0f5053b025d47p-53, 0x1.192a69741367cp-53,
    0x1.227a28f7a1af9p-53, 0x1.2b52e3863d884p-53, 0x1.33c3fc05791f9p-53,
    0x1.3bd9ec1a2b133p-53, 0x1.439ef8dff9b58p-53, 0x1.4b1bb363dfeabp-53,
    0x1.52575621ad378p-53, 0x1.59580a707ce9ap-53, 0x1.60231cfd97eeep-53,
    0x1.66bd261a37c40p-53, 0x1.6d2a292000573p-53, 0x1.736dad346f8aap-53,
    0x1.798ad10b32a79p-53, 0x1.7f845ad46f545p-53, 0x1.855cc53430a79p-53,
    0x1.8b1649e7b769bp-53, 0x1.90b2ea94ecf9ap-53, 0x1.96347822c1eecp-53,
    0x1.9b9c98e38c548p-53, 0x1.a0eccdca4a72ep-53, 0x1.a62676d77cd5bp-53,
    0x1.ab4ad6e101632p-53, 0x1.b05b16d136c9ep-53, 0x1.b558487427a2bp-53,
    0x1.ba4368e529f3cp-53, 0x1.bf1d62abf8234p-53, 0x1.c3e70f9594ef3p-53,
    0x1.c8a13a5323b61p-53, 0x1.cd4c9fe72268bp-53, 0x1.d1e9f0e80b748p-53,
    0x1.d679d29e41f10p-53, 0x1.dafce0023b8c3p-53, 0x1.df73aa9f17653p-53,
    0x1.e3debb5d2edfep-53, 0x1.e83e9337a6f00p-53, 0x1.ec93abdf982cep-53,
    0x1.f0de784f06226p-53, 0x1.f51f654d8f688p-53, 0x1.f956d9e87d7aep-53,
    0x1.fd8537dfa2eacp-53, 0x1.00d56e04234ecp-52, 0x1.02e40f5398f9ap-52,
    0x1.04eea9e16a5fcp-52, 0x1.06f565b72a010p-52, 0x1.08f869071f40bp-52,
    0x1.0af7d84bc6113p-52, 0x1.0cf3d664bcc7fp-52, 0x1.0eec84b16086bp-52,
    0x1.10e20329515eep-52, 0x1.12d4707310fbep-52, 0x1.14c3e9f8e9141p-52,
    0x1.16b08bfc4201ep-52, 0x1.189a71a78da34p-52, 0x1.1a81b51ee6d88p-52,
    0x1.1c666f8f82acbp-52, 0x1.1e48b93e0d42ep-52, 0x1.2028a9940a09fp-52,
    0x1.2206572c4c6e9p-52, 0x1.23e1d7de9c31fp-52, 0x1.25bb40ca96bfbp-52,
    0x1.2792a661dd37fp-52, 0x1.29681c719d71bp-52, 0x1.2b3bb62b82edap-52,
    0x1.2d0d862e1b853p-52, 0x1.2edd9e8cba98ep-52, 0x1.30ac10d6e48d7p-52,
    0x1.3278ee1f4b930p-52, 0x1.3444470265ea1p-52, 0x1.360e2baca52d5p-52,
    0x1.37d6abe05586ap-52, 0x1.399dd6fb2b265p-52, 0x1.3b63bbfb83d04p-52,
    0x1.3d28698561de1p-52, 0x1.3eebede725a83p-52, 0x1.40ae571e09e74p-52,
    0x1.426fb2da6745dp-52, 0x1.44300e83c30a4p-52, 0x1.45ef773cac75dp-52,
    0x1.47adf9e66c336p-52, 0x1.496ba32488f2fp-52, 0x1.4b287f602415dp-52,
    0x1.4ce49acb311dcp-52, 0x1.4ea001638a605p-52, 0x1.505abef5e5562p-52,
    0x1.5214df20a8b5ap-52, 0x1.53ce6d56a664fp-52, 0x1.558774e1bb2c8p-52,
    0x1.574000e555f78p-52, 0x1.58f81c60e8514p-52, 0x1.5aafd23241b59p-52,
    0x1.5c672d17d733dp-52, 0x1.5e1e37b2f8cd3p-52, 0x1.5fd4fc89f5e38p-52,
    0x1.618b860a31fc3p-52, 0x1.6341de8a2b0a2p-52, 0x1.64f8104b7260bp-52,
    0x1.66ae257c99672p-52, 0x1.6864283b13137p-52, 0x1.6a1a22950b2b1p-52,
    0x1.6bd01e8b343bbp-52, 0x1.6d8626128d352p-52, 0x1.6f3c43161f854p-52,
    0x1.70f27f78b68ebp-52, 0x1.72a8e516914c6p-52, 0x1.745f7dc70eedcp-52,
    0x1.7616535e5731fp-52, 0x1.77cd6faeff449p-52, 0x1.7984dc8babd93p-52,
    0x1.7b3ca3c8b1409p-52, 0x1.7cf4cf3db22fbp-52, 0x1.7ead68c73dee7p-52,
    0x1.80667a486ea1fp-52, 0x1.82200dac88676p-52, 0x1.83da2ce899f15p-52,
    0x1.8594e1fd1f5bdp-52, 0x1.875036f7a7ec6p-52, 0x1.890c35f47f72ep-52,
    0x1.8ac8e9205c044p-52, 0x1.8c865aba10c9cp-52, 0x1.8e44951446a27p-52,
    0x1.9003a2973b58fp-52, 0x1.91c38dc288347p-52, 0x1.9384612ef0afcp-52,
    0x1.954627903a28ap-52, 0x1.9708ebb70d5eep-52, 0x1.98ccb892e2a31p-52,
    0x1.9a919933f99bfp-52, 0x1.9c5798cd5d92cp-52, 0x1.9e1ec2b6f7411p-52,
    0x1.9fe7226fad24ap-52, 0x1.a1b0c39f93692p-52, 0x1.a37bb21a2c85bp-52,
    0x1.a547f9e0bbb88p-52, 0x1.a715a724aa9a4p-52, 0x1.a8e4c64a0313dp-52,
    0x1.aab563e9ff108p-52, 0x1.ac878cd5af5cep-52, 0x1.ae5b4e18bb336p-52,
    0x1.b030b4fc3a11ap-52, 0x1.b207cf09a985bp-52, 0x1.b3e0aa0e00c00p-52,
    0x1.b5bb541ce3d03p-52, 0x1.b797db93f8927p-52, 0x1.b9764f1e5f73cp-52,
    0x1.bb56bdb85256ep-52, 0x1.bd3936b2ec0a2p-52, 0x1.bf1dc9b81ae83p-52,
    0x1.c10486cec16a0p-52, 0x1.c2ed7e5f07a2dp-52, 0x1.c4d8c136e0d1cp-52,
    0x1.c6c6608ec8705p-52, 0x1.c8b66e0eba617p-52, 0x1.caa8fbd36a2abp-52,
    0x1.cc9e1c73bd690p-52, 0x1.ce95e3068e037p-52, 0x1.d0906328b8f6ep-52,
    0x1.d28db1037ef20p-52, 0x1.d48de1533c647p-52, 0x1.d691096e7f123p-52,
    0x1.d8973f4d7fba5p-52, 0x1.daa0999206e70p-52, 0x1.dcad2f8fc490ep-52,
    0x1.debd195522e37p-52, 0x1.e0d06fb49d21cp-52, 0x1.e2e74c4ea46f6p-52,
    0x1.e501c99c1d188p-52, 0x1.e72002f97fe25p-52, 0x1.e94214b2abf0ap-52,
    0x1.eb681c0f76f08p-52, 0x1.ed9237610a73ap-52, 0x1.efc086101eca9p-52,
    0x1.f1f328ac25321p-52, 0x1.f42a40fb74d6dp-52, 0x1.f665f20c90168p-52,
    0x1.f8a6604899782p-52, 0x1.faebb187122bfp-52, 0x1.fd360d22fe785p-52,
    0x1.ff859c118f60bp-52, 0x1.00ed447d3a075p-51, 0x1.021a8028fc947p-51,
    0x1.034a983a902abp-51, 0x1.047da4e3ef5c7p-51, 0x1.05b3bf6adb37ep-51,
    0x1.06ed023a72668p-51, 0x1.082988f632e17p-51, 0x1.0969708e8a254p-51,
    0x1.0aacd7571c0c4p-51, 0x1.0bf3dd1eed448p-51, 0x1.0d3ea34aa3d30p-51,
    0x1.0e8d4cf116593p-51, 0x1.0fdffefa69fb6p-51, 0x1.1136e04207041p-51,
    0x1.129219bbb5d35p-51, 0x1.13f1d69c4096dp-51, 0x1.1556448602e3bp-51,
    0x1.16bf93b9deef3p-51, 0x1.182df74d21261p-51, 0x1.19a1a564eebacp-51,
    0x1.1b1ad777f2f8ep-51, 0x1.1c99ca971a694p-51, 0x1.1e1ebfbe4ae39p-51,
    0x1.1fa9fc2e2d901p-51, 0x1.213bc9d04cc81p-51, 0x1.22d477a6fd3eep-51,
    0x1.24745a4ac9c24p-51, 0x1.261bcc77658e0p-51, 0x1.27cb2faa8592ep-51,
    0x1.2982ecd770e78p-51, 0x1.2b437532a0a52p-51, 0x1.2d0d43196db97p-51,
    0x1.2ee0db1a978f5p-51, 0x1.30becd256aeeep-51, 0x1.32a7b5e68a4a3p-51,
    0x1.349c405ae12a3p-51, 0x1.369d27a33a840p-51, 0x1.38ab39256410ap-51,
    0x1.3ac7570ae88fap-51, 0x1.3cf27b31704a6p-51, 0x1.3f2dbaa60f475p-51,
    0x1.417a49cb9e5dap-51, 0x1.43d9815545e94p-51, 0x1.464ce44a73a15p-51,
    0x1.48d62759c43bcp-51, 0x1.4b7739d6b5a27p-51, 0x1.4e3250dcd8902p-51,
    0x1.5109f53e9ac41p-51, 0x1.54011523a7e42p-51, 0x1.571b1a94ae41bp-51,
    0x1.5a5c08b718dd9p-51, 0x1.5dc8a243ad0fep-51, 0x1.61669cf861e4cp-51,
    0x1.653ce7b006aeap-51, 0x1.69540be9fe5c3p-51, 0x1.6db6b8d09e232p-51,
    0x1.72728f05f7a34p-51, 0x1.7799556090673p-51, 0x1.7d42df4d6ce8cp-51,
    0x1.839030529f234p-51, 0x1.8ab0fbfaa7c15p-51, 0x1.92ee0946f4497p-51,
    0x1.9cbee014057acp-51, 0x1.a8fdc7894775ap-51, 0x1.b981f3878fdb1p-51,
    0x1.d3bb48209ad33p-51
};
static const double nh_zig_f[256] = {
    0x1.0000000000000p+0, 0x1.f446ac979f083p-1, 0x1.eb7545b6ca912p-1,
    0x1.e3f11e027f074p-1, 0x1.dd36fa704de92p-1, 0x1.d70920657bcefp-1,
    0x1.d144978a119d9p-1, 0x1.cbd33a8a72de9p-1, 0x1.c6a5ecea9787dp-1,
    0x1.c1b1cd9eebae8p-1, 0x1.bceeb4ee1dc80p-1, 0x1.b85653a8ff550p-1,
    0x1.b3e3a8234dd0ep-1, 0x1.af92a3f6ce8a0p-1, 0x1.ab5fef17a2502p-1,
    0x1.a748bd550c9dfp-1, 0x1.a34aafdf5af0dp-1, 0x1.9f63bee651fd6p-1,
    0x1.9b9228d24067fp-1, 0x1.97d4657617abfp-1, 0x1.94291c21b7a45p-1,
    0x1.908f1bd31714dp-1, 0x1.8d0554fe60aa6p-1, 0x1.898ad48badf00p-1,
    0x1.861ebfc37bcaap-1, 0x1.82c050f56cf6dp-1, 0x1.7f6ed4b20e2cap-1,
    0x1.7c29a779c6857p-1, 0x1.78f033ca0b0d4p-1, 0x1.75c1f0770d855p-1,
    0x1.729e5f43f6d11p-1, 0x1.6f850baea7aedp-1, 0x1.6c7589e635a88p-1,
    0x1.696f75e513b29p-1, 0x1.667272a92e322p-1, 0x1.637e298550c17p-1,
    0x1.6092498802664p-1, 0x1.5dae86f4aff69p-1, 0x1.5ad29acc85c88p-1,
    0x1.57fe4264c8d8fp-1, 0x1.55313f08d9e46p-1, 0x1.526b55a656cd5p-1,
    0x1.4fac4e820b667p-1, 0x1.4cf3f4f494ec0p-1, 0x1.4a42172dc5278p-1,
    0x1.479685fdf5012p-1, 0x1.44f114a493679p-1, 0x1.425198a355fe3p-1,
    0x1.3fb7e99585b82p-1, 0x1.3d23e10af31a3p-1, 0x1.3a955a662cd0ep-1,
    0x1.380c32bda00d5p-1, 0x1.358848bf550e9p-1, 0x1.33097c9703a35p-1,
    0x1.308fafd6438efp-1, 0x1.2e1ac55ea3beep-1, 0x1.2baaa14d7954ap-1,
    0x1.293f28e93cd15p-1, 0x1.26d84290504edp-1, 0x1.2475d5a90db84p-1,
    0x1.2217ca92ff7f2p-1, 0x1.1fbe0a9929620p-1, 0x1.1d687fe549969p-1,
    0x1.1b171573fd111p-1, 0x1.18c9b709b3c50p-1, 0x1.16805128639dap-1,
    0x1.143ad105ea99cp-1, 0x1.11f9248311f38p-1, 0x1.0fbb3a2325913p-1,
    0x1.0d810104142a0p-1, 0x1.0b4a68d70d9aep-1, 0x1.091761d995d81p-1,
    0x1.06e7dccf03c36p-1, 0x1.04bbcafa63f2ep-1, 0x1.02931e18b822ap-1,
    0x1.006dc85b8cac4p-1, 0x1.fc9778c7bbda1p-2, 0x1.f859da7a900cap-2,
    0x1.f4229cb2f7af3p-2, 0x1.eff1a717e8f95p-2, 0x1.ebc6e20bd1f54p-2,
    0x1.e7a236a4ec3c5p-2, 0x1.e3838ea5f9b83p-2, 0x1.df6ad47763a06p-2,
    0x1.db57f320b56afp-2, 0x1.d74ad6426de33p-2, 0x1.d3436a1021080p-2,
    0x1.cf419b4ae5b6dp-2, 0x1.cb45573c0a848p-2, 0x1.c74e8bb00d7c7p-2,
    0x1.c35d26f1d2cb8p-2, 0x1.bf7117c616a17p-2, 0x1.bb8a4d6716d91p-2,
    0x1.b7a8b7807131bp-2, 0x1.b3cc462b331cap-2, 0x1.aff4e9ea18552p-2,
    0x1.ac2293a5f5a9ep-2, 0x1.a85534aa4d880p-2, 0x1.a48cbea20c04dp-2,
    0x1.a0c923946843ep-2, 0x1.9d0a55e1e93dfp-2, 0x1.995048418c0c6p-2,
    0x1.959aedbe09f93p-2, 0x1.91ea39b33cb17p-2, 0x1.8e3e1fcb9f115p-2,
    0x1.8a9693fde9188p-2, 0x1.86f38a8ac5ab6p-2, 0x1.8354f7faa0dd9p-2,
    0x1.7fbad11b8d911p-2, 0x1.7c250aff414b0p-2, 0x1.78939af9252ebp-2,
    0x1.7506769c7b1edp-2, 0x1.717d93ba9614cp-2, 0x1.6df8e86124caap-2,
    0x1.6a786ad88de21p-2, 0x1.66fc11a25cbe2p-2, 0x1.6383d377be515p-2,
    0x1.600fa7480d2c8p-2, 0x1.5c9f84376c244p-2, 0x1.5933619d6eebep-2,
    0x1.55cb3703d0100p-2, 0x1.5266fc2533bedp-2, 0x1.4f06a8ebf6d92p-2,
    0x1.4baa357109ca2p-2, 0x1.485199fad6ad4p-2, 0x1.44fccefc324fep-2,
    0x1.41abcd1357a19p-2, 0x1.3e5e8d08ed2dap-2, 0x1.3b1507cf143adp-2,
    0x1.37cf368081377p-2, 0x1.348d125f9d19ep-2, 0x1.314e94d5af62fp-2,
    0x1.2e13b77210766p-2, 0x1.2adc73e963fddp-2, 0x1.27a8c414db11ep-2,
    0x1.2478a1f17de89p-2, 0x1.214c079f7cc9ep-2, 0x1.1e22ef6188116p-2,
    0x1.1afd539c2f050p-2, 0x1.17db2ed5454e8p-2, 0x1.14bc7bb34ee67p-2,
    0x1.11a134fcf2423p-2, 0x1.0e895598709c4p-2, 0x1.0b74d88b242dap-2,
    0x1.0863b8f904336p-2, 0x1.0555f2242e9d9p-2, 0x1.024b7f6c7747ep-2,
    0x1.fe88b89df93c5p-3, 0x1.f88108cb83235p-3, 0x1.f27fe6ce998d2p-3,
    0x1.ec854a4c99c44p-3, 0x1.e6912b2283cddp-3, 0x1.e0a3816457184p-3,
    0x1.dabc455c7900ap-3, 0x1.d4db6f8b2514fp-3, 0x1.cf00f8a5e6fccp-3,
    0x1.c92cd9971df53p-3, 0x1.c35f0b7d89d47p-3, 0x1.bd9787abe18a1p-3,
    0x1.b7d647a8731aap-3, 0x1.b21b452ccd13ap-3, 0x1.ac667a2571807p-3,
    0x1.a6b7e0b19267ep-3, 0x1.a10f7322d7e3dp-3, 0x1.9b6d2bfd2fe5ap-3,
    0x1.95d105f6a7c27p-3, 0x1.903afbf74fa69p-3, 0x1.8aab09192815bp-3,
    0x1.852128a819a38p-3, 0x1.7f9d5621f7175p-3, 0x1.7a1f8d368a323p-3,
    0x1.74a7c9c7ab5a6p-3, 0x1.6f3607e964716p-3, 0x1.69ca43e21f25cp-3,
    0x1.64647a2adf19cp-3, 0x1.5f04a76f883f9p-3, 0x1.59aac88f31d6cp-3,
    0x1.5456da9c86835p-3, 0x1.4f08dade31fc1p-3, 0x1.49c0c6cf5ce2dp-3,
    0x1.447e9c20375d5p-3, 0x1.3f4258b6931aep-3, 0x1.3a0bfaae8d7eep-3,
    0x1.34db805b4ab88p-3, 0x1.2fb0e847c2a65p-3, 0x1.2a8c3137a071ap-3,
    0x1.256d5a2835eb7p-3, 0x1.2054625183c34p-3, 0x1.1b41492757d42p-3,
    0x1.16340e5a82d63p-3, 0x1.112cb1da26eb9p-3, 0x1.0c2b33d5209bap-3,
    0x1.072f94bb8bf85p-3, 0x1.0239d54067d2ap-3, 0x1.fa93ecb6b222cp-4,
    0x1.f0bff29520e1cp-4, 0x1.e6f7bf29aa54bp-4, 0x1.dd3b56176e88fp-4,
    0x1.d38abb9bd91e5p-4, 0x1.c9e5f493b740ap-4, 0x1.c04d0680b1015p-4,
    0x1.b6bff78f2e233p-4, 0x1.ad3ece9caf633p-4, 0x1.a3c9933ea6286p-4,
    0x1.9a604dc9d5b19p-4, 0x1.9103075a4a0abp-4, 0x1.87b1c9dbf2852p-4,
    0x1.7e6ca013eefd6p-4, 0x1.753395aaa1176p-4, 0x1.6c06b73694a4cp-4,
    0x1.62e6124854d18p-4, 0x1.59d1b577466a4p-4, 0x1.50c9b06fa2baep-4,
    0x1.47ce1401b2213p-4, 0x1.3edef23269a86p-4, 0x1.35fc5e4d93e70p-4,
    0x1.2d266cf9b3111p-4, 0x1.245d344dd0d91p-4, 0x1.1ba0cbe97897dp-4,
    0x1.12f14d0f2179dp-4, 0x1.0a4ed2c159625p-4, 0x1.01b979e30e497p-4,
    0x1.f262c2b6c6e35p-5, 0x1.e16d547b25181p-5, 0x1.d092efeadf162p-5,
    0x1.bfd3e0f282a2cp-5, 0x1.af30790385f70p-5, 0x1.9ea90f9295563p-5,
    0x1.8e3e02a68b5abp-5, 0x1.7defb77af271ep-5, 0x1.6dbe9b398d064p-5,
    0x1.5dab23cf2add4p-5, 0x1.4db5d0e11275dp-5, 0x1.3ddf2ce98eecbp-5,
    0x1.2e27ce83df497p-5, 0x1.1e9059f1f6abcp-5, 0x1.0f1982e968011p-5,
    0x1.ff881d718a5c4p-6, 0x1.e121adb828c75p-6, 0x1.c301983cd091ap-6,
    0x1.a529f4e22ebf8p-6, 0x1.879d1b600c10ap-6, 0x1.6a5daf40bbf82p-6,
    0x1.4d6eaf2fbb064p-6, 0x1.30d388dab5e13p-6, 0x1.1490334603012p-6,
    0x1.f152a4f72dd49p-7, 0x1.ba48d274f8facp-7, 0x1.841040d8da478p-7,
    0x1.4eb96421acfe0p-7, 0x1.1a59229952f8ep-7, 0x1.ce160f8ec6830p-8,
    0x1.69ea8d90cb857p-8, 0x1.08a1f03b0b1fdp-8, 0x1.55f9f43c1b067p-9,
    0x1.4a605b6b9f70fp-10
};
/* END ziggurat tables */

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

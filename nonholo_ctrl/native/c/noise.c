/* numpy's measurement noise in C for the native kernels and the C master: sample i's standard normals of
 * Generator(PCG64(SeedSequence(entropy, spawn_key=(i,)))).standard_normal(count) (nonholo_ctrl.loop.measurement_noise),
 * drawn by nh_noise.h with the ziggurat tables of the installed numpy (nh_zig_tables.h, generated at build). */
#include <stdint.h>

#include "nh_noise.h"

#define NH_EXPORT __attribute__((visibility("default")))

/* Samples i0 <= i < i1, count draws each, into out ((i1 - i0) * count doubles, sample by sample). */
NH_EXPORT void nh_noise_draw(const uint32_t *entropy, uint32_t n_entropy, long long i0, long long i1,
                             long long count, double *out) {
    long long i;
    for (i = i0; i < i1; i++) nh_noise_spawned(entropy, n_entropy, (uint64_t)i, out + (i - i0) * count, (uint32_t)count);
}

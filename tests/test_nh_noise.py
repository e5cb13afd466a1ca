"""cmodel/c/src/nh_noise.h against numpy: SeedSequence, PCG64 and Generator.standard_normal, through ctypes.

The library is compiled twice: with unsigned __int128 and with the 64-bit-halves fallback (NH_NOISE_PORTABLE),
with the ziggurat tables that nonholo_ctrl/cmodel/_ziggurat.py reads from the installed numpy (nh_zig_tables.h).
SeedSequence, PCG64 and the normal draws (tails included) are bit-identical: no draw of 10^6 and more differs.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import math
import shutil
import subprocess

import mpmath
import numpy as np
import pytest

from nonholo_ctrl.cmodel import _ziggurat
from nonholo_ctrl.fmi.exporter import C_ROOT
from nonholo_ctrl.native.noise import entropy_words

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")

_SOURCE = r"""
#include "nh_noise.h"
void t_pool(const uint32_t *a, uint32_t na, const uint32_t *b, uint32_t nb, uint32_t *pool) {
    nh_ss_pool(a, na, b, nb, pool);
}
void t_state(const uint32_t *pool, uint32_t *out, uint32_t n) { nh_ss_generate(pool, out, n); }
void t_raw(const uint32_t *pool, uint64_t *out, uint32_t n) {
    nh_pcg64 g;
    uint32_t i;
    nh_pcg64_seed(&g, pool);
    for (i = 0; i < n; i++) out[i] = nh_pcg64_next(&g);
}
void t_doubles(const uint32_t *pool, double *out, uint32_t n) {
    nh_pcg64 g;
    uint32_t i;
    nh_pcg64_seed(&g, pool);
    for (i = 0; i < n; i++) out[i] = nh_pcg64_double(&g);
}
void t_sample(const uint32_t *w, uint32_t nw, uint64_t k, double *z, uint32_t n) { nh_noise_sample(w, nw, k, z, n); }
void t_spawned(const uint32_t *w, uint32_t nw, uint64_t i, double *z, uint32_t n) {
    nh_noise_spawned(w, nw, i, z, n);
}
"""
_U32 = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
_U64 = np.ctypeslib.ndpointer(np.uint64, flags="C_CONTIGUOUS")
_F64 = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
_N = ctypes.c_uint32
TABLES = _ziggurat.probe()  # probed afresh, not from the cache


@pytest.fixture(scope="module", params=["int128", "portable"])
def lib(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"nh_noise_{request.param}")
    (folder / "t.c").write_text(_SOURCE)
    (folder / _ziggurat.HEADER_NAME).write_text(_ziggurat.c_tables(TABLES))
    flags = ["-DNH_NOISE_PORTABLE"] if request.param == "portable" else []
    subprocess.run(["gcc", "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
                    "-pedantic", *flags, "-I", str(folder), "-I", str(C_ROOT / "src"), "-o", str(folder / "t.so"),
                    str(folder / "t.c"), "-lm"], check=True)
    c = ctypes.CDLL(str(folder / "t.so"))
    c.t_pool.argtypes = [_U32, _N, _U32, _N, _U32]
    c.t_state.argtypes = [_U32, _U32, _N]
    c.t_raw.argtypes = [_U32, _U64, _N]
    c.t_doubles.argtypes = [_U32, _F64, _N]
    c.t_sample.argtypes = c.t_spawned.argtypes = [_U32, _N, ctypes.c_uint64, _F64, _N]
    return c


#: a non-negative int as numpy's SeedSequence takes it: little-endian 32-bit words, at least one
words = entropy_words


def pool(lib, entropy: np.ndarray, tail: np.ndarray) -> np.ndarray:
    """The C pool of the entropy words followed by the tail's."""
    out = np.zeros(4, np.uint32)
    lib.t_pool(entropy, len(entropy), tail, len(tail), out)
    return out


ENTROPIES = [0, 1, 2**32 - 1, 2**32, 12345678901234567890, 2**127 + 99, 2**200 + 3,
             *(int(x) for x in np.random.default_rng(7).integers(0, 2**63, 4))]


@pytest.mark.parametrize("entropy", ENTROPIES)
def test_seed_sequence_state_and_pcg64_stream_are_bit_identical(lib, entropy):
    p = pool(lib, words(entropy), np.zeros(0, np.uint32))
    state = np.zeros(16, np.uint32)
    lib.t_state(p, state, 16)
    seq = np.random.SeedSequence(entropy)
    np.testing.assert_array_equal(p, seq.pool)
    np.testing.assert_array_equal(state, seq.generate_state(16))
    raw = np.zeros(5000, np.uint64)
    lib.t_raw(p, raw, 5000)
    np.testing.assert_array_equal(raw, np.random.PCG64(seq).random_raw(5000))
    doubles = np.zeros(2000)
    lib.t_doubles(p, doubles, 2000)
    np.testing.assert_array_equal(doubles.view(np.uint64), np.random.Generator(np.random.PCG64(seq)).random(2000)
                                  .view(np.uint64))


def test_spawn_key_pool_pads_the_entropy_to_the_pool_size(lib):
    for entropy in (0, 5, 2**64 + 1, 2**127 + 3, 2**160 + 11):
        for i in (0, 1, 2**32 + 7):
            ent, key = words(entropy), words(i)
            run = np.concatenate([ent, np.zeros(max(0, 4 - len(ent)), np.uint32)])
            np.testing.assert_array_equal(pool(lib, run, key),
                                          np.random.SeedSequence(entropy, spawn_key=(i,)).pool)


def _compare(z: np.ndarray, ref: np.ndarray, counts: dict) -> None:
    same = z.view(np.uint64) == ref.view(np.uint64)
    tail = np.abs(ref) > TABLES.r
    counts["draws"] += z.size
    counts["differ"] += int(np.count_nonzero(~same))
    counts["tail"] += int(np.count_nonzero(tail))
    np.testing.assert_array_equal(z.view(np.uint64), ref.view(np.uint64))


def test_normals_of_default_rng_seed_and_sample_index(lib):
    """>= 10^6 draws of np.random.default_rng((seed, k)).standard_normal(n), as measurement_noise draws them."""
    rng = np.random.default_rng(11)
    counts = dict(draws=0, differ=0, tail=0)
    seeds = [0, 1, 2, 2**32, 2**64 + 5, 2**100 + 1, *(int(s) for s in rng.integers(0, 2**63, 120))]
    indices = [0, 1, 2, 3, 999, 2**32 + 1, *(int(k) for k in rng.integers(0, 2**40, 34))]
    for seed in seeds:
        sw = words(seed)
        for k in indices:
            z = np.zeros(200)
            lib.t_sample(sw, len(sw), k, z, z.size)
            _compare(z, np.random.default_rng((seed, k)).standard_normal(z.size), counts)
    assert counts["draws"] >= 10**6 and counts["tail"] > 200 and counts["differ"] == 0, counts
    print(f"default_rng((seed, k)): {counts}")


def test_normals_of_spawned_128_bit_entropy(lib):
    """The native kernels' draws: Generator(PCG64(SeedSequence(entropy, spawn_key=(i,)))), 128-bit entropy."""
    rng = np.random.default_rng(12)
    counts = dict(draws=0, differ=0, tail=0)
    for _ in range(100):
        entropy = int(rng.integers(0, 2**63)) << 65 | int(rng.integers(0, 2**63))
        ent = words(entropy)
        for i in [0, 1, *(int(k) for k in rng.integers(0, 2**20, 8))]:
            z = np.zeros(1000)
            lib.t_spawned(ent, len(ent), i, z, z.size)
            seq = np.random.SeedSequence(entropy, spawn_key=(i,))
            _compare(z, np.random.Generator(np.random.PCG64(seq)).standard_normal(z.size), counts)
    for entropy in (0, 3):  # entropy shorter than the pool
        for i in (0, 5):
            z = np.zeros(1000)
            lib.t_spawned(words(entropy), 1, i, z, z.size)
            seq = np.random.SeedSequence(entropy, spawn_key=(i,))
            _compare(z, np.random.Generator(np.random.PCG64(seq)).standard_normal(z.size), counts)
    assert counts["draws"] >= 10**6 and counts["tail"] > 200 and counts["differ"] == 0, counts
    print(f"spawned: {counts}")


def test_no_numpy_table_is_committed_and_the_header_includes_the_generated_one():
    text = (C_ROOT / "src" / "nh_noise.h").read_text()
    assert f'#include "{_ziggurat.HEADER_NAME}"' in text
    assert "#define NH_ZIG_R" not in text and "nh_zig_w[256] =" not in text and "0x1.d3bb48209ad33p+1" not in text
    header = _ziggurat.c_tables(TABLES)
    assert TABLES.r.hex() in header and header.count("UINT64_C(") == 256 and f"numpy {np.__version__}" in header


def test_forced_pcg64_states_give_the_chosen_raw_draws():
    """The probe's state inversion, against numpy's own stream."""
    probe = _ziggurat._Probe()
    rng = np.random.default_rng(5)
    for first, second in rng.integers(0, 2**64, (200, 2), dtype=np.uint64):
        after = probe.force(int(first), int(second))
        np.testing.assert_array_equal(probe.bits.random_raw(2), [first, second])
        assert after != probe.bits.state["state"]["state"]
    probe.force(1, 2, earlier=lambda r: r & 0xFF == 7)
    assert probe.bits.random_raw() & 0xFF == 7 and list(probe.bits.random_raw(2)) == [1, 2]


def test_probed_tables_are_cached_per_numpy_version(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    z = _ziggurat.tables()
    cache = tmp_path / "nonholo-ctrl" / f"ziggurat-numpy-{np.__version__}.json"
    assert cache.is_file() and z == TABLES
    cache.write_text(cache.read_text().replace(TABLES.r.hex(), (TABLES.r * 2).hex()))
    assert _ziggurat.tables().r == 2 * TABLES.r  # read from the cache, not probed again
    cache.write_text("{")
    assert _ziggurat.tables() == TABLES  # a broken cache is probed again and rewritten
    assert _ziggurat.tables() == TABLES and json.loads(cache.read_text())["r"] == TABLES.r.hex()


def test_tables_are_a_ziggurat_of_equal_areas():
    z = TABLES
    scale = 2.0 ** 52
    x = np.array(z.w) * scale
    f = np.array(z.f)
    with mpmath.workdps(30):
        tail = float(mpmath.sqrt(mpmath.pi / 2) * mpmath.erfc(mpmath.mpf(z.r) / mpmath.sqrt(2)))
    v = z.r * f[255] + tail
    areas = x[1:] * (f[:-1] - f[1:])  # layers 1..255 (layer 1 up to f = 1)
    np.testing.assert_allclose(areas, v, rtol=1e-12)
    assert x[0] * f[255] == pytest.approx(v, rel=1e-14)
    assert z.k[1] == 0 and all(0 < k < 2**52 for k in (z.k[0], *z.k[2:]))
    np.testing.assert_allclose(np.array(z.k[2:]) / scale, x[1:-1] / x[2:], rtol=1e-14)
    assert z.inv_r == pytest.approx(1 / z.r, rel=1e-16)


def test_wedge_check_rejects_an_f_that_numpy_does_not_use():
    """The probe's check of the computed f: numpy's wedge decisions with forced uniforms catch an f[i] a few ulps
    off (here f[100] 16 ulps up, which moves the least rabs rejected with the uniform 0)."""
    f = list(TABLES.f)
    for _ in range(16):
        f[100] = math.nextafter(f[100], 1.0)
    with pytest.raises(RuntimeError, match="layer 100"):
        _ziggurat._check_wedges(_ziggurat._Probe(), dataclasses.replace(TABLES, f=tuple(f)))


def test_f_is_read_from_numpy_not_from_the_guess():
    """_read_f from a guess 3 ulps off in three layers (and from the layer widths' exp) gives the probed f."""
    guess = [1.0, *(math.exp(-0.5 * (x * 2.0**52) ** 2) for x in TABLES.w[1:255]), math.exp(-0.5 * TABLES.r ** 2)]
    for i in (5, 50, 200):
        for _ in range(3):
            guess[i] = math.nextafter(guess[i], 0.0)
    assert guess != list(TABLES.f)
    assert _ziggurat._read_f(_ziggurat._Probe(), list(TABLES.w), list(TABLES.k), guess) == list(TABLES.f)
    with pytest.raises(RuntimeError, match="layer 5:"):
        _ziggurat._read_f(_ziggurat._Probe(), list(TABLES.w), list(TABLES.k), guess, spread=2)

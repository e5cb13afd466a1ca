"""The ziggurat tables of the installed numpy's ``Generator.standard_normal``, read from numpy itself.

``nh_noise.h`` (numpy's SeedSequence, PCG64 and standard_normal in C) must draw what the installed numpy draws, bit
for bit. The tables of numpy's 256-layer ziggurat (Marsaglia & Tsang 2000; Doornik 2005) cannot be recomputed to
the bit: the recipe of Doornik's initialisation in doubles misses 46 of numpy's 254 layer widths (by up to 89 ulps)
and 75 of its thresholds k (the exact layer edges at 60 digits miss 200 widths), which changed 17.6 % of the normal
draws. numpy's tables are not public API and are not copied here; this module reads them from the generator's
behaviour at export time, by setting the PCG64 state so that the next raw draws are chosen words and watching
what ``standard_normal`` returns:

- PCG64 steps s <- s M + inc (mod 2^128) and outputs XSL-RR of the new state, rotr64(hi ^ lo, hi >> 58); for two
  chosen consecutive outputs, each state's hi is free (lo = hi ^ rotl64(out, hi >> 58)), inc = s_2 - s_1 M (odd)
  and the state to set is (s_1 - inc) M^-1 (``_Probe.force``).
- A normal's first draw: layer i = bits 0-7, sign = bit 8, rabs = bits 9-60; x = rabs w[i] is returned at once
  when rabs < k[i]. So rabs = 1 returns ``w[i]``, and ``k[i]`` is the least rabs for which the generator steps
  more than once (bisection, 52 calls per layer).
- ``r``: a tail draw (layer 0, rabs >= k[0]) with the first uniform 0 returns r + 0. ``1 / r``: the correctly
  rounded 1 / r and its neighbours, kept if r + (1/r) L reproduces the tail draws for uniforms with
  L = -log1p(-U) in [29.3, 31.3] (where that sum shows every bit of the product); exactly one must remain.
- ``f[i]`` (the wedge test (f[i-1] - f[i]) U + f[i] < exp(-x^2 / 2), both sides evaluated here in doubles as in
  C): from the guess exp(-x_i^2 / 2), x_i = 2^52 w[i] (f[255] from r, f[0] = 1), the doubles within 8 ulps of it
  are kept while they predict numpy's decision at a draw and a uniform on which the lowest and the highest of them
  disagree, layer by layer (``_read_f``; it raises unless exactly one remains, not at either end). With numpy
  2.4.6 the guess is numpy's f in 254 layers, one ulp low in layer 38. Last, the wedge decisions with the uniform
  forced to 0 and to 1 - 2^-53 are checked on either side of the least rabs these f reject, in every layer
  (``_check_wedges``).

Probing takes 0.3 to 1.2 s, so :func:`tables` caches the tables per numpy version in
``$XDG_CACHE_HOME/nonholo-ctrl/`` (``~/.cache`` without it). :func:`c_tables` prints them as the generated header
``nh_zig_tables.h`` that ``nh_noise.h`` includes; the diagram FMU writes it into its sources at export.
``python -m nonholo_ctrl.cmodel._ziggurat`` prints that header.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

__all__ = ["HEADER_NAME", "Ziggurat", "c_tables", "probe", "tables"]

#: the name under which :func:`c_tables` is included by ``nh_noise.h``
HEADER_NAME = "nh_zig_tables.h"
_LAYERS = 256
_SCALE = 2.0 ** 52
_MASK64 = (1 << 64) - 1
_MASK128 = (1 << 128) - 1
_MULT = (2549297995355413924 << 64) + 4865540595714422341  # PCG64's multiplier (nh_noise.h, numpy)
_MULT_INV = pow(_MULT, -1, 1 << 128)
_TOP = (1 << 64) - 1  # a raw draw whose double is 1 - 2^-53


@dataclass(frozen=True)
class Ziggurat:
    """The ziggurat's constants and tables, as doubles and 64-bit integers.

    Parameters
    ----------
    r : float
        The base strip's right edge x_255.
    inv_r : float
        1 / r as numpy rounds it.
    k : tuple of int
        The acceptance thresholds of the 52-bit integers, one per layer.
    w : tuple of float
        The layer widths divided by 2^52.
    f : tuple of float
        f at the layer edges.
    """

    r: float
    inv_r: float
    k: tuple[int, ...]
    w: tuple[float, ...]
    f: tuple[float, ...]


def _rotl(v: int, rot: int) -> int:
    return ((v << rot) | (v >> (64 - rot))) & _MASK64 if rot else v


def _output(state: int) -> int:
    """PCG64's XSL-RR output of a state."""
    hi, lo = state >> 64, state & _MASK64
    rot = hi >> 58
    v = hi ^ lo
    return ((v >> rot) | (v << (64 - rot))) & _MASK64 if rot else v


def _with_output(out: int, hi: int) -> int:
    """The state with this hi word whose output is ``out``."""
    return (hi << 64) | (hi ^ _rotl(out, hi >> 58))


class _Probe:
    """numpy's standard_normal on a PCG64 whose next raw draws are chosen."""

    def __init__(self) -> None:
        self.bits = np.random.PCG64()
        self.gen = np.random.Generator(self.bits)
        self.hi = 0x5A17_C0DE_0000_0001  # the hi words of the forced states: any, varied per search

    def _set(self, state: int, inc: int) -> None:
        self.bits.state = {"bit_generator": "PCG64", "state": {"state": state, "inc": inc}, "has_uint32": 0,
                           "uinteger": 0}

    def force(self, first: int, second: int, earlier: Callable[[int], bool] | None = None) -> int:
        """Set the generator so that its next raw draws are ``first`` and ``second`` (with ``earlier``, a test of a
        raw draw, one more draw before them that passes it); returns the state after ``first``."""
        while True:
            self.hi = (self.hi * 6364136223846793005 + 1442695040888963407) & _MASK64
            s1 = _with_output(first, self.hi)
            s2 = _with_output(second, self.hi ^ 0x9E37_79B9_7F4A_7C15)
            inc = (s2 - s1 * _MULT) & _MASK128
            if not inc & 1:  # inc must be odd: flip bit 0 of s2's hi and lo (its output is unchanged)
                s2 ^= (1 << 64) | 1
                inc = (s2 - s1 * _MULT) & _MASK128
            s0 = ((s1 - inc) * _MULT_INV) & _MASK128
            if earlier is None:
                self._set(s0, inc)
                return s1
            if earlier(_output(s0)):
                self._set(((s0 - inc) * _MULT_INV) & _MASK128, inc)
                return s1

    def normal(self, first: int, second: int = 0) -> tuple[float, bool]:
        """The normal drawn from these two raw draws, and whether it took only the first."""
        after = self.force(first, second)
        x = float(self.gen.standard_normal())
        return x, self.bits.state["state"]["state"] == after

    def tail(self, k0: int, u1: int, u2: int) -> float:
        """The magnitude of a tail draw (layer 0, rabs >= k0) whose two uniforms come from the raw draws ``u1``,
        ``u2``."""
        self.force(u1, u2, earlier=lambda r: r & 0xFF == 0 and (r >> 9) & 0xF_FFFF_FFFF_FFFF >= k0)
        return abs(float(self.gen.standard_normal()))


def _draw(i: int, rabs: int) -> int:
    return i | rabs << 9


def _threshold(p: _Probe, i: int) -> int:
    """The least rabs whose draw in layer i is not accepted at once (numpy's k[i])."""
    low, high = 0, 1 << 52  # accepted at low (or low = 0), not at high
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (mid, high) if p.normal(_draw(i, mid))[1] else (low, mid)
    return high if p.normal(_draw(i, low))[1] else low


def _double(raw: int) -> float:
    return (raw >> 11) * (1.0 / 9007199254740992.0)


def _inverse_r(p: _Probe, k0: int, r: float) -> float:
    guess = float(1 / Fraction(r))
    candidates = {guess, *(math.nextafter(guess, d) for d in (0.0, 1.0))}
    candidates |= {math.nextafter(c, d) for c in list(candidates) for d in (0.0, 1.0)}
    for n in range(24):
        u1 = int((1.0 - math.exp(-(29.3 + 2.0 * n / 24))) * 2**53) << 11
        got = p.tail(k0, u1, _TOP)
        big = -math.log1p(-_double(u1))
        candidates = {c for c in candidates if r + c * big == got}
    if len(candidates) != 1:
        raise RuntimeError(f"numpy's 1/r not identified: {sorted(candidates)}")
    return candidates.pop()


def _wedge(above: float, here: float, x: float, u: float) -> bool:
    """The wedge test (as numpy and nh_noise.h do it) with f[i-1] = above, f[i] = here."""
    return (above - here) * u + here < math.exp(-0.5 * x * x)


def _accepts(z: Ziggurat, i: int, rabs: int, u: float) -> bool:
    """The wedge test of layer i for a draw rabs and the uniform u."""
    return _wedge(z.f[i - 1], z.f[i], rabs * z.w[i], u)


def _least_rejected(above: float, here: float, x: float) -> int:
    """The least 53-bit uniform (as an integer) that the wedge test with these f rejects at x (2^53 if none)."""
    low, high = -1, 1 << 53  # accepted at low (or -1), rejected at high (or 2^53)
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (mid, high) if _wedge(above, here, x, mid * 2.0 ** -53) else (low, mid)
    return high


def _read_f(p: _Probe, w: list[float], k: list[int], guess: list[float], spread: int = 8) -> list[float]:
    """numpy's f[1..255] from its wedge decisions: for each layer the doubles within ``spread`` ulps of the guess,
    kept while they predict numpy's decision at a draw and a uniform on which the lowest and the highest of them
    disagree (the draw from mid-layer towards x_i until they do)."""
    f = [guess[0]]
    for i in range(1, _LAYERS):
        below, above = [guess[i]], [guess[i]]
        for _ in range(spread):
            below.append(math.nextafter(below[-1], 0.0))
            above.append(math.nextafter(above[-1], 1.0))
        candidates = sorted({*below, *above})
        ends = (candidates[0], candidates[-1])
        while len(candidates) > 1:
            low, high = candidates[0], candidates[-1]
            for j in range(1, 40):  # from mid-layer towards x_i, where the sum keeps f[i]'s binade
                rabs = (1 << 52) - (((1 << 52) - k[i]) >> j)
                x = rabs * w[i]
                m = _least_rejected(f[i - 1], high, x)  # the highest rejects here; the lowest accepts if it differs
                if m != _least_rejected(f[i - 1], low, x):
                    break
            else:
                raise RuntimeError(f"layer {i}: the candidates for numpy's f cannot be told apart")
            taken = p.normal(_draw(i, rabs), m << 11)[0] == x
            candidates = [c for c in candidates if _wedge(f[i - 1], c, x, m * 2.0 ** -53) == taken]
        if not candidates or candidates[0] in ends:  # at an end, numpy's f may lie beyond it
            raise RuntimeError(f"layer {i}: numpy's f is not within {spread - 1} ulps of {guess[i]!r}")
        f.append(candidates[0])
    return f


def _check_wedges(p: _Probe, z: Ziggurat) -> None:
    """Raise unless numpy's wedge decisions with the uniform forced to 0 and to 1 - 2^-53 flip where these f
    predict, in every layer: the least rabs in [k[i], 2^52) that is rejected (2^52 when none is)."""
    for i in range(1, _LAYERS):
        for raw in (0, _TOP):
            u = _double(raw)
            low, high = z.k[i], 1 << 52
            if not _accepts(z, i, low, u):
                high = low
            while high - low > 1:  # the prediction: accepted at low, rejected at high
                mid = (low + high) // 2
                low, high = (mid, high) if _accepts(z, i, mid, u) else (low, mid)
            for rabs in (r for r in {high - 1, high} if z.k[i] <= r < 1 << 52):
                x, _ = p.normal(_draw(i, rabs), raw)  # accepted: rabs w[i]; rejected: a later draw
                if (x == rabs * z.w[i]) != _accepts(z, i, rabs, u):
                    raise RuntimeError(f"layer {i}: numpy's wedge test differs from f at rabs {rabs}, u {u}")


def probe() -> Ziggurat:
    """Read the tables from the installed numpy's ``Generator.standard_normal`` (see the module docstring).

    Returns
    -------
    Ziggurat
        numpy's constants and tables.
    """
    p = _Probe()
    w = [p.normal(_draw(i, 1))[0] for i in range(_LAYERS)]
    k = [_threshold(p, i) for i in range(_LAYERS)]
    r = p.tail(k[0], 0, _TOP)
    inv_r = _inverse_r(p, k[0], r)
    guess = [1.0, *(math.exp(-0.5 * (x * _SCALE) ** 2) for x in w[1:_LAYERS - 1]), math.exp(-0.5 * r * r)]
    z = Ziggurat(r, inv_r, tuple(k), tuple(w), tuple(_read_f(p, w, k, guess)))
    _check_wedges(p, z)
    return z


def _cache() -> Path:
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "nonholo-ctrl" / f"ziggurat-numpy-{np.__version__}.json"


def tables() -> Ziggurat:
    """numpy's ziggurat tables, probed once per numpy version and cached (see the module docstring).

    Returns
    -------
    Ziggurat
        The installed numpy's constants and tables.
    """
    path = _cache()
    try:
        data = json.loads(path.read_text())
        return Ziggurat(float.fromhex(data["r"]), float.fromhex(data["inv_r"]), tuple(data["k"]),
                        tuple(map(float.fromhex, data["w"])), tuple(map(float.fromhex, data["f"])))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    z = probe()
    data = {key: [v.hex() if isinstance(v, float) else v for v in value] if isinstance(value, tuple)
            else value.hex() for key, value in asdict(z).items()}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temp = path.with_suffix(f".{os.getpid()}.tmp")
        temp.write_text(json.dumps(data))
        temp.replace(path)
    except OSError:
        pass  # a read-only cache: probe again next time
    return z


def _rows(values: list[str], per_row: int) -> str:
    return ",\n".join("    " + ", ".join(values[i:i + per_row]) for i in range(0, len(values), per_row))


def c_tables(z: Ziggurat | None = None) -> str:
    """The generated header ``nh_zig_tables.h``: the constants and the three tables.

    Parameters
    ----------
    z : Ziggurat, optional
        The tables (default :func:`tables`, the installed numpy's).

    Returns
    -------
    str
        C source, ending with a newline.
    """
    z = z or tables()
    return "\n".join([
        f"/* {HEADER_NAME}: the ziggurat tables of numpy {np.__version__}'s Generator.standard_normal, read from"
        " numpy at export", " * by nonholo_ctrl.cmodel._ziggurat (probed, not copied); included by nh_noise.h */",
        f"#define NH_ZIG_R {z.r.hex()}",
        f"#define NH_ZIG_INV_R {z.inv_r.hex()}",
        "static const uint64_t nh_zig_k[256] = {", _rows([f"UINT64_C({k:#015x})" for k in z.k], 3), "};",
        "static const double nh_zig_w[256] = {", _rows([w.hex() for w in z.w], 3), "};",
        "static const double nh_zig_f[256] = {", _rows([f.hex() for f in z.f], 3), "};", ""])


if __name__ == "__main__":
    sys.stdout.write(c_tables())

"""The measurement noise of the native kernels and the C master, drawn in C (``c/noise.c`` on the FMU C tree's
``nh_noise.h``) bit for bit as :func:`nonholo_ctrl.loop.measurement_noise` draws it in numpy.

Sample i's draws are ``Generator(PCG64(SeedSequence(entropy, spawn_key=(i,)))).standard_normal``: numpy's
SeedSequence, PCG64 and ziggurat, with the ziggurat tables read from the installed numpy
(:func:`nonholo_ctrl.cmodel._ziggurat.c_tables`, generated into the build), so a noisy run is the same run on both
backends. The library is cached like the kernels (:func:`nonholo_ctrl.native.build.cache_dir`, ``noise/``), keyed by
its sources, the generated tables, the compiler and the flags.
"""

from __future__ import annotations

import ctypes

import numpy as np

from nonholo_ctrl.cmodel import _ziggurat
from nonholo_ctrl.cmodel.compiler import C_ROOT
from nonholo_ctrl.native import build

__all__ = ["draws", "entropy_words", "library"]

_SOURCE = build.HOST_ROOT / "noise.c"
_HEADER = C_ROOT / "src" / "nh_noise.h"


def entropy_words(entropy: int) -> np.ndarray:
    """A non-negative int as numpy's SeedSequence takes it: little-endian 32-bit words, at least one.

    Parameters
    ----------
    entropy : int
        The run's entropy (:func:`nonholo_ctrl.loop.noise_entropy`), >= 0.

    Returns
    -------
    numpy.ndarray
        The words (uint32).

    Raises
    ------
    ValueError
        For a negative entropy.
    """
    if entropy < 0:
        raise ValueError(f"entropy must be >= 0, got {entropy}")
    words = [entropy & 0xFFFFFFFF]
    while entropy >> 32 * len(words):
        words.append((entropy >> 32 * len(words)) & 0xFFFFFFFF)
    return np.array(words, dtype=np.uint32)


def library() -> ctypes.CDLL:
    """The loaded noise library: from the cache, else built once (under a file lock).

    Returns
    -------
    ctypes.CDLL
        The library (``nh_noise_draw``).

    Raises
    ------
    NoCompilerError
        Without a C compiler.
    RuntimeError
        If gcc fails (its messages).
    """
    lib = build.source_library("noise", _SOURCE, "the noise library", {_ziggurat.HEADER_NAME: _ziggurat.c_tables()},
                               (_HEADER,))
    lib.nh_noise_draw.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_longlong, ctypes.c_longlong,
                                  ctypes.c_longlong, ctypes.c_void_p]
    lib.nh_noise_draw.restype = None
    return lib


def draws(entropy: int, i0: int, i1: int, shape: tuple[int, ...]) -> np.ndarray:
    """The standard normal draws of samples ``i0 <= i < i1``, each as ``measurement_noise(entropy, i, shape)``.

    Parameters
    ----------
    entropy : int
        The run's entropy (:func:`nonholo_ctrl.loop.noise_entropy`).
    i0, i1 : int
        The samples, 0 <= i0 <= i1.
    shape : tuple of int
        The shape of one sample's draws.

    Returns
    -------
    numpy.ndarray
        Shape ``(i1 - i0, *shape)``.

    Raises
    ------
    ValueError
        For samples out of order or one sample's draws beyond 2^32.
    """
    count = int(np.prod(shape, dtype=np.int64))
    if not 0 <= i0 <= i1 or count >= 2**32:
        raise ValueError(f"samples {i0}..{i1} of {count} draws each cannot be drawn")
    out = np.empty((i1 - i0, *shape))
    words = entropy_words(entropy)
    if out.size:
        library().nh_noise_draw(words.ctypes.data, len(words), i0, i1, count, out.ctypes.data)
    return out

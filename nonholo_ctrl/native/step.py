"""One measured sample of a law in C, the plant outside the process: the MAVLink bridge's law call.

:meth:`nonholo_ctrl.loop.ClosedLoop.step_measured` runs a law's numpy kernel on one state (a few hundred
microseconds, mostly numpy's per-call overhead); :class:`LawStep` runs the same sample in the law's FMU model C
(``c/step.c`` with the law's unit of ``c/unit.c``, built and cached as the closed-loop kernels are, see
:mod:`nonholo_ctrl.native.build`), called through ctypes in a few microseconds. Gains, the goal and every other
value are passed at run time as the variable vector, so one library serves every value of the law's tunable
parameters. Its outputs equal numpy's to round-off (libm against numpy's transcendental functions).
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Sequence

import numpy as np

from nonholo_ctrl import registry
from nonholo_ctrl.cmodel import _models
from nonholo_ctrl.native import resolve, wants_native
from nonholo_ctrl.native.kernel import _start_vector, _vr, registered_name, units_library
from nonholo_ctrl.protocol import Controller

__all__ = ["LawStep", "select_step"]

logger = logging.getLogger(__name__)

_P = ctypes.c_void_p
_DOUBLES = ctypes.POINTER(ctypes.c_double)


class LawStep:
    """A law's C model stepped one measured sample at a time (``nh_step`` of ``c/step.c``).

    Parameters
    ----------
    lib : ctypes.CDLL
        The step library of the law's model.
    v0 : numpy.ndarray
        Every variable's value by value reference (gains, goal, constants).
    n_meas, n_cmd, n_xc : int
        Measurements, commands, controller states.
    name : str
        The model's name (for messages).
    """

    def __init__(self, lib: ctypes.CDLL, v0: np.ndarray, n_meas: int, n_cmd: int, n_xc: int, name: str):
        self.lib, self.name = lib, name
        self.n_meas, self.n_cmd, self.n_xc = n_meas, n_cmd, n_xc
        self._v0 = np.ascontiguousarray(v0, dtype=float)
        self._inst = ctypes.create_string_buffer(lib.nh_step_size())
        self._y = (ctypes.c_double * max(n_meas, 1))()
        self._u = (ctypes.c_double * max(n_cmd, 1))()
        self._step = lib.nh_step
        self.reset(np.zeros(n_xc))

    @classmethod
    def of(cls, controller: Controller) -> LawStep | None:
        """The step of ``controller`` (built or taken from the cache), None when the law has no C model.

        Parameters
        ----------
        controller : Controller
            A registered law.

        Returns
        -------
        LawStep or None
            The step, set to the zero controller state (call :meth:`reset`).

        Raises
        ------
        NoCompilerError
            Without a C compiler.
        RuntimeError
            If the build fails.
        """
        name = registered_name(controller, registry.LAWS)
        if name is None or registry.LAWS[name].c_model is None:
            return None
        law = _models.model_of(controller)
        sizes = {"N_MEAS": len(controller.measurement_names), "N_CMD": len(controller.command_names),
                 "N_XC": len(controller.state_names), "LAW_NV": len(law.variables)}
        tables = {"LAW_INPUT_VR": _vr(law, controller.measurement_names),
                  "LAW_OUTPUT_VR": _vr(law, controller.command_names), "LAW_XC_VR": _vr(law, controller.state_names)}
        lib = units_library({"law": law}, sizes, tables, "step.c", _declare)
        return cls(lib, _start_vector(law), sizes["N_MEAS"], sizes["N_CMD"], sizes["N_XC"], law.name)

    def reset(self, xc0: Sequence[float] | np.ndarray) -> None:
        """A fresh instance with the controller state ``xc0``.

        Parameters
        ----------
        xc0 : array_like, shape (n_xc,)
            The controller state (``ClosedLoop.xc`` after ``reset``).
        """
        xc = np.ascontiguousarray(np.reshape(np.asarray(xc0, dtype=float), self.n_xc))
        if self.lib.nh_step_init(self._inst, self._v0.ctypes.data, xc.ctypes.data):
            raise ValueError(f"the C model of the law {self.name!r} refuses its parameters")

    def step(self, t: float, h: float, y: Sequence[float]) -> tuple[float, ...]:
        """The sample at ``t`` on the measurement ``y``; the controller state then advances over [t, t + h).

        Parameters
        ----------
        t : float
            The sample's time, s.
        h : float
            The sampling period, s.
        y : sequence of float
            The measurement (n_meas values).

        Returns
        -------
        tuple of float
            The commands (n_cmd values).
        """
        buf = self._y
        for k, value in enumerate(y):
            buf[k] = value
        code = self._step(self._inst, t, h, buf, self._u)
        if code:
            what = "outputs" if code == 1 else "state update"
            raise RuntimeError(f"the C model of the law {self.name!r} failed in its {what} at t = {t!r}")
        return tuple(self._u[:self.n_cmd])

    @property
    def state(self) -> np.ndarray:
        """The controller state, shape (n_xc,)."""
        xc = np.empty(self.n_xc)
        self.lib.nh_step_state(self._inst, xc.ctypes.data)
        return xc


def _declare(lib: ctypes.CDLL) -> None:
    lib.nh_step_size.restype = ctypes.c_size_t
    lib.nh_step_init.restype = ctypes.c_int
    lib.nh_step_init.argtypes = [_P, _P, _P]
    lib.nh_step.restype = ctypes.c_int
    lib.nh_step.argtypes = [_P, ctypes.c_double, ctypes.c_double, _DOUBLES, _DOUBLES]
    lib.nh_step_state.restype = None
    lib.nh_step_state.argtypes = [_P, _P]


def select_step(backend: str, controller: Controller, log: logging.Logger = logger) -> LawStep | None:
    """The C step a bridge with ``backend`` takes, or None for the numpy law.

    Parameters
    ----------
    backend : {"auto", "c", "numpy"}
        "numpy": None. "c": the step, or a one-line error saying why not. "auto": the step where a compiler and
        the law's C model exist, else None with one logged line.
    controller : Controller
        The law.
    log : logging.Logger, optional
        Where "auto"'s line goes.

    Returns
    -------
    LawStep or None
        The step, or None for numpy.

    Raises
    ------
    ValueError
        For an unknown backend, or "c" with a law without a C model.
    NoCompilerError
        For "c" without a C compiler.
    """
    if not wants_native(backend):
        return None
    name = registered_name(controller, registry.LAWS)
    why = None if name is not None and registry.LAWS[name].c_model is not None else \
        f"no C model for the law {type(controller).__name__}"
    return resolve(backend, why, lambda: LawStep.of(controller), "law", "the numpy law", log)

"""A native closed-loop kernel of one (law, plant) pair: the FMU models' C driven by ``c/host.c`` through ctypes.

The FMU descriptions of :mod:`nonholo_ctrl.cmodel._models` (built from the instances' own descriptions, their
specs' ``c_model``) give the variables and C of each side. Structural parameters and generated C go into the
compiled ``config.h``; every other value (gains, the goal, constants) is passed at run time as the variable
vector, so one library serves every value of the tunable parameters. Measurement noise is drawn in C by
:mod:`nonholo_ctrl.native.noise` (the per-sample generator of :func:`nonholo_ctrl.loop.measurement_noise`, bit for
bit, in chunks) and applied in C as ``y + sigma * z``, the numpy path's operation: a noisy run is the same run on
both backends.
"""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nonholo_ctrl import registry
from nonholo_ctrl.cmodel import _models
from nonholo_ctrl.native import build, noise
from nonholo_ctrl.protocol import Controller, Plant

#: the most bytes of noise drawn ahead of one call into C (samples are run in chunks of this size)
NOISE_CHUNK_BYTES = 32 * 2**20

_D = _B = ctypes.c_void_p  # double arrays and instance memory, passed as addresses
_LL = ctypes.c_longlong


class KernelError(RuntimeError):
    """A model of the kernel returned Error (naming the side, the member and the sample)."""


def registered_name(obj: object, specs: Mapping[str, Any]) -> str | None:
    """The registry name of a law or plant instance (its exact class).

    Parameters
    ----------
    obj : object
        The instance.
    specs : Mapping
        :data:`nonholo_ctrl.registry.LAWS` or :data:`~nonholo_ctrl.registry.PLANTS`.

    Returns
    -------
    str or None
        The name; None for an unregistered class.
    """
    return next((name for name, spec in specs.items() if type(obj) is spec.cls), None)


def has_c_models(plant: object, controller: object) -> bool:
    """Whether both instances are of registered classes with a C model (the registry's word, without building the
    FMU descriptions :func:`models_of` returns).

    Parameters
    ----------
    plant, controller : object
        The plant and the law instances.

    Returns
    -------
    bool
        True when :func:`models_of` gives the pair.
    """
    law_name, plant_name = registered_name(controller, registry.LAWS), registered_name(plant, registry.PLANTS)
    if law_name is None or plant_name is None:
        return False
    return registry.LAWS[law_name].c_model is not None and registry.PLANTS[plant_name].c_model is not None


def models_of(plant: object, controller: object) -> tuple[_models.FmuModel, _models.FmuModel] | None:
    """The FMU descriptions (law, plant) of the instances.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller
        The law.

    Returns
    -------
    tuple of FmuModel or None
        None when either has no C model.
    """
    if not has_c_models(plant, controller):
        return None
    return _models.model_of(controller), _models.model_of(plant)


def _compiled_config(model: _models.FmuModel) -> str:
    """The model's config.h with every start value zeroed (values are run-time inputs, not part of the build)."""
    plain = dataclasses.replace(model, variables=[dataclasses.replace(v, start=0.0) for v in model.variables])
    return _models.config_h(plain, "{native-kernel}", 1.0)


def _structure(model: _models.FmuModel) -> tuple:
    """Everything of a model's compiled sources (what :func:`_compiled_config` writes and the C it includes)."""
    return (model.name, model.sources, tuple(model.defines), tuple(sorted(model.generated.items())),
            tuple((v.name, v.kind, v.type, v.minimum, v.maximum) for v in model.variables))


#: the libraries loaded by this process, by the structure of their sources (skips re-hashing the texts)
_LIBRARIES: dict[tuple, ctypes.CDLL] = {}


def _table(name: str, values: list[int]) -> str:
    body = ", ".join(f"{v}u" for v in values) or "0u"
    return f"static const unsigned int {name}[{max(len(values), 1)}] = {{{body}}};"


def units_library(sides: dict[str, _models.FmuModel], sizes: dict[str, int], tables: dict[str, list[int]],
                  host: str, declare: Callable[[ctypes.CDLL], None]) -> ctypes.CDLL:
    """The library of these model units with ``host`` and a ``kernel.h`` of ``sizes`` and value-reference
    ``tables``: loaded once per process (by the structure of the sources), built once per machine.

    Parameters
    ----------
    sides : dict
        "law" (and "plant") -> the model's FMU description.
    sizes : dict of str to int
        The ``#define`` sizes of ``kernel.h``.
    tables : dict of str to list of int
        The value-reference tables of ``kernel.h``.
    host : str
        The entry points' source under ``c/`` (:data:`~nonholo_ctrl.native.build.ENTRY_SOURCES`).
    declare : callable
        Sets the entry points' ctypes signatures on a newly loaded library.

    Returns
    -------
    ctypes.CDLL
        The library.
    """
    kernel_h = "\n".join(["/* kernel.h: written by nonholo_ctrl.native (sizes, value references) */",
                          *(f"#define {k} {v}" for k, v in sizes.items()),
                          *(_table(k, v) for k, v in tables.items()), ""])
    key = (host, *(_structure(m) for m in sides.values()), kernel_h)
    lib = _LIBRARIES.get(key)
    if lib is None:
        units = {side: {"config.h": _compiled_config(m), **m.generated} for side, m in sides.items()}
        lib = build.library(units, {side: m.sources[0] for side, m in sides.items()}, kernel_h, host)
        declare(lib)
        _LIBRARIES[key] = lib
    return lib


def _vr(model: _models.FmuModel, names) -> list[int]:
    index = {v.name: vr for vr, v in enumerate(model.variables)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f"the C model {model.name!r} has no variable(s) {missing}")
    return [index[n] for n in names]


def _start_vector(model: _models.FmuModel) -> np.ndarray:
    """The start of every variable by value reference (the C layer stores Integer and Boolean ones as doubles)."""
    return np.array([0.0 if v.start is None else float(v.start) for v in model.variables])


@dataclass
class Kernel:
    """The loaded library of one (law, plant) pair with the run-time variable vectors of the given instances.

    Parameters
    ----------
    lib : ctypes.CDLL
        The kernel library.
    law_v0, plant_v0 : numpy.ndarray
        Every variable's value by value reference (gains, goal, constants).
    n_state, n_meas, n_cmd, n_xc : int
        Plant states, measurements, commands, controller states.
    law_name, plant_name : str
        The models' names (for messages).
    """

    lib: ctypes.CDLL
    law_v0: np.ndarray
    plant_v0: np.ndarray
    n_state: int
    n_meas: int
    n_cmd: int
    n_xc: int
    law_name: str
    plant_name: str

    @classmethod
    def of(cls, plant: Plant, controller: Controller) -> Kernel | None:
        """The kernel of ``controller`` driving ``plant`` (built or taken from the cache), None if either has no C
        model; :class:`~nonholo_ctrl.cmodel.compiler.NoCompilerError` without a compiler."""
        pair = models_of(plant, controller)
        if pair is None:
            return None
        law, model = pair
        tables = {
            "PLANT_STATE_VR": _vr(model, plant.state_names), "PLANT_OUTPUT_VR": _vr(model, plant.output_names),
            "PLANT_INPUT_VR": _vr(model, plant.input_names), "LAW_INPUT_VR": _vr(law, controller.measurement_names),
            "LAW_OUTPUT_VR": _vr(law, controller.command_names), "LAW_XC_VR": _vr(law, controller.state_names)}
        sizes = {"N_STATE": len(plant.state_names), "N_MEAS": len(plant.output_names),
                 "N_CMD": len(plant.input_names), "N_XC": len(controller.state_names),
                 "LAW_NV": len(law.variables), "PLANT_NV": len(model.variables)}
        lib = units_library({"law": law, "plant": model}, sizes, tables, "host.c", _declare)
        return cls(lib, _start_vector(law), _start_vector(model), sizes["N_STATE"], sizes["N_MEAS"],
                   sizes["N_CMD"], sizes["N_XC"], law.name, model.name)

    def _instances(self, q0: np.ndarray, xc0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The law's and the plant's instance memory of the batch ``q0`` (B, n) from controller states ``xc0``."""
        q0 = np.ascontiguousarray(q0, dtype=float)
        xc0 = np.ascontiguousarray(xc0, dtype=float)
        batch = q0.shape[0]
        law_buf = np.zeros(batch * self.lib.nh_law_size(), dtype=np.uint8)
        plant_buf = np.zeros(batch * self.lib.nh_plant_size(), dtype=np.uint8)
        code = self.lib.nh_init(batch, _p(self.law_v0), _p(self.plant_v0), _p(q0), _p(xc0),
                                law_buf.ctypes.data, plant_buf.ctypes.data)
        if code:
            side = ("law", self.law_name) if code == 1 else ("plant", self.plant_name)
            raise ValueError(f"the C model of the {side[0]} {side[1]!r} refuses its parameters")
        return law_buf, plant_buf

    def bare(self, q0: np.ndarray, xc0: np.ndarray, n_steps: int, dt: float, last: float,
             t0: float = 0.0) -> np.ndarray:
        """The final states of the batch ``q0`` after the bare loop of the same model units (``c/bare.c``).

        The floor of any host around this law and plant, which ``nonholo-ctrl bench kernels`` compares
        :meth:`run` to: measurement, law outputs, law step, command, plant step, with no noise, no recording and
        no status checks.

        Parameters
        ----------
        q0 : numpy.ndarray
            Starts (B, n).
        xc0 : numpy.ndarray
            Controller states (B, n_c).
        n_steps : int
            Steps.
        dt : float
            Step, s.
        last : float
            Length of the last step, s.
        t0 : float, default 0.0
            Start time, s.

        Returns
        -------
        numpy.ndarray
            The states after the last step (B, n).
        """
        batch = q0.shape[0]
        law_buf, plant_buf = self._instances(q0, xc0)
        self.lib.nh_bare(batch, n_steps, t0, dt, last, law_buf.ctypes.data, plant_buf.ctypes.data)
        final = np.empty((batch, self.n_state))
        self.lib.nh_states(batch, plant_buf.ctypes.data, _p(final))
        return final

    def run(self, q0: np.ndarray, xc0: np.ndarray, n_steps: int, dt: float, last: float, record_every: int,
            n_rec: int, sigma: np.ndarray | None = None, entropy: int = 0,
            t0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Run the batch ``q0`` (B, n) from controller states ``xc0`` (B, n_c) over n_steps steps.

        Returns the recorded (states, inputs, measurements, controller states), each (n_rec, B, width), sampled
        as :func:`~nonholo_ctrl.simulate.simulate` records them.
        """
        batch = q0.shape[0]
        law_buf, plant_buf = self._instances(q0, xc0)
        out = [np.empty((n_rec, batch, w)) for w in (self.n_state, self.n_cmd, self.n_meas, self.n_xc)]
        failed = ctypes.c_longlong(-1)
        if sigma is None:
            chunks = [(0, n_steps + 1)]
        else:
            per = max(1, NOISE_CHUNK_BYTES // (8 * batch * max(self.n_meas, 1)))
            chunks = [(i, min(i + per, n_steps + 1)) for i in range(0, n_steps + 1, per)]
            sigma = np.ascontiguousarray(sigma, dtype=float)
        for i0, i1 in chunks:
            z = None if sigma is None else noise.draws(entropy, i0, i1, (batch, self.n_meas))
            code = self.lib.nh_run(batch, i0, i1, n_steps, t0, dt, last, record_every, n_rec,
                                   None if sigma is None else _p(sigma), None if z is None else _p(z),
                                   law_buf.ctypes.data, plant_buf.ctypes.data, *(_p(a) for a in out),
                                   ctypes.byref(failed))
            if code:
                member, what = -code // 4 - 1, ("law outputs", "law step", "plant step")[-code % 4 - 1]
                raise KernelError(f"the native kernel failed in the {what} of batch member {member} at sample "
                                  f"{failed.value} ({self.law_name} + {self.plant_name})")
        return out[0], out[1], out[2], out[3]


def _p(a: np.ndarray) -> int:
    return a.ctypes.data


def _declare(lib: ctypes.CDLL) -> None:
    lib.nh_law_size.restype = lib.nh_plant_size.restype = ctypes.c_size_t
    lib.nh_init.restype = ctypes.c_int
    lib.nh_init.argtypes = [_LL, _D, _D, _D, _D, _B, _B]
    lib.nh_bare.restype = None
    lib.nh_bare.argtypes = [_LL, _LL, ctypes.c_double, ctypes.c_double, ctypes.c_double, _B, _B]
    lib.nh_states.restype = None
    lib.nh_states.argtypes = [_LL, _B, _D]
    lib.nh_run.restype = _LL
    lib.nh_run.argtypes = [_LL, _LL, _LL, _LL, ctypes.c_double, ctypes.c_double, ctypes.c_double, _LL, _LL, _D, _D,
                           _B, _B, _D, _D, _D, _D, ctypes.POINTER(_LL)]

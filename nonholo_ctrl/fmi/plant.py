"""A cart plant FMU (Co-Simulation) as a :class:`~nonholo_ctrl.protocol.Plant`: the physics of the simulated rover
(``nonholo-ctrl sim-rover --plant-fmu FILE``) or of anything else that steps a Plant.

The FMU must take the inputs ``v``, ``omega`` and output ``x``, ``y``, ``theta`` (the registry's names, as every
plant FMU exported by :func:`nonholo_ctrl.fmi.export` does), with start parameters ``x_start``, ``y_start``,
``theta_start``, and step at the caller's period (its ``defaultExperiment stepSize``). The FMU holds the plant
state: :meth:`FmuPlant.step` advances it by one doStep of its instance, driven through the
:class:`~nonholo_ctrl.protocol.Component` calls (``set_inputs``, ``do_step``, ``outputs``); when the state it is
given is not the one the FMU holds (the first step, or a reset of the rover's pose) the instance is started again
from that state. The plant is :class:`~nonholo_ctrl.protocol.Closable`: close it (or use it as a context manager)
to free the instance and the unzipped FMU; the simulated rover closes the plant it was given when it stops.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.cosim.components import Fmu, FmuComponent
from nonholo_ctrl.description import names
from nonholo_ctrl.signals import CART_COMMAND, CART_STATE

STATE = names(CART_STATE)
COMMAND = names(CART_COMMAND)


class FmuPlant:
    """The cart of a Co-Simulation FMU file, with the state (x, y, theta) and the input (v, omega).

    Parameters
    ----------
    path : str or Path
        The .fmu file: inputs ``v``, ``omega``, outputs ``x``, ``y``, ``theta``, start parameters ``x_start``,
        ``y_start``, ``theta_start`` and a ``defaultExperiment stepSize``.

    Raises
    ------
    ValueError
        If the file does not exist or is not such a cart plant FMU (naming what is missing).
    """

    n_states = 3
    n_inputs = 2
    state_names = STATE
    input_names = COMMAND
    output_names = STATE

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise ValueError(f"plant FMU {str(path)!r} does not exist")
        self._file = Fmu(self.path)
        f = self._file
        missing = [n for n in COMMAND if n not in f.inputs] + [n for n in STATE if n not in f.outputs]
        missing += [f"{n}_start" for n in STATE if f"{n}_start" not in f.starts]
        if missing or f.dt is None:
            self._file.close()
            raise ValueError(f"{self.path.name} is not a cart plant FMU (Co-Simulation with inputs v, omega, outputs "
                             f"x, y, theta, x_start, y_start, theta_start and a step size): missing "
                             f"{missing or ['defaultExperiment stepSize']}")
        self.dt = f.dt
        # None until the first step() starts the instance (step() checks `is None` first)
        self._instance: FmuComponent = None  # type: ignore[assignment]
        self._held: np.ndarray = None  # type: ignore[assignment]

    def _start(self, t: float, q: np.ndarray) -> None:
        self._free()
        if self._file.unzip_dir is None:
            raise RuntimeError(f"{self.path.name}: the plant FMU has been closed")
        self._instance = self._file.instantiate("rover_plant", COMMAND, STATE)
        self._instance.initialize(t, {f"{n}_start": float(v) for n, v in zip(STATE, q, strict=True)})
        self._held = self._instance.outputs()

    def output(self, q: np.ndarray) -> np.ndarray:
        """Measured configuration (x, y, theta)."""
        return q[..., :3]

    def validate_state(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """q as a finite array of shape (3,)."""
        q = as_finite_array(q, name, last_dim=3)
        if q.shape != (3,):
            raise ValueError(f"{name} must be one configuration (x, y, theta), got shape {q.shape}")
        return q

    def f(self, t: float, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Not available: a Co-Simulation FMU exposes no derivatives (use its step)."""
        raise TypeError(f"{self.path.name} is a Co-Simulation FMU: it has no f, only step")

    def step(self, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """One doStep of ``dt`` (which must be the FMU's step size) with (v, omega) = u held; returns the new state."""
        q = self.validate_state(q)
        if abs(dt - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"{self.path.name} steps by {self.dt:g} s, not {dt:g} s: use --rate {1.0 / self.dt:g}")
        if self._instance is None or not np.array_equal(q, self._held):
            self._start(t, q)
        self._instance.set_inputs(np.asarray(u, dtype=float).reshape(2))
        self._instance.do_step(t, dt)
        self._held = self._instance.outputs()
        return self._held.copy()

    def _free(self) -> None:
        if self._instance is not None:
            try:
                self._instance.close()
            finally:
                self._instance = None  # type: ignore[assignment]  # closed: step() starts a new one

    def close(self) -> None:
        """Free the FMU instance and remove the unzipped FMU."""
        try:
            self._free()
        finally:
            self._file.close()

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

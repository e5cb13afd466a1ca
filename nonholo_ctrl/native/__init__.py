"""Native closed loops: :func:`~nonholo_ctrl.simulate.simulate` with ``backend="c"`` runs the C of the FMUs.

For a (law, plant) pair whose both sides have an FMU model (:mod:`nonholo_ctrl.cmodel._models`), the law's and the
plant's C are compiled into one shared library with a closed-loop entry point (:mod:`.build`, :mod:`.kernel`),
cached in ``$XDG_CACHE_HOME/nonholo-ctrl/kernels`` (default ``~/.cache/nonholo-ctrl``; delete the folder to clear
it). :func:`select` decides which backend a run takes.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TypeVar

from nonholo_ctrl.cmodel.compiler import NoCompilerError, find_compiler
from nonholo_ctrl.native.build import cache_dir
from nonholo_ctrl.native.kernel import Kernel, KernelError, has_c_models
from nonholo_ctrl.protocol import Controller, Plant

__all__ = ["BACKENDS", "Kernel", "KernelError", "NoCompilerError", "cache_dir", "resolve", "select", "wants_native"]

logger = logging.getLogger(__name__)

BACKENDS = ("auto", "c", "numpy")
T = TypeVar("T")


def wants_native(backend: str, backends: tuple[str, ...] = BACKENDS, off: str = "numpy") -> bool:
    """Whether ``backend`` asks for native code at all ("auto" or "c"), after checking it is one of ``backends``.

    Parameters
    ----------
    backend : str
        The backend asked for.
    backends : tuple of str, default BACKENDS
        The values the caller takes.
    off : str, default "numpy"
        The value that means no native code.

    Returns
    -------
    bool
        False for ``off``, True otherwise.

    Raises
    ------
    ValueError
        For a backend not in ``backends``.
    """
    if backend not in backends:
        raise ValueError(f"backend must be one of {backends}, got {backend!r}")
    return backend != off


def resolve(backend: str, why: str | None, build: Callable[[], T], what: str, fallback: str,
            log: logging.Logger = logger) -> T | None:
    """The rule of every C backend: "c" gets the native object or a one-line error, "auto" the native object where
    it can be had, else None with one logged line.

    Parameters
    ----------
    backend : {"auto", "c"}
        The backend asked for.
    why : str or None
        Why this run cannot go native (None: it can).
    build : callable
        Builds or loads the native object (after a C compiler was found); OSError / RuntimeError when it cannot.
    what : str
        What runs ("loop", "system"), for the refusal.
    fallback : str
        What "auto" runs instead ("numpy", "the Python master"), for the logged line.
    log : logging.Logger, optional
        Where the line goes (default this package's logger).

    Returns
    -------
    object or None
        ``build()``, or None for the fallback.

    Raises
    ------
    ValueError
        For "c" with a ``why``.
    NoCompilerError
        For "c" without a C compiler.
    OSError, RuntimeError
        For "c" when ``build`` fails.
    """
    if why is not None and backend == "c":
        raise ValueError(f"backend='c' cannot run this {what}: {why}")
    if why is None:
        try:
            find_compiler()
        except NoCompilerError as exc:
            if backend == "c":
                raise NoCompilerError(f"backend='c' needs a C compiler: {exc}") from None
            why = str(exc)
    if why is None:
        try:
            return build()
        except (OSError, RuntimeError) as exc:  # an unwritable cache, a failed build: "c" says so, "auto" falls back
            if backend == "c":
                raise
            why = f"the native code could not be built or loaded: {str(exc).splitlines()[0]}"
    log.info("backend='auto' runs %s: %s", fallback, why)
    return None


def _unsupported(plant, controller, method: str, feedback: str) -> str | None:
    """Why the pair cannot run natively, or None."""
    if method != "exact":
        return f"method={method!r} (the C models step with their own exact/RK4 step only: method='exact')"
    if feedback != "sampled":
        return f"feedback={feedback!r} (the native loop is sampled)"
    if not has_c_models(plant, controller):  # the FMU descriptions are built once, by Kernel.of
        return f"no C model for {type(controller).__name__} driving {type(plant).__name__}"
    return None


def select(backend: str, plant: Plant, controller: Controller, method: str = "exact",
           feedback: str = "sampled") -> Kernel | None:
    """The native kernel a run with ``backend`` takes, or None for numpy.

    Parameters
    ----------
    backend : {"auto", "c", "numpy"}
        "numpy": None. "c": the kernel, or a one-line error saying why not. "auto": the kernel where a compiler
        and a C model of both sides exist, else None with one logged line.
    plant : Plant
        The plant.
    controller : Controller
        The law.
    method : str, default "exact"
        The integration method of the run (only "exact" runs natively).
    feedback : str, default "sampled"
        The feedback of the run (only "sampled" runs natively).

    Returns
    -------
    Kernel or None
        The kernel, or None for the numpy loop.

    Raises
    ------
    ValueError
        For an unknown backend, or "c" with a loop the kernels cannot run.
    NoCompilerError
        For "c" without a C compiler.
    """
    if not wants_native(backend):
        return None
    return resolve(backend, _unsupported(plant, controller, method, feedback),
                   lambda: Kernel.of(plant, controller), "loop", "numpy")

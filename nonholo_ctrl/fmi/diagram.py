"""A python-control diagram of exportable blocks, flattened: :func:`analyse` and the reference stepper.

:func:`analyse` takes a discrete-time system made of the blocks of :mod:`nonholo_ctrl.blocks` (registry laws and
plants, saturation, rate_transition, wheel_gain_error, measurement_noise, rate_limiter, expression), discrete
``ct.StateSpace`` / ``ct.TransferFunction`` systems (a transfer function through python-control's state-space
realisation; static gains and ``ct.summing_junction``) and ``ct.InterconnectedSystem`` of these nested to any depth,
and returns a :class:`Diagram`: the leaf blocks in python-control's state order, the wiring of every leaf input and
external output (sums of leaf outputs and external inputs with the interconnections' gains), the parameters under
block-prefixed names (``law.k``, ``filter.A[0][1]``), the states and their ``<block>.<state>_start`` names, and the
evaluation order (outputs of blocks without direct feedthrough first, then every block after the blocks its direct
feedthrough reads), computed once. :meth:`Diagram.step` is the pure-Python reference of one sample: the outputs of
the leaves in that order, then every leaf's update; the C of a diagram FMU must do the same.

What cannot be exported is refused with :class:`DiagramError`, one line naming the block or signal: an algebraic
loop (the blocks on it), a block of unknown kind (a user's ``ct.nlsys`` with Python functions), a continuous-time
block, mixed sample periods, name clashes. Our blocks are recognised by their functions: the bound methods of the
kernels of :mod:`~nonholo_ctrl.blocks.expression` and :mod:`~nonholo_ctrl.blocks.rate_limiter`, and the closures
of the factories of :mod:`nonholo_ctrl.blocks` (``law_block``, ``plant_block``, the signal blocks), read without
changing those modules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np
import numpy.typing as npt

from nonholo_ctrl.blocks.expression import ExpressionKernel
from nonholo_ctrl.blocks.rate_limiter import RateLimiterKernel

#: What a diagram may be made of (the refusal of any other block lists them).
EXPORTABLE = ("nonholo_ctrl.blocks laws and plants, saturation, rate_transition, wheel_gain_error, "
              "measurement_noise, rate_limiter, expression; discrete ct.StateSpace and ct.TransferFunction "
              "(static gains, ct.summing_junction); ct.interconnect of these")
#: The factory functions of nonholo_ctrl.blocks whose output closures name the kind of block.
_FACTORIES = {
    ("nonholo_ctrl.blocks._core", "law_block.<locals>.outfcn"): "law",
    ("nonholo_ctrl.blocks._core", "plant_block.<locals>.outfcn"): "plant",
    ("nonholo_ctrl.blocks.conditioning", "saturation.<locals>.outfcn"): "saturation",
    ("nonholo_ctrl.blocks.conditioning", "rate_transition.<locals>.outfcn"): "rate_transition",
    ("nonholo_ctrl.blocks.conditioning", "wheel_gain_error.<locals>.outfcn"): "wheel_gain_error",
    ("nonholo_ctrl.blocks.conditioning", "measurement_noise.<locals>.outfcn"): "measurement_noise",
}


class DiagramError(ValueError):
    """A diagram that cannot be exported: one line naming the block or signal."""


@dataclass(frozen=True)
class Source:
    """One term of a sum: ``gain`` times output ``signal`` of leaf ``leaf``, or external input ``signal``
    (``leaf`` None).

    Parameters
    ----------
    leaf : int or None
        Index of the leaf in :attr:`Diagram.leaves`; None: an external input of the diagram.
    signal : int
        Index of the leaf's output (or of the external input).
    gain : float
        The interconnection's gain on it.
    """

    leaf: int | None
    signal: int
    gain: float


@dataclass
class Leaf:
    """One block of the flattened diagram.

    Parameters
    ----------
    name : str
        The block's name.
    path : tuple of str
        The names of the interconnections around it, outermost first, then its own.
    kind : str
        "law", "plant", "saturation", "rate_transition", "wheel_gain_error", "measurement_noise",
        "rate_limiter", "expression" or "lti".
    system : control.InputOutputSystem
        The python-control block.
    inputs, outputs, states : tuple of str
        Its signal and state names.
    feedthrough : tuple of tuple of int
        For every output, the inputs it reads directly.
    params : mapping of str to object
        Block-prefixed parameter name -> value (scalars, vectors, matrices).
    tunable : tuple of str
        The keys python-control's ``params=`` changes.
    info : dict, default {}
        What the kind needs: the spec, the kernel, the matrices, ...
    wiring : tuple of tuple of Source, default ()
        For every input, the sum that feeds it (set by :func:`analyse`).
    state_offset : int, default 0
        Index of its first state in python-control's state vector (set by :func:`analyse`).
    """

    name: str
    path: tuple[str, ...]  # the names of the interconnections around it, outermost first, then its own
    kind: str  # law, plant, saturation, rate_transition, wheel_gain_error, measurement_noise, rate_limiter,
    #            expression, lti
    system: ct.InputOutputSystem
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    feedthrough: tuple[tuple[int, ...], ...]  # for every output, the inputs it reads directly
    params: Mapping[str, object]  # block-prefixed name -> value (scalars, vectors, matrices)
    tunable: tuple[str, ...]  # the keys python-control's params= changes
    info: dict = field(default_factory=dict)  # what the kind needs: the spec, the kernel, the matrices, ...
    wiring: tuple[tuple[Source, ...], ...] = ()  # for every input, the sum that feeds it
    state_offset: int = 0

    @property
    def has_feedthrough(self) -> bool:
        return any(self.feedthrough)

    def reads(self) -> set[int]:
        """The inputs some output reads directly."""
        return {j for out in self.feedthrough for j in out}

    def _matrices(self, params: Mapping) -> tuple[np.ndarray, ...]:
        mats = []
        for key in "ABCD":
            m = np.array(self.info[key], dtype=float)
            for (i, j), _ in np.ndenumerate(m):
                name = f"{self.name}.{key}[{i}][{j}]"
                if name in params:
                    m[i, j] = float(params[name])
            mats.append(m)
        return tuple(mats)

    def output(self, t: float, x: np.ndarray, u: np.ndarray, params: Mapping) -> np.ndarray:
        """The leaf's outputs; an LTI leaf as C computes them: y_i = sum_j C_ij x_j + sum_j D_ij u_j in order."""
        if self.kind == "lti":
            _, _, c, d = self._matrices(params)
            return np.array([_dot(d[i], u, _dot(c[i], x, 0.0)) for i in range(len(self.outputs))])
        return np.asarray(self.system.outfcn(t, x, u, {**self.system.params, **params}), dtype=float).reshape(-1)

    def update(self, t: float, x: np.ndarray, u: np.ndarray, params: Mapping) -> np.ndarray:
        """The leaf's next state; an LTI leaf as C computes it: x_i = sum_j A_ij x_j + sum_j B_ij u_j in order."""
        if not self.states:
            return np.zeros(0)
        if self.kind == "lti":
            a, b, _, _ = self._matrices(params)
            return np.array([_dot(b[i], u, _dot(a[i], x, 0.0)) for i in range(len(self.states))])
        return np.asarray(self.system.updfcn(t, x, u, {**self.system.params, **params}), dtype=float).reshape(-1)


def _dot(row: np.ndarray, v: np.ndarray, acc: float) -> float:
    """acc + row[0] v[0] + row[1] v[1] + ..., left to right in doubles (the order of the generated C)."""
    for a, b in zip(row.tolist(), v.tolist(), strict=True):
        acc = acc + a * b
    return acc


def _closure(fn) -> dict:
    """The variables a nested function closes over."""
    cells = getattr(fn, "__closure__", None) or ()
    return dict(zip(fn.__code__.co_freevars, (c.cell_contents for c in cells), strict=True))


def scalars(name: str, value: object) -> dict[str, float]:
    """A parameter value as scalars: ``name``, ``name[i]`` or ``name[i][j]``.

    Parameters
    ----------
    name : str
        The parameter's block-prefixed name (``law.k``, ``filter.A``).
    value : float or array_like
        Its value: a scalar, a vector or a matrix.

    Returns
    -------
    dict of str to float
        ``{name: value}`` for a scalar, else one entry per element, ``name[i]`` or ``name[i][j]``.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return {name: float(arr)}
    return {name + "".join(f"[{i}]" for i in idx): float(v) for idx, v in np.ndenumerate(arr)}


def _numeric_params(params: Mapping) -> dict:
    out = {}
    for k, v in params.items():
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            continue  # a structural value that is not a number (none are tunable)
        out[k] = float(arr) if arr.ndim == 0 else arr
    return out


def _lti_leaf(sys: ct.StateSpace, name: str, path: tuple[str, ...]) -> Leaf:
    a, b, c, d = (np.array(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    params = {}
    for key, m in zip("ABCD", (a, b, c, d), strict=True):
        params.update(scalars(f"{name}.{key}", m) if m.size else {})
    feed = tuple(tuple(int(j) for j in np.flatnonzero(d[i])) for i in range(d.shape[0]))
    return Leaf(name, path, "lti", sys, tuple(sys.input_labels), tuple(sys.output_labels), tuple(sys.state_labels),
                feed, params, (), {"A": a, "B": b, "C": c, "D": d})


def _nl_leaf(sys: ct.NonlinearIOSystem, name: str, path: tuple[str, ...]) -> Leaf:
    """One of our nonlinear blocks, recognised by its output function; DiagramError for any other."""
    fn = sys.outfcn
    ins, outs, states = tuple(sys.input_labels), tuple(sys.output_labels), tuple(sys.state_labels)
    every = tuple(tuple(range(len(ins))) for _ in outs)
    diagonal = tuple((i,) for i in range(len(outs)))
    owner = getattr(fn, "__self__", None)
    tunable = tuple(sys.params)
    params = _numeric_params(sys.params)
    if isinstance(owner, ExpressionKernel):
        feed = tuple(tuple(owner.inputs.index(u) for u in reads) for reads in owner.feedthrough)
        return Leaf(name, path, "expression", sys, ins, outs, states, feed, params, tunable, {"kernel": owner})
    if isinstance(owner, RateLimiterKernel):
        return Leaf(name, path, "rate_limiter", sys, ins, outs, states, diagonal, params, tunable, {"kernel": owner})
    kind = _FACTORIES.get((getattr(fn, "__module__", None),  # type: ignore[arg-type]  # None: no key, kind None
                           getattr(fn, "__qualname__", None)))
    if kind is None:
        what = getattr(fn, "__qualname__", type(fn).__name__)
        raise DiagramError(f"block {'.'.join(path)!r} cannot be exported: a ct.nlsys with Python functions "
                           f"({what}); exportable: {EXPORTABLE}")
    env = _closure(fn)
    if kind in ("law", "plant"):
        cached = env["law_for" if kind == "law" else "model_for"]
        build = _closure(cached.build)
        info = {"spec": build["spec"], "structural": build["structural"]}
        if kind == "law":
            info["goal_inputs"] = _closure(env["measured"])["goal_inputs"]
        else:
            info["method"] = _closure(sys.updfcn)["advance"]
        feed = every if kind == "law" else tuple(() for _ in outs)
        return Leaf(name, path, kind, sys, ins, outs, states, feed, params, tunable, info)
    if kind == "saturation":
        return Leaf(name, path, kind, sys, ins, outs, states, diagonal, scalars(f"{name}.limits", env["lim"]),
                    (), {"limits": env["lim"]})
    if kind == "wheel_gain_error":
        m = np.asarray(env["matrix"], dtype=float)
        feed = tuple(tuple(int(j) for j in np.flatnonzero(m[i])) for i in range(m.shape[0]))
        return Leaf(name, path, kind, sys, ins, outs, states, feed, scalars(f"{name}.matrix", m), (), {"matrix": m})
    if kind == "measurement_noise":
        params = {f"{name}.sigma": np.asarray(env["sig"], dtype=float), f"{name}.seed": float(env["seed"])}
        return Leaf(name, path, kind, sys, ins, outs, states, diagonal, params, (f"{name}.sigma",),
                    {"sigma": env["sig"], "seed": env["seed"], "dt": env["dt"]})
    tick = _closure(_closure(fn)["tick"])
    return Leaf(name, path, kind, sys, ins, outs, states, diagonal, {f"{name}.factor": float(tick["factor"])}, (),
                {"factor": tick["factor"], "dt": tick["dt"]})


@dataclass
class _Flat:
    """A flattened (sub)system: its leaves, its leaf inputs and its outputs as rows over [leaf outputs, inputs]."""

    leaves: list[Leaf]
    wiring: np.ndarray  # (leaf inputs, leaf outputs + system inputs)
    outputs: np.ndarray  # (system outputs, leaf outputs + system inputs)


def _block_diag(mats: Sequence[np.ndarray], rows: Sequence[int], cols: Sequence[int]) -> np.ndarray:
    out = np.zeros((sum(rows), sum(cols)))
    r = c = 0
    for m, nr, nc in zip(mats, rows, cols, strict=True):
        out[r:r + nr, c:c + nc] = m
        r, c = r + nr, c + nc
    return out


def _flatten(sys: ct.InputOutputSystem, path: tuple[str, ...]) -> _Flat:
    if isinstance(sys, ct.TransferFunction):
        sys = ct.ss(sys)
    if not isinstance(sys, ct.InterconnectedSystem):
        if isinstance(sys, ct.StateSpace):
            leaf = _lti_leaf(sys, str(sys.name), path)
        elif isinstance(sys, ct.NonlinearIOSystem):
            leaf = _nl_leaf(sys, str(sys.name), path)
        else:
            raise DiagramError(f"block {'.'.join(path)!r} cannot be exported: a {type(sys).__name__}; "
                               f"exportable: {EXPORTABLE}")
        n_in, n_out = sys.ninputs, sys.noutputs
        return _Flat([leaf], np.hstack([np.zeros((n_in, n_out)), np.eye(n_in)]),
                     np.hstack([np.eye(n_out), np.zeros((n_out, n_in))]))
    subs = [_flatten(s, (*path, str(s.name))) for s in sys.syslist]
    ny = [sum(len(leaf.outputs) for leaf in f.leaves) for f in subs]  # leaf outputs of each subsystem
    n_sub_in = [s.ninputs for s in sys.syslist]
    n_sub_out = [s.noutputs for s in sys.syslist]
    n_leaf_in = [f.wiring.shape[0] for f in subs]
    o_y = _block_diag([f.outputs[:, :k] for f, k in zip(subs, ny, strict=True)], n_sub_out, ny)
    o_u = _block_diag([f.outputs[:, k:] for f, k in zip(subs, ny, strict=True)], n_sub_out, n_sub_in)
    w_y = _block_diag([f.wiring[:, :k] for f, k in zip(subs, ny, strict=True)], n_leaf_in, ny)
    w_u = _block_diag([f.wiring[:, k:] for f, k in zip(subs, ny, strict=True)], n_leaf_in, n_sub_in)
    conn, inmap = np.asarray(sys.connect_map, dtype=float), np.asarray(sys.input_map, dtype=float)
    # subsystem inputs U = conn (o_y Y + o_u U) + inmap u: solved by the series of (conn o_u)^k, finite without
    # a loop of pure wires
    loop = conn @ o_u
    series, power = np.eye(loop.shape[0]), np.eye(loop.shape[0])
    for _ in range(loop.shape[0] + 1):
        power = power @ loop
        if not power.any():
            break
        series = series + power
    else:
        raise DiagramError(f"algebraic loop: the wiring of {'.'.join(path)!r} feeds subsystem outputs back to "
                           "their inputs without a block between")
    u_y, u_u = series @ conn @ o_y, series @ inmap
    outmap = np.asarray(sys.output_map, dtype=float)
    om_y, om_u = outmap[:, :sum(n_sub_out)], outmap[:, sum(n_sub_out):]
    through = om_y @ o_u + om_u
    return _Flat([leaf for f in subs for leaf in f.leaves],
                 np.hstack([w_y + w_u @ u_y, w_u @ u_u]),
                 np.hstack([om_y @ o_y + through @ u_y, through @ u_u]))


def _terms(row: np.ndarray, out_index: list[tuple[int, int]]) -> tuple[Source, ...]:
    n = len(out_index)
    terms = []
    for j in np.flatnonzero(row):
        leaf, signal = out_index[j] if j < n else (None, int(j - n))
        terms.append(Source(leaf, signal, float(row[j])))
    return tuple(terms)


def _is_period(dt) -> bool:
    return not isinstance(dt, bool) and dt is not None and dt > 0


def _check_periods(dt, leaves: list[Leaf]) -> None:
    for leaf in leaves:
        if leaf.system.dt == 0 and leaf.states:
            raise DiagramError(f"block {leaf.name!r} is continuous-time (dt=0): discretise it (ct.c2d) or build "
                               "it with a sample period")
    if not _is_period(dt):
        raise DiagramError(f"the diagram has no sample period (dt={dt!r}): build its blocks with dt > 0")
    for leaf in leaves:
        ldt = leaf.system.dt
        if _is_period(ldt) and not math.isclose(ldt, dt, rel_tol=1e-12):
            raise DiagramError(f"mixed sample periods: block {leaf.name!r} has dt={ldt!r}, the diagram dt={dt!r} "
                               "(use blocks.rate_transition for slower blocks)")


def _check_names(leaves: list[Leaf], inputs: Sequence[str], outputs: Sequence[str]) -> None:
    by_name: dict[str, Leaf] = {}
    for leaf in leaves:
        other = by_name.setdefault(leaf.name, leaf)
        if other is not leaf and other.system is leaf.system:
            raise DiagramError(f"name clash: block {leaf.name!r} is one object used twice ({'.'.join(other.path)}); "
                               "build it once per use, with distinct names")
        if other is not leaf:
            raise DiagramError(f"name clash: two blocks are named {leaf.name!r} ({'.'.join(other.path)} and "
                               f"{'.'.join(leaf.path)}); give them distinct names")
    owner: dict[str, str] = {}

    def claim(name: str, what: str) -> None:
        if name in owner:
            raise DiagramError(f"name clash: {name!r} is {owner[name]} and {what}")
        owner[name] = what

    for s in inputs:
        claim(s, "an input of the diagram")
    for s in outputs:
        claim(s, "an output of the diagram")
    for leaf in leaves:
        for p in leaf.params:
            for scalar in scalars(p, leaf.params[p]):
                claim(scalar, f"a parameter of block {leaf.name!r}")
        for s in leaf.states:
            claim(f"{leaf.name}.{s}", f"a state of block {leaf.name!r}")
            claim(f"{leaf.name}.{s}_start", f"the start of a state of block {leaf.name!r}")


def _order(leaves: list[Leaf]) -> tuple[int, ...]:
    """Blocks without direct feedthrough first, then each block after the blocks its feedthrough reads."""
    needs: list[set[int]] = [set() for _ in leaves]
    for b, leaf in enumerate(leaves):
        for j in leaf.reads():
            needs[b].update(s.leaf for s in leaf.wiring[j] if s.leaf is not None)
    done: list[int] = []
    pending = sorted(range(len(leaves)), key=lambda i: (leaves[i].has_feedthrough, i))
    while pending:
        ready = next((b for b in pending if needs[b] <= set(done)), None)
        if ready is None:
            raise DiagramError(f"algebraic loop through blocks {' -> '.join(_cycle(needs, pending, leaves))}")
        done.append(ready)
        pending.remove(ready)
    return tuple(done)


def _cycle(needs: list[set[int]], pending: list[int], leaves: list[Leaf]) -> list[str]:
    """The names on one cycle among the pending blocks (each reads the next one's output directly)."""
    node, seen = pending[0], []
    while node not in seen:
        seen.append(node)
        node = min(b for b in needs[node] if b in pending)
    loop = seen[seen.index(node):] + [node]
    return [leaves[b].name for b in loop]


@dataclass
class Diagram:
    """A flattened diagram (see :func:`analyse`).

    Parameters
    ----------
    system : control.InputOutputSystem
        The analysed python-control system.
    dt : float
        Its sample period, s.
    leaves : list of Leaf
        The leaf blocks in python-control's state order.
    inputs, outputs : tuple of str
        The external signal names.
    output_wiring : tuple of tuple of Source
        For every external output, the sum that gives it.
    order : tuple of int
        The evaluation order of the leaves' outputs (indices into ``leaves``).
    """

    system: ct.InputOutputSystem
    dt: float
    leaves: list[Leaf]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    output_wiring: tuple[tuple[Source, ...], ...]
    order: tuple[int, ...]

    @property
    def nstates(self) -> int:
        return sum(len(leaf.states) for leaf in self.leaves)

    @property
    def parameters(self) -> dict[str, float]:
        """Every block's parameters as scalars under block-prefixed names (``law.k``, ``filter.A[0][1]``)."""
        return {k: v for leaf in self.leaves for p, val in leaf.params.items() for k, v in scalars(p, val).items()}

    @property
    def states(self) -> tuple[str, ...]:
        """``<block>.<state>`` for every state, in python-control's state order."""
        return tuple(f"{leaf.name}.{s}" for leaf in self.leaves for s in leaf.states)

    @property
    def starts(self) -> tuple[str, ...]:
        """The initial-state parameters ``<block>.<state>_start``, in python-control's state order."""
        return tuple(f"{s}_start" for s in self.states)

    @property
    def dependencies(self) -> tuple[tuple[int, ...], ...]:
        """For every external output, the external inputs it reads directly (within the same sample), through the
        feedthrough of the leaves: what an FMU's ModelStructure declares."""
        direct: dict[tuple[int, int], set[int]] = {}

        def of(terms: tuple[Source, ...]) -> set[int]:
            found: set[int] = set()
            for s in terms:
                found |= {s.signal} if s.leaf is None else direct.get((s.leaf, s.signal), set())
            return found

        for b in self.order:  # a leaf's feedthrough reads only leaves earlier in the order
            leaf = self.leaves[b]
            for i, reads in enumerate(leaf.feedthrough):
                direct[(b, i)] = set().union(*(of(leaf.wiring[j]) for j in reads))
        return tuple(tuple(sorted(of(w))) for w in self.output_wiring)

    def _check_params(self, params: Mapping | None) -> dict:
        params = dict(params or {})
        allowed = {k for leaf in self.leaves for k in leaf.tunable}
        allowed |= {k for leaf in self.leaves if leaf.kind == "lti" for k in leaf.params}
        unknown = sorted(k for k in params if k not in allowed)
        if unknown:
            raise ValueError(f"params: {unknown[0]!r} is not a tunable parameter of the diagram")
        return params

    def _combine(self, terms: tuple[Source, ...], y: list, u: np.ndarray) -> float:
        acc = 0.0
        for s in terms:
            acc = acc + s.gain * (u[s.signal] if s.leaf is None else y[s.leaf][s.signal])
        return acc

    def step(self, t: float, x: np.ndarray, u: np.ndarray, params: Mapping | None = None) \
            -> tuple[np.ndarray, np.ndarray]:
        """(outputs at t, state at t + dt) from the state ``x`` (python-control's layout) and the inputs ``u``:
        the leaves' outputs in :attr:`order`, then every leaf's update from its full inputs."""
        params = self._check_params(params)
        x = np.asarray(x, dtype=float).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        y: list = [None] * len(self.leaves)
        zeros = [np.zeros(len(leaf.outputs)) for leaf in self.leaves]  # outputs not computed yet read as 0
        for b in self.order:
            leaf = self.leaves[b]
            avail = [v if v is not None else zeros[i] for i, v in enumerate(y)]
            lin = np.array([self._combine(w, avail, u) for w in leaf.wiring])
            y[b] = leaf.output(t, self._x(leaf, x), lin, params)
        x_next = np.empty_like(x)
        for leaf in self.leaves:
            lin = np.array([self._combine(w, y, u) for w in leaf.wiring])
            n = len(leaf.states)
            x_next[leaf.state_offset:leaf.state_offset + n] = leaf.update(t, self._x(leaf, x), lin, params)
        out = np.array([self._combine(w, y, u) for w in self.output_wiring])
        return out, x_next

    @staticmethod
    def _x(leaf: Leaf, x: np.ndarray) -> np.ndarray:
        return x[leaf.state_offset:leaf.state_offset + len(leaf.states)]

    def simulate(self, n_steps: int, inputs: npt.ArrayLike | None = None,
                 initial_state: npt.ArrayLike | None = None, params: Mapping | None = None,
                 t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(outputs (n_outputs, n_steps), states (n_states, n_steps)) at t_k = t0 + k dt, as
        ``ct.input_output_response`` returns them; ``inputs`` of shape (n_inputs, n_steps)."""
        u = np.zeros((len(self.inputs), n_steps)) if inputs is None else \
            np.asarray(inputs, dtype=float).reshape(len(self.inputs), n_steps)
        x = np.zeros(self.nstates) if initial_state is None else np.asarray(initial_state, dtype=float).copy()
        ys, xs = np.zeros((len(self.outputs), n_steps)), np.zeros((self.nstates, n_steps))
        for k in range(n_steps):
            xs[:, k] = x
            ys[:, k], x = self.step(t0 + k * self.dt, x, u[:, k], params)
        return ys, xs


def analyse(system: ct.InputOutputSystem) -> Diagram:
    """The flattened diagram of ``system`` (see the module docstring); DiagramError, one line, for what cannot
    be exported.

    Parameters
    ----------
    system : control.InputOutputSystem
        A discrete-time system of exportable blocks (a state-space or transfer-function system, one of
        :mod:`nonholo_ctrl.blocks`, or an interconnection of these nested to any depth).

    Returns
    -------
    Diagram
        The leaves, their wiring, parameters, states and evaluation order.
    """
    if not isinstance(system, ct.InputOutputSystem):
        raise TypeError(f"system must be a python-control system, got {type(system).__name__}")
    top = ct.ss(system) if isinstance(system, ct.TransferFunction) else system
    flat = _flatten(top, (str(top.name),))
    leaves = flat.leaves
    _check_periods(top.dt, leaves)
    inputs, outputs = tuple(top.input_labels), tuple(top.output_labels)
    _check_names(leaves, inputs, outputs)
    out_index = [(b, i) for b, leaf in enumerate(leaves) for i in range(len(leaf.outputs))]
    row = offset = 0
    for leaf in leaves:
        leaf.wiring = tuple(_terms(flat.wiring[row + j], out_index) for j in range(len(leaf.inputs)))
        leaf.state_offset = offset
        row += len(leaf.inputs)
        offset += len(leaf.states)
    out_wiring = tuple(_terms(r, out_index) for r in flat.outputs)
    return Diagram(top, float(top.dt), leaves, inputs, outputs, out_wiring, _order(leaves))

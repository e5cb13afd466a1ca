"""C of the leaves of a flattened diagram (:mod:`nonholo_ctrl.fmi.diagram`) and of one sample of the whole diagram.

Each leaf becomes ``static void <prefix>_output(const double *x, const double *u, const double *p, double *y)``
and ``<prefix>_update(..., double *xn)``, where ``p`` holds the leaf's scalar parameters in the order of
:attr:`~nonholo_ctrl.fmi.diagram.Leaf.params` (an LTI leaf: A, B, C, D row by row; an expression leaf: its
parameters). The operations are those of the Python reference (:meth:`Leaf.output`, :meth:`Leaf.update`): LTI sums
left to right from 0.0, expression leaves the same :mod:`nonholo_ctrl.straight_line` programs, so C compiled without
contraction (``-ffp-contract=off``) gives the same bits. A registry law or plant leaf reuses the C of its FMU
(``cmodel/c/models/<model>.c``) in a translation unit of its own (:func:`registry_leaf_c`): the model's functions run
on a local instance that holds only that model's variables, loaded from the diagram's state, inputs and
parameters at every call (a law with goal inputs: the measurement in the goal's frame; a plant integrated by
"euler" or "rk4": that step of the model's right-hand side instead of its doStep). The instance's time is the
diagram's t; model_start, the only reader of its start time, is never called (the states start from the diagram's
``<block>.<state>_start``), so a diagram FMU started at t0 runs as python-control from t0. No FMU packaging here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from nonholo_ctrl.cmodel import _models
from nonholo_ctrl.cmodel._variables import OUTPUT, TUNABLE
from nonholo_ctrl.cmodel.compiler import C_ROOT
from nonholo_ctrl.fmi.diagram import Diagram, Leaf, scalars
from nonholo_ctrl.models.integrators import METHODS
from nonholo_ctrl.native.noise import entropy_words


def c_prefix(name: str) -> str:
    """A C identifier for a block name (other characters as '_', hex-free and stable).

    Parameters
    ----------
    name : str
        The block's name.

    Returns
    -------
    str
        ``"leaf_" + name`` with every character outside ``[A-Za-z0-9_]`` replaced by '_'.
    """
    return "leaf_" + re.sub(r"[^A-Za-z0-9_]", "_", name)


def _lti_rows(leaf: Leaf, lhs: str, first: str, second: str, n_rows: int) -> list[str]:
    info = leaf.info
    n_x, n_u = len(leaf.states), len(leaf.inputs)
    offsets = {"A": 0, "B": n_x * n_x, "C": n_x * n_x + n_x * n_u}
    offsets["D"] = offsets["C"] + len(leaf.outputs) * n_x
    lines = []
    for i in range(n_rows):
        terms = [f"p[{offsets[first] + i * n_x + j}] * x[{j}]" for j in range(n_x) if info[first].size]
        terms += [f"p[{offsets[second] + i * n_u + j}] * u[{j}]" for j in range(n_u) if info[second].size]
        code = "0.0"
        for t in terms:
            code = f"({code} + {t})"
        lines.append(f"    {lhs}[{i}] = {code};")
    return lines


def leaf_c(leaf: Leaf) -> str:
    """The C functions of one LTI or expression leaf; ValueError for other kinds (not generated yet).

    Parameters
    ----------
    leaf : Leaf
        A leaf of :func:`~nonholo_ctrl.fmi.diagram.analyse` of kind "lti" or "expression".

    Returns
    -------
    str
        C source of ``static void <prefix>_output(...)`` and ``<prefix>_update(...)``.
    """
    pre = c_prefix(leaf.name)
    head = "const double *x, const double *u, const double *p"
    if leaf.kind == "lti":
        out = [f"static void {pre}_output({head}, double *y) {{", "    (void)x; (void)u; (void)p;",
               *_lti_rows(leaf, "y", "C", "D", len(leaf.outputs)), "}"]
        upd = [f"static void {pre}_update({head}, double *xn) {{", "    (void)x; (void)u; (void)p; (void)xn;",
               *_lti_rows(leaf, "xn", "A", "B", len(leaf.states)), "}"]
        return "\n".join(out + upd) + "\n"
    if leaf.kind == "expression":
        k = leaf.info["kernel"]
        consts = ", ".join(repr(c) for c in k.constants) or "0.0"
        arrays = {"_xv": len(k.states), "_uv": len(k.inputs), "_pv": len(k.params), "_kv": len(k.constants)}
        parts = [f"static const double {pre}_k[] = {{{consts}}};",
                 "#pragma GCC diagnostic push",  # a program need not read every array
                 '#pragma GCC diagnostic ignored "-Wunused-parameter"',
                 k.output_program.c_function(f"{pre}_output_program", arrays, "_yv"),
                 k.update_program.c_function(f"{pre}_update_program", arrays, "_yv"),
                 "#pragma GCC diagnostic pop",
                 f"static void {pre}_output({head}, double *y) {{ {pre}_output_program(x, u, p, {pre}_k, y); }}",
                 f"static void {pre}_update({head}, double *xn) {{ {pre}_update_program(x, u, p, {pre}_k, xn); }}"]
        return "#include <math.h>\n" + "\n".join(parts) + "\n"
    raise ValueError(f"leaf {leaf.name!r}: C is generated for LTI and expression leaves only, not {leaf.kind}")


def _clip(v: str, lo: str, hi: str) -> str:
    """np.clip(v, lo, hi) for finite values: max first, then min (as numpy)."""
    return f"nh_min(nh_max({v}, {lo}), {hi})"


def _signal_leaf_c(leaf: Leaf, dt: float) -> str:
    """C of a saturation or rate-limiter leaf (their parameters: limits / rates, one per signal)."""
    pre = c_prefix(leaf.name)
    head = "const double *x, const double *u, const double *p"
    n = len(leaf.inputs)
    if leaf.kind == "saturation":
        rows = [f"    y[{i}] = {_clip(f'u[{i}]', f'-p[{i}]', f'p[{i}]')};" for i in range(n)]
        return "\n".join([f"static void {pre}_output({head}, double *y) {{", "    (void)x;", *rows, "}",
                          f"static void {pre}_update({head}, double *xn) {{ (void)x; (void)u; (void)p; "
                          "(void)xn; }"]) + "\n"
    steps = [f"    const double s{i} = p[{i}] * {dt!r};" for i in range(n)]
    rows = [f"    y[{i}] = x[{i}] + {_clip(f'u[{i}] - x[{i}]', f'-s{i}', f's{i}')};" for i in range(n)]
    return "\n".join([f"static void {pre}_output({head}, double *y) {{", *steps, *rows, "}",
                      f"static void {pre}_update({head}, double *xn) {{ {pre}_output(x, u, p, xn); }}"]) + "\n"


def _timed_leaf_c(leaf: Leaf) -> str:
    """C of a rate-transition leaf: the input at the samples k = 0, N, 2N, ... of t, the held state otherwise."""
    pre = c_prefix(leaf.name)
    head = "double t, const double *x, const double *u, const double *p"
    tick = f"(lround(t / {leaf.info['dt']!r}) % {int(leaf.info['factor'])}L == 0)"
    rows = [f"    y[{i}] = {tick} ? u[{i}] : x[{i}];" for i in range(len(leaf.inputs))]
    return "\n".join([f"static void {pre}_output({head}, double *y) {{", "    (void)p;", *rows, "}",
                      f"static void {pre}_update({head}, double *xn) {{ {pre}_output(t, x, u, p, xn); }}"]) + "\n"


def _matrix_leaf_c(leaf: Leaf) -> str:
    """C of a wheel_gain_error leaf (M 2 x 2): y_i = fma(M_i0, u_0, M_i1 u_1), the rounding of numpy's
    ``matrix @ u`` here (its BLAS kernel fuses the first product; equal on 40,000 random inputs, where the plain
    sum differs in 5 %)."""
    pre = c_prefix(leaf.name)
    rows = [f"    y[{i}] = fma(p[{2 * i}], u[0], p[{2 * i + 1}] * u[1]);" for i in range(len(leaf.outputs))]
    head = "const double *x, const double *u, const double *p"
    return "\n".join([f"static void {pre}_output({head}, double *y) {{", "    (void)x;", *rows, "}",
                      f"static void {pre}_update({head}, double *xn) {{ (void)x; (void)u; (void)p; "
                      "(void)xn; }"]) + "\n"


def _noise_leaf_c(leaf: Leaf) -> str:
    """C of a measurement_noise leaf: y_i = u_i + sigma_i z_i, z the draws of
    ``np.random.default_rng((seed, k)).standard_normal(n)`` for the sample k = round(t / dt) (``nh_noise.h``;
    ``nearbyint`` rounds half to even as Python's ``round``). The seed is fixed at export (its 32-bit words here);
    the sigmas are the leaf's first parameters. Before t = 0 (k < 0, which numpy refuses) the outputs are NaN."""
    pre = c_prefix(leaf.name)
    words = entropy_words(int(leaf.info["seed"])).tolist()
    n = len(leaf.inputs)
    head = "double t, const double *x, const double *u, const double *p"
    return "\n".join([
        f"static const uint32_t {pre}_seed[{len(words)}] = {{{', '.join(f'{w:#x}u' for w in words)}}};",
        f"static void {pre}_output({head}, double *y) {{", f"    double z[{n}];",
        f"    const double k = nearbyint(t / {float(leaf.info['dt'])!r});", "    int i;", "    (void)x;",
        "    if (!(k >= 0.0 && k < 18446744073709551616.0)) {",
        f"        for (i = 0; i < {n}; i++) y[i] = NAN;", "        return;", "    }",
        f"    nh_noise_sample({pre}_seed, {len(words)}u, (uint64_t)k, z, {n}u);",
        f"    for (i = 0; i < {n}; i++) y[i] = u[i] + p[i] * z[i];", "}",
        f"static void {pre}_update({head}, double *xn) {{ (void)t; (void)x; (void)u; (void)p; (void)xn; }}"]) + "\n"


#: the leaves whose functions take the time first
_TIMED = ("rate_transition", "law", "plant", "measurement_noise")
_HELPERS = """/* numpy's maximum and minimum (NaN from the first argument) */
static inline double nh_max(double a, double b) { return (a != a || a > b) ? a : b; }
static inline double nh_min(double a, double b) { return (a != a || a < b) ? a : b; }
"""


def _sum(terms, y_of, u: str) -> str:
    code = "0.0"
    for s in terms:
        value = f"{u}[{s.signal}]" if s.leaf is None else f"{y_of(s.leaf)}[{s.signal}]"
        code = f"({code} + {s.gain!r} * {value})"
    return code


def diagram_step_c(diagram: Diagram, name: str = "diagram_step") -> str:
    """``static void name(double t, const double *x, const double *u, const double *p, double *y, double *xn)``: one
    sample
    of the whole diagram as :meth:`~nonholo_ctrl.fmi.diagram.Diagram.step` computes it (leaf outputs in the
    diagram's order with outputs not computed yet read as 0, then every leaf's update, then the external outputs);
    ``p`` is :attr:`~nonholo_ctrl.fmi.diagram.Diagram.parameters` in order. Law and plant leaves are declared
    here and defined by :func:`registry_leaf_c`; a measurement_noise leaf draws numpy's normals with ``nh_noise.h``.

    Parameters
    ----------
    diagram : Diagram
        What :func:`~nonholo_ctrl.fmi.diagram.analyse` returned.
    name : str, default "diagram_step"
        The C function's name.

    Returns
    -------
    str
        C source: every leaf's functions, then the step function.
    """
    parts = ["#include <math.h>", _HELPERS]
    if any(leaf.kind == "measurement_noise" for leaf in diagram.leaves):
        parts.insert(1, '#include "nh_noise.h"')
    offsets, at = [], 0
    for leaf in diagram.leaves:
        if leaf.kind in ("lti", "expression"):
            parts.append(leaf_c(leaf))
        elif leaf.kind in ("saturation", "rate_limiter"):
            parts.append(_signal_leaf_c(leaf, diagram.dt))
        elif leaf.kind == "rate_transition":
            parts.append(_timed_leaf_c(leaf))
        elif leaf.kind == "wheel_gain_error":
            parts.append(_matrix_leaf_c(leaf))
        elif leaf.kind in ("law", "plant"):
            parts.append(registry_prototypes(leaf))
        elif leaf.kind == "measurement_noise":
            parts.append(_noise_leaf_c(leaf))
        else:
            raise ValueError(f"leaf {leaf.name!r}: no C for {leaf.kind} blocks in a diagram step yet")
        offsets.append(at)
        at += sum(len(scalars(p, v)) for p, v in leaf.params.items())
    body = [f"static void {name}(double t, const double *x, const double *u, const double *p, double *y, "
            "double *xn) {", "    (void)t; (void)x; (void)u; (void)p; (void)xn;"]

    def call(leaf: Leaf, what: str) -> str:
        return f"{c_prefix(leaf.name)}_{what}({'t, ' if leaf.kind in _TIMED else ''}x + {leaf.state_offset}, "
    for b, leaf in enumerate(diagram.leaves):
        body.append(f"    double y{b}[{max(len(leaf.outputs), 1)}] = {{0.0}};")
        body.append(f"    double u{b}[{max(len(leaf.inputs), 1)}] = {{0.0}};")

    def y_of(b: int) -> str:
        return f"y{b}"

    for b in diagram.order:
        leaf = diagram.leaves[b]
        body += [f"    u{b}[{j}] = {_sum(w, y_of, 'u')};" for j, w in enumerate(leaf.wiring)]
        body.append(f"    {call(leaf, 'output')}u{b}, p + {offsets[b]}, y{b});")
    for b, leaf in enumerate(diagram.leaves):
        body += [f"    u{b}[{j}] = {_sum(w, y_of, 'u')};" for j, w in enumerate(leaf.wiring)]
        body.append(f"    {call(leaf, 'update')}u{b}, p + {offsets[b]}, xn + {leaf.state_offset});")
    body += [f"    y[{i}] = {_sum(w, y_of, 'u')};" for i, w in enumerate(diagram.output_wiring)]
    body.append("}")
    return "\n".join(parts + body) + "\n"



@dataclass(frozen=True)
class RegistryLeaf:
    """A registry law or plant leaf mapped onto the FMU model of its law or plant.

    Parameters
    ----------
    leaf : Leaf
        The leaf (kind "law" or "plant").
    model : FmuModel
        The FMU description of the same law or plant (:func:`nonholo_ctrl.cmodel._models.describe`).
    params : dict of str to int
        Diagram parameter (``law.k``, ``law.goal[0]``) -> value reference in ``model`` of the tunable FMU
        parameter it sets; the leaf's other parameters are fixed at export.
    inputs, outputs, states : tuple of int
        The value references in ``model`` of the leaf's inputs, outputs and states, in the leaf's order; a law
        block with ``goal_inputs=True``: its measurements, then ``goal_x``, ``goal_y``, ``goal_theta`` for the
        goal inputs (their units; the C loads the measurement in the goal's frame instead, see
        :func:`registry_leaf_c`).
    method : str, default "exact"
        A plant: "exact" (the model's own step, its FMU's doStep), "euler" or "rk4" (of the model's right-hand
        side, as the block integrates it).
    """

    leaf: Leaf
    model: _models.FmuModel
    params: dict[str, int]
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    states: tuple[int, ...]
    method: str = "exact"


def _model_name(base: str, index: tuple[int, ...], goal: bool) -> str:
    """The FMU model's name of a diagram parameter's element: goal[i] -> goal_x/y/theta, v[i] -> v[i+1]."""
    if goal and base == "goal" and len(index) == 1:
        return ("goal_x", "goal_y", "goal_theta")[index[0]]
    return base + (f"[{','.join(str(i + 1) for i in index)}]" if index else "")


def registry_leaf(leaf: Leaf) -> RegistryLeaf:
    """The FMU model of a law or plant leaf and the value references the diagram's C loads and reads.

    Parameters
    ----------
    leaf : Leaf
        A leaf of kind "law" or "plant".

    Returns
    -------
    RegistryLeaf
        The mapping.
    """
    info = leaf.info
    prefix = f"{leaf.name}."
    tunable = {k[len(prefix):]: v for k, v in leaf.system.params.items() if k.startswith(prefix)}
    model, obj = _models.describe(info["spec"].name, **info["structural"], **tunable)
    vr = {v.name: i for i, v in enumerate(model.variables)}
    kinds = {v.name: v.kind for v in model.variables}
    params: dict[str, int] = {}
    for key, value in leaf.params.items():
        base = key[len(prefix):]
        arr = np.asarray(value, dtype=float)
        for index in (np.ndindex(arr.shape) if arr.ndim else [()]):
            name = _model_name(base, tuple(int(i) for i in index), leaf.kind == "law")
            if kinds.get(name) == TUNABLE:
                params[key + "".join(f"[{i}]" for i in index)] = vr[name]
    is_law = leaf.kind == "law"
    ins = tuple(obj.measurement_names if is_law else obj.input_names)  # type: ignore[attr-defined]
    if is_law and info["goal_inputs"]:
        ins += tuple(name for name, _ in _models.GOAL_VARIABLES)
    outs = [v.name for v in model.variables if v.kind == OUTPUT]
    states = tuple(obj.state_names)  # type: ignore[attr-defined]
    method = "exact" if is_law else next(k for k, f in METHODS.items() if f is info["method"])
    return RegistryLeaf(leaf, model, params, tuple(vr[n] for n in ins), tuple(vr[n] for n in outs),
                        tuple(vr[n] for n in states), method)


_LEAF_SHIM = """#include <math.h>
#include <stddef.h>
#include <string.h>
/* This model's own instance: the FMU's cosim.h and config.h are not read in this file. */
#define NH_COSIM_H
#define NH_CONFIG_H
typedef enum {{ NH_OK = 0, NH_WARNING = 1, NH_DISCARD = 2, NH_ERROR = 3 }} Status;
typedef struct Instance {{
    double t_base;
    double t;
    const void *owner; /* the diagram FMU's instance, for the parameter checks' messages */
    double v[{nv}];
}} Instance;
void nh_leaf_log(const void *owner, const char *name, double value, const char *what);
static const char *const LEAF_NAMES[{nv}] = {{{names}}};
static inline double cs_time(const Instance *m) {{ return m->t; }}
static inline int cs_check(const Instance *m, int ok, unsigned int vr, const char *what) {{
    if (ok) return 0;
    nh_leaf_log(m->owner, LEAF_NAMES[vr], m->v[vr], what);
    return 1;
}}
static inline int cs_check_positive(const Instance *m, unsigned int vr) {{
    return cs_check(m, isfinite(m->v[vr]) && m->v[vr] > 0.0, vr, "must be positive and finite");
}}
#define NH_STATELESS_LAW \\
    void model_start(Instance *m) {{ (void)m; }} \\
    Status model_step(Instance *m, double t, double h) {{ (void)m; (void)t; (void)h; return NH_OK; }}
"""


def _load_inputs(mapped: RegistryLeaf) -> list[str]:
    """C that loads the leaf's inputs ``u`` into its instance ``s``: as they come, or for a law with goal inputs
    the measurement in the frame of the goal on the last three inputs (4.2), as ``blocks.law_block`` gives it to
    the law (operation by operation :func:`~nonholo_ctrl.geometry.to_goal_frame`, a trailer's angles less
    theta_goal); the law keeps its own goal, the origin."""
    if mapped.leaf.kind != "law" or not mapped.leaf.info["goal_inputs"]:
        return [f"    s->v[{vr}] = u[{j}];" for j, vr in enumerate(mapped.inputs)]
    meas = mapped.inputs[:-3]
    return ["    {", f"        const double *g = u + {len(meas)};",
            "        const double dx = u[0] - g[0], dy = u[1] - g[1], c = cos(g[2]), sn = sin(g[2]);",
            f"        s->v[{meas[0]}] = c * dx + sn * dy;", f"        s->v[{meas[1]}] = -sn * dx + c * dy;",
            *(f"        s->v[{vr}] = u[{j}] - g[2];" for j, vr in enumerate(meas) if j >= 2), "    }"]


def _advance(mapped: RegistryLeaf, pre: str, dt: float) -> list[str]:
    """The body of a leaf's update after loading ``s``: the model's doStep over ``dt``, or one explicit Euler or
    classical RK4 step of its right-hand side ``rhs`` with the input held, as ``models.integrators`` evaluates
    them for the plant block (``q + dt f``; ``rk4_step`` with one piece: ``nh_rk4``)."""
    n = len(mapped.states)
    if mapped.method == "euler":
        return [f"    double dq[{n}];", "    int i;", "    rhs(s.v, x, u, dq);",
                f"    for (i = 0; i < {n}; i++) xn[i] = x[i] + {dt!r} * dq[i];"]
    if mapped.method == "rk4":
        return [f"    memcpy(xn, x, {n} * sizeof(double));", f"    nh_rk4(rhs, s.v, {n}, xn, u, {dt!r}, 1);"]
    return [f"    {pre}_model_step(&s, t, {dt!r});",
            *(f"    xn[{i}] = s.v[{vr}];" for i, vr in enumerate(mapped.states))]


def registry_leaf_c(mapped: RegistryLeaf, dt: float) -> dict[str, str]:
    """The source files of a law or plant leaf: its translation unit and the model's C (``nh_<model>.inc``).

    The unit defines ``<prefix>_output(t, x, u, p, y)``, ``<prefix>_update(t, x, u, p, xn)`` (the model's
    outputs and its doStep over ``dt``, or for a plant block integrated by "euler" or "rk4" that step of the
    model's right-hand side ``rhs``) and ``int <prefix>_check(owner, p)`` (the model's parameter checks, logged
    through ``nh_leaf_log``), with ``p`` the leaf's parameters in the order of :attr:`Leaf.params`. A law with
    goal inputs reads its measurement in the goal's frame (:func:`_load_inputs`).

    Parameters
    ----------
    mapped : RegistryLeaf
        What :func:`registry_leaf` returned.
    dt : float
        The diagram's sample period, s.

    Returns
    -------
    dict of str to str
        File name -> text.
    """
    leaf, model = mapped.leaf, mapped.model
    pre = c_prefix(leaf.name)
    keys = [k for p, v in leaf.params.items() for k in scalars(p, v)]
    display = {i: f"{leaf.name}.{v.name}" for i, v in enumerate(model.variables)}
    display.update({vr: key for key, vr in mapped.params.items()})
    names = ", ".join(f'"{display[i]}"' for i in range(len(model.variables)))
    starts = ", ".join(repr(0.0 if v.start is None else float(v.start)) for v in model.variables)
    inc = f"nh_{model.sources[0][:-2]}.inc"
    inline = "".join(model.generated.values())
    load = _load_inputs(mapped)
    load += [f"    s->v[{vr}] = x[{i}];" for i, vr in enumerate(mapped.states)]
    load += [f"    s->v[{vr}] = p[{keys.index(key)}];" for key, vr in mapped.params.items()]
    head = "double t, const double *x, const double *u, const double *p"
    lines = [_LEAF_SHIM.format(nv=len(model.variables), names=names),
             *(f"#define VR_{v.c_name} {i}u" for i, v in enumerate(model.variables)), *model.defines,
             inline, *(f"#define model_{f} {pre}_model_{f}" for f in ("validate", "start", "outputs", "step")),
             *(("#define NH_WITH_RHS", '#include "nh_rk4.h"') if mapped.method != "exact" else ()),
             f'#include "{inc}"',
             f"static const double {pre}_starts[{len(model.variables)}] = {{{starts}}};",
             f"static void {pre}_load(Instance *s, {head}) {{",
             "    memcpy(s->v, " + pre + "_starts, sizeof s->v);",
             "    s->t_base = 0.0; /* read by model_start only, never called */", "    s->t = t;",
             "    s->owner = NULL;", "    (void)x; (void)u; (void)p;", *load, "}",
             f"void {pre}_output({head}, double *y) {{", "    Instance s;", f"    {pre}_load(&s, t, x, u, p);",
             f"    {pre}_model_outputs(&s);", *(f"    y[{i}] = s.v[{vr}];" for i, vr in enumerate(mapped.outputs)),
             "}", f"void {pre}_update({head}, double *xn) {{", "    Instance s;", f"    {pre}_load(&s, t, x, u, p);",
             "    (void)xn;", *_advance(mapped, pre, dt), "}",
             f"int {pre}_check(const void *owner, const double *p) {{", "    Instance s;",
             f"    static const double zeros[{max(len(leaf.inputs), len(leaf.states), 1)}];",
             f"    {pre}_load(&s, 0.0, zeros, zeros, p);", "    s.owner = owner;",
             f"    return {pre}_model_validate(&s);",
             "}"]
    return {f"{pre}.c": "\n".join(lines) + "\n", inc: (C_ROOT / "models" / model.sources[0]).read_text()}


def registry_prototypes(leaf: Leaf) -> str:
    """The declarations of a law or plant leaf's functions (defined in its own unit, :func:`registry_leaf_c`).

    Parameters
    ----------
    leaf : Leaf
        A leaf of kind "law" or "plant".

    Returns
    -------
    str
        C declarations.
    """
    pre = c_prefix(leaf.name)
    head = "double t, const double *x, const double *u, const double *p"
    return (f"void {pre}_output({head}, double *y);\nvoid {pre}_update({head}, double *xn);\n"
            f"int {pre}_check(const void *owner, const double *p);\n")

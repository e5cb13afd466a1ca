"""C of the LTI and expression leaves of a flattened diagram (:mod:`nonholo_ctrl.fmi.diagram`).

Each leaf becomes ``static void <prefix>_output(const double *x, const double *u, const double *p, double *y)``
and ``<prefix>_update(..., double *xn)``, where ``p`` holds the leaf's scalar parameters in the order of
:attr:`~nonholo_ctrl.fmi.diagram.Leaf.params` (an LTI leaf: A, B, C, D row by row; an expression leaf: its
parameters). The operations are those of the Python reference (:meth:`Leaf.output`, :meth:`Leaf.update`): LTI sums
left to right from 0.0, expression leaves the same :mod:`nonholo_ctrl.straight_line` programs, so C compiled without
contraction (``-ffp-contract=off``) gives the same bits. No FMU packaging here.
"""

from __future__ import annotations

import re

from nonholo_ctrl.fmi.diagram import Diagram, Leaf, scalars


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
        upd = [f"static void {pre}_update({head}, double *xn) {{", "    (void)x; (void)u; (void)p;",
               *_lti_rows(leaf, "xn", "A", "B", len(leaf.states)), "}"]
        return "\n".join(out + upd) + "\n"
    if leaf.kind == "expression":
        k = leaf.info["kernel"]
        consts = ", ".join(repr(c) for c in k.constants) or "0.0"
        arrays = {"_xv": len(k.states), "_uv": len(k.inputs), "_pv": len(k.params), "_kv": len(k.constants)}
        parts = [f"static const double {pre}_k[] = {{{consts}}};",
                 k.output_program.c_function(f"{pre}_output_program", arrays, "_yv"),
                 k.update_program.c_function(f"{pre}_update_program", arrays, "_yv"),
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


#: wheel_gain_error is not here: its Python (numpy's matrix @ u) rounds differently from a C sum of products
_TIMED = ("rate_transition",)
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
    ``p`` is :attr:`~nonholo_ctrl.fmi.diagram.Diagram.parameters` in order. LTI, expression, saturation,
    rate-limiter and rate-transition leaves only (ValueError naming another).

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
    offsets, at = [], 0
    for leaf in diagram.leaves:
        if leaf.kind in ("lti", "expression"):
            parts.append(leaf_c(leaf))
        elif leaf.kind in ("saturation", "rate_limiter"):
            parts.append(_signal_leaf_c(leaf, diagram.dt))
        elif leaf.kind in _TIMED:
            parts.append(_timed_leaf_c(leaf))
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


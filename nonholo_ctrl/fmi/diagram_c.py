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

from nonholo_ctrl.fmi.diagram import Leaf


def c_prefix(name: str) -> str:
    """A C identifier for a block name (other characters as '_', hex-free and stable)."""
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
    """The C functions of one LTI or expression leaf; ValueError for other kinds (not generated yet)."""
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

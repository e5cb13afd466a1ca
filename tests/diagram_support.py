"""Random diagrams for the diagram tests: stable LTI blocks, expression blocks, static blocks, random wiring with
gains, nested interconnections, feedback only through bounded outputs read without feedthrough (no algebraic
loop, nothing diverges)."""

from __future__ import annotations

import control as ct
import numpy as np

from nonholo_ctrl import blocks

DT = 0.01


def _stable(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    radius = max(abs(np.linalg.eigvals(a))) if n else 1.0
    return a / radius * rng.uniform(0.2, 0.85)


def _lti(rng, name: str, n_in: int, n_out: int):
    """A random stable ct.StateSpace of order 0-4 (D zero half of the time), or a SISO TransferFunction."""
    ins, outs = [f"{name}_u{j}" for j in range(n_in)], [f"{name}_y{i}" for i in range(n_out)]
    if n_in == n_out == 1 and rng.random() < 0.3:
        poles = rng.uniform(-0.8, 0.8, size=int(rng.integers(1, 3)))
        num = rng.normal(size=len(poles) + int(rng.integers(0, 2)))
        sys = ct.tf(num, np.poly(poles), DT, inputs=ins, outputs=outs, name=name)
        return sys, bool(len(num) <= len(poles))  # strictly proper: no feedthrough
    order = int(rng.integers(0, 5))
    d = rng.normal(size=(n_out, n_in)) if order == 0 or rng.random() < 0.5 else np.zeros((n_out, n_in))
    sys = ct.ss(_stable(rng, order), rng.normal(size=(order, n_in)), rng.normal(size=(n_out, order)), d, DT,
                inputs=ins, outputs=outs, name=name)
    return sys, not d.any()


_FUNCS = ("sin", "cos", "tanh", "atan")


def _expression(rng, name: str, n_in: int, n_out: int):
    """Random states 0-2 with contracting updates; outputs bounded (tanh) and read-state-only half of the time."""
    n_x = int(rng.integers(0, 3))
    xs, us = [f"{name}_x{i}" for i in range(n_x)], [f"{name}_u{j}" for j in range(n_in)]
    params = {f"p{i}": float(rng.uniform(0.5, 1.5)) for i in range(2)}

    def term(pool):
        f = rng.choice(_FUNCS)
        a, b = (rng.choice(pool) for _ in range(2))
        return f"{rng.uniform(-1, 1):.6f}*{f}({a} - p0*{b}) + {b}**2/(1 + {a}**2 + {b}**2)"

    update = {x: f"{rng.uniform(-0.8, 0.8):.5f}*{x} + 0.3*{term(us + xs)}" for x in xs}
    state_only = bool(xs) and rng.random() < 0.5
    output = [f"tanh(p1*{term(xs if state_only else us + xs)})" for _ in range(n_out)]
    sys = blocks.expression(name, DT, states=xs, inputs=us, outputs=[f"{name}_y{i}" for i in range(n_out)],
                            update=update, output=output, params=params)
    return sys, state_only


def _static(rng, name: str, n_in: int, n_out: int):
    if rng.random() < 0.5:
        sys = blocks.saturation(DT, limits=rng.uniform(0.2, 1.0, size=n_in), signals=[f"{name}_u{j}"
                                for j in range(n_in)], outputs=[f"{name}_y{j}" for j in range(n_in)], name=name)
    else:
        sys = ct.summing_junction([f"{name}_u{j}" for j in range(n_in)], f"{name}_y0", name=name, dt=DT)
    return sys, False


def random_diagram(seed: int) -> tuple[ct.InterconnectedSystem, list[str]]:
    """(diagram, its external input names) for one seed."""
    rng = np.random.default_rng(seed)
    n_blocks = int(rng.integers(4, 8))
    ext = [f"w{k}" for k in range(int(rng.integers(1, 4)))]
    systems, bounded_back = [], []
    for b in range(n_blocks):
        kind = rng.choice(["lti", "expr", "static"], p=[0.45, 0.35, 0.2])
        n_in = int(rng.integers(1, 3))
        n_out = n_in if kind == "static" else int(rng.integers(1, 3))
        make = {"lti": _lti, "expr": _expression, "static": _static}[kind]
        sys, no_feedthrough = make(rng, f"b{b}", n_in, n_out)
        systems.append(sys)
        # a later block may feed this one only through an output that is bounded and read without feedthrough
        bounded_back.append(kind == "expr" and no_feedthrough)
    sources: dict[str, list[tuple[str | None, str, float]]] = {}
    for b, sys in enumerate(systems):
        for u in sys.input_labels:
            terms = []
            for _ in range(int(rng.integers(1, 3))):
                pool = [(None, w) for w in ext]
                pool += [(systems[j].name, y) for j in range(b) for y in systems[j].output_labels]
                pool += [(systems[j].name, y) for j in range(b, n_blocks) if bounded_back[j]
                         for y in systems[j].output_labels]
                src = pool[int(rng.integers(len(pool)))]
                if src not in [t[:2] for t in terms]:
                    terms.append((*src, float(rng.choice([1.0, -1.0, rng.uniform(-1.5, 1.5)]))))
            sources[u] = terms
    return _nest(rng, systems, sources, ext), ext


def _nest(rng, systems, sources, ext) -> ct.InterconnectedSystem:
    """Groups random runs of blocks into interconnections (up to two levels), wiring each input at the lowest
    level that holds all its sources, external inputs at the top."""
    where = {s.name: s.name for s in systems}  # block -> the child of the current level holding it
    wired: set[str] = set()
    level = list(systems)
    for depth in range(2):
        if len(level) < 3 or rng.random() < 0.25:
            break
        start = int(rng.integers(0, len(level) - 1))
        group = _group(level[start:start + 2], sources, where, wired, name=f"g{depth}")
        level = level[:start] + [group] + level[start + 2:]
    ins: dict[str, list] = {}
    conns = []
    for u, terms in sources.items():
        if u in wired:
            continue
        owner = where[u.split("_")[0]]
        outs = [(where[b], y, g) for b, y, g in terms if b is not None]
        if outs:
            conns.append([(owner, u), *outs])
        for b, w, _ in terms:
            if b is None:
                ins.setdefault(w, []).append((owner, u))
    outlist = [(where[s.name], y, float(rng.choice([1.0, rng.uniform(-2, 2)]))) for s in systems
               for y in s.output_labels]
    return ct.interconnect(level, connections=conns or False, inplist=[ins.get(w, []) for w in ext], inputs=ext,
                           outlist=outlist, outputs=[f"out_{y}" for _, y, _ in outlist], name="diagram")


def _group(members, sources, where, wired: set[str], name: str) -> ct.InterconnectedSystem:
    """The interconnection of ``members``: inputs fed from inside only are wired here, the others exposed."""
    inside = {b for b, holder in where.items() if holder in {m.name for m in members}}
    conns, exposed = [], []
    for u, terms in sources.items():
        owner = u.split("_")[0]
        if owner not in inside or u in wired:
            continue
        if all(b is not None and b in inside for b, _, _ in terms):
            conns.append([(where[owner], u), *((where[b], y, g) for b, y, g in terms)])
            wired.add(u)
        else:
            exposed.append((where[owner], u))
    outputs = [(m.name, y) for m in members for y in m.output_labels]
    group = ct.interconnect(members, connections=conns or False, inplist=exposed, inputs=[u for _, u in exposed],
                            outlist=outputs, outputs=[y for _, y in outputs], name=name)
    for b in inside:
        where[b] = name
    return group

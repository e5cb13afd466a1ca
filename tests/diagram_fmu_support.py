"""Diagram FMU tests' helpers: diagrams with our laws and plants around the random ones, a plain C host (FMI 2
and 3, dlopen, no Python in the process), runs of an FMU through fmpy and through the host."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import control as ct
import numpy as np
from diagram_support import random_diagram
from fmpy import read_model_description

from nonholo_ctrl import blocks
from nonholo_ctrl.fmi.host import FmuInstance

DT = 0.01


def with_our_blocks(seed: int) -> ct.InterconnectedSystem:
    """The random diagram of ``seed`` beside a loop of our blocks: a cart (unicycle plant, its step "exact",
    "euler" or "rk4" by seed % 3) measured by the circle law (position deadband 0.05 m; one random output added to
    its x, or for an odd seed the goal taken on inputs, from that output), wheel-gain error, saturation and rate
    limiter back to the cart."""
    inner, _ = random_diagram(seed)
    rng = np.random.default_rng(1000 + seed)
    goal = seed % 2 == 1
    # the deadband keeps the law well conditioned: without it, near the goal alpha = atan2 of the position amplifies
    # the last-bit differences of python-control's BLAS products in the LTI blocks (1/r) to 1e-12 in omega
    law = blocks.circle_stabilizer(DT, k=float(rng.uniform(2, 5)), deadband=0.05, goal_inputs=goal,
                                   inputs=["lx", "ly", "lth", *(("lgx", "lgy", "lgth") if goal else ())],
                                   outputs=["lv", "lw"], name="law")
    wge = blocks.wheel_gain_error(DT, wheel_gains=tuple(rng.uniform(0.8, 1.2, 2)), inputs=["lv", "lw"],
                                  outputs=["ev", "ew"], name="wge")
    sat = blocks.saturation(DT, limits=[1.0, 2.0], signals=["ev", "ew"], outputs=["sv", "sw"], name="sat")
    rl = blocks.rate_limiter(DT, rates=[2.0, 8.0], signals=["sv", "sw"], outputs=["cv", "cw"], name="rl")
    cart = blocks.unicycle(DT, ("exact", "euler", "rk4")[seed % 3], inputs=["cv", "cw"], outputs=["cx", "cy", "cth"],
                           states=["px", "py", "pth"], name="cart")
    first = inner.output_labels[0]
    outs = [*inner.output_labels, "cv", "cw", "cx", "cy", "cth"]
    measured = [[("law", "lx"), ("cart", "cx")], [("law", "lgx"), ("diagram", first, 0.1)],
                [("law", "lgy"), ("diagram", first, -0.1)], [("law", "lgth"), ("diagram", first, 0.2)]] if goal \
        else [[("law", "lx"), ("cart", "cx"), ("diagram", first, 0.1)]]
    return ct.interconnect([inner, law, wge, sat, rl, cart], inputs=list(inner.input_labels), outputs=outs,
                           connections=[*measured, [("law", "ly"), ("cart", "cy")], [("law", "lth"), ("cart", "cth")],
                                        [("wge", "lv"), ("law", "lv")], [("wge", "lw"), ("law", "lw")],
                                        [("sat", "ev"), ("wge", "ev")], [("sat", "ew"), ("wge", "ew")],
                                        [("rl", "sv"), ("sat", "sv")], [("rl", "sw"), ("sat", "sw")],
                                        [("cart", "cv"), ("rl", "cv")], [("cart", "cw"), ("rl", "cw")]],
                           name="mixed")


def initial_state(system: ct.InputOutputSystem, seed: int) -> np.ndarray:
    """Random states in [-0.5, 0.5], the law's terminal-mode states 0 and the cart away from the goal."""
    rng = np.random.default_rng(2000 + seed)
    x0 = rng.uniform(-0.5, 0.5, system.nstates)
    for i, label in enumerate(system.state_labels):
        if label.startswith("law_"):
            x0[i] = 0.0
        if label == "cart_py":
            x0[i] = 1.0
    return x0


def starts(diagram, system: ct.InputOutputSystem, x0: np.ndarray) -> dict[str, float]:
    """The FMU's ``<block>.<state>_start`` values for python-control's initial state ``x0``."""
    return dict(zip(diagram.starts, map(float, x0), strict=True))


def reference(system: ct.InputOutputSystem, u: np.ndarray, x0: np.ndarray, params=None) -> np.ndarray:
    """ct.input_output_response at t_k = k dt: outputs (n_outputs, n_steps)."""
    time = system.dt * np.arange(u.shape[1])
    resp = ct.input_output_response(system, time, u, initial_state=x0, params=params or {})
    return np.asarray(resp.outputs).reshape(system.noutputs, u.shape[1])


def run_fmpy(path: Path, inputs: list[str], outputs: list[str], u: np.ndarray, init: dict[str, float]) -> np.ndarray:
    """The FMU (fmpy) stepped over the columns of ``u``: outputs (n_outputs, n_steps) at every communication
    point, after setting that point's inputs."""
    inst = FmuInstance(path, init=init)
    try:
        out = np.zeros((len(outputs), u.shape[1]))
        for k in range(u.shape[1]):
            if inputs:
                inst.set_many(inputs, u[:, k])
            out[:, k] = inst.get(*outputs)
            inst.step()
        return out
    finally:
        inst.free()


HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#if FMI == 2
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...) {
    (void)e; (void)cat; fprintf(stderr, "[%s %d] %s\n", name, (int)s, msg);
}
#else
#include "fmi3Functions.h"
static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String cat, fmi3String msg) {
    (void)e; (void)cat; fprintf(stderr, "[%d] %s\n", (int)s, msg);
}
#endif
#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "no %s\n", #f); return 2; }
/* argv: so token dt steps n_in n_out n_init, then the value references (inputs, outputs, initial values); stdin:
   the n_init initial values, then steps rows of n_in inputs. Prints one row of outputs per communication point. */
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    double dt = atof(argv[3]), *u, *y, *v;
    int i, k, steps = atoi(argv[4]), n_in = atoi(argv[5]), n_out = atoi(argv[6]), n_init = atoi(argv[7]);
    unsigned int *vin, *vout, *vinit;
    if (!lib || argc != 8 + n_in + n_out + n_init) { fprintf(stderr, "usage\n"); return 2; }
    vin = calloc(n_in + 1, sizeof *vin); vout = calloc(n_out + 1, sizeof *vout);
    vinit = calloc(n_init + 1, sizeof *vinit);
    u = calloc(n_in + 1, sizeof *u); y = calloc(n_out + 1, sizeof *y); v = calloc(n_init + 1, sizeof *v);
    for (i = 0; i < n_in; i++) vin[i] = (unsigned int)atoi(argv[8 + i]);
    for (i = 0; i < n_out; i++) vout[i] = (unsigned int)atoi(argv[8 + n_in + i]);
    for (i = 0; i < n_init; i++) vinit[i] = (unsigned int)atoi(argv[8 + n_in + n_out + i]);
    for (i = 0; i < n_init; i++) if (scanf("%lf", &v[i]) != 1) return 5;
#if FMI == 2
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep) LOAD(fmi2FreeInstance)
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0) || fmi2EnterInitializationMode(c) ||
        fmi2SetReal(c, vinit, n_init, v) || fmi2ExitInitializationMode(c)) return 3;
#else
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3EnterInitializationMode) LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3SetFloat64) LOAD(fmi3GetFloat64) LOAD(fmi3DoStep) LOAD(fmi3FreeInstance)
    fmi3Instance c = fmi3InstantiateCoSimulation("host", argv[2], "", fmi3False, fmi3False, fmi3False, fmi3False,
                                                 NULL, 0, NULL, logger, NULL);
    if (!c || fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) ||
        fmi3SetFloat64(c, vinit, n_init, v, n_init) || fmi3ExitInitializationMode(c)) return 3;
#endif
    for (k = 0; k < steps; k++) {
        for (i = 0; i < n_in; i++) if (scanf("%lf", &u[i]) != 1) return 5;
#if FMI == 2
        if (fmi2SetReal(c, vin, n_in, u) || fmi2GetReal(c, vout, n_out, y) || fmi2DoStep(c, k * dt, dt, fmi2True))
            return 4;
#else
        if (fmi3SetFloat64(c, vin, n_in, u, n_in) || fmi3GetFloat64(c, vout, n_out, y, n_out) ||
            fmi3DoStep(c, k * dt, dt, fmi3True, &event, &terminate, &early, &last))
            return 4;
#endif
        for (i = 0; i < n_out; i++) printf("%.17g%c", y[i], i + 1 < n_out ? ' ' : '\n');
    }
#if FMI == 2
    fmi2FreeInstance(c);
#else
    fmi3FreeInstance(c);
#endif
    return 0;
}
"""


def run_c_host(path: Path, folder: Path, inputs: list[str], outputs: list[str], u: np.ndarray,
               init: dict[str, float]) -> np.ndarray:
    """The FMU stepped by the plain C host: outputs (n_outputs, n_steps)."""
    md = read_model_description(str(path))
    version = int(md.fmiVersion[0])
    with zipfile.ZipFile(path) as zf:
        zf.extractall(folder / "fmu")
    (folder / "host.c").write_text(HOST)
    exe = folder / "host"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-DFMI={version}", "-I",
                    str(folder / "fmu" / "sources"), str(folder / "host.c"), "-o", str(exe), "-ldl"], check=True,
                   capture_output=True, timeout=120)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    token = md.guid if version == 2 else md.instantiationToken
    ident = md.coSimulation.modelIdentifier
    so = folder / "fmu" / "binaries" / ("linux64" if version == 2 else "x86_64-linux") / f"{ident}.so"
    args = [str(exe), str(so), token, repr(DT), str(u.shape[1]), str(len(inputs)), str(len(outputs)), str(len(init)),
            *(str(vr[n]) for n in (*inputs, *outputs, *init))]
    stdin = " ".join(repr(float(v)) for v in init.values()) + "\n" + \
        "\n".join(" ".join(repr(float(x)) for x in u[:, k]) for k in range(u.shape[1])) + "\n"
    proc = subprocess.run(args, input=stdin, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return np.loadtxt(proc.stdout.splitlines(), ndmin=2).T

"""Dependencies measured on an FMU's compiled C by perturbation, and read from its ModelStructure."""

from __future__ import annotations

import itertools

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def declared(path) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(outputs, initial unknowns): output name -> names it depends on, as the modelDescription.xml says."""
    md = read_model_description(str(path))

    def table(unknowns):
        out = {}
        for u in unknowns:
            assert u.dependencies is not None, f"{u.variable.name} has no dependencies attribute"
            out[u.variable.name] = {d.name for d in u.dependencies}
        return out

    return table(md.outputs), table(md.initialUnknowns)


#: how a value is changed: a small step up, a large step up, a shrink (positive values stay positive)
CHANGES = ((1.0 + 1e-3, 1e-3), (1.7, 1.0), (0.05, 0.0))


def _perturbed(value: float, name: str, change: tuple[float, float]) -> float:
    if name == "norm":  # 1 or 2
        return 3.0 - value
    factor, offset = change
    return value * factor + offset


class _Probe:
    """One FMI 2.0 instance driven through fmpy (reset between runs)."""

    def __init__(self, path):
        self.md = read_model_description(str(path))
        self.unzip = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        var = {v.name: v for v in self.md.modelVariables}
        self.inputs = [n for n, v in var.items() if v.causality == "input"]
        self.outputs = [n for n, v in var.items() if v.causality == "output"]
        self.params = [n for n, v in var.items() if v.causality == "parameter"]
        self.start = {n: float(v.start) for n, v in var.items() if v.start is not None}
        self.dt = float(self.md.defaultExperiment.stepSize)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="probe")
        self.slave.instantiate()

    def _vr(self, names):
        return [self.vr[n] for n in names]

    def initial(self, values: dict[str, float], t0: float) -> np.ndarray | None:
        """Outputs in initialization mode at ``t0`` with ``values`` set; None where the FMU refuses them."""
        s = self.slave
        s.reset()
        self.t0 = t0
        s.setupExperiment(startTime=t0)
        s.enterInitializationMode()
        try:
            s.setReal(self._vr(values), list(values.values()))
            return np.array(s.getReal(self._vr(self.outputs)))
        except Exception:  # an FMI Error status (a value the FMU refuses)
            return None

    def stepped(self, values: dict[str, float], t0: float, inputs: list[dict[str, float]]) -> np.ndarray | None:
        """Initialise with ``values``, step once per element of ``inputs`` (all but the last), then set the last
        and return the outputs; None where the FMU refuses."""
        if self.initial(values, t0) is None:
            return None
        s = self.slave
        try:
            s.exitInitializationMode()
            for k, u in enumerate(inputs[:-1]):
                s.setReal(self._vr(u), list(u.values()))
                s.doStep(currentCommunicationPoint=t0 + k * self.dt, communicationStepSize=self.dt)
            s.setReal(self._vr(inputs[-1]), list(inputs[-1].values()))
            return np.array(s.getReal(self._vr(self.outputs)))
        except Exception:
            return None

    def close(self):
        import shutil

        self.slave.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def _changed(base, other, outputs) -> set[str]:
    if base is None or other is None:
        return set()
    return {o for o, a, b in zip(outputs, base, other, strict=True) if a != b}


def measured(path, samples: int = 24, seed: int = 0) -> tuple[dict[str, set[str]], dict[str, set[str]], set[str]]:
    """(outputs, initial unknowns, unmeasurable): what each output's value changes with when one input (step
    mode) or one input or parameter (initialization mode) is perturbed, over random inputs near and far from the
    start values; the names whose perturbation the FMU refused everywhere."""
    p = _Probe(path)
    rng = np.random.default_rng(seed)
    out_deps = {o: set() for o in p.outputs}
    init_deps = {o: set() for o in p.outputs}
    refused = set(p.inputs + p.params)
    try:
        for i in range(samples):
            scale = (1e-3, 0.3, 1.0, 2.0)[i % 4]
            inputs = {n: p.start.get(n, 0.0) + scale * rng.uniform(-1, 1) for n in p.inputs}
            values = {n: p.start[n] for n in p.params}
            for n in p.params:
                if n.endswith("_start"):
                    values[n] = scale * rng.uniform(-1, 1)
            t0 = 0.0 if i % 3 == 0 else float(rng.uniform(0, 20))
            base = p.initial({**values, **inputs}, t0)
            for n, change in itertools.product(p.inputs + p.params, CHANGES):
                both = {**values, **inputs}
                both[n] = _perturbed(both[n], n, change)
                other = p.initial(both, t0)
                if other is not None:
                    refused.discard(n)
                for o in _changed(base, other, p.outputs):
                    init_deps[o].add(n)
            history = [{n: p.start.get(n, 0.0) + scale * rng.uniform(-1, 1) for n in p.inputs}
                       for _ in range(1 + i % 4)]
            base = p.stepped(values, t0, history)
            for n, change in itertools.product(p.inputs, CHANGES):
                last = dict(history[-1])
                last[n] = _perturbed(last[n], n, change)
                for o in _changed(base, p.stepped(values, t0, [*history[:-1], last]), p.outputs):
                    out_deps[o].add(n)
    finally:
        p.close()
    return out_deps, init_deps, refused

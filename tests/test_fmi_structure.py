"""ModelStructure of every FMU we export: the declared dependencies against the ones measured on the compiled C,
and a Gauss-Seidel initialisation order of our closed loops from the XML alone (no algebraic loop)."""

import graphlib

import pytest
from fmi_dependencies import declared, measured
from fmi_support import EXPORTS, VARIANTS, VERSIONS

ALL = sorted(EXPORTS) + sorted(VARIANTS)
#: knowns an initial output reads only after a switch at the first sample, which these exports' starts never
#: trigger (the path follower's p_0 is never within its tolerance at t0): declared, not measurable here
BRANCH_ONLY = {"path_follower": {"gamma", "lam", "deadband"}}
#: laws whose initial outputs are not compared one by one: the path follower (BRANCH_ONLY) and the trailer law,
#: whose (v0, omega) is scaled by one factor (the curvature kept), so that v0 reads omega's gains only where the
#: turn-rate bound is active
SHARED_BOUND = {"path_follower", "trailer"}


def _model(name):
    return VARIANTS[name][0] if name in VARIANTS else name


@pytest.fixture(scope="module")
def measurements(fmus):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = measured(fmus[name, 2])
        return cache[name]

    return get


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_declared_dependencies_equal_measured(fmus, measurements, name, version):
    """Perturbing each input (step mode) and each input and parameter (initialization mode) over 24 random states,
    start times and step counts changes only outputs that declare it, every declared known changes some output,
    and for the plants and the laws but two each output's measured set equals its declared one."""
    out_decl, init_decl = declared(fmus[name, version])
    out_meas, init_meas, refused = measurements(name)
    assert refused == set()
    assert set(out_decl) == set(out_meas) == set(init_decl)
    for o in out_decl:
        assert out_meas[o] <= out_decl[o], (o, out_meas[o] - out_decl[o])
        assert init_meas[o] <= init_decl[o], (o, init_meas[o] - init_decl[o])
    # per known: a declared dependency is one the C shows for some output (the laws' outputs: every input)
    used = set().union(*out_meas.values())
    assert used == set().union(*out_decl.values())
    init_used = set().union(*init_meas.values()) | BRANCH_ONLY.get(_model(name), set())
    assert init_used == set().union(*init_decl.values())
    if _model(name) in ("unicycle", "dynamic_unicycle", "car_trailers", "chained_system"):
        assert init_meas == init_decl and all(not d for d in out_decl.values())
    elif _model(name) not in SHARED_BOUND:  # every law output: exactly what it reads
        assert init_meas == init_decl and out_meas == out_decl


LOOPS = [("circle", "unicycle"), ("polar", "unicycle"), ("pomet", "unicycle"), ("path_follower", "unicycle"),
         ("circle", "dynamic_unicycle"), ("trailer", "car_trailers"), ("trailer2", "car_trailers"),
         ("chained", "chained_system4"), ("teel_murray_walsh", "chained_system4")]



def initialization_order(parts: dict[str, tuple[dict, dict]]) -> list[tuple[str, str]]:
    """A Gauss-Seidel order of the initial unknowns of connected FMUs (outputs feed inputs of the same name in
    the other FMUs), from their InitialUnknowns; graphlib.CycleError on an algebraic loop."""
    graph = {}
    outputs = {o: fmu for fmu, (_, init) in parts.items() for o in init}
    for fmu, (_, init) in parts.items():
        for o, deps in init.items():
            graph[(fmu, o)] = {(outputs[d], d) for d in deps if d in outputs and outputs[d] != fmu}
    return list(graphlib.TopologicalSorter(graph).static_order())


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize(("law", "plant"), LOOPS)
def test_closed_loops_initialise_without_algebraic_loop(fmus, law, plant, version):
    """The loop's dependency graph at initialization is acyclic: the plant's outputs first (from their
    <state>_start), then the law's; with the pre-issue-21 XML (plant outputs on every known) it is cyclic."""
    parts = {"law": declared(fmus[law, version]), "plant": declared(fmus[plant, version])}
    law_out, plant_out = set(parts["law"][1]), set(parts["plant"][1])
    law_in = set().union(*parts["law"][0].values())
    assert law_in <= plant_out  # every law input is a plant output (connected by name)
    order = initialization_order(parts)
    assert {o for f, o in order if f == "plant"} == plant_out and {o for f, o in order if f == "law"} == law_out
    first_law = min(i for i, (f, _) in enumerate(order) if f == "law")
    assert all(f == "plant" for f, _ in order[:first_law]) and len(order[:first_law]) == len(plant_out)
    # the same plant read as FMI 2.0 reads a missing dependencies attribute: on every known (incl. the law's
    # outputs connected to its inputs) -> the loop the issue found in OMSimulator
    everything = {o: set(parts["law"][1]) for o in plant_out}
    with pytest.raises(graphlib.CycleError):
        initialization_order({"law": parts["law"], "plant": (parts["plant"][0], everything)})

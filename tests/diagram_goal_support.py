"""A diagram of the blocks a diagram FMU exports beyond exact plants and goals given as parameters: every law with
a goal taken on inputs (``goal_inputs=True``) closing a loop with a plant integrated by "euler" or "rk4", the other
plant/method pairs driven from outside, and the path follower on an exact cart (for runs from t0 != 0). The parts
are independent, so any subset of them is the same diagram restricted to those blocks."""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np

from nonholo_ctrl import blocks

DT = 0.01
CORRIDOR = dict(points=[(1, 1, np.pi / 2), (1, 2, np.pi / 2), (2, 3, 0)], speeds=[0, 0.5], tolerances=[0.001, 0.01])
#: the goal laws: name -> (factory, the plant it drives, that plant's method, number of trailers)
LOOPS = {"gc": (blocks.circle_stabilizer, blocks.unicycle, "euler", 0),
         "gp": (blocks.polar_stabilizer, blocks.unicycle, "rk4", 0),
         "gm": (blocks.pomet_stabilizer, blocks.dynamic_unicycle, "euler", 0),
         "gt": (blocks.trailer_stabilizer, blocks.car_trailers, "rk4", 1)}
#: the plants driven by the diagram's inputs: name -> (factory, method, structural arguments)
OPEN = {"od": (blocks.dynamic_unicycle, "rk4", ()), "ot": (blocks.car_trailers, "euler", ([0.8, 1.2],)),
        "o3": (blocks.chained_system, "euler", (3,)), "o6": (blocks.chained_system, "rk4", (6,))}
PARTS = (*LOOPS, *OPEN, "pf")
#: the plant blocks of the loops and the open plants: (block name, method)
INTEGRATED = tuple((f"{n}_plant", v[2]) for n, v in LOOPS.items()) + tuple((f"{n}_plant", v[1])
                                                                           for n, v in OPEN.items())


def _pieces(plant) -> dict[str, int]:
    """The RK4 models' own step in 3 pieces: "exact" is then not the block's "rk4" (one piece)."""
    return {"substeps": 3} if plant in (blocks.dynamic_unicycle, blocks.car_trailers) else {}


def _pose(name: str, trailers: int) -> list[str]:
    return [f"{name}_x", f"{name}_y", *(f"{name}_th{i}" for i in range(trailers + 1))]


def goal_diagram(parts: Sequence[str] = PARTS, method: str | None = None) -> ct.InterconnectedSystem:
    """The diagram of ``parts`` (of :data:`PARTS`): inputs the goals ``<law>_g{x,y,th}`` and the open plants'
    inputs, outputs every command and every plant output (python-control connects the signals by name); every
    plant integrated by ``method`` if given."""
    systems, inputs, outputs = [], [], []
    for name in parts:
        if name in LOOPS:
            law, plant, how, trailers = LOOPS[name]
            pose, cmd, goal = _pose(name, trailers), [f"{name}_v", f"{name}_w"], [f"{name}_g{s}" for s in "xy"]
            goal.append(f"{name}_gth")
            args = ([1.0],) if trailers else ()
            systems += [law(*args, dt=DT, goal_inputs=True, inputs=pose + goal, outputs=cmd, name=name),
                        plant(*args, DT, method or how, inputs=cmd, outputs=pose, name=f"{name}_plant",
                              **_pieces(plant))]
            inputs += goal
            outputs += cmd + pose
        elif name in OPEN:
            plant, how, args = OPEN[name]
            labels = plant(*args, DT)
            p = plant(*args, DT, method or how, name=f"{name}_plant", **_pieces(plant),
                      inputs=[f"{name}_{s}" for s in labels.input_labels],
                      outputs=[f"{name}_{s}" for s in labels.output_labels])
            systems.append(p)
            inputs += list(p.input_labels)
            outputs += list(p.output_labels)
        else:
            pose = ["pf_x", "pf_y", "pf_th0"]
            systems += [blocks.path_follower(**CORRIDOR, dt=DT, inputs=pose, outputs=["pf_v", "pf_w"], name="pf"),
                        blocks.unicycle(DT, inputs=["pf_v", "pf_w"], outputs=pose, name="pf_cart")]
            outputs += ["pf_v", "pf_w", *pose]
    return ct.interconnect(systems, inputs=inputs, outputs=outputs, name="goals")


def goal_case(n: int, t0: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(initial state, inputs (n_inputs, n)) of the whole :func:`goal_diagram` from time ``t0``: the carts 0.5-1.5 m
    from the origin, the path follower started at t0, goals that jump every 125 steps (headings within 0.3 rad for
    the trailer), the open plants' inputs random at every step."""
    system = goal_diagram()
    rng = np.random.default_rng(seed)
    x0 = np.zeros(system.nstates)
    for i, label in enumerate(system.state_labels):
        if "_plant_" in label and label.endswith(("_x", "_y")):
            x0[i] = rng.choice([-1, 1]) * rng.uniform(0.5, 1.5)
        if label in ("pf_cart_x", "pf_cart_y"):
            x0[i] = 0.5
        if label in ("pf_t_switch", "pf_t_start", "pf_t_correction"):
            x0[i] = t0  # PathFollower.initial_state(q0, t0)
    u = np.zeros((system.ninputs, n))
    for j, label in enumerate(system.input_labels):
        if "_g" in label:
            span = 0.3 if label == "gt_gth" else (np.pi / 2 if label.endswith("th") else 0.5)
            u[j] = np.repeat(rng.uniform(-span, span, n // 125 + 1), 125)[:n]
        else:  # RK4 is exact for the chained system of n <= 5: a larger input shows its error at n = 6
            u[j] = rng.uniform(-1.0, 1.0, n) * (3.0 if label.startswith("o6") else 1.0)
    return x0, u


def restricted(system: ct.InterconnectedSystem, part: ct.InterconnectedSystem, x0: np.ndarray, u: np.ndarray) \
        -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The initial state and inputs of the whole diagram restricted to the sub-diagram ``part``, and the rows of the
    whole diagram's outputs that ``part`` has."""
    states = [system.state_labels.index(s) for s in part.state_labels]
    ins = [system.input_labels.index(s) for s in part.input_labels]
    return x0[states], u[ins], [system.output_labels.index(s) for s in part.output_labels]

"""Gain design (3.45) and the baseline laws."""

import numpy as np
import pytest

from nonholo_ctrl import Unicycle, simulate
from nonholo_ctrl.laws.baselines import PolarStabilizer, PometStabilizer
from nonholo_ctrl.laws.design import design_gains, gamma_bound


def test_design_gains_reproduces_thesis_example():
    g = design_gains(5, 1, 0.01, 0.01)
    assert abs(g.k - 4.6) < 0.05 and abs(g.gamma - 1.3) < 0.05
    # the optimum is at epsilon = 0.028 (printed as 0.28): check it is a minimum of (3.45) on a grid
    eps = np.linspace(0.001, 0.9, 5000)
    grid = gamma_bound(eps, g.k, 5, 0.01)
    assert g.gamma <= grid.min() + 1e-9
    assert g.epsilon == pytest.approx(0.028, abs=0.001)


def test_designed_gains_meet_the_specification():
    """With the designed gains a(T_a)/a(0) <= n_a and alpha(T_alpha)/alpha(0) <= n_alpha in closed loop."""
    g = design_gains(5, 1, 0.01, 0.01)
    from nonholo_ctrl import CircleStabilizer
    starts = np.array([[-0.05, 1, np.pi / 2], [1, 0, np.pi - 1e-3], [0.5, 0.5, -2.5]])
    res = simulate(Unicycle(), CircleStabilizer.as_printed(g.gamma, g.k), starts, 5.0, 1e-3, method="rk4",
                   feedback="continuous")
    assert np.all(np.abs(res.a[-1] / res.a[0]) <= 0.01)
    i1 = np.argmin(np.abs(res.time - 1.0))
    assert np.all(np.abs(res.alpha[i1] / res.alpha[0]) <= 0.0101)


@pytest.mark.parametrize("args, name", [((0, 1, 0.01, 0.01), "T_a"), ((5, 1, 1.5, 0.01), "n_a"),
                                        ((5, -1, 0.01, 0.01), "T_alpha"), ((5, 1, 0.01, 0.0), "n_alpha"),
                                        ((0.1, 1, 0.01, 0.01), "T_a")])
def test_design_bad_input(args, name):
    with pytest.raises(ValueError, match=name):
        design_gains(*args)


def test_pomet_law_printed_form():
    law = PometStabilizer(40.0, 2.1)
    q = np.array([0.3, -0.4, 0.5])
    t = 0.7
    x, y, th = q
    a, lam = 2.1, 40.0
    u2 = -a * np.cos(th / a) * np.sin(th / a) + a * lam * np.cos(th / a) ** 2 * (
        -y * (np.sin(t) - np.cos(t)) - (y * np.sin(th) + x * np.cos(th)) * np.cos(t) * np.sin(th))
    v, w = law(q, t)
    assert v == pytest.approx(-y * np.sin(th) - x * np.cos(th)) and w == pytest.approx(u2)
    with pytest.raises(ValueError, match="a"):
        PometStabilizer(a=2.0)


def test_pomet_is_slow_and_polar_branches():
    res = simulate(Unicycle(), PometStabilizer(), [-0.05, 1, np.pi / 2], 10.0, 0.005, method="euler")
    assert np.linalg.norm(res.states[-1]) > 1e-2  # the circle law is at 1e-5 here
    polar = PolarStabilizer()
    v, _ = polar([1.0, 0.0, 0.0])  # goal behind: drives backwards
    assert v == pytest.approx(-9.0)
    v, w = polar([-1.0, 0.0, 0.0])  # goal ahead, aligned: straight forward
    assert v == pytest.approx(9.0) and w == pytest.approx(0.0)
    vr, wr = PolarStabilizer(reverse="reflect")([1.0, 0.0, 0.0])
    assert vr == pytest.approx(-9.0) and wr == pytest.approx(0.0)
    for kwargs, name in [({"k_beta": 1.0}, "k_beta"), ({"k_alpha": 1.0}, "k_alpha"), ({"reverse": "x"}, "reverse"),
                         ({"k_rho": 0}, "k_rho")]:
        with pytest.raises(ValueError, match=name):
            PolarStabilizer(**kwargs)

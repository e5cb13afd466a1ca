"""Car with n trailers (5.1) and its chained form (Theorem 5.1)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from nonholo_ctrl import chained_form as cf
from nonholo_ctrl.models.car_trailers import CarTrailers

LENGTHS = {1: (1.0,), 2: (1.0, 0.7), 3: (0.8, 1.2, 0.6)}


def random_state(rng, n, spread=0.6, batch=()):
    """States with relative angles (and theta_n) in +-spread: inside the domain."""
    a = rng.uniform(-spread, spread, batch + (n + 1,))  # a_1..a_{n+1}
    th = np.cumsum(a[..., ::-1], axis=-1)[..., ::-1]  # theta_{m-1} = a_m + ... + a_{n+1}
    return np.concatenate([rng.normal(size=batch + (2,)), th], axis=-1)


def test_unit_speeds_and_axles():
    plant = CarTrailers(LENGTHS[3])
    rng = np.random.default_rng(1)
    q = random_state(rng, 3, batch=(5,))
    v = plant.unit_speeds(q, 2.0)
    th = q[:, 2:]
    expected = [np.full(5, 2.0)]
    for i in range(1, 4):
        expected.append(expected[-1] * np.cos(th[:, i - 1] - th[:, i]))
    np.testing.assert_allclose(v, np.stack(expected, -1), rtol=1e-14)
    axles = plant.axle_positions(q)
    assert axles.shape == (5, 4, 2)
    np.testing.assert_allclose(axles[:, 3], q[:, :2])
    gaps = np.linalg.norm(axles[:, :-1] - axles[:, 1:], axis=-1)
    np.testing.assert_allclose(gaps, np.broadcast_to(LENGTHS[3], (5, 3)), rtol=1e-14)


def test_rolling_constraints_hold_for_every_unit():
    """(5.3): sin(theta_i) x_i' - cos(theta_i) y_i' = 0 for the car and each trailer, and |axle_i'| = |v_i|."""
    plant = CarTrailers(LENGTHS[3])
    rng = np.random.default_rng(2)
    q = random_state(rng, 3, batch=(20,))
    nu = rng.normal(size=(20, 2))
    qd = plant.f(0.0, q, nu)
    h = 1e-6
    vel = (plant.axle_positions(q + h * qd) - plant.axle_positions(q - h * qd)) / (2 * h)
    th = q[:, 2:]
    lateral = np.sin(th) * vel[..., 0] - np.cos(th) * vel[..., 1]
    assert np.abs(lateral).max() < 1e-8
    speed = np.cos(th) * vel[..., 0] + np.sin(th) * vel[..., 1]
    np.testing.assert_allclose(speed, plant.unit_speeds(q, nu[:, 0]), atol=1e-8)


def test_domain_margin():
    plant = CarTrailers((1.0, 1.0))
    q = np.array([[0, 0, 0.0, 0.0, 0.0], [0, 0, 2.0, 0.2, 0.1], [0, 0, 0.0, 0.0, 1.7]])
    np.testing.assert_allclose(plant.domain_margin(q), [1.0, np.cos(1.8), np.cos(1.7)])
    assert plant.in_domain(q).tolist() == [True, False, False]


def test_rk4_step_converges():
    plant = CarTrailers(LENGTHS[2])
    q0 = np.array([0.0, 0.0, 0.3, 0.1, -0.1])
    nu = np.array([1.0, 0.4])
    ref = solve_ivp(lambda t, q: plant.f(t, q, nu), (0, 0.5), q0, rtol=1e-13, atol=1e-13, method="DOP853").y[:, -1]
    err = [np.abs(CarTrailers(LENGTHS[2], substeps=s).step(0.0, q0, nu, 0.5) - ref).max() for s in (10, 100)]
    assert err[1] < 1e-10
    assert err[0] / err[1] > 5e3  # fourth order


@pytest.mark.parametrize("n", [1, 2, 3])
def test_chained_equations_along_random_inputs(n):
    """xi(t) = F(z(t)) obeys the chained system with u = G(z) nu, to integration accuracy."""
    plant = CarTrailers(LENGTHS[n])
    rng = np.random.default_rng(10 + n)
    amp, freq, phase = rng.uniform(0.05, 0.15, (2, 3)), rng.uniform(0.5, 2.0, (2, 3)), rng.uniform(0, 6, (2, 3))

    def nu_of(t):  # mostly forward driving with a wiggling steering rate
        return np.array([0.5, 0.0]) + (amp * np.sin(freq * t + phase)).sum(axis=1)

    q0 = random_state(rng, n, spread=0.3)
    xi0 = plant.to_chained(q0)

    def rhs(t, w):
        q, xi = w[: n + 3], w[n + 3 :]
        nu = nu_of(t)
        u = plant.inputs_to_chained(q, nu)
        return np.concatenate([plant.f(t, q, nu), u, xi[1:-1] * u[0]])

    sol = solve_ivp(rhs, (0.0, 6.0), np.concatenate([q0, xi0]), rtol=1e-11, atol=1e-12, dense_output=True)
    t = np.linspace(0, 6.0, 61)
    w = sol.sol(t).T
    q, xi_chained = w[:, : n + 3], w[:, n + 3 :]
    assert plant.domain_margin(q).min() > 0.3  # the run stays well inside the domain
    xi_mapped = plant.to_chained(q)
    scale = 1.0 + np.abs(xi_mapped).max()
    assert np.abs(xi_mapped - xi_chained).max() < 1e-8 * scale
    assert np.abs(xi_mapped - xi0).max() > 0.05  # the test moved the system


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_round_trips(n, seed):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.5, 2.0, n)
    q = random_state(rng, n, spread=0.9, batch=(8,))
    nu = rng.normal(size=(8, 2))
    np.testing.assert_allclose(cf.from_chained(cf.to_chained(q, d), d), q, rtol=0, atol=1e-10)
    back = cf.inputs_from_chained(q, cf.inputs_to_chained(q, nu, d), d)
    np.testing.assert_allclose(back, nu, rtol=0, atol=1e-10)


def test_from_chained_is_onto_the_domain():
    """Any xi in R^(n+3) maps back into the domain, and F(F^-1(xi)) = xi."""
    rng = np.random.default_rng(3)
    d = LENGTHS[3]
    xi = rng.normal(scale=3.0, size=(50, 6))
    q = cf.from_chained(xi, d)
    assert cf.domain_margin(q, 3).min() > 0.0
    np.testing.assert_allclose(cf.to_chained(q, d), xi, rtol=1e-10, atol=1e-10)


def _trig_literal(n):
    """Theorem 5.1 written directly with sympy trig functions (small n only), as an independent derivation."""
    th = sp.symbols(f"theta0:{n + 1}")
    d = sp.symbols(f"d1:{n + 1}", positive=True)
    ext = (*th, 0)

    def p(i):
        return sp.Mul(*[sp.cos(ext[j] - ext[j + 1]) for j in range(i, n + 1)])

    def c(i):  # first form of (5.20)
        return sp.Mul(*[sp.cos(ext[j - 1] - ext[j]) ** (j - i + 3) * d[n + i - j - 1] for j in range(i, n + 2)])

    f = {i: sp.tan(th[i - 1] - th[i]) / (d[i - 1] * p(i)) for i in range(1, n + 1)}
    xi = {n + 2: sp.tan(th[n]), n + 1: sp.tan(th[n - 1] - th[n]) / (d[n - 1] * sp.cos(th[n]) ** 3)}
    for i in range(n, 1, -1):
        xi[i] = sp.tan(th[i - 2] - th[i - 1]) / c(i) + sum(sp.diff(xi[i + 1], th[j]) * f[j] for j in range(i, n + 1))
    tau1 = sum(sp.diff(xi[2], th[j]) * f[j] for j in range(1, n + 1))
    j22 = 1 / (sp.cos(th[0] - th[1]) ** 2 * c(2))
    funcs = sp.lambdify((*th, *d), [xi[i] for i in range(2, n + 3)] + [tau1, j22, p(0)])
    return funcs


@pytest.mark.parametrize("n", [1, 2, 3])
def test_polynomial_derivation_matches_trig_form(n):
    """The (T, R) polynomial derivation equals (5.14)-(5.23) in trig form, with c_i by the first form of (5.20)
    and the diagonal J_22 = 1/(cos^2(theta_0 - theta_1) c_2) of the proof."""
    rng = np.random.default_rng(n)
    d = tuple(rng.uniform(0.5, 2.0, n))
    q = random_state(rng, n, batch=(10,))
    ref = _trig_literal(n)(*[q[:, 2 + i] for i in range(n + 1)], *d)
    xi = cf.to_chained(q, d)
    np.testing.assert_allclose(xi[:, 1:-1], np.stack(ref[: n + 1], -1), rtol=1e-11)
    p0, tau1, j22 = cf.input_map(q, d)
    np.testing.assert_allclose(tau1, ref[n + 1], rtol=1e-11)
    np.testing.assert_allclose(j22, ref[n + 2], rtol=1e-11)
    np.testing.assert_allclose(p0, ref[n + 3], rtol=1e-12)


def test_derivation_is_cached_and_handles_six_trailers():
    der = cf.derivation(6)
    assert cf.derivation(6) is der
    rng = np.random.default_rng(6)
    d = rng.uniform(0.8, 1.5, 6)
    q = random_state(rng, 6, spread=0.3, batch=(4,))
    np.testing.assert_allclose(cf.from_chained(cf.to_chained(q, d), d), q, atol=1e-10)


@pytest.mark.parametrize("lengths", [(1.0, 0.0), (-1.0,), (), (1.0, float("nan"))])
def test_bad_lengths(lengths):
    with pytest.raises(ValueError, match="lengths"):
        CarTrailers(lengths)


def test_bad_states():
    plant = CarTrailers((1.0, 1.0))
    with pytest.raises(ValueError, match="margin"):
        plant.to_chained([0.0, 0.0, 0.0, 0.0, 1.6])
    with pytest.raises(ValueError, match="margin"):
        plant.inputs_from_chained([0.0, 0.0, 2.0, 0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="q"):
        plant.to_chained([0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="xi"):
        plant.from_chained([0.0, 0.0, np.inf, 0.0, 0.0])
    with pytest.raises(ValueError, match="nu"):
        plant.inputs_to_chained([0.0] * 5, [np.nan, 0.0])
    with pytest.raises(ValueError, match="shape"):
        plant.to_chained([0.0] * 4)

"""Chained system (6.10), the K-exponential law (6.11)-(6.59) and the Teel-Murray-Walsh baseline (6.86)-(6.87)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from nonholo_ctrl.experiments.chapter6 import envelope_rate, switching_rates, thesis_run, tmw_run
from nonholo_ctrl.laws.chained import ChainedStabilizer, default_f, eta_default, p4_constants
from nonholo_ctrl.laws.chained_symbolic import chained_law, chained_law_literal
from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
from nonholo_ctrl.models.chained import ChainedSystem
from nonholo_ctrl.models.integrators import rk4_step
from nonholo_ctrl.simulate import simulate


def printed_u2(f0, f1, f2, x2, x3, x4, k, lam):
    """u2 exactly as printed in section 6.7 (n = 4, lambda_2 = lambda_3 = lambda_4 = lam)."""
    return (
        -(lam * (1 + f0**3 + f0**5)) * x2
        - (f0 * lam * (f0 * lam + f0**3 * lam + f0**6 * lam + 2 * f1 + 8 * f0**2 * f1) / k) * x3
        - (f0 * lam * (f0**5 * lam**2 + 4 * f0 * lam * f1 + 6 * f0**4 * lam * f1 + 8 * f1**2 + 4 * f0 * f2) / k**2)
        * x4
    )


@pytest.mark.parametrize("lam", [1.0, 0.6, 2.5])
def test_generated_u2_matches_printed_expression(lam):
    rng = np.random.default_rng(int(lam * 10))
    law = ChainedStabilizer(4, lambdas=lam)
    fs = default_f()
    for _ in range(20):
        t = rng.uniform(0.0, 40.0)
        q = rng.uniform(-1.0, 1.0, (50, 4))
        k = rng.uniform(0.05, 2.0, 50) * rng.choice([-1.0, 1.0], 50)
        xc = np.stack([k, np.full(50, 1e9)], axis=-1)  # no switch due
        u = law.output(t, xc, q)
        expected = printed_u2(fs[0](t), fs[1](t), fs[2](t), q[:, 1], q[:, 2], q[:, 3], k, lam)
        np.testing.assert_allclose(u[:, 1], expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u[:, 0], k * fs[0](t), rtol=1e-15)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_scaled_derivation_equals_literal_one(n):
    """The Poly derivation in s_j = x_j / k^(j-2) equals the literal x, k derivation (the Mathematica route)."""
    scaled, literal = chained_law(n), chained_law_literal(n)
    sub = {sd: xd for sd, xd in zip(scaled.f, literal.f, strict=True)}
    sub.update({scaled.s[0]: literal.x[1]})
    sub.update({scaled.s[j - 2]: literal.x[j - 1] / literal.k ** (j - 2) for j in range(3, n + 1)})
    sub.update(dict(zip(scaled.lam, literal.lam, strict=True)))
    assert sp.expand(scaled.u2_expr().subs(sub, simultaneous=True) - literal.u2) == 0
    for j, (sdj, xdj) in enumerate(zip(scaled.s_d, literal.x_d, strict=True), start=2):
        assert sp.expand(sdj.subs(sub, simultaneous=True) * literal.k ** (j - 2) - xdj) == 0
    # Lemma 6.1: every x^d vanishes where f = 0
    assert all(sp.expand(sdj.subs(scaled.f[0], 0)) == 0 for sdj in scaled.s_d)


def test_error_dynamics_of_lower_part():
    """(6.34): with k held, x~_2 = x_2 - x_2^d decays exactly as exp(-lambda_2 t) (n = 5, distinct lambdas)."""
    n, k, lams = 5, -0.8, (1.3, 0.9, 1.1, 0.7)
    law = ChainedStabilizer(n, lambdas=lams)
    sym = chained_law(n)
    x2d = sp.lambdify((*sym.f, *sym.s[1:], *sym.lam), sym.s_d[0])
    fs = default_f()

    def tilde2(t, x):
        s = [x[j - 1] / k ** (j - 2) for j in range(3, n + 1)]
        return x[1] - x2d(*[g(t) for g in fs[: n - 1]], *s, *lams)

    xc = np.array([k, 1e9])

    def rhs(t, x):
        u = law.output(t, xc, x)
        return ChainedSystem(n).f(t, x, u)

    x0 = np.array([0.0, 0.3, -0.2, 0.1, 0.4])
    t = np.linspace(0, 8, 9)
    sol = solve_ivp(rhs, (0, 8), x0, t_eval=t, rtol=1e-12, atol=1e-13)
    err = [tilde2(ti, xi) - tilde2(0.0, x0) * math.exp(-lams[0] * ti) for ti, xi in zip(t, sol.y.T, strict=True)]
    assert np.abs(err).max() < 1e-9


def test_p4_constants_of_default_f():
    """eta_3 = 5/16 (printed 5/11) and eta_4 = 63/256 for f = (1 - cos t)/2; P_j <= 1/2 as printed."""
    assert eta_default(3) == 5 / 16
    assert eta_default(4) == 63 / 256
    f = default_f()[0]
    for j in (3, 4, 5, 6):
        eta, big_p = p4_constants(f, 2 * math.pi, j)
        assert eta == pytest.approx(eta_default(j), rel=1e-10)
        assert 0.3 < big_p <= 0.5
    assert ChainedStabilizer(4).beta == pytest.approx(1 / math.pi, rel=1e-15)  # (6.59)


def test_default_f_derivatives():
    fs = default_f(3.0)
    t = np.linspace(0, 6, 13)
    h = 1e-5
    for m in range(4):
        np.testing.assert_allclose((fs[m](t + h) - fs[m](t - h)) / (2 * h), fs[m + 1](t), atol=1e-7 * 2.1**m)


def test_exact_step_of_chained_system():
    plant = ChainedSystem(6)
    rng = np.random.default_rng(0)
    q, u = rng.normal(size=(5, 6)), rng.normal(size=(5, 2))
    ref = rk4_step(plant.f, 0.0, q, u, 0.7, substeps=200)
    np.testing.assert_allclose(plant.step(0.0, q, u, 0.7), ref, atol=1e-11)


def test_switching_parameter_and_latch():
    law = ChainedStabilizer(4)
    q = np.array([[0.5, 0.0, 0.0, 0.0], [-0.2, 0.0, 0.0, 1e-4], [0.0, 0.0, 0.0, 0.0], [10.0, 0.0, 0.0, 0.0]])
    g = 3.0 * 1e-4 ** 0.25
    np.testing.assert_allclose(law.switching_parameter(q), [-0.5 / math.pi, (0.2 + g) / math.pi, 0.0, -2.0])
    xc = law.initial_state(q[:1])
    xc1 = law.update(0.0, xc, q[:1])
    assert xc1[0, 0] == pytest.approx(-0.5 / math.pi) and xc1[0, 1] == pytest.approx(2 * math.pi)
    # held over [t_0, t_1) whatever the state, switched at t_1
    xc2 = law.update(3.0, xc1, q[3:4])
    np.testing.assert_array_equal(xc2, xc1)
    xc3 = law.update(2 * math.pi, xc2, q[3:4])
    assert xc3[0, 0] == -2.0 and xc3[0, 1] == pytest.approx(4 * math.pi)
    assert xc1[0, 0] == pytest.approx(-0.5 / math.pi)  # pure: inputs not mutated


def test_k_zero_gives_zero_input_without_division():
    law = ChainedStabilizer(5)
    with np.errstate(all="raise"):
        xc = law.update(0.0, law.initial_state(np.zeros(5)), np.zeros(5))
        assert xc[0] == 0.0
        np.testing.assert_array_equal(law.output(1.0, xc, np.zeros(5)), [0.0, 0.0])
        # k = 0 latched but the state moved (noise): x^d = 0, u2 = -lambda_2 x_2, finite
        np.testing.assert_allclose(law.output(1.0, xc, np.array([0, 0.1, 0.2, 0.3, 0.4])), [0.0, -0.1])


def test_thesis_run_and_tmw_baseline(record_property):
    r = thesis_run(60.0)
    x60 = float(np.linalg.norm(r.states[-1]))
    assert x60 < 1e-2
    z = np.linalg.norm(r.states[:, 1:], axis=1)
    rate = envelope_rate(r.time, z)
    record_property("z_rate", rate)
    print(f"thesis run: ||x(60)|| = {x60:.3g}, fitted rate of ||(x2, x3, x4)|| = {rate:.3f} /s")
    assert rate > 0.1
    assert z[-1] < 1e-3 * z[0]
    rt = tmw_run(60.0)
    x60_tmw = float(np.linalg.norm(rt.states[-1]))
    print(f"TMW: ||x(60)|| = {x60_tmw:.3g}, ratio {x60_tmw / x60:.0f}")
    assert x60_tmw > 100 * x60
    assert x60_tmw < np.linalg.norm(rt.states[0])  # TMW does converge, slowly


def _switching_ratio(n: int, n_starts: int, t_final: float, t_start: float, record_property) -> np.ndarray:
    """Run n_starts random starts; return the z norms and assert the rate ratio of Theorem 6.2 is near 2(n-2)."""
    rng = np.random.default_rng(n)
    q0 = rng.uniform(-0.5, 0.5, (n_starts, n))
    r = simulate(ChainedSystem(n), ChainedStabilizer(n), q0, t_final, 0.01, method="euler")
    rate_z, rate_x1 = switching_rates(r.time, r.states, t_start=t_start)
    ratio = rate_z / rate_x1
    record_property("rates", (rate_z.tolist(), rate_x1.tolist()))
    print(f"n = {n}: rates ||z(t_i)||_1 {rate_z.round(3)}, |x1(t_i)| {rate_x1.round(3)} /s, ratios {ratio.round(2)}")
    assert np.all(rate_z > 0.1) and np.all(rate_x1 > 0.0)
    return np.linalg.norm(r.states[..., 1:], axis=-1), ratio


@pytest.mark.parametrize("n", [5, 6])
def test_higher_dimensions_converge_quick(n, record_property):
    """Fast version of the slow study below: 2 starts, 60 s; x1 already converges at about rate_z / (2(n-2))."""
    z, ratio = _switching_ratio(n, 2, 60.0, 20.0, record_property)
    assert np.all(z[-1] < 1e-3 * z[0])
    assert np.all(np.abs(ratio / (2 * (n - 2)) - 1.0) < 0.2)


@pytest.mark.slow
@pytest.mark.parametrize("n", [5, 6])
def test_higher_dimensions_converge(n, record_property):
    """Theorem 6.2 at chained dimensions 5, 6: z below 1e-6 by 120 s; at the switching instants the rate of x1
    is that of ||z|| divided by 2(n - 2) (to 10 %) once k is unsaturated (6.66)."""
    z, ratio = _switching_ratio(n, 6, 120.0, 40.0, record_property)
    assert z[-1].max() < 1e-6
    assert np.all(np.abs(ratio / (2 * (n - 2)) - 1.0) < 0.1)


def test_tmw_law_values():
    law = TeelMurrayWalsh()
    q = np.array([0.2, -0.1, 0.3, 0.4])
    xi3, xi4 = -0.3 + 0.2 * -0.1, 0.4 - 0.2 * 0.3 + 0.5 * 0.04 * -0.1
    sat = lambda v: max(-0.5, min(0.5, v))  # noqa: E731
    t = 0.7
    u1 = -0.2 - sat(math.hypot(xi3, xi4)) ** 2 * (math.sin(t) - math.cos(t))
    u2 = 0.1 - 2 * sat(xi3) * math.cos(t) - 2 * sat(xi4) * math.cos(2 * t)
    np.testing.assert_allclose(law.evaluate(t, q), [u1, u2], rtol=1e-14)


def _sin4(period: float) -> list:
    """f = sin^4(pi t / T) and its first two derivatives, by hand (P1-P4 with period T)."""
    w = math.pi / period
    return [lambda t: np.sin(w * t) ** 4,
            lambda t: 4 * w * np.sin(w * t) ** 3 * np.cos(w * t),
            lambda t: 4 * w**2 * (3 * np.sin(w * t) ** 2 * np.cos(w * t) ** 2 - np.sin(w * t) ** 4)]


def test_custom_f():
    """A different f with P1-P4 (f = sin^4(pi t / T)) works; beta comes from quadrature."""
    period = 4.0
    law = ChainedStabilizer(4, period=period, f=_sin4(period))
    assert law.beta == pytest.approx(1 / (3 * period / 8), rel=1e-10)
    r = simulate(ChainedSystem(4), law, [0.0, -0.1, 0.1, 1.0], 120.0, 0.01, method="exact", record_every=10)
    z = np.linalg.norm(r.states[:, 1:], axis=1)
    print(f"custom f: ||z(120)|| = {z[-1]:.3g}, |x1(120)| = {abs(r.states[-1, 0]):.3g}")
    assert z[-1] < 1e-3 * z[0]
    assert np.abs(r.states[-len(r.time) // 10 :, 0]).max() < 0.1


def test_custom_f_as_an_expression_equals_the_callables():
    """f = sin^4(pi t / 4) given as text (and as a sympy expression): f, f', f'' from sympy equal the hand-written
    derivatives to 1e-15, beta is the same, and a 30 s run equals the run with the callables to 1e-12."""
    period = 4.0
    by_hand = ChainedStabilizer(4, period=period, f=_sin4(period))
    text = ChainedStabilizer(4, period=period, f="sin(pi*t/4)**4")
    expr = ChainedStabilizer(4, period=period, f=sp.sin(sp.pi * sp.Symbol("t") / 4) ** 4)
    assert text.f_program == expr.f_program and str(text.f_expr) == "sin(pi*t/4)**4"
    for t in np.linspace(0.0, 8.0, 33):
        np.testing.assert_allclose(text.f_values(t), by_hand.f_values(t), rtol=1e-14, atol=1e-15)
    assert text.beta == pytest.approx(by_hand.beta, rel=1e-12)
    q0 = [0.0, -0.1, 0.1, 1.0]
    runs = [simulate(ChainedSystem(4), law, q0, 30.0, 0.05, method="exact") for law in (text, by_hand)]
    np.testing.assert_allclose(runs[0].states, runs[1].states, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("f", "match"), [("sin(u)", "f: column 5: name 'u' is not allowed"),
                                          ("sin(t)", "P2"), ("cos(t/2)**2", "P3"), ("0", "P4"),
                                          ("exp(exp(exp(exp(100*t))))", "finite over one period"),
                                          ("abs(sin(t/2))", "cannot be compiled"),
                                          ("sin(t/2", "f: column 4: '\\(' was never closed")])
def test_bad_custom_f_is_refused_naming_it(f, match):
    with pytest.raises(ValueError, match=match):
        ChainedStabilizer(4, f=f)


def test_bad_input():
    for n in (2, 0, 3.5, True):
        with pytest.raises(ValueError, match="n must"):
            ChainedStabilizer(n)
    with pytest.raises(ValueError, match="lambdas"):
        ChainedStabilizer(4, lambdas=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="lambdas"):
        ChainedStabilizer(4, lambdas=[1.0, 1.0])
    with pytest.raises(ValueError, match="lambdas"):
        ChainedStabilizer(4, lambdas=np.nan)
    with pytest.raises(ValueError, match="K"):
        ChainedStabilizer(4, K=0.0)
    with pytest.raises(ValueError, match="kappa"):
        ChainedStabilizer(4, kappa=np.nan)
    with pytest.raises(ValueError, match="period"):
        ChainedStabilizer(4, period=-1.0)
    with pytest.raises(ValueError, match="f must"):
        ChainedStabilizer(4, f=[np.cos, np.sin, np.cos])  # f(0) != 0: violates P3
    with pytest.raises(ValueError, match="f must"):
        ChainedStabilizer(4, f=[np.sin])
    with pytest.raises(ValueError, match="q0"):
        ChainedStabilizer(4).initial_state([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="q0"):
        simulate(ChainedSystem(4), ChainedStabilizer(4), [0.0, 0.0, np.inf, 0.0], 1.0, 0.1)
    with pytest.raises(ValueError, match="n must"):
        ChainedSystem(1)
    with pytest.raises(ValueError, match="c1"):
        TeelMurrayWalsh(c1=-1.0)


@pytest.mark.slow
def test_largest_dimension_derives_and_its_gamma_is_exact():
    """n = MAX_N = 10 (about 35 s): Gamma~ holds f**73, written as a product; the compiled program equals the
    polynomials evaluated in exact rationals to 1e-13 relative, and the law runs."""
    from nonholo_ctrl.laws.chained_symbolic import MAX_N

    law = chained_law(MAX_N)
    assert max(int(p.exp) for g in law.gamma for p in g.atoms(sp.Pow)) == 73
    point = [0.7, -0.4, 1.3, 0.2, -0.9, 0.5, 0.1, -0.3, 0.8] + [1.0, 0.5, 2.0, 1.5, 0.75, 1.25, 3.0, 0.6, 0.9]
    values = law.gamma_func(*point)
    subs = dict(zip((*law.f, *law.lam), map(sp.Rational, point), strict=True))
    exact = [float(g.subs(subs)) for g in law.gamma]
    np.testing.assert_allclose(values, exact, rtol=1e-13, atol=0)
    stab = ChainedStabilizer(MAX_N)
    q = np.linspace(-0.3, 0.4, MAX_N)
    assert np.all(np.isfinite(stab.output(1.0, stab.initial_state(q), q)))

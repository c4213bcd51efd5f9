"""The friction laws: mu(v), the per-node implicit update, rate-and-state, specs, swapping.

The Amontons limit of a block with ConstantFriction in the core loop is
``test_block.py::test_amontons_limit_for_a_nearly_rigid_block``; the rate-and-state analogue
is here.
"""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import laws
import skfric
from laws import ConstantFriction, Coulomb, RateState, VelocityWeakening, otsuki2013
from skfric import Material
from skfric.stepping import constraints, csr, stencil_kernels

from conftest import small_params

EPS = np.finfo(float).eps

# A law with a finite regularisation v_e, and the paper's exact-static limit v_e = 0.
VW = VelocityWeakening(mu_s=0.4, mu_k=0.1, v_c=1e-3, v_e=1e-5)
VW0 = VelocityWeakening(mu_s=0.4, mu_k=0.1, v_c=1e-3, v_e=0.0)
# Rate-and-state with mu0 / a = 60: asinh is ln to 1e-50 at any speed near v0.
RS = RateState(a=0.01, b=0.015, d_c=1e-5, v0=1e-6, mu0=0.6)
RS_SLIP = RateState(a=0.01, b=0.015, d_c=1e-5, v0=1e-6, mu0=0.6, evolution="slip")

# ---------------------------------------------------------------------------- mu(v)

# (law, v, expected mu, why) -- hand-computed; slope of VW's weakening branch: 0.3 / 1e-3.
MU_TABLE = [
    (VW, 0.0, 0.0, "regularised static branch starts at 0"),
    (VW, 0.5e-5, 0.2, "mu_s v / v_e = 0.4 * 0.5"),
    (VW, 1e-5, 0.4, "branch point v = v_e: mu_s"),
    (VW, 1e-5 * (1 + 1e-12), 0.4 - 300 * 1e-5, "just past v_e: weakening branch"),
    (VW, 5e-4, 0.25, "0.4 - 300 * 5e-4"),
    (VW, 1e-3, 0.1, "branch point v = v_c: mu_k"),
    (VW, 1.0, 0.1, "kinetic"),
    (VW, -5e-4, 0.25, "mu depends on |v|"),
    (VW0, 0.0, 0.4, "v_e = 0: the static bound at rest"),
    (VW0, 1e-300, 0.4, "weakening starts at mu_s"),
    (VW0, 2.5e-4, 0.325, "0.4 - 300 * 2.5e-4"),
    (VW0, 2e-3, 0.1, "kinetic"),
    (Coulomb(0.4, 0.1), 0.0, 0.4, "static bound"),
    (Coulomb(0.4, 0.1), 1e-12, 0.1, "any slip is kinetic"),
    (Coulomb(0.4, 0.1), 3.0, 0.1, "kinetic"),
    (ConstantFriction(0.3), 0.0, 0.3, "constant"),
    (ConstantFriction(0.3), 7.0, 0.3, "constant"),
    (otsuki2013(), 1.7e-4, 0.38 - 0.28 * 0.5, "half way to v_c = 3.4e-4"),
    (otsuki2013(), 3.4e-4, 0.1, "v_c"),
    (RS, 1e-6, 0.6, "steady state at v0: mu0"),
    (RS, 1e-4, 0.6 - 0.005 * math.log(100.0), "steady state: mu0 + (a - b) ln(v / v0)"),
    (RS, 1e-9, 0.6 + 0.005 * math.log(1000.0), "steady state, slow: stronger (b > a)"),
]


@pytest.mark.parametrize("law, v, expected, why", MU_TABLE,
                         ids=[f"{t[0].name}-{t[1]:g}" for t in MU_TABLE])
def test_mu_at_chosen_speeds(law, v, expected, why):
    # the formulas are a few flops: agreement to round-off (1e-12 leaves 1e3 ulps)
    assert float(law.mu(v)) == pytest.approx(expected, rel=1e-12, abs=1e-15), why


def test_rate_state_mu_with_a_given_state():
    """mu(v, theta) = mu0 + a ln(v/v0) + b ln(v0 theta/D_c) where asinh ~ ln; 0 at rest;
    a asinh(v exp(psi/a) / (2 v0)) ~ a v exp(psi / a) / (2 v0) deep in the creep regime."""
    theta = 3e3 * RS.d_c / RS.v0
    v = 2e-7
    classical = 0.6 + 0.01 * math.log(0.2) + 0.015 * math.log(3e3)
    assert float(RS.mu(v, theta)) == pytest.approx(classical, rel=1e-12)
    assert float(RS.mu(0.0, theta)) == 0.0
    # linear regime: z = v exp(psi / a) / (2 v0) = 1e-6, asinh(z) = z (1 - z^2 / 6)
    psi = 0.6 + 0.015 * math.log(3e3)
    v_creep = 1e-6 * 2e-6 * math.exp(-psi / 0.01)
    assert float(RS.mu(v_creep, theta)) == pytest.approx(0.01 * 1e-6, rel=1e-11)
    # no overflow where exp(psi / a) would exceed 1e308 (mu0 / a = 1000)
    big = RateState(a=1e-3, b=0.0, mu0=1.0)
    assert float(big.mu(big.v0)) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("law", [VW, VW0, Coulomb(0.4, 0.1), ConstantFriction(0.3), otsuki2013()],
                         ids=lambda law: law.name)
def test_static_bound(law):
    """No speed mobilises more than mu_static, and the bound is reached."""
    v = np.concatenate([[0.0, 1e-5], np.geomspace(1e-12, 10.0, 2000)])  # 1e-5: VW's v_e
    mu = law.mu(v)
    assert np.all(mu <= law.mu_static * (1 + 1e-15))
    assert mu.max() == pytest.approx(law.mu_static, rel=1e-12)
    assert np.all(mu >= 0)


def test_rate_state_has_no_finite_static_bound():
    assert RS.mu_static == np.inf
    theta = RS.d_c / RS.v0
    # at a fixed state the strength keeps growing with the slip rate (direct effect a ln v)
    mu = RS.mu(np.geomspace(1e-10, 1e2, 50), theta)
    assert np.all(np.diff(mu) > 0)


@pytest.mark.parametrize("law, lo, hi, lipschitz", [
    (VW0, 0.0, np.inf, 0.3 / 1e-3),
    (otsuki2013(), 0.0, np.inf, 0.28 / 3.4e-4),
    (VW, 1e-5, np.inf, 0.3 / 1e-3),  # above v_e
    (VW, 0.0, 1e-5, 0.4 / 1e-5),  # the regularised static branch, up to v_e
    (ConstantFriction(0.3), 0.0, np.inf, 0.0)],
    ids=["vw0", "otsuki", "vw-above-ve", "vw-below-ve", "constant"])
def test_continuity_where_continuous(law, lo, hi, lipschitz):
    """|d mu| <= L |dv| on a fine grid that straddles every branch point (1e-6 relative
    either side), with L the steepest slope of the law's branches: a jump would show as a
    difference of order (mu_s - mu_k) across a 1e-11 gap."""
    branch_points = [1e-5, 3.4e-4, 1e-3]
    v = np.unique(np.concatenate([np.linspace(0, 3e-3, 30001)] +
                                 [b * (1 + np.linspace(-1e-6, 1e-6, 11)) for b in branch_points]))
    v = v[(v > lo) & (v < hi)]
    mu = law.mu(v)
    # 1e-15: round-off of mu itself (values < 1)
    assert np.all(np.abs(np.diff(mu)) <= lipschitz * np.diff(v) * (1 + 1e-6) + 1e-15)


def test_rate_state_is_continuous_down_to_rest():
    """At a fixed state |d mu / d ln v| = a z / sqrt(1 + z^2) <= a: Lipschitz in ln v, and
    mu -> 0 as v -> 0 (z = v exp(psi / a) / (2 v0) = 5.7e31 v here, so the grid reaches
    the linear regime z << 1)."""
    v = np.geomspace(1e-50, 1.0, 20001)
    mu = RS.mu(v, RS.d_c / RS.v0)
    assert np.all(np.abs(np.diff(mu)) <= 0.01 * np.diff(np.log(v)) * (1 + 1e-9))
    assert mu[0] < 1e-19 and float(RS.mu(0.0, 1.0)) == 0.0


def test_the_papers_law_jumps_at_v_e_by_the_weakening_over_v_e():
    """Eq. (mu_v) as printed is discontinuous at v_e: mu_s below, mu_s - (mu_s - mu_k) v_e / v_c
    above. The jump vanishes in the paper's limit v_e -> 0."""
    below = float(VW.mu(1e-5))
    above = float(VW.mu(1e-5 * (1 + 1e-13)))
    assert below - above == pytest.approx(0.3 * 1e-5 / 1e-3, rel=1e-6)


def test_coulomb_jumps_at_rest():
    assert float(Coulomb(0.4, 0.1).mu(0.0)) - float(Coulomb(0.4, 0.1).mu(1e-300)) == \
        pytest.approx(0.3, rel=1e-15)


# ---------------------------------------------------------------------------- per-node update

M, DT = 1.0, 1e-3  # nodal mass and step of the hand-computed cases below (a = dt N / m)


# (law, w, N, expected new speed, expected mu): a = 1e-3 N; VW: slope 300, 1 - a 300 = 0.7
UPDATE_CASES = [
    (VW, 2e-3, 1.0, 2e-3 - 1e-3 * 0.1, 0.1),  # kinetic: s = w - a mu_k >= v_c
    (VW, 8e-4, 1.0, (8e-4 - 4e-4) / 0.7, 0.4 - 300 * (4e-4 / 0.7)),  # weakening
    (VW, 3e-4, 1.0, 3e-4 / 41.0, 0.4 * 30.0 / 41.0),  # regularised static: s (1 + a mu_s/v_e)
    (VW0, 8e-4, 1.0, (8e-4 - 4e-4) / 0.7, 0.4 - 300 * (4e-4 / 0.7)),
    (VW0, 2e-3, 1.0, 1.9e-3, 0.1),
    (Coulomb(0.4, 0.1), 5e-4, 1.0, 4e-4, 0.1),  # w > a mu_s: slips at w - a mu_k
    (ConstantFriction(0.3), 1e-3, 2.0, 1e-3 - 2e-3 * 0.3, 0.3),
]


@pytest.mark.parametrize("law, w, normal, s_expected, mu_expected", UPDATE_CASES)
def test_update_in_slip_satisfies_the_law_at_the_new_speed(law, w, normal, s_expected,
                                                           mu_expected):
    direction = np.array([0.6, -0.8])
    v_new, traction, stuck = law.update(w * direction, normal, M, DT)
    speed = np.linalg.norm(v_new)
    assert not stuck
    assert speed == pytest.approx(s_expected, rel=1e-12)
    # |t| = mu(|v|) N; (w - s) / w >= 0.05 here, so m (v - w) / dt loses < 1e-14 to rounding
    assert np.linalg.norm(traction) == pytest.approx(float(law.mu(speed)) * normal, rel=1e-12)
    assert float(law.mu(speed)) == pytest.approx(mu_expected, rel=1e-12)
    # opposite to the slip, and the node keeps its direction
    assert np.dot(traction, v_new) < 0
    assert np.allclose(v_new / speed, direction, rtol=0, atol=1e-15)


@pytest.mark.parametrize("law, w", [(VW0, 3e-4), (VW0, 4e-4), (Coulomb(0.4, 0.1), 3e-4),
                                    (Coulomb(0.4, 0.1), 4e-4), (ConstantFriction(0.3), 2e-4),
                                    (otsuki2013(), 1e-6)])
def test_update_in_stick(law, w):
    """w <= a mu_S: the node stops and the traction m w / dt is within mu_S N."""
    normal = 1.0
    v_new, traction, stuck = law.update(np.array([w, 0.0]), normal, M, DT)
    assert stuck and np.all(v_new == 0.0)
    assert np.linalg.norm(traction) == pytest.approx(M * w / DT, rel=1e-12)
    assert np.linalg.norm(traction) <= law.mu_static * normal * (1 + 1e-12)


SWEEP_LAWS = [VW, VW0, Coulomb(0.4, 0.1), ConstantFriction(0.3), otsuki2013(v_e=5e-7), RS,
              RS_SLIP, RateState(a=0.02, b=0.0, d_c=1e-4, v0=1e-3, mu0=0.1)]


@pytest.mark.parametrize("law", SWEEP_LAWS, ids=lambda law: law.name)
def test_kernel_over_random_inputs(law, rng):
    """Over 12 decades of w and a: 0 <= s <= w, s + a mu = w in slip (the implicit balance)
    with mu = mu(s) (rate-state: at the state before the step), stick within mu_S."""
    n = 3000
    w = 10.0 ** rng.uniform(-12, 0, n)
    a = np.where(rng.random(n) < 0.05, 0.0, 10.0 ** rng.uniform(-12, 0, n))
    params = law.param_array(1)
    theta0 = 10.0 ** rng.uniform(-3, 3, n) * (law.initial_state(1)[0, 0] if law.state_names
                                              else 1.0)
    for k in range(n):
        state = law.initial_state(1)
        if law.state_names:
            state[0, 0] = theta0[k]
        before = state.copy()
        s, mu = law.slip(w[k], a[k], DT, params, 0, state)
        assert 0.0 <= s <= w[k]
        mu_law = float(law.mu(s, before[0, 0])) if law.state_names else float(law.mu(s))
        if s > 0.0:
            # both the balance and the law to round-off: the root is bracketed to 8 ulps
            assert abs(s + a[k] * mu - w[k]) <= 1e-13 * w[k], (w[k], a[k])
            assert mu == pytest.approx(mu_law, rel=1e-12, abs=1e-300)
        else:
            assert not law.state_names  # rate-state never sticks for w > 0
            assert a[k] * law.mu_static >= w[k]  # stick only within the static strength
            # the coefficient the stick traction m w / dt mobilises
            assert mu == pytest.approx(w[k] / a[k], rel=1e-15)


def test_traction_never_points_along_the_slip(rng):
    """2D trial velocities in every direction: t . v_new <= 0, t . w <= 0, v_new || w."""
    for law in SWEEP_LAWS:
        state = law.initial_state(1)
        for _ in range(300):
            w_vec = rng.normal(size=2) * 10.0 ** rng.uniform(-8, -2)
            v_new, traction, _ = law.update(w_vec, 10.0 ** rng.uniform(-3, 1), M, DT,
                                            state=state)
            assert np.dot(traction, v_new) <= 0.0
            assert np.dot(traction, w_vec) <= 0.0
            assert abs(v_new[0] * w_vec[1] - v_new[1] * w_vec[0]) <= 1e-15 * np.dot(w_vec, w_vec)


def test_per_node_parameters_pick_the_nodes_value():
    law = ConstantFriction(coefficient=[0.1, 0.5])
    params = law.param_array(2)
    w, a = 1.0, 1.0
    assert law.slip(w, a, DT, params, 0, law.initial_state(2)) == (pytest.approx(0.9), 0.1)
    assert law.slip(w, a, DT, params, 1, law.initial_state(2)) == (pytest.approx(0.5), 0.5)
    rs = RateState(a=[0.01, 0.02], b=0.0, v0=1.0, d_c=1.0, mu0=0.5, theta0=[1.0, 1.0])
    state = rs.initial_state(2)
    s0, mu0_ = rs.slip(1.0, 0.0, DT, rs.param_array(2), 0, state)
    s1, mu1_ = rs.slip(np.e, 0.0, DT, rs.param_array(2), 1, state)
    assert mu0_ == pytest.approx(0.5, rel=1e-12)  # v = v0
    assert mu1_ == pytest.approx(0.5 + 0.02, rel=1e-9)  # a ln(e) with node 1's a


# ---------------------------------------------------------------------------- rate and state


def _ageing_exact(theta, v, t, d_c):
    return d_c / v + (theta - d_c / v) * math.exp(-v * t / d_c)


def _slip_exact(theta, v, t, d_c):
    return d_c / v * (v * theta / d_c) ** math.exp(-v * t / d_c)


@pytest.mark.parametrize("law", [RS, RS_SLIP], ids=["ageing", "slip"])
@pytest.mark.parametrize("v, theta_factor", [(1e-4, 1e3), (1e-4, 1e-3), (3e-7, 20.0)])
def test_state_relaxes_to_steady_state_at_constant_slip_rate(law, v, theta_factor):
    """a = 0 prescribes the speed (s = w): theta -> D_c / v, mu -> mu0 + (a - b) ln(v / v0)."""
    params = law.param_array(1)
    state = np.array([[theta_factor * law.d_c / v]])
    dt = 0.1 * law.d_c / v
    for _ in range(600):  # 60 D_c of slip: the initial offset has decayed by exp(-60)
        s, mu = law.slip(v, 0.0, dt, params, 0, state)
    assert s == v
    assert state[0, 0] == pytest.approx(law.d_c / v, rel=1e-12)
    # mu is evaluated with the state before the last step, already steady to exp(-59.9)
    assert mu == pytest.approx(0.6 + (0.01 - 0.015) * math.log(v / 1e-6), rel=1e-12)


@pytest.mark.parametrize("law", [RS, RS_SLIP], ids=["ageing", "slip"])
def test_steady_state_with_friction_acting(law):
    """Constant trial speed with friction acting (a > 0): the speed settles at s with
    theta = D_c / s and mu = mu_ss(s); s + a mu_ss(s) = w."""
    params = law.param_array(1)
    state = law.initial_state(1)
    w, alpha = 2e-4, 1e-4
    dt = 1e-2
    for _ in range(3000):  # slip ~ 3000 * 1e-2 * 2e-4 = 6e-3 = 600 D_c
        s, mu = law.slip(w, alpha, dt, params, 0, state)
    assert state[0, 0] == pytest.approx(law.d_c / s, rel=1e-10)
    assert mu == pytest.approx(0.6 - 0.005 * math.log(s / 1e-6), rel=1e-10)
    assert s + alpha * mu == pytest.approx(w, rel=1e-14)


@pytest.mark.parametrize("law, exact", [(RS, _ageing_exact), (RS_SLIP, _slip_exact)],
                         ids=["ageing", "slip"])
@pytest.mark.parametrize("v, dt, theta", [(1e-4, 1e-3, 0.05), (1e-4, 1.0, 0.05),
                                          (1e-4, 1e-9, 3.0), (1e-8, 10.0, 1e-3)])
def test_state_update_matches_the_closed_form_over_a_step(law, exact, v, dt, theta):
    """One step at prescribed speed v (a = 0) against the ODE's solution: the closed form
    written plainly, and an independent numerical integration (rtol 1e-12)."""
    state = np.array([[theta]])
    s, _ = law.slip(v, 0.0, dt, law.param_array(1), 0, state)
    assert s == v
    # plain closed form loses ~ eps / x to cancellation for x = v dt / D_c -> 0; here x >= 1e-8
    assert state[0, 0] == pytest.approx(exact(theta, v, dt, law.d_c), rel=1e-8)
    d_c = law.d_c
    if law.evolution == "ageing":
        def rhs(t, th):
            return 1.0 - v * th / d_c
    else:
        def rhs(t, th):
            return -(v * th / d_c) * np.log(v * th / d_c)
    sol = solve_ivp(rhs, (0.0, dt), [theta], method="DOP853", rtol=1e-12, atol=1e-14 * theta)
    assert state[0, 0] == pytest.approx(sol.y[0, -1], rel=1e-9)


def test_at_rest_the_ageing_law_heals_and_the_slip_law_does_not():
    """w = 0 and a = 0 (a free node at rest, no load): s = mu = 0, no NaN; theta + dt for
    ageing (d theta / dt = 1), unchanged for the slip law."""
    for law, expected in ((RS, 0.05 + 2.5), (RS_SLIP, 0.05)):
        for alpha in (0.0, 1e-3):
            state = np.array([[0.05]])
            assert law.slip(0.0, alpha, 2.5, law.param_array(1), 0, state) == (0.0, 0.0)
            assert state[0, 0] == pytest.approx(expected, rel=1e-15)


def test_rate_state_never_sticks_exactly_and_survives_extreme_inputs():
    law = RS
    params = law.param_array(1)
    for w in (1e-250, 1e-30, 1e-12, 1.0, 1e3):
        for alpha in (0.0, 1e-250, 1e-12, 1.0, 1e6):
            for theta in (1e-30, 1.0, 1e30):
                state = np.array([[theta]])
                s, mu = law.slip(w, alpha, DT, params, 0, state)
                assert np.isfinite(s) and np.isfinite(mu) and np.isfinite(state[0, 0])
                assert 0.0 < s <= w
                assert state[0, 0] > 0.0


def test_rate_state_block_slides_at_steady_state_friction():
    """Velocity-strengthening rate-state (a > b) in the core loop, nearly rigid block: after
    60 D_c of sliding every node moves at V_rod, and F_T/F_N = mu_ss(V_rod)
    = mu0 + (a - b) ln(V_rod / v0). The transient left decays as exp(-U / D_c) = exp(-60),
    and a block translating at constant speed has neither inertial nor viscous forces; the
    measured mismatch is ~1e-13, so 1e-9 leaves room for round-off over 1e4 steps."""
    v_rod = 2e-5
    mu_ss = 0.3 + 0.01 * math.log(0.1)
    ratio = {}
    for evolution in ("ageing", "slip"):
        law = RateState(a=0.02, b=0.01, d_c=1e-5, v0=10 * v_rod, mu0=0.3, evolution=evolution)
        r = skfric.run(small_params(law, material=Material(E=100.0), v_rod=v_rod, u_end=6e-4))
        ratio[evolution] = r.series["ratio"]
        assert r.series["ratio"][-1] == pytest.approx(mu_ss, rel=1e-9)
    # healing during the relaxation (rod free, ~19 time units at rest) raises the first peak
    # of the ageing law well above that of the slip law, which does not heal at rest
    assert ratio["ageing"].max() > ratio["slip"].max() + 0.005


# ---------------------------------------------------------------------------- invalid parameters

INVALID = [
    (VelocityWeakening, dict(mu_s=0.4, mu_k=0.5), "mu_k"),
    (VelocityWeakening, dict(mu_s=-0.1, mu_k=0.0), "mu_s"),
    (VelocityWeakening, dict(v_c=-1e-3), "v_c"),
    (VelocityWeakening, dict(v_c=0.0), "v_c"),
    (VelocityWeakening, dict(v_e=-1e-6), "v_e"),
    (VelocityWeakening, dict(v_e=1e-3, v_c=1e-3), "v_e"),
    (VelocityWeakening, dict(mu_s=float("nan")), "mu_s"),
    (VelocityWeakening, dict(mu_s=[0.4, 0.4], mu_k=[0.1, 0.5]), "mu_k"),
    (Coulomb, dict(mu_s=0.1, mu_k=0.2), "mu_k"),
    (Coulomb, dict(mu_s=-0.1), "mu_s"),
    (ConstantFriction, dict(coefficient=-0.3), "coefficient"),
    (RateState, dict(a=0.0), "a"),
    (RateState, dict(a=-0.01), "a"),
    (RateState, dict(a=[0.01, -0.01]), "a"),
    (RateState, dict(b=-0.1), "b"),
    (RateState, dict(d_c=0.0), "d_c"),
    (RateState, dict(v0=-1.0), "v0"),
    (RateState, dict(mu0=0.0), "mu0"),
    (RateState, dict(theta0=-1.0), "theta0"),
    (RateState, dict(evolution="dieterich"), "evolution"),
]


@pytest.mark.parametrize("cls, kwargs, name", INVALID,
                         ids=[f"{c.name}-{n}-{i}" for i, (c, _, n) in enumerate(INVALID)])
def test_invalid_parameters_raise_value_error_naming_the_parameter(cls, kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        cls(**kwargs)


def test_otsuki2013_is_the_papers_parameter_set():
    law = otsuki2013()
    assert (law.mu_s, law.mu_k, law.v_c, law.v_e) == (0.38, 0.1, 3.4e-4, 0.0)


def test_rate_state_describes_to_json():
    d = RateState(evolution="aging", a=[0.01, 0.02]).describe()
    assert d["evolution"] == "ageing" and d["a"] == [0.01, 0.02] and d["theta0"] is None
    json.dumps(d)


# ---------------------------------------------------------------------------- specs

@pytest.mark.parametrize("text, v_rod, expected", [
    ("velocity-weakening", None, VelocityWeakening()),
    ("velocity-weakening", 2e-5, VelocityWeakening(v_e=0.025 * 2e-5)),
    ("velocity-weakening:mu_s=0.4,v_c=1e-3", None, VelocityWeakening(mu_s=0.4, v_c=1e-3)),
    ("velocity-weakening:v_e=0", 2e-5, VelocityWeakening(v_e=0.0)),  # explicit v_e wins
    (" Velocity_Weakening : mu_S = 0.4 ", None, VelocityWeakening(mu_s=0.4)),
    ("coulomb:mu_s=0.38,mu_k=0.1", 2e-5, Coulomb(0.38, 0.1)),
    ("constant:coefficient=0.3", None, ConstantFriction(0.3)),
    ("otsuki2013", 2e-5, otsuki2013(v_e=0.025 * 2e-5)),
    ("otsuki2013", None, otsuki2013()),
    ("rate-state:a=0.01,b=0.015,D_c=2e-5,evolution=Slip", None,
     RateState(a=0.01, b=0.015, d_c=2e-5, evolution="slip")),
])
def test_from_spec(text, v_rod, expected):
    law = laws.from_spec(text, v_rod=v_rod)
    assert type(law) is type(expected)
    assert law.describe() == expected.describe()


def test_a_spec_of_the_defaults_law_fills_the_keys_it_leaves_out():
    """A preset's law as ``defaults``: the spec's keys change, the others stay (``v_e``
    follows the rod speed); a spec of another law ignores it."""
    own = VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=4.81e-4, v_e=1e-6)
    law = laws.from_spec("velocity-weakening:mu_k=0.12", v_rod=2e-5, defaults=own)
    assert law == VelocityWeakening(mu_s=0.38, mu_k=0.12, v_c=4.81e-4, v_e=0.025 * 2e-5)
    assert laws.from_spec("velocity-weakening", defaults=own) == own
    assert laws.from_spec("coulomb:mu_k=0.2", defaults=own) == Coulomb(0.38, 0.2)


@pytest.mark.parametrize("text, message", [
    ("friction", r"unknown friction law 'friction'; allowed: velocity-weakening, coulomb, "
                 r"constant, rate-state, otsuki2013"),
    ("coulomb:mu=0.3", r"unknown parameter 'mu' for law 'coulomb'; allowed: mu_s, mu_k"),
    ("coulomb:mu_s", r"malformed 'mu_s'"),
    ("coulomb:mu_s=", r"malformed"),
    ("coulomb:mu_s=high", r"mu_s = 'high' of law 'coulomb' is not a number"),
    ("coulomb:mu_s=0.3,mu_s=0.4", r"'mu_s' given twice"),
    ("coulomb:mu_s=0.1,mu_k=0.2", r"^mu_k "),  # the law's own validation
    ("rate-state:evolution=fast", r"^evolution "),
    ("otsuki2013:mu_s=0.5", r"allowed: v_e"),
])
def test_from_spec_errors(text, message):
    with pytest.raises(ValueError, match=message):
        laws.from_spec(text)


@pytest.mark.parametrize("law", [VW, Coulomb(0.4, 0.1), ConstantFriction(0.25), RS_SLIP,
                                 RateState(theta0=3.0)], ids=lambda law: law.name)
def test_to_spec_round_trips(law):
    again = laws.from_spec(laws.to_spec(law))
    assert again.describe() == law.describe()


def test_registry_and_spec_names_cover_every_law():
    registered = laws.registered()
    assert {"velocity-weakening", "coulomb", "constant", "rate-state", "otsuki2013"} \
        <= set(registered)
    assert registered["rate-state"] is RateState and registered["otsuki2013"] is otsuki2013
    for name in laws.spec_names():
        assert isinstance(laws.from_spec(name, v_rod=2e-5), laws.FrictionLaw)
        assert name in laws.spec_help()
    with pytest.raises(ValueError, match="per-node"):
        laws.to_spec(ConstantFriction([0.1, 0.2]))


# ---------------------------------------------------------------------------- swapping


@laws.slip_kernel
def _frictionless_kernel(w, a, dt, params, i, state):
    return w, 0.0


class _Frictionless(laws.FrictionLaw):
    """A law defined in a test module, outside the package."""

    name = "frictionless"
    kernel = _frictionless_kernel

    def mu(self, v, state=None):
        return np.zeros_like(np.asarray(v, dtype=float))

    @property
    def mu_static(self):
        return 0.0


def test_swapping_the_law_changes_only_the_law_argument():
    """Same mesh, same matrices, same dt, one compiled loop for built-in, stateful and
    external laws; the runs differ (the law is really used)."""
    runs = {}
    for law in (VW, RS, _Frictionless()):
        sim = skfric.Simulation(small_params(law))
        sim.loop.advance(300)
        runs[law.name] = sim
    ref = runs["velocity-weakening"]
    for sim in runs.values():
        assert np.array_equal(sim.block.bottom_nodes, ref.block.bottom_nodes)
        assert np.array_equal(sim.matrices.K.data, ref.matrices.K.data)
        # dt comes from an ARPACK eigenvalue with a random start: equal to round-off
        assert sim.dt == pytest.approx(ref.dt, rel=1e-12)
        n_state = len(sim.params.law.state_names)
        assert sim.loop.law_state.shape == (n_state, ref.block.bottom_nodes.size)
    # every step kernel that takes a slip kernel was compiled once, for all the laws
    # (found by signature, so that this holds whatever the loop's kernels are called)
    loops = [f for module in (constraints, csr, stencil_kernels) for f in vars(module).values()
             if hasattr(f, "signatures")
             and any(laws.SLIP_KERNEL_TYPE in sig for sig in f.signatures)]
    assert loops
    for loop_kernel in loops:
        assert len(loop_kernel.signatures) == 1 and len(loop_kernel.overloads) == 1
    # the laws acted: different tractions after the same steps
    t = {name: np.abs(sim.loop.traction).sum() for name, sim in runs.items()}
    assert t["frictionless"] == 0.0 and t["velocity-weakening"] > 0 and t["rate-state"] > 0
    # the rate-state loop kept and evolved its per-node state (the unrelaxed block slides
    # as the load comes on, so theta falls below D_c / v0 at some nodes, ages at others)
    theta = runs["rate-state"].loop.law_state
    assert np.all(np.isfinite(theta) & (theta > 0))
    assert np.ptp(theta) > 0.1 * RS.d_c / RS.v0

"""The simplified-model theory: constants, closed forms, stability criteria, asymptotics."""

import numpy as np
import pytest

from skfric.analysis import CORRECTED, PAPER, E1, E2, ModelParams, checks, eta_t
from skfric.analysis import fit, large_l, large_w, otsuki2013

MODELS = (("large-l", large_l, 4.0, 0.2), ("large-w", large_w, 4.0, 0.2),
          ("otsuki2013", otsuki2013, 2.0, 0.05))


# ----------------------------------------------------------------- constants and params
def test_effective_constants_of_the_paper():
    assert E1(1.0, 0.34) == pytest.approx(1.0 / (1.34 * 0.66), rel=1e-15)
    assert E2(1.0, 0.34) == pytest.approx(1.0 / 2.68, rel=1e-15)
    assert eta_t(2.0, 2.0) == pytest.approx(3.0, rel=1e-15)  # 2 (2 + 4) / 4
    assert PAPER.E1 == E1(PAPER.E, PAPER.nu)
    assert PAPER.v_e == pytest.approx(0.025 * 2e-5)
    assert CORRECTED.eta1 == 1.41 and CORRECTED.v_c == 4.81e-4 and CORRECTED.v_rod == 2.83e-5
    np.testing.assert_allclose(E1([1.0, 2.0], 0.0), [1.0, 2.0])


@pytest.mark.parametrize("kwargs, name", [
    (dict(nu=0.5), "nu"), (dict(E=0.0), "E"), (dict(eta1=-1.0), "eta1"),
    (dict(mu_k=0.5), "mu_s"), (dict(v_c=0.0), "v_c"), (dict(ve_over_vrod=100.0), "ve_over_vrod"),
    (dict(H=float("nan")), "H"),
])
def test_model_params_refuse_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ModelParams(**kwargs)


@pytest.mark.parametrize("fn, args, name", [
    (large_l.critical_area, (-0.01, 4.0), "p_ext"),
    (large_l.critical_area, (0.01, 0.0), "L"),
    (large_l.mu_m, (0.01, 4.0, 0.0), "alpha"),
    (large_l.mu_m, (0.01, 4.0, -0.2), "alpha"),
    (large_w.critical_area, (0.01, -4.0), "W"),
    (large_w.mu_m_asymptotic, (0.0, 4.0), "p_ext"),
    (otsuki2013.critical_area, (0.01, 2.0, 0.0), "alpha"),
    (otsuki2013.mu_m, (float("inf"), 2.0), "p_ext"),
    (large_l.precursor_length, (-1e-3, 0.01), "U"),
    (large_l.growth_rates, (0.0, 0.01, 4.0), "area_ratio"),
    (otsuki2013.friction_ratio_at_area, (1.5, 0.01, 2.0), "area_ratio"),
    (E1, (1.0, 0.6), "nu"),
    (eta_t, (0.0, 1.0), "eta1"),
])
def test_bad_arguments_raise_value_error_naming_the_parameter(fn, args, name):
    with pytest.raises(ValueError, match=name):
        fn(*args)


def test_growth_rates_refuse_mode_zero():
    with pytest.raises(ValueError, match="m = 0"):
        large_l.growth_rates(0.1, 0.01, 4.0, m=0)


def test_vectorised_over_pressure_size_and_alpha():
    p = np.array([0.004, 0.012, 0.02])[:, None]
    L = np.array([1.0, 2.0, 4.0, 8.0])
    for _, mod, _, _ in MODELS:
        a = mod.critical_area(p, L)
        assert a.shape == (3, 4)
        assert isinstance(mod.critical_area(0.012, 4.0), float)
        np.testing.assert_allclose(a[1, 2], mod.critical_area(0.012, 4.0), rtol=1e-14)
        # more pressure, longer/wider block: smaller precursor (the paper's main result)
        assert np.all(np.diff(a, axis=0) <= 0) and np.all(np.diff(a, axis=1) <= 0)
    alphas = large_l.mu_m(0.012, 4.0, np.array([0.1, 0.2, 0.4]))
    assert np.all(np.diff(alphas) > 0)


# ----------------------------------------------------------------- the paper's algebra
def test_closed_forms_equal_the_roots_of_the_implicit_equations():
    for row in checks.closed_vs_implicit():
        assert row["rel_diff"] < 1e-10, row


@pytest.mark.parametrize("name, mod, size, alpha", MODELS)
def test_implicit_equation_is_the_double_real_root_of_the_growth_rates(name, mod, size, alpha):
    """S-eqs. lambda_ver3 / lambda_1dw_ver2 (and the derived 2013 quadratic): at A_c the two
    eigenvalues merge on the positive real axis (condition S-eq. lambda_c1)."""
    for p in (0.004, 0.012, 0.02, 0.1):
        a_c = mod.critical_area_implicit(p, size, alpha)
        r1, r2 = mod.growth_rates(a_c, p, size, alpha)
        assert abs((r1 - r2) ** 2 / (r1 + r2) ** 2) < 1e-10
        assert r1.real > 0
        lo = mod.growth_rates(a_c * 0.99, p, size, alpha)[0]
        hi = mod.growth_rates(a_c * 1.01, p, size, alpha)
        assert lo.imag != 0  # oscillatory below A_c (arrested by static friction)
        assert hi[0].imag == 0 and hi[1].imag == 0 and hi[1].real > 0


def test_oscillatory_instability_starts_at_the_printed_asymptotic_area():
    """Re(lambda) > 0 first where gamma L^2 = pi^2 eta_t (A/A_0)^-2, i.e. at eq. (5)'s value:
    between that area and A_c the precursor oscillates (seen in the 1D runs as bursts)."""
    p, L = 0.012, 4.0
    a_osc = large_l.critical_area_asymptotic(p, L)
    assert large_l.growth_rates(a_osc * (1 - 1e-9), p, L)[0].real < 0
    assert large_l.growth_rates(a_osc * (1 + 1e-9), p, L)[0].real > 0
    assert a_osc < large_l.critical_area(p, L)


def test_printed_asymptotics_against_the_small_area_limit():
    all_rows = checks.asymptotic_limits()

    def row(model, start):
        (found,) = [r for r in all_rows if r["model"] == model and r["check"].startswith(start)]
        return found

    for model, eq_a, eq_mu in (("large-l", "eq. 5", "eq. 7"), ("large-w", "eq. 12", "eq. 13")):
        assert row(model, f"{eq_a} as printed / implicit limit")["rel_diff"] < 1e-6
        assert row(model, f"{eq_mu} as printed")["rel_diff"] < 1e-6
    # the 2013 prefactor pi^2/(pi^2-4) is not the limit of S-eq. Ac_equal_2013: the limit is
    # (pi^4 / (4 (pi^2 - 4)))^(1/3), 4.65 % smaller (docs/analysis.md)
    r = row("otsuki2013", "S-eq. Ac_A0_2013 as printed / implicit limit")
    assert r["value"] / r["reference"] == pytest.approx(
        otsuki2013.PRINTED_PREFACTOR / otsuki2013.LIMIT_PREFACTOR, rel=1e-6)
    assert otsuki2013.PRINTED_PREFACTOR / otsuki2013.LIMIT_PREFACTOR == pytest.approx(1.0465,
                                                                                      abs=1e-4)
    r = row("otsuki2013", "derived prefactor")
    assert r["rel_diff"] < 1e-6
    for r in all_rows:
        if r["check"].startswith("exponent"):
            assert r["rel_diff"] < 1e-6, r


def test_quasi_static_solutions_meet_their_conditions():
    for row in checks.quasi_static():
        assert row["rel_diff"] < 1e-10, row


def test_clipping_when_the_whole_interface_slips():
    # L/H = 1 at low pressure: eq. (4) gives A_c/A_0 = 1.56 > 1
    assert large_l.critical_area(0.004, 1.0, clip=False) > 1.0
    assert large_l.critical_area(0.004, 1.0) == 1.0
    assert large_l.whole_interface_slips(0.004, 1.0)
    assert large_l.mu_m(0.004, 1.0) == PAPER.mu_s
    assert not large_l.whole_interface_slips(0.02, 4.0)
    mask = large_w.whole_interface_slips(np.array([0.001, 0.02]), 1.0)
    assert mask.tolist() == [True, False]
    assert otsuki2013.mu_m(0.001, 1.0) == PAPER.mu_s


def test_paper_numbers_large_l():
    """Spot values (eq. 4 closed form, eq. 6) at the paper's parameters, alpha_A = 0.2."""
    assert large_l.critical_area(0.012, 4.0) == pytest.approx(0.21116278605732, rel=1e-12)
    assert large_l.mu_m(0.012, 4.0) == pytest.approx(0.1 + 0.28 * 0.21116278605732, rel=1e-12)
    # A_c L depends on P only while A_c < A_0 (the stick region does not enter)
    assert large_l.critical_area(0.02, 8.0) * 8 == pytest.approx(
        large_l.critical_area(0.02, 2.0) * 2, rel=1e-14)


def test_large_w_is_large_l_with_half_width_shear_constants():
    """Eq. (11) is eq. (4) with L -> W/2, E1 -> E2, eta_t -> eta1/2 (and A_0 = W L)."""
    p = np.array([0.004, 0.012, 0.02])
    mapped = PAPER.replace(nu=0.0)  # E1 = E, E2 = E/2: remap by hand below
    a_w = large_w.critical_area_closed(p, 4.0, 0.2, mapped)
    re2 = mapped.rho * mapped.E2
    b = mapped.dmu * p / (mapped.v_c * 0.2) * mapped.eta1 / 2
    a_generic = np.pi * (mapped.eta1 / 2) / (2.0 * (-np.sqrt(re2) + np.sqrt(re2 + b)))
    np.testing.assert_allclose(a_w, a_generic, rtol=1e-12)


def test_quasi_static_branch_of_large_l():
    p, L = 0.012, 4.0
    U = np.linspace(0, large_l.critical_displacement(p, L), 5)
    a = large_l.area_ratio(U, p, L)
    assert a[-1] == pytest.approx(large_l.critical_area(p, L), rel=1e-12)
    np.testing.assert_allclose(large_l.friction_ratio(U, p, L), 0.1 + 0.28 * a, rtol=1e-14)
    y = np.linspace(0, L, 9)
    u = large_l.displacement(y, U[2], p, L)
    assert u[0] == pytest.approx(U[2], rel=1e-12)
    assert large_w.critical_displacement(p, 4.0) > 0


# ----------------------------------------------------------------- 2013 model (derived)
def test_otsuki2013_initial_state_solves_its_equation():
    p, L, alpha = 0.012, 2.0, 0.05
    y = np.linspace(0, L, 2001)
    u = otsuki2013.u_y0(y, p, L, alpha)
    h = y[1] - y[0]
    upp = (u[2:] - 2 * u[1:-1] + u[:-2]) / h ** 2
    # alpha H E1 u'' + 2 E2 (0 - u) / H = mu_K p(y)
    lhs = alpha * PAPER.E1 * upp - 2 * PAPER.E2 * u[1:-1]
    rhs = PAPER.mu_k * otsuki2013.pressure(y[1:-1], p, L)
    np.testing.assert_allclose(lhs, rhs, atol=1e-6 * np.max(np.abs(rhs)))
    scale = np.max(np.abs(np.diff(u))) / h
    d0 = (-3 * u[0] + 4 * u[1] - u[2]) / (2 * h)  # second-order one-sided differences
    d1 = (3 * u[-1] - 4 * u[-2] + u[-3]) / (2 * h)
    assert abs(d0) < 1e-5 * scale and abs(d1) < 1e-5 * scale


def test_otsuki2013_precursor_length_and_limits():
    p, L, alpha = 0.012, 2.0, 0.05
    lengths = np.linspace(0, L, 7)
    U = otsuki2013.displacement_at_length(lengths, p, L, alpha)
    assert np.all(np.diff(U) > 0)
    np.testing.assert_allclose(otsuki2013.precursor_length(U, p, L, alpha), lengths,
                               rtol=1e-12, atol=1e-14)
    # kappa l -> 0: U = s l / 2 and F_T/F_N -> eq. (6)
    big_alpha = 1e6
    a = np.array([0.1, 0.3, 0.6])
    np.testing.assert_allclose(otsuki2013.friction_ratio_at_area(a, p, L, big_alpha),
                               0.1 + 0.28 * a, rtol=1e-6)
    # the paper's alpha: the stick region's extra stress makes F_T/F_N exceed eq. (6)
    assert np.all(otsuki2013.friction_ratio_at_area(a, p, L, alpha) > 0.1 + 0.28 * a)
    assert otsuki2013.friction_ratio_at_area(1.0, p, L, alpha) == pytest.approx(0.38)


# ----------------------------------------------------------------- fit
@pytest.mark.parametrize("model, mod, true", [("large-l", large_l, 0.2),
                                               ("large-w", large_w, 0.35),
                                               ("otsuki2013", otsuki2013, 0.05)])
def test_fit_recovers_alpha_from_its_own_curve(model, mod, true):
    p = np.array([0.004, 0.008, 0.012, 0.016, 0.02, 0.012])
    size = np.array([2.0, 2.0, 4.0, 4.0, 8.0, 1.0])
    res = fit.fit_alpha(model, p, mod.mu_m(p, size, true), size, alpha0=0.1)
    assert res.success and res.at_bound is None
    assert res.alpha == pytest.approx(true, rel=1e-8)
    assert res.rms < 1e-10 and res.residuals.shape == p.shape


def test_a_fit_that_ends_at_an_end_of_its_interval_says_so():
    """Data below what the large-L model reaches at any alpha (mu_M - mu_K ~ alpha^(1/2)
    falls towards 0): the residual falls all the way to the lower end, which the result
    names; a wider interval takes the fit further down, to its own end, and data the model
    can reach give an interior fit."""
    p = np.array([0.004, 0.008, 0.012])
    data = np.full(p.size, 0.1)
    res = fit.fit_alpha("large-l", p, data, 4.0)
    assert res.alpha == pytest.approx(1e-4, rel=1e-6) and res.at_bound == "lower"
    wider = fit.fit_alpha("large-l", p, data, 4.0, bounds=(1e-8, 1e2))
    assert wider.alpha < 1e-4 and wider.at_bound == "lower"
    inside = fit.fit_alpha("large-l", p, large_l.mu_m(p, 4.0, 0.2) - 0.002, 4.0)
    assert inside.at_bound is None and 0.1 < inside.alpha < 0.2


def test_fit_with_noise_returns_residuals():
    rng = np.random.default_rng(7)
    p = np.linspace(0.004, 0.02, 9)
    data = large_l.mu_m(p, 4.0, 0.2) + rng.normal(0, 2e-3, p.size)
    res = fit.fit_alpha("large-l", p, data, 4.0)
    assert res.alpha == pytest.approx(0.2, rel=0.1)
    np.testing.assert_allclose(res.residuals, large_l.mu_m(p, 4.0, res.alpha) - data)
    assert res.rms == pytest.approx(np.sqrt(np.mean(res.residuals ** 2)))


@pytest.mark.parametrize("kwargs, match", [
    (dict(model="nope"), "model"), (dict(p_ext=[-0.01, 0.02]), "p_ext"),
    (dict(mu_m=[0.2]), "pair up"), (dict(mu_m=[0.2, float("nan")]), "finite"),
    (dict(size=0.0), "size"), (dict(weights=[-1, 1]), "weights"),
    (dict(alpha0=0.0), "alpha0"), (dict(bounds=(0.0, 1.0)), "bounds"),
])
def test_fit_refuses_bad_input(kwargs, match):
    args = dict(model="large-l", p_ext=[0.01, 0.02], mu_m=[0.2, 0.15], size=4.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fit.fit_alpha(**args)

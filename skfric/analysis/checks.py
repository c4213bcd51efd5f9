"""Numerical checks of the paper's algebra.

Each check compares two routes to the same number and returns a row
``{"check", "model", "value", "reference", "rel_diff"}``:

* closed forms (S-eqs. lc_p_1dl_ver2, lc_p_1dw_ver2) against the roots of the implicit
  equations they solve (eqs. 4, 11);
* the implicit equations against the stability criterion they come from: at ``A_c`` the
  growth-rate quadratic (S-eqs. lambda_ver3, lambda_1dw_ver2; the derived 2013 quadratic)
  has a double real positive root;
* each printed small-area formula (eqs. 5, 7, 12, 13, S-eq. Ac_A0_2013, eq. mu_p_1dl_2013)
  against its own implicit equation at a tiny area (``A_c/A_0 ~ 1e-7``), where the
  corrections are ``O(1e-7)``: a ratio that is not 1 there is a wrong prefactor;
* the exponents, as the logarithmic slopes of the implicit solution in the same limit;
* the quasi-static solutions against their own boundary and matching conditions and the
  force balance ``F_T = -E1 alpha H u_y1'(0) W`` (S-eqs. FT_ver2, FT_1dw_ver2).

Run ``python -m skfric.analysis.checks`` to print the table.
"""

from __future__ import annotations

import numpy as np

from . import large_l, large_w, models, otsuki2013
from .common import PAPER, ModelParams

#: Grid on which closed forms and implicit roots are compared.
P_GRID = np.array([1e-4, 1e-3, 0.004, 0.012, 0.02, 0.1, 1.0])
SIZE_GRID = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 32.0])
ALPHA_GRID = np.array([0.01, 0.05, 0.2, 1.0])


def _row(check, model, value, reference):
    value = float(value)
    reference = float(reference)
    return {"check": check, "model": model, "value": value, "reference": reference,
            "rel_diff": abs(value - reference) / abs(reference)}


def _grid():
    return np.meshgrid(P_GRID, SIZE_GRID, ALPHA_GRID, indexing="ij")


def closed_vs_implicit(params: ModelParams = PAPER) -> list[dict]:
    """Closed forms against numerical roots of eqs. (4) and (11) over :data:`P_GRID` etc."""
    rows = []
    P, S, A = _grid()
    for name in ("large-l", "large-w"):
        mod = models.model(name)
        closed = mod.critical_area_closed(P, S, A, params)
        implicit = mod.critical_area_implicit(P, S, A, params)
        k = np.argmax(np.abs(closed - implicit) / implicit)
        rows.append(_row("closed form = root of implicit eq. (max over grid)", name,
                         closed.flat[k], implicit.flat[k]))
    return rows


def stability_criterion(params: ModelParams = PAPER) -> list[dict]:
    """At the root of the implicit equation the growth-rate quadratic has a double root.

    Reports the relative discriminant ``(lambda_1 - lambda_2)^2 / (lambda_1 + lambda_2)^2``
    of the quadratic (0 at a double root), and checks that the roots are complex just below
    ``A_c`` and real positive just above.
    """
    rows = []
    for name, size in (("large-l", 4.0), ("large-w", 4.0), ("otsuki2013", 2.0)):
        mod, alpha = models.model(name), models.default_alpha(name)
        for p in (0.004, 0.012, 0.02):
            a_c = mod.critical_area_implicit(p, size, alpha, params)
            r1, r2 = mod.growth_rates(a_c, p, size, alpha, params)
            below = mod.growth_rates(a_c * (1 - 1e-4), p, size, alpha, params)[0]
            above = mod.growth_rates(a_c * (1 + 1e-4), p, size, alpha, params)
            ok = (abs(below.imag) > 0 and float(above[0].imag) == 0.0
                  and float(above[1].real) > 0 and float(r1.real) > 0)
            disc = float(abs((r1 - r2) ** 2 / (r1 + r2) ** 2))
            rows.append({"check": f"double root at A_c (P_ext={p:g}); complex below, real "
                                  f"positive above: {ok}",
                         "model": name, "value": disc, "reference": 0.0, "rel_diff": disc,
                         "ok": ok})
    return rows


def _tiny_area_pressure(mod, size, alpha, params, target=1e-7):
    """A pressure at which the implicit ``A_c/A_0`` is about ``target`` (fixed point)."""
    p = 1.0
    for _ in range(60):
        a = mod.critical_area_implicit(p, size, alpha, params)
        p *= (a / target) ** 2.5
        if abs(a / target - 1) < 1e-3:
            break
    return p


def asymptotic_limits(params: ModelParams = PAPER) -> list[dict]:
    """Printed small-area formulas against the small-area limit of their implicit equation."""
    rows = []
    cases = (("large-l", "eq. 5", "eq. 7", 4.0), ("large-w", "eq. 12", "eq. 13", 4.0),
             ("otsuki2013", "S-eq. Ac_A0_2013", "eq. mu_p_1dl_2013", 2.0))
    for name, eq_a, eq_mu, size in cases:
        mod, alpha = models.model(name), models.default_alpha(name)
        p = _tiny_area_pressure(mod, size, alpha, params)
        a_exact = mod.critical_area_implicit(p, size, alpha, params)
        a_asym = mod.critical_area_asymptotic(p, size, alpha, params)
        rows.append(_row(f"{eq_a} as printed / implicit limit (A_c/A_0 = {a_exact:.1e})",
                         name, a_asym, a_exact))
        # mu_M - mu_K of the printed formula against eq. (6) with the implicit area
        dmu_exact = params.dmu * a_exact
        dmu_asym = mod.mu_m_asymptotic(p, size, alpha, params) - params.mu_k
        rows.append(_row(f"{eq_mu} as printed: (mu_M - mu_K) / eq. 6 limit", name,
                         dmu_asym, dmu_exact))
        # exponents: logarithmic slopes in the same limit
        f = 1.01
        sp = np.log(mod.critical_area_implicit(p * f, size, alpha, params) / a_exact) / np.log(f)
        ss = np.log(mod.critical_area_implicit(p, size * f, alpha, params) / a_exact) / np.log(f)
        want_p, want_s = (-1 / 3, -2 / 3) if name == "otsuki2013" else (-0.5, -1.0)
        rows.append(_row(f"exponent of P_ext in {eq_a}", name, sp, want_p))
        rows.append(_row(f"exponent of {models.SIZE_NAME[name]}/H in {eq_a}",
                         name, ss, want_s))
        if name == "otsuki2013":
            rows.append(_row("derived prefactor (pi^4/(4(pi^2-4)))^(1/3) / implicit limit",
                             name, otsuki2013.critical_area_limit(p, size, alpha, params),
                             a_exact))
    return rows


def quasi_static(params: ModelParams = PAPER) -> list[dict]:
    """The quasi-static solutions meet their own conditions.

    Derivatives by 3-point stencils, which are exact for these quadratic profiles.
    """
    rows = []
    p, alpha, U = 0.012, 0.2, 1e-3
    h = 1e-3

    def d_right(f, x):  # one-sided, exact for quadratics
        return (-3.0 * f(x) + 4.0 * f(x + h) - f(x + 2 * h)) / (2 * h)

    def d_left(f, x):
        return (3.0 * f(x) - 4.0 * f(x - h) + f(x - 2 * h)) / (2 * h)

    # large L: u1(0) = U, u1 = u0 and u1' = u0' at y = l, u0'(L) = 0, F_T balance
    L = 4.0
    length = large_l.precursor_length(U, p, alpha, params)
    u1 = lambda y: large_l.u_y1(y, U, p, L, alpha, params)  # noqa: E731
    u0 = lambda y: large_l.u_y0(y, p, L, alpha, params)  # noqa: E731
    rows.append(_row("large-L: u_y1(0) = U", "large-l", u1(0.0), U))
    rows.append(_row("large-L: u_y1(l) = u_y0(l)", "large-l", u1(length), u0(length)))
    rows.append(_row("large-L: u_y1'(l) = u_y0'(l)", "large-l", d_left(u1, length),
                     d_right(u0, length)))
    d_end = d_left(u0, L)
    rows.append({"check": "large-L: u_y0'(L) = 0 (relative to u_y0'(0))",
                 "model": "large-l", "value": d_end, "reference": 0.0,
                 "rel_diff": abs(d_end) / abs(d_right(u0, 0.0))})
    ft = -params.E1 * alpha * params.H * d_right(u1, 0.0)
    rows.append(_row("large-L: -E1 alpha H u_y1'(0) / (P L) = S-eq. FT_ver2", "large-l",
                     ft / (p * L), large_l.friction_ratio(U, p, L, alpha, params)))
    # large W
    W = 4.0
    w = large_w.precursor_width(U, p, alpha, params)
    v1 = lambda x: large_w.u_y1(x, U, p, W, alpha, params)  # noqa: E731
    v0 = lambda x: large_w.u_y0(x, p, W, alpha, params)  # noqa: E731
    rows.append(_row("large-W: u_y1(0) = U", "large-w", v1(0.0), U))
    rows.append(_row("large-W: u_y1(w/2) = u_y0(w/2)", "large-w", v1(w / 2), v0(w / 2)))
    rows.append(_row("large-W: u_y1'(w/2) = u_y0'(w/2)", "large-w", d_left(v1, w / 2),
                     d_right(v0, w / 2)))
    d_end = d_left(v0, W / 2)
    rows.append({"check": "large-W: u_y0'(W/2) = 0 (relative to u_y0'(0))",
                 "model": "large-w", "value": d_end, "reference": 0.0,
                 "rel_diff": abs(d_end) / abs(d_right(v0, 0.0))})
    ft = -2 * params.E2 * alpha * params.H * d_right(v1, 0.0)
    rows.append(_row("large-W: -2 E2 alpha H u_y1'(0) / (P W) = S-eq. FT_1dw_ver2", "large-w",
                     ft / (p * W), large_w.friction_ratio(U, p, W, alpha, params)))
    return rows


def all_checks(params: ModelParams = PAPER) -> list[dict]:
    """Every check, in the order of the docs' table."""
    return (closed_vs_implicit(params) + stability_criterion(params)
            + asymptotic_limits(params) + quasi_static(params))


def format_table(rows: list[dict]) -> str:
    """Markdown table of check rows."""
    lines = ["| model | check | value | reference | rel. diff |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['check']} | {r['value']:.10g} | "
                     f"{r['reference']:.10g} | {r['rel_diff']:.2e} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_table(all_checks()))

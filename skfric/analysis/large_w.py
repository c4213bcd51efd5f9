"""The simplified model for large ``W/H`` (main text eqs. 8-13; Supplementary Note 2.2).

The displacement along the push, as a function of the transverse coordinate ``x`` measured
from the rod (``|x| <= W/2``), obeys (eq. 9)::

    rho u_tt = d sigma_xy / dx - mu(u_t) P_ext / (alpha_B H),
    sigma_xy = E2 u_x + (eta1 / 2) u_tx                              (eq. 10)

with ``u_y(0, t) = U(t)`` and ``u_y,x(|x| = W/2) = 0`` (Methods). The problem is symmetric in
``x``, so everything is written on ``0 <= x <= W/2``. The precursor of width ``w`` occupies
``|x| <= w/2``; ``A/A_0 = w L / (W L) = w/W``.

Functions are vectorised over ``p_ext``, ``W`` and ``alpha`` and write out the printed
equations literally (see :mod:`skfric.analysis.large_l` for the conventions).
"""

from __future__ import annotations

import numpy as np

from .common import PAPER, ModelParams, check_params, clip_area, out, positive, nonnegative
from .common import quadratic_roots, solve_decreasing

#: The paper's fitted thickness parameter for this model (Figs. 2(c), 3(d)).
ALPHA_B = 0.2


def _args(p_ext, W, alpha, params):
    check_params(params)
    p_ext = positive("p_ext", p_ext)
    W = positive("W", W)
    alpha = positive("alpha", alpha)
    return np.broadcast_arrays(p_ext, W, alpha)


def weakening_rate(p_ext, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``gamma = (mu_S - mu_K) P_ext / (v_c alpha_B H)`` (S-eq. eom_sa_1dw)."""
    check_params(params)
    p_ext = positive("p_ext", p_ext)
    alpha = positive("alpha", alpha)
    return out(params.dmu * p_ext / (params.v_c * alpha * params.H))


# ----------------------------------------------------------------- quasi-static solution
def u_y0(x, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Displacement at ``U = 0`` (friction ``mu_K P_ext``), S-eq. u0_1dw.

    ``u_y0(x) = mu_K P_ext / (2 E2 alpha_B H) (x^2 - W x)`` for ``0 <= x <= W/2``.

    Parameters
    ----------
    x : float or array_like
        Distance from the rod along the width, ``0 <= x <= W/2`` (length units).
    p_ext : float or array_like
        External pressure ``P_ext > 0`` (stress units).
    W : float or array_like
        Block width ``> 0`` (length units).
    alpha : float or array_like
        Thickness parameter ``alpha_B > 0``.
    params : ModelParams

    Returns
    -------
    float or ndarray
        ``u_y0`` (length units).
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    x = nonnegative("x", x)
    return out(params.mu_k * p_ext / (2.0 * params.E2 * alpha * params.H) * (x * x - W * x))


def precursor_width(U, p_ext, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Width of the quasi-static precursor, S-eq. l_1dw (not clipped to ``W``).

    ``w = 2 {2 E2 alpha_B H U / ((mu_S - mu_K) P_ext)}^(1/2)`` (length units).
    """
    check_params(params)
    U = nonnegative("U", U)
    p_ext = positive("p_ext", p_ext)
    alpha = positive("alpha", alpha)
    return out(2.0 * np.sqrt(2.0 * params.E2 * alpha * params.H * U / (params.dmu * p_ext)))


def u_y1(x, U, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Displacement inside the precursor (``0 <= x <= w/2``), S-eq. u1_1dw.

    ``u_y1 = u_y0 + (mu_S - mu_K) P_ext / (2 E2 alpha_B H) (x^2 - w x + w^2/4)``.
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    x = nonnegative("x", x)
    w = precursor_width(U, p_ext, alpha, params)
    return out(u_y0(x, p_ext, W, alpha, params) + params.dmu * p_ext
               / (2.0 * params.E2 * alpha * params.H) * (x * x - w * x + w * w / 4.0))


def displacement(x, U, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """The quasi-static solution, S-eq. ua_1dw: ``u_y1`` for ``x <= w/2``, else ``u_y0``."""
    w = precursor_width(U, p_ext, alpha, params)
    return out(np.where(np.asarray(x) <= w / 2.0, u_y1(x, U, p_ext, W, alpha, params),
                        u_y0(x, p_ext, W, alpha, params)))


def area_ratio(U, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``A/A_0 = w/W`` on the quasi-static branch (S-eqs. def_w, A_1dw), clipped at 1."""
    W = positive("W", W)
    return out(np.minimum(precursor_width(U, p_ext, alpha, params) / W, 1.0))


def friction_ratio(U, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``F_T/F_N = mu_K + (mu_S - mu_K) A/A_0`` on the quasi-static branch (S-eq. FT_1dw_ver2)."""
    return out(params.mu_k + params.dmu * area_ratio(U, p_ext, W, alpha, params))


def critical_displacement(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``U`` at which the precursor width reaches ``A_c W / A_0`` (S-eq. l_1dw inverted)."""
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    w = critical_area(p_ext, W, alpha, params) * W
    return out(params.dmu * p_ext * (w / 2.0) ** 2 / (2.0 * params.E2 * alpha * params.H))


# ----------------------------------------------------------------- stability
def growth_rates(area_ratio, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER, m: int = 1):
    """Both eigenvalues of mode ``m``, S-eq. lambda_1dw_ver2.

    ``rho W^2 lambda^2 + [2 k^2 eta1 (A/A_0)^-2 - gamma W^2] lambda + 4 k^2 E2 (A/A_0)^-2 = 0``,
    ``k = m pi``. Returns the two complex roots (1/time), the larger real part first.
    """
    if not (isinstance(m, (int, np.integer)) and m >= 1):
        raise ValueError(f"m = {m!r} is outside the allowed range: integers >= 1")
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    a = positive("area_ratio", area_ratio)
    k2 = (m * np.pi) ** 2
    gamma = weakening_rate(p_ext, alpha, params)
    return quadratic_roots(params.rho * W ** 2,
                           2.0 * k2 * params.eta1 / a ** 2 - gamma * W ** 2,
                           4.0 * k2 * params.E2 / a ** 2)


def critical_area_residual(area_ratio, p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Relative residual ``LHS / RHS - 1`` of eq. (11) at ``A_c/A_0 = area_ratio``.

    Eq. (11): ``2 pi^2 eta1 (A_c/A_0)^-2 + 4 pi W sqrt(rho E2) (A_c/A_0)^-1
    = (mu_S - mu_K) P_ext W^2 / (v_c alpha_B H)``.
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    a = positive("area_ratio", area_ratio)
    lhs = (2.0 * np.pi ** 2 * params.eta1 / a ** 2
           + 4.0 * np.pi * W * np.sqrt(params.rho * params.E2) / a)
    rhs = params.dmu * p_ext * W ** 2 / (params.v_c * alpha * params.H)
    return out(lhs / rhs - 1.0)


def critical_area_implicit(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``A_c/A_0`` as the root of the implicit eq. (11) (not clipped)."""
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    res = np.empty(p_ext.shape)
    for idx in np.ndindex(p_ext.shape):
        res[idx] = solve_decreasing(
            lambda a: critical_area_residual(a, p_ext[idx], W[idx], alpha[idx], params))
    return out(res)


def critical_area_closed(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``A_c/A_0`` from the closed form S-eq. lc_p_1dw_ver2 (not clipped).

    ``A_c/A_0 = pi eta1 / (W [-sqrt(rho E2) + sqrt(rho E2 + (mu_S - mu_K) P_ext eta1 /
    (2 v_c alpha_B H))])``.
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    re2 = params.rho * params.E2
    b = weakening_rate(p_ext, alpha, params) * params.eta1 / 2.0
    # difference of square roots rewritten to avoid cancellation (same expression)
    denom = W * b / (np.sqrt(re2 + b) + np.sqrt(re2))
    return out(np.pi * params.eta1 / denom)


def critical_area(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER, clip: bool = True):
    """Normalised critical area ``A_c/A_0`` of eq. (11) (closed form S-eq. lc_p_1dw_ver2).

    Parameters
    ----------
    p_ext : float or array_like
        External pressure ``P_ext > 0`` (stress units).
    W : float or array_like
        Block width ``> 0`` (length units).
    alpha : float or array_like
        Thickness parameter ``alpha_B > 0``.
    params : ModelParams
    clip : bool
        Clip at 1 (the whole interface slips; ``mu_M = mu_S``).

    Returns
    -------
    float or ndarray
        ``A_c/A_0``.
    """
    a = critical_area_closed(p_ext, W, alpha, params)
    return clip_area(a)[0] if clip else a


def whole_interface_slips(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """True where eq. (11) gives ``A_c/A_0 > 1``."""
    return clip_area(critical_area_closed(p_ext, W, alpha, params))[1]


def critical_area_asymptotic(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Small-area form, eq. (12) as printed (not clipped).

    ``A_c/A_0 ~ pi ((mu_S - mu_K)/alpha_B)^(-1/2) (P_ext H / (2 eta1 v_c))^(-1/2) (W/H)^(-1)``.
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    H = params.H
    return out(np.pi * (params.dmu / alpha) ** -0.5
               * (p_ext * H / (2.0 * params.eta1 * params.v_c)) ** -0.5 * (W / H) ** -1.0)


def mu_m(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """``mu_M = mu_K + (mu_S - mu_K) A_c/A_0`` (eq. 6 with the clipped area of eq. 11)."""
    return out(params.mu_k + params.dmu * critical_area(p_ext, W, alpha, params))


def mu_m_asymptotic(p_ext, W, alpha=ALPHA_B, params: ModelParams = PAPER):
    """Small-area form of ``mu_M``, eq. (13) as printed.

    ``mu_M - mu_K ~ pi (mu_S - mu_K)^(1/2) alpha_B^(1/2) (P_ext H / (2 eta1 v_c))^(-1/2)
    (W/H)^(-1)``; returns ``mu_M``.
    """
    p_ext, W, alpha = _args(p_ext, W, alpha, params)
    H = params.H
    return out(params.mu_k + np.pi * params.dmu ** 0.5 * alpha ** 0.5
               * (p_ext * H / (2.0 * params.eta1 * params.v_c)) ** -0.5 * (W / H) ** -1.0)

"""The simplified model for large ``L/H`` (main text eqs. 2-7; Supplementary Note 2.1).

The interface displacement ``u_y(y, t)`` along the pushing direction obeys (eq. 2)::

    rho u_tt = d sigma_yy / dy - mu(u_t) P_ext / (alpha_A H),
    sigma_yy = E1 u_y' + eta_t u_t'                                  (eq. 3)

on ``0 <= y <= L`` with ``u_y(0, t) = U(t)`` (the rod) and ``u_y'(L, t) = 0`` (Methods). At
``U = 0`` the frictional stress is ``mu_K P_ext`` everywhere (the state right after bulk
sliding). A quasi-static precursor of length ``l(U)`` slips with ``mu = mu_S`` and becomes
unstable at the critical area ``A_c`` of eq. (4); ``mu_M = mu_K + (mu_S - mu_K) A_c/A_0``
(eq. 6).

Every function here is a plain function of the physical parameters, vectorised (numpy
broadcasting) over ``p_ext``, ``L`` and ``alpha``; each one writes out the paper's equation
it names, so that the checks in :mod:`skfric.analysis.checks` test the paper's algebra, not a
re-derivation. Areas are returned as ``A/A_0`` (``A_0 = L W``; ``W`` drops out).
"""

from __future__ import annotations

import numpy as np

from .common import PAPER, ModelParams, check_params, clip_area, out, positive, nonnegative
from .common import quadratic_roots, solve_decreasing

#: The paper's fitted thickness parameter for this model (Figs. 2(b), 3(c)).
ALPHA_A = 0.2


def _args(p_ext, L, alpha, params):
    check_params(params)
    p_ext = positive("p_ext", p_ext)
    L = positive("L", L)
    alpha = positive("alpha", alpha)
    return np.broadcast_arrays(p_ext, L, alpha)


def weakening_rate(p_ext, alpha=ALPHA_A, params: ModelParams = PAPER):
    """``gamma = (mu_S - mu_K) P_ext / (v_c alpha_A H)``: the negative damping per unit mass
    density of the velocity weakening (S-eq. eom_sa), units of ``stress x time / length^2``.
    """
    check_params(params)
    p_ext = positive("p_ext", p_ext)
    alpha = positive("alpha", alpha)
    return out(params.dmu * p_ext / (params.v_c * alpha * params.H))


# ----------------------------------------------------------------- quasi-static solution
def u_y0(y, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Displacement at ``U = 0`` (friction ``mu_K P_ext`` everywhere), S-eq. u0_1dl.

    ``u_y0(y) = mu_K P_ext / (E1 alpha_A H) (y^2 / 2 - L y)``.

    Parameters
    ----------
    y : float or array_like
        Position along the block, ``0 <= y <= L`` (length units).
    p_ext : float or array_like
        External pressure ``P_ext > 0`` (stress units).
    L : float or array_like
        Block length ``> 0`` (length units).
    alpha : float or array_like
        Thickness parameter ``alpha_A > 0`` (dimensionless).
    params : ModelParams

    Returns
    -------
    float or ndarray
        ``u_y0`` (length units); negative: the rod side is compressed.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    y = nonnegative("y", y)
    return out(params.mu_k * p_ext / (params.E1 * alpha * params.H) * (y * y / 2.0 - L * y))


def precursor_length(U, p_ext, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Length of the quasi-static precursor slip, S-eq. l_u1.

    ``l = {2 E1 alpha_A H U / ((mu_S - mu_K) P_ext)}^(1/2)``; valid while ``l <= L``.

    Parameters
    ----------
    U : float or array_like
        Rod displacement since the last bulk slip, ``>= 0`` (length units).
    p_ext, alpha, params
        As in :func:`u_y0`.

    Returns
    -------
    float or ndarray
        ``l`` (length units), not clipped to ``L``.
    """
    check_params(params)
    U = nonnegative("U", U)
    p_ext = positive("p_ext", p_ext)
    alpha = positive("alpha", alpha)
    return out(np.sqrt(2.0 * params.E1 * alpha * params.H * U / (params.dmu * p_ext)))


def u_y1(y, U, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Displacement inside the precursor (``0 <= y <= l``, ``mu = mu_S``), S-eq. u1.

    ``u_y1 = u_y0 + (mu_S - mu_K) P_ext / (2 E1 alpha_A H) (y^2 - 2 l y + l^2)``, with ``l``
    from :func:`precursor_length`. Units and parameters as in :func:`u_y0`.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    y = nonnegative("y", y)
    length = precursor_length(U, p_ext, alpha, params)
    return out(u_y0(y, p_ext, L, alpha, params) + params.dmu * p_ext
               / (2.0 * params.E1 * alpha * params.H) * (y * y - 2.0 * length * y + length ** 2))


def displacement(y, U, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """The quasi-static solution ``u_y^(a)(y)``, S-eq. ua: ``u_y1`` for ``y <= l``, else ``u_y0``.

    Units and parameters as in :func:`u_y0`; ``U`` as in :func:`precursor_length`.
    """
    length = precursor_length(U, p_ext, alpha, params)
    return out(np.where(np.asarray(y) <= length, u_y1(y, U, p_ext, L, alpha, params),
                        u_y0(y, p_ext, L, alpha, params)))


def area_ratio(U, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Precursor area ``A/A_0 = l/L`` on the quasi-static branch (S-eqs. def_l, A_u1).

    Clipped at 1 (the whole interface slips). Parameters as in :func:`precursor_length`.
    """
    L = positive("L", L)
    return out(np.minimum(precursor_length(U, p_ext, alpha, params) / L, 1.0))


def friction_ratio(U, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """``F_T/F_N = mu_K + (mu_S - mu_K) A/A_0`` along the quasi-static branch (S-eq. FT_ver2).

    Parameters as in :func:`precursor_length`; dimensionless result.
    """
    return out(params.mu_k + params.dmu * area_ratio(U, p_ext, L, alpha, params))


def critical_displacement(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Rod displacement at which the precursor reaches ``A_c`` (S-eq. l_u1 solved for ``U``).

    ``U_c = (mu_S - mu_K) P_ext (A_c L / A_0)^2 / (2 E1 alpha_A H)``, with the clipped
    closed-form ``A_c/A_0``. Length units.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    length = critical_area(p_ext, L, alpha, params) * L
    return out(params.dmu * p_ext * length ** 2 / (2.0 * params.E1 * alpha * params.H))


# ----------------------------------------------------------------- stability
def growth_rates(area_ratio, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER, m: int = 1):
    """Both eigenvalues ``lambda_m`` of the precursor's mode ``m``, S-eq. lambda_ver3.

    ``rho L^2 lambda^2 + [k^2 eta_t (A/A_0)^-2 - gamma L^2] lambda + k^2 E1 (A/A_0)^-2 = 0``
    with ``k = m pi`` and ``gamma`` from :func:`weakening_rate`.

    Parameters
    ----------
    area_ratio : float or array_like
        Precursor area ``A/A_0 > 0``.
    p_ext, L, alpha, params
        As in :func:`u_y0`.
    m : int
        Mode number ``>= 1``.

    Returns
    -------
    (ndarray, ndarray)
        The two complex roots (1/time units), the larger real part first.
    """
    if not (isinstance(m, (int, np.integer)) and m >= 1):
        raise ValueError(f"m = {m!r} is outside the allowed range: integers >= 1")
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    a = positive("area_ratio", area_ratio)
    k2 = (m * np.pi) ** 2
    gamma = weakening_rate(p_ext, alpha, params)
    return quadratic_roots(params.rho * L ** 2,
                           k2 * params.eta_t / a ** 2 - gamma * L ** 2,
                           k2 * params.E1 / a ** 2)


def critical_area_residual(area_ratio, p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Relative residual ``LHS / RHS - 1`` of eq. (4) at ``A_c/A_0 = area_ratio``.

    Eq. (4): ``pi^2 eta_t (A_c/A_0)^-2 + 2 pi L sqrt(rho E1) (A_c/A_0)^-1
    = (mu_S - mu_K) P_ext L^2 / (v_c alpha_A H)``. Strictly decreasing in the area.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    a = positive("area_ratio", area_ratio)
    lhs = (np.pi ** 2 * params.eta_t / a ** 2
           + 2.0 * np.pi * L * np.sqrt(params.rho * params.E1) / a)
    rhs = params.dmu * p_ext * L ** 2 / (params.v_c * alpha * params.H)
    return out(lhs / rhs - 1.0)


def critical_area_implicit(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """``A_c/A_0`` as the root of the implicit eq. (4), by bracketing (not clipped)."""
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    res = np.empty(p_ext.shape)
    for idx in np.ndindex(p_ext.shape):
        res[idx] = solve_decreasing(
            lambda a: critical_area_residual(a, p_ext[idx], L[idx], alpha[idx], params))
    return out(res)


def critical_area_closed(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """``A_c/A_0`` from the closed form S-eq. lc_p_1dl_ver2 (not clipped).

    ``A_c/A_0 = pi eta_t / (L [-sqrt(rho E1) + sqrt(rho E1 + (mu_S - mu_K) P_ext eta_t /
    (v_c alpha_A H))])``. Dimensionless.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    re1 = params.rho * params.E1
    gamma = weakening_rate(p_ext, alpha, params)
    # sqrt(a + b) - sqrt(a) written as b / (sqrt(a + b) + sqrt(a)) to avoid cancellation
    # when the weakening term is small (large areas)
    b = gamma * params.eta_t
    denom = L * b / (np.sqrt(re1 + b) + np.sqrt(re1))
    return out(np.pi * params.eta_t / denom)


def critical_area(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER, clip: bool = True):
    """Normalised critical area ``A_c/A_0`` (closed form S-eq. lc_p_1dl_ver2 of eq. 4).

    Parameters
    ----------
    p_ext : float or array_like
        External pressure ``P_ext > 0`` (stress units).
    L : float or array_like
        Block length ``> 0`` (length units).
    alpha : float or array_like
        Thickness parameter ``alpha_A > 0``.
    params : ModelParams
    clip : bool
        Clip at 1: a value above 1 means that the whole interface slips quasi-statically
        before the precursor can become unstable (then ``mu_M = mu_S``). See
        :func:`whole_interface_slips`.

    Returns
    -------
    float or ndarray
        ``A_c/A_0`` (dimensionless).
    """
    a = critical_area_closed(p_ext, L, alpha, params)
    return clip_area(a)[0] if clip else a


def whole_interface_slips(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """True where eq. (4) gives ``A_c/A_0 > 1``: the precursor covers the whole interface."""
    return clip_area(critical_area_closed(p_ext, L, alpha, params))[1]


def critical_area_asymptotic(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Small-area form of ``A_c/A_0``, eq. (5) as printed (not clipped).

    ``A_c/A_0 ~ pi ((mu_S - mu_K)/alpha_A)^(-1/2) (P_ext H / (eta_t v_c))^(-1/2) (L/H)^(-1)``.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    H = params.H
    return out(np.pi * (params.dmu / alpha) ** -0.5
               * (p_ext * H / (params.eta_t * params.v_c)) ** -0.5 * (L / H) ** -1.0)


def mu_m(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Macroscopic static friction coefficient, eq. (6) with the clipped ``A_c/A_0`` of eq. (4).

    ``mu_M = mu_K + (mu_S - mu_K) A_c/A_0``; ``mu_S`` where the whole interface slips.
    """
    return out(params.mu_k + params.dmu * critical_area(p_ext, L, alpha, params))


def mu_m_asymptotic(p_ext, L, alpha=ALPHA_A, params: ModelParams = PAPER):
    """Small-area form of ``mu_M``, eq. (7) as printed (not clipped).

    ``mu_M - mu_K ~ pi (mu_S - mu_K)^(1/2) alpha_A^(1/2) (P_ext H / (eta_t v_c))^(-1/2)
    (L/H)^(-1)``; returns ``mu_M``.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    H = params.H
    return out(params.mu_k + np.pi * params.dmu ** 0.5 * alpha ** 0.5
               * (p_ext * H / (params.eta_t * params.v_c)) ** -0.5 * (L / H) ** -1.0)

"""The non-uniform-pressure model of Otsuki & Matsukawa (2013), Supplementary Note 3.

Equation of motion (S-eq. eom_2013) on ``0 <= y <= L``::

    rho u_tt = d sigma_yy / dy + (sigma_zy - mu(u_t) p(y)) / (alpha H),
    sigma_yy = E1 u_y' + eta_t u_t'                              (S-eq. sigma_yy_2013)
    sigma_zy = E2 (U - u) / (H/2) + (eta1/2) (V_rod - u_t) / (H/2)   (S-eq. sigma_zy_2013)

with ``p(y) = 2 P_ext y / L`` (the torque makes the pressure grow along the push) and free
ends ``u_y'(0) = u_y'(L) = 0`` (S-eq. bc_2013): the rod drives the interface through the
shear coupling ``sigma_zy``, not through a boundary condition.

Printed in the paper: the implicit equation for ``A_c/A_0`` (S-eq. Ac_equal_2013), its
small-area form (S-eq. Ac_A0_2013), and ``mu_M - mu_K`` (main-text eq. mu_p_1dl_2013, with
"``mu_M`` also given by eq. (6)").

Not printed, derived here (see docs/analysis.md) for the same model and the same
assumptions as Supplementary Note 2 (``mu = mu_S`` in the precursor, the stick region frozen at
the ``U = 0`` state, ``V_rod -> 0``):

* with ``kappa = sqrt(2 E2 / (alpha E1)) / H`` and ``s = (mu_S - mu_K) P_ext H / (E2 L)``,
  the precursor length ``l`` and the rod displacement satisfy
  ``U = s (l - tanh(kappa l / 2) / kappa)``  (C^1 matching at ``y = l`` and ``u_y'(0) = 0``);
* the stick region carries ``mu_K p + 2 E2 U / H``, so the force balance gives
  ``F_T/F_N = mu_K + (mu_S - mu_K) [a^2 + 2 (1 - a)(a - tanh(kappa a L / 2) / (kappa L))]``
  with ``a = l/L``. This is eq. (6) only in the limit ``kappa L -> 0``;
* the small-area limit of S-eq. Ac_equal_2013 has the prefactor
  ``(pi^4 / (4 (pi^2 - 4)))^(1/3) = 1.6069``, not the printed ``pi^2 / (pi^2 - 4) = 1.6815``.
"""

from __future__ import annotations

import numpy as np

from .common import PAPER, ModelParams, check_params, clip_area, out, positive, nonnegative
from .common import quadratic_roots, solve_decreasing

#: The thickness parameter the paper fits for this model (Supplementary Fig. S3).
ALPHA = 0.05

#: ``(pi^2 - 4) / pi^2``: the pressure ``2 P_ext y / L`` projected on the precursor's first
#: mode ``cos(pi y / (2 l))``, per unit ``P_ext A/A_0`` (derivation of S-eq. Ac_equal_2013).
MODE_PRESSURE_FACTOR = (np.pi ** 2 - 4.0) / np.pi ** 2

#: Prefactor of S-eq. Ac_A0_2013 as printed.
PRINTED_PREFACTOR = np.pi ** 2 / (np.pi ** 2 - 4.0)

#: The small-area limit of S-eq. Ac_equal_2013 (derived; differs from the printed one).
LIMIT_PREFACTOR = (np.pi ** 4 / (4.0 * (np.pi ** 2 - 4.0))) ** (1.0 / 3.0)


def _args(p_ext, L, alpha, params):
    check_params(params)
    p_ext = positive("p_ext", p_ext)
    L = positive("L", L)
    alpha = positive("alpha", alpha)
    return np.broadcast_arrays(p_ext, L, alpha)


def pressure(y, p_ext, L):
    """Bottom pressure of the 2013 model, ``p(y) = 2 P_ext y / L`` (stress units)."""
    y = nonnegative("y", y)
    return out(2.0 * positive("p_ext", p_ext) * y / positive("L", L))


def coupling_wavenumber(alpha=ALPHA, params: ModelParams = PAPER):
    """``kappa = sqrt(2 E2 / (alpha E1)) / H`` (1/length): the inverse screening length of the
    shear coupling ``sigma_zy`` against the longitudinal stiffness (derived)."""
    check_params(params)
    alpha = positive("alpha", alpha)
    return out(np.sqrt(2.0 * params.E2 / (alpha * params.E1)) / params.H)


def u_y0(y, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Displacement at ``U = 0`` with friction ``mu_K p(y)`` everywhere (derived).

    Solves ``alpha H E1 u'' - (2 E2 / H) u = mu_K p(y)``, ``u'(0) = u'(L) = 0``:
    ``u = -c y + (c / kappa) [sinh(kappa y) + (1 - cosh(kappa L)) / sinh(kappa L) cosh(kappa y)]``
    with ``c = mu_K P_ext H / (E2 L)``. Length units.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    y = nonnegative("y", y)
    kappa = coupling_wavenumber(alpha, params)
    c = params.mu_k * p_ext * params.H / (params.E2 * L)
    return out(-c * y + c / kappa * (np.sinh(kappa * y) + (1.0 - np.cosh(kappa * L))
                                     / np.sinh(kappa * L) * np.cosh(kappa * y)))


def displacement_at_length(length, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Rod displacement ``U`` at which the quasi-static precursor has length ``l`` (derived).

    ``U = s (l - tanh(kappa l / 2) / kappa)``, ``s = (mu_S - mu_K) P_ext H / (E2 L)``; for
    ``kappa l << 1`` this is ``U = s l / 2``, for ``kappa l >> 1`` ``U = s (l - 1/kappa)``.
    Length units; ``l`` up to ``L``.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    length = nonnegative("length", length)
    kappa = coupling_wavenumber(alpha, params)
    s = params.dmu * p_ext * params.H / (params.E2 * L)
    return out(s * (length - np.tanh(kappa * length / 2.0) / kappa))


def precursor_length(U, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Inverse of :func:`displacement_at_length` (monotone), clipped at ``L`` (length units)."""
    from scipy.optimize import brentq

    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    U = nonnegative("U", U)
    U, p_ext, L, alpha = np.broadcast_arrays(U, p_ext, L, alpha)
    res = np.empty(U.shape)
    for idx in np.ndindex(U.shape):
        def f(length):
            return displacement_at_length(length, p_ext[idx], L[idx], alpha[idx], params) - U[idx]
        if U[idx] == 0.0:
            res[idx] = 0.0
        elif f(L[idx]) <= 0.0:
            res[idx] = L[idx]
        else:
            res[idx] = brentq(f, 0.0, L[idx], xtol=1e-15 * L[idx], rtol=4 * np.finfo(float).eps)
    return out(res)


def area_ratio(U, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """``A/A_0 = l/L`` on the quasi-static branch (derived), clipped at 1."""
    return out(precursor_length(U, p_ext, L, alpha, params) / positive("L", L))


def friction_ratio_at_area(area_ratio, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Quasi-static ``F_T/F_N`` at precursor area ``a = A/A_0`` (derived force balance).

    ``mu_K + (mu_S - mu_K) [a^2 + 2 (1 - a) (a - tanh(kappa a L / 2) / (kappa L))]``: the
    precursor carries ``mu_S p`` on a fraction ``a^2`` of the load, the stick region the
    static stress ``mu_K p + 2 E2 U / H``. Tends to eq. (6) as ``kappa L -> 0``.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    a = in_unit("area_ratio", area_ratio)
    kappa = coupling_wavenumber(alpha, params)
    stick = 2.0 * (1.0 - a) * (a - np.tanh(kappa * a * L / 2.0) / (kappa * L))
    return out(params.mu_k + params.dmu * (a * a + stick))


def friction_ratio(U, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Quasi-static ``F_T/F_N`` against the rod displacement ``U`` (derived)."""
    return friction_ratio_at_area(area_ratio(U, p_ext, L, alpha, params), p_ext, L, alpha,
                                  params)


def in_unit(name, value):
    """``value`` in ``[0, 1]`` as an array, else ``ValueError``."""
    arr = nonnegative(name, value)
    if np.any(arr > 1.0):
        raise ValueError(f"{name} = {float(np.max(arr)):g} is outside the allowed range [0, 1]")
    return arr


# ----------------------------------------------------------------- stability
def growth_rates(area_ratio, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Both eigenvalues of the precursor's first mode ``cos(pi y / (2 l))`` (derived; the
    quadratic behind S-eq. Ac_equal_2013), multiplied through by ``L^2``::

        rho L^2 lambda^2 + [pi^2 eta_t / 4 a^-2 + eta1 L^2 / (alpha H^2)
                            - (pi^2 - 4)/pi^2 gamma L^2 a] lambda
                         + pi^2 E1 / 4 a^-2 + 2 E2 L^2 / (alpha H^2) = 0,

    ``gamma = (mu_S - mu_K) P_ext / (v_c alpha H)``, ``a = A/A_0``. Returns the two complex
    roots (1/time), the larger real part first.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    a = positive("area_ratio", area_ratio)
    H = params.H
    gamma = params.dmu * p_ext / (params.v_c * alpha * H)
    b = (np.pi ** 2 * params.eta_t / 4.0 / a ** 2 + params.eta1 * L ** 2 / (alpha * H ** 2)
         - MODE_PRESSURE_FACTOR * gamma * L ** 2 * a)
    c = np.pi ** 2 * params.E1 / 4.0 / a ** 2 + 2.0 * params.E2 * L ** 2 / (alpha * H ** 2)
    return quadratic_roots(params.rho * L ** 2, b, c)


def critical_area_residual(area_ratio, p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """Relative residual ``LHS / RHS - 1`` of S-eq. Ac_equal_2013 (strictly decreasing)::

        pi^2 eta_t / 4 a^-2 + (eta1 / alpha)(L/H)^2
          + 2 L sqrt(rho {pi^2 E1 / 4 a^-2 + (2 E2 / alpha)(L/H)^2})
        = (pi^2 - 4)/pi^2 (mu_S - mu_K) P_ext L^2 / (alpha v_c H) a
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    a = positive("area_ratio", area_ratio)
    H = params.H
    lhs = (np.pi ** 2 * params.eta_t / 4.0 / a ** 2 + params.eta1 / alpha * (L / H) ** 2
           + 2.0 * L * np.sqrt(params.rho * (np.pi ** 2 * params.E1 / 4.0 / a ** 2
                                             + 2.0 * params.E2 / alpha * (L / H) ** 2)))
    rhs = MODE_PRESSURE_FACTOR * params.dmu * p_ext * L ** 2 / (alpha * params.v_c * H) * a
    return out(lhs / rhs - 1.0)


def critical_area_implicit(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """``A_c/A_0``: the root of S-eq. Ac_equal_2013, solved numerically (not clipped)."""
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    res = np.empty(p_ext.shape)
    for idx in np.ndindex(p_ext.shape):
        res[idx] = solve_decreasing(
            lambda a: critical_area_residual(a, p_ext[idx], L[idx], alpha[idx], params))
    return out(res)


def critical_area(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER, clip: bool = True):
    """``A_c/A_0`` of S-eq. Ac_equal_2013, clipped at 1 unless ``clip=False``.

    Parameters
    ----------
    p_ext : float or array_like
        Mean external pressure ``P_ext > 0`` (stress units).
    L : float or array_like
        Block length ``> 0`` (length units).
    alpha : float or array_like
        Fitting parameter ``alpha > 0`` (the paper uses 0.05).
    params : ModelParams
    clip : bool
        A value above 1 means the whole interface slips (``mu_M = mu_S``).
    """
    a = critical_area_implicit(p_ext, L, alpha, params)
    return clip_area(a)[0] if clip else a


def whole_interface_slips(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """True where S-eq. Ac_equal_2013 gives ``A_c/A_0 > 1``."""
    return clip_area(critical_area_implicit(p_ext, L, alpha, params))[1]


def critical_area_asymptotic(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER,
                             prefactor: float = PRINTED_PREFACTOR):
    """Small-area form S-eq. Ac_A0_2013 (not clipped)::

        A_c/A_0 ~ C ((mu_S - mu_K)/alpha)^(-1/3) (P_ext H / (eta_t v_c))^(-1/3) (L/H)^(-2/3)

    with ``C = pi^2 / (pi^2 - 4)`` as printed (default). The actual small-area limit of
    S-eq. Ac_equal_2013 has ``C =`` :data:`LIMIT_PREFACTOR`; pass it to get that limit.
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    H = params.H
    return out(prefactor * (params.dmu / alpha) ** (-1.0 / 3.0)
               * (p_ext * H / (params.eta_t * params.v_c)) ** (-1.0 / 3.0)
               * (L / H) ** (-2.0 / 3.0))


def critical_area_limit(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """The true small-area limit of S-eq. Ac_equal_2013 (prefactor :data:`LIMIT_PREFACTOR`)."""
    return critical_area_asymptotic(p_ext, L, alpha, params, prefactor=LIMIT_PREFACTOR)


def mu_m(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """``mu_M`` as the paper states it for this model: eq. (6) with S-eq. Ac_equal_2013."""
    return out(params.mu_k + params.dmu * critical_area(p_ext, L, alpha, params))


def mu_m_force_balance(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER):
    """``mu_M`` from the derived quasi-static force balance at ``A_c`` (see
    :func:`friction_ratio_at_area`): what ``F_T/F_N`` of the model reaches at ``A_c``."""
    a = critical_area(p_ext, L, alpha, params)
    return friction_ratio_at_area(a, p_ext, L, alpha, params)


def mu_m_asymptotic(p_ext, L, alpha=ALPHA, params: ModelParams = PAPER,
                    prefactor: float = PRINTED_PREFACTOR):
    """Main-text eq. mu_p_1dl_2013 as printed::

        mu_M - mu_K ~ C (mu_S - mu_K)^(2/3) alpha^(1/3) (P_ext H / (eta_t v_c))^(-1/3)
                      (L/H)^(-2/3),     C = pi^2 / (pi^2 - 4);

    returns ``mu_M``. It is ``(mu_S - mu_K)`` times S-eq. Ac_A0_2013, i.e. eq. (6).
    """
    p_ext, L, alpha = _args(p_ext, L, alpha, params)
    H = params.H
    return out(params.mu_k + prefactor * params.dmu ** (2.0 / 3.0) * alpha ** (1.0 / 3.0)
               * (p_ext * H / (params.eta_t * params.v_c)) ** (-1.0 / 3.0)
               * (L / H) ** (-2.0 / 3.0))

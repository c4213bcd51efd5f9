"""Material constants and parameter handling shared by the simplified models.

The paper (Iwashita, Matsukawa & Otsuki, Sci. Rep. 13, 2511, 2023) reduces the 3D block to
1D effective models whose elastic and viscous constants are combinations of the 3D ones:

* ``E1 = E / ((1 + nu)(1 - nu))`` -- plane-stress longitudinal modulus (main text, after
  eq. 3: the block is a thin plate in the large-``L/H`` model);
* ``E2 = E / (2 (1 + nu))`` -- shear modulus (after eq. 10, large-``W/H`` model);
* ``eta_t = eta1 (eta1 + 2 eta2) / (eta1 + eta2)`` -- plane-stress viscosity of the same
  plate (after eq. 3); the shear viscosity of the large-``W/H`` model is ``eta1 / 2``.

All quantities are dimensional-consistent: with the paper's choice ``H = rho = E = 1`` the
time unit is ``H sqrt(rho / E)``, speeds are in ``sqrt(E / rho)`` and stresses in ``E``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import laws

#: ``v_e / V_rod`` of the paper's regularised static friction (Methods).
from laws.spec import VE_OVER_VROD  # noqa: E402  (one definition for the project)


def E1(E, nu):
    """Plane-stress longitudinal modulus ``E1 = E / ((1 + nu)(1 - nu))`` (after eq. 3).

    Parameters
    ----------
    E : float or array_like
        Young's modulus (stress units), ``> 0``.
    nu : float or array_like
        Poisson's ratio, in ``(-1, 0.5)``.

    Returns
    -------
    float or ndarray
        ``E1`` (stress units).
    """
    E = in_range("E", E, low=0.0, low_open=True)
    nu = in_range("nu", nu, low=-1.0, high=0.5, low_open=True, high_open=True)
    return out(E / ((1.0 + nu) * (1.0 - nu)))


def E2(E, nu):
    """Shear modulus ``E2 = E / (2 (1 + nu))`` (after eq. 10).

    Parameters
    ----------
    E : float or array_like
        Young's modulus (stress units), ``> 0``.
    nu : float or array_like
        Poisson's ratio, in ``(-1, 0.5)``.

    Returns
    -------
    float or ndarray
        ``E2`` (stress units).
    """
    E = in_range("E", E, low=0.0, low_open=True)
    nu = in_range("nu", nu, low=-1.0, high=0.5, low_open=True, high_open=True)
    return out(E / (2.0 * (1.0 + nu)))


def eta_t(eta1, eta2):
    """Plane-stress viscosity ``eta_t = eta1 (eta1 + 2 eta2) / (eta1 + eta2)`` (after eq. 3).

    Parameters
    ----------
    eta1, eta2 : float or array_like
        Viscosities of ``sigma_V = eta1 epsdot + eta2 tr(epsdot) I`` (Methods, eq. sigma_V),
        ``eta1 > 0``, ``eta2 >= 0`` (stress x time units).

    Returns
    -------
    float or ndarray
        ``eta_t`` (stress x time units).
    """
    eta1 = in_range("eta1", eta1, low=0.0, low_open=True)
    eta2 = in_range("eta2", eta2, low=0.0)
    return out(eta1 * (eta1 + 2.0 * eta2) / (eta1 + eta2))


@dataclasses.dataclass(frozen=True)
class ModelParams:
    """Material, friction and driving parameters of the simplified models.

    Defaults are the paper's (Methods, "Parameters"), dimensionless with ``H = rho = E = 1``.

    Parameters
    ----------
    E : float
        Young's modulus, ``> 0`` (stress units).
    nu : float
        Poisson's ratio, in ``(-1, 0.5)``.
    rho : float
        Density, ``> 0``.
    eta1, eta2 : float
        Viscosities (Methods, eq. sigma_V), ``eta1 > 0``, ``eta2 >= 0``.
    H : float
        Block height, ``> 0`` (length units); the thickness parameters ``alpha`` multiply it.
    mu_s : float
        Local static friction coefficient, ``> mu_k``.
    mu_k : float
        Local kinetic friction coefficient, ``0 <= mu_k < mu_s``.
    v_c : float
        Characteristic velocity of the velocity weakening (Methods, eq. mu_v), ``> 0``.
    v_rod : float
        Rod speed, ``> 0``; only the 1D simulators use it (the theory is quasi-static).
    ve_over_vrod : float
        ``v_e / V_rod`` of the regularised static friction, in ``[0, v_c / V_rod)``;
        ``0`` is exact static friction.
    """

    E: float = 1.0
    nu: float = 0.34
    rho: float = 1.0
    eta1: float = 2.0
    eta2: float = 2.0
    H: float = 1.0
    mu_s: float = 0.38
    mu_k: float = 0.1
    v_c: float = 3.4e-4
    v_rod: float = 2e-5
    ve_over_vrod: float = VE_OVER_VROD

    def __post_init__(self):
        for name in ("E", "rho", "H", "v_c", "v_rod", "eta1"):
            _scalar(name, getattr(self, name), low=0.0, low_open=True)
        _scalar("nu", self.nu, low=-1.0, high=0.5, low_open=True, high_open=True)
        _scalar("eta2", self.eta2, low=0.0)
        _scalar("mu_k", self.mu_k, low=0.0)
        _scalar("mu_s", self.mu_s, low=self.mu_k, low_open=True)
        _scalar("ve_over_vrod", self.ve_over_vrod, low=0.0, high=self.v_c / self.v_rod,
                high_open=True)

    @property
    def E1(self) -> float:
        """``E / ((1 + nu)(1 - nu))``."""
        return float(E1(self.E, self.nu))

    @property
    def E2(self) -> float:
        """``E / (2 (1 + nu))``."""
        return float(E2(self.E, self.nu))

    @property
    def eta_t(self) -> float:
        """``eta1 (eta1 + 2 eta2) / (eta1 + eta2)``."""
        return float(eta_t(self.eta1, self.eta2))

    @property
    def v_e(self) -> float:
        """Regularisation velocity ``v_e = ve_over_vrod * v_rod``."""
        return self.ve_over_vrod * self.v_rod

    @property
    def dmu(self) -> float:
        """``mu_s - mu_k``."""
        return self.mu_s - self.mu_k

    def law(self) -> laws.VelocityWeakening:
        """The paper's velocity-weakening law (Methods, eq. mu_v) with these parameters."""
        return laws.VelocityWeakening(mu_s=self.mu_s, mu_k=self.mu_k, v_c=self.v_c, v_e=self.v_e)

    def replace(self, **changes) -> "ModelParams":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


in_range = laws.check_range  # ``value`` of any shape, or ValueError naming it and its range


def _scalar(name, value, **limits) -> float:
    """Validate one scalar (``ValueError`` naming it and its allowed range)."""
    if np.ndim(value) != 0:
        raise ValueError(f"{name} must be a scalar, got shape {np.shape(value)}")
    return float(in_range(name, value, **limits))


def positive(name: str, value) -> np.ndarray:
    """``value`` as a float array, or ``ValueError`` unless every entry is finite and ``> 0``."""
    return in_range(name, value, low=0.0, low_open=True)


def nonnegative(name: str, value) -> np.ndarray:
    """``value`` as a float array, or ``ValueError`` unless every entry is finite and ``>= 0``."""
    return in_range(name, value, low=0.0)


#: The paper's parameter set (Methods, "Parameters").
PAPER = ModelParams()

#: The Author Correction (Sci. Rep. 14, 5461, 2024): ``V_rod = 2.83e-5``, ``eta1 = eta2 = 1.41``,
#: ``v_c = 4.81e-4``.
CORRECTED = ModelParams(eta1=1.41, eta2=1.41, v_c=4.81e-4, v_rod=2.83e-5)


def check_params(params) -> ModelParams:
    """``params`` if it is a :class:`ModelParams`, else ``TypeError``."""
    if not isinstance(params, ModelParams):
        raise TypeError(f"params must be a ModelParams, got {type(params).__name__}")
    return params


def out(x):
    """A 0-d result as a Python float, arrays unchanged (so scalar calls return scalars)."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def solve_decreasing(func, *, lo: float = 1e-8, hi: float = 10.0, rtol: float = 1e-15) -> float:
    """Root of a strictly decreasing ``func`` on ``(0, inf)`` (bracket widened as needed).

    Used for the implicit critical-area equations, whose residuals are monotone in the area.
    """
    from scipy.optimize import brentq

    f_lo, f_hi = func(lo), func(hi)
    while f_lo < 0.0:
        lo *= 1e-3
        if lo < 1e-300:
            raise ArithmeticError("no sign change found below the bracket")
        f_lo = func(lo)
    while f_hi > 0.0:
        hi *= 10.0
        if hi > 1e300:
            raise ArithmeticError("no sign change found above the bracket")
        f_hi = func(hi)
    return brentq(func, lo, hi, xtol=1e-300, rtol=max(rtol, 4 * np.finfo(float).eps),
                  maxiter=500)


def clip_area(ratio):
    """``(min(ratio, 1), ratio > 1)``: ``A_c/A_0 > 1`` means the whole interface slips."""
    ratio = np.asarray(ratio, dtype=float)
    return out(np.minimum(ratio, 1.0)), (bool(ratio > 1.0) if ratio.ndim == 0 else ratio > 1.0)


def quadratic_roots(a2, a1, a0):
    """Both roots of ``a2 x^2 + a1 x + a0 = 0`` (complex), the larger real part first."""
    a2, a1, a0 = np.broadcast_arrays(*(np.asarray(c, dtype=complex) for c in (a2, a1, a0)))
    disc = np.sqrt(a1 * a1 - 4.0 * a2 * a0)
    r1 = (-a1 + disc) / (2.0 * a2)
    r2 = (-a1 - disc) / (2.0 * a2)
    swap = r2.real > r1.real
    return np.where(swap, r2, r1), np.where(swap, r1, r2)


__all__ = ["E1", "E2", "eta_t", "ModelParams", "PAPER", "CORRECTED", "VE_OVER_VROD",
           "in_range", "positive", "nonnegative", "check_params", "clip_area", "quadratic_roots",
           "solve_decreasing", "out"]

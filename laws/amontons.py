"""Amontons-type laws: local friction proportional to the normal force.

* :class:`VelocityWeakening` -- the paper's law, Methods eq. (mu_v);
* :class:`Coulomb` -- static ``mu_S`` and kinetic ``mu_K`` (the ``v_c -> 0`` limit);
* :class:`ConstantFriction` -- ``mu_S = mu_K = mu``: the control case where Amontons' law
  must hold for the block as a whole;
* :func:`otsuki2013` -- the friction parameters of the 2013 FEM study that the paper adopts.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .base import FrictionLaw, check_array, slip_kernel


def _check_static_kinetic(mu_s, mu_k) -> None:
    mu_s = check_array("mu_s", mu_s, low=0.0)
    mu_k = check_array("mu_k", mu_k, low=0.0)
    if np.any(mu_k > mu_s):
        raise ValueError(f"mu_k = {np.max(mu_k):g} must not exceed mu_s = {np.min(mu_s):g} "
                         "(allowed range: 0 <= mu_k <= mu_s)")


@slip_kernel
def _velocity_weakening_kernel(w, a, dt, params, i, state):
    mu_s = params[0, i]
    mu_k = params[1, i]
    v_c = params[2, i]
    v_e = params[3, i]
    # Branches from fast to slow: the first valid one is the root that continues a slip.
    s = w - a * mu_k
    if s >= v_c:
        return s, mu_k
    slope = (mu_s - mu_k) / v_c
    den = 1.0 - a * slope
    if den != 0.0:
        s = (w - a * mu_s) / den
        if v_e < s < v_c:
            return s, mu_s - slope * s
    if v_e > 0.0:  # regularised static branch mu_S v / v_e
        s = w / (1.0 + a * mu_s / v_e)
        return s, mu_s * s / v_e
    if a > 0.0:  # exact static friction, |traction| = m w / dt <= mu_S N
        return 0.0, min(w / a, mu_s)
    return 0.0, 0.0


@slip_kernel
def _coulomb_kernel(w, a, dt, params, i, state):
    mu_s = params[0, i]
    mu_k = params[1, i]
    if w <= a * mu_s:
        return 0.0, (w / a if a > 0.0 else 0.0)
    return w - a * mu_k, mu_k


@dataclasses.dataclass(frozen=True, eq=False)
class VelocityWeakening(FrictionLaw):
    """The paper's velocity-weakening law (Methods, eq. mu_v).

    ``mu(v) = mu_s v / v_e`` for ``0 <= v <= v_e``, ``mu_s - (mu_s - mu_k) v / v_c`` for
    ``v_e < v < v_c`` and ``mu_k`` for ``v >= v_c``. ``v_e = 0`` is exact static friction
    (set-valued at ``v = 0``, traction up to ``mu_s p``), not a small number.

    Parameters
    ----------
    mu_s : float or array
        Local static friction coefficient, ``>= mu_k``.
    mu_k : float or array
        Local kinetic friction coefficient, ``0 <= mu_k <= mu_s``.
    v_c : float or array
        Characteristic velocity of the weakening, ``> 0`` (speed units).
    v_e : float or array
        Regularisation velocity of static friction, ``0 <= v_e < v_c`` (speed units).
    """

    mu_s: float = 0.38
    mu_k: float = 0.1
    v_c: float = 3.4e-4
    v_e: float = 0.0

    name = "velocity-weakening"
    param_names = ("mu_s", "mu_k", "v_c", "v_e")
    kernel = _velocity_weakening_kernel

    def validate(self):
        _check_static_kinetic(self.mu_s, self.mu_k)
        v_c = check_array("v_c", self.v_c, low=0.0, low_open=True)
        v_e = check_array("v_e", self.v_e, low=0.0)
        if np.any(v_e >= v_c):
            raise ValueError(f"v_e = {np.max(v_e):g} must be smaller than v_c = {np.min(v_c):g} "
                             "(allowed range: 0 <= v_e < v_c)")

    def mu(self, v, state=None):
        """Friction coefficient; at ``v = 0`` with ``v_e = 0`` the static bound ``mu_s``."""
        v = np.abs(np.asarray(v, dtype=float))
        mu_s, mu_k, v_c, v_e = (np.asarray(p, dtype=float) for p in self.kernel_params())
        weak = mu_s - (mu_s - mu_k) * v / v_c
        with np.errstate(divide="ignore", invalid="ignore"):
            static = np.where(v_e > 0, mu_s * v / np.where(v_e > 0, v_e, 1.0), mu_s)
        return np.where(v <= v_e, static, np.where(v < v_c, weak, mu_k))

    @property
    def mu_static(self):
        return self.mu_s


@dataclasses.dataclass(frozen=True, eq=False)
class Coulomb(FrictionLaw):
    """Static ``mu_s`` at rest, kinetic ``mu_k`` in slip (the ``v_c -> 0`` limit).

    Parameters
    ----------
    mu_s : float or array
        Static friction coefficient, ``>= mu_k``.
    mu_k : float or array
        Kinetic friction coefficient, ``0 <= mu_k <= mu_s``.
    """

    mu_s: float = 0.38
    mu_k: float = 0.1

    name = "coulomb"
    param_names = ("mu_s", "mu_k")
    kernel = _coulomb_kernel

    def validate(self):
        _check_static_kinetic(self.mu_s, self.mu_k)

    def mu(self, v, state=None):
        """``mu_s`` at ``v = 0`` (the static bound), ``mu_k`` for ``v > 0``."""
        v = np.abs(np.asarray(v, dtype=float))
        return np.where(v > 0, self.mu_k, self.mu_s) * np.ones_like(v)

    @property
    def mu_static(self):
        return self.mu_s


@dataclasses.dataclass(frozen=True, eq=False)
class ConstantFriction(FrictionLaw):
    """Velocity-independent friction ``mu_s = mu_k = coefficient``; 0 is frictionless.

    Parameters
    ----------
    coefficient : float or array
        The friction coefficient, ``>= 0``.
    """

    coefficient: float = 0.3

    name = "constant"
    param_names = ("mu_s", "mu_k")
    kernel = _coulomb_kernel

    def validate(self):
        check_array("coefficient", self.coefficient, low=0.0)

    def kernel_params(self):
        return (self.coefficient, self.coefficient)

    def mu(self, v, state=None):
        v = np.asarray(v, dtype=float)
        return np.broadcast_to(np.asarray(self.coefficient, dtype=float), v.shape).copy()

    @property
    def mu_static(self):
        return self.coefficient


def otsuki2013(v_e: float = 0.0) -> VelocityWeakening:
    """The friction parameters of Otsuki & Matsukawa's 2013 FEM study (Sci. Rep. 3, 1586).

    The paper (Methods, "Parameters") takes ``mu_S = 0.38``, ``mu_K = 0.1`` and
    ``v_c sqrt(rho/E) = 3.4e-4`` "following previous FEM simulations"; this names that set so
    comparison runs read as such. Dimensionless units (``rho = E = 1``).
    """
    return VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=3.4e-4, v_e=v_e)

"""Dieterich-Ruina rate-and-state friction, regularised at v = 0 (arcsinh form).

The friction coefficient depends on the slip speed ``v`` and a state variable ``theta``
(a time: the age of the contacts),

    mu(v, theta) = a asinh( v / (2 v0) exp(psi / a) ),   psi = mu0 + b ln(v0 theta / D_c),

which equals the classical ``mu0 + a ln(v / v0) + b ln(v0 theta / D_c)`` up to a relative
error ``~ 1 / (4 z^2)``, ``z = v exp(psi / a) / (2 v0)``, once ``z >> 1``, and goes smoothly
to zero at ``v = 0`` instead of to minus infinity (Rice & Ben-Zion 1996, Lapusta et al. 2000).
The state follows one of two evolution laws:

* ageing (Dieterich):  d theta / dt = 1 - v theta / D_c   -- contacts heal at rest;
* slip (Ruina):        d theta / dt = -(v theta / D_c) ln(v theta / D_c)  -- no healing at rest.

Both have the steady state ``theta_ss = D_c / v``, where
``mu_ss(v) = mu0 + (a - b) ln(v / v0)``: velocity weakening for ``b > a``.

The paper (Discussion) names ageing as the ingredient its local law leaves out; this law adds
it. There is no exact stick: for ``w > 0`` the node always slips a little (``s > 0``).

Per-node update
---------------
Within a step the speed is implicit and the state explicit: the kernel solves

    s + alpha mu(s, theta_n) = w,    alpha = dt N / m,

for the new speed ``s`` with the state at the start of the step, then advances the state over
the step with the exact solution of its ODE at constant ``v = s``:

* ageing: ``theta_{n+1} = D_c / s + (theta_n - D_c / s) exp(-s dt / D_c)``,
* slip:   ``ln(s theta_{n+1} / D_c) = ln(s theta_n / D_c) exp(-s dt / D_c)``.

Why this split: ``g(s) = s + alpha mu(s, theta_n)`` is strictly increasing in ``s``, so the
balance has exactly one root in ``[0, w]`` whatever ``alpha`` (a coupled implicit state
could make ``g`` non-monotone for velocity-weakening parameters and large steps), and the exact
state update is unconditionally stable (the new ``theta``, or ``ln theta`` for the slip law,
is a convex combination of the old one and the steady state).

A node out of contact (``N = 0``, so ``alpha = 0``) moves at ``s = w`` and its state evolves
as if it slipped at that speed: on landing again it carries contacts as young as
``D_c / w`` rather than its age before lift-off.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from .base import FrictionLaw, check_array, slip_kernel

#: Evolution laws and the number that encodes them in the kernel's parameter rows.
EVOLUTION_LAWS = {"ageing": 0.0, "slip": 1.0}
_SLIP = EVOLUTION_LAWS["slip"]

# The speed solve stops at a residual |g| <= _REL_TOL w or a bracket narrower than
# _REL_TOL times its right end: a few ulps, what the round-off of g allows.
_REL_TOL = 8.0 * np.finfo(float).eps
_MAX_ITER = 200


@numba.njit(cache=True)
def _asinh_exp(x):
    """``asinh(exp(x))`` without overflow for large ``x`` (``exp(x)`` may exceed 1e308)."""
    if x > 0.0:
        # asinh(z) = ln z + ln(1 + sqrt(1 + z^-2)); z^-2 = exp(-2x) cannot overflow here.
        return x + math.log(1.0 + math.sqrt(1.0 + math.exp(-2.0 * x)))
    return math.asinh(math.exp(x))


@numba.njit(cache=True)
def _mu_rs(s, log_c, a_rs):
    """``a asinh(s C)`` with ``ln C = log_c``; 0 at ``s = 0``."""
    if s <= 0.0:
        return 0.0
    return a_rs * _asinh_exp(math.log(s) + log_c)


@numba.njit(cache=True)
def _balance(s, w, alpha, log_c, a_rs):
    """``g(s) = s + alpha mu(s) - w``: negative left of the root, positive right of it."""
    return s + alpha * _mu_rs(s, log_c, a_rs) - w


@numba.njit(cache=True)
def _solve_speed(w, alpha, log_c, a_rs):
    """Root ``s`` in ``(0, w]`` of ``g(s) = s + alpha a asinh(s C) - w`` (``w > 0``).

    ``g`` is increasing and concave in ``s`` but convex in ``y = ln s``. Newton in ``y`` from
    the right end of the bracket ``[lo, hi]`` therefore approaches the root from the right,
    Newton in ``s`` from the left end approaches it from the left; each iteration takes one
    step of each. Newton in ``y`` is nearly exact where ``asinh`` is logarithmic (``s C >> 1``,
    the usual case), Newton in ``s`` where it is linear (``s C << 1``, deep in the creep
    regime). Every trial point is classified by the sign of ``g``, so round-off cannot lose
    the root, and a bisection (geometric when the ends are far apart) runs whenever the
    Newton steps fail to halve the bracket.

    The iteration stops when ``|g| <= 8 eps w``; that bounds the relative error of ``s`` by
    about ``8 eps mu / a`` and the mismatch between ``(w - s) / alpha`` (the traction the
    loop applies, per unit normal force) and ``mu(s)`` by ``8 eps w / (w - s)``.
    """
    if alpha <= 0.0:
        return w
    tol = _REL_TOL * w
    hi = w
    g_hi = alpha * _mu_rs(w, log_c, a_rs)  # = g(w) >= 0
    if g_hi <= tol:
        return w
    # w - alpha mu(w) is left of the root (mu increases with s) and, for a node that
    # slides, already within alpha (mu(w) - mu(s)) of it.
    lo = max(w - g_hi, 0.0)
    g_lo = _balance(lo, w, alpha, log_c, a_rs)
    # 1/C^2 for the derivative C / sqrt(1 + (sC)^2) = 1 / sqrt(1/C^2 + s^2); may underflow.
    inv_c2 = math.exp(-2.0 * log_c) if log_c > -300.0 else math.inf
    for _ in range(_MAX_ITER):
        if -g_lo <= tol or g_hi <= tol or hi - lo <= _REL_TOL * hi:
            break
        width = hi - lo
        # Newton in y = ln s from hi; dg/dy = s dg/ds.
        dg_dy = hi + alpha * a_rs * hi / math.sqrt(inv_c2 + hi * hi)
        trial = hi * math.exp(-g_hi / dg_dy)
        if lo < trial < hi:
            g = _balance(trial, w, alpha, log_c, a_rs)
            if g > 0.0:
                hi, g_hi = trial, g
            else:
                lo, g_lo = trial, g
        # Newton in s from lo.
        dg_ds = 1.0 + alpha * a_rs / math.sqrt(inv_c2 + lo * lo)
        trial = lo - g_lo / dg_ds
        if lo < trial < hi:
            g = _balance(trial, w, alpha, log_c, a_rs)
            if g > 0.0:
                hi, g_hi = trial, g
            else:
                lo, g_lo = trial, g
        if hi - lo > 0.5 * width:
            mid = math.sqrt(lo * hi) if lo > 0.0 and hi > 4.0 * lo else 0.5 * (lo + hi)
            if not (lo < mid < hi):
                break
            g = _balance(mid, w, alpha, log_c, a_rs)
            if g > 0.0:
                hi, g_hi = mid, g
            else:
                lo, g_lo = mid, g
    # The end with the smaller residual; lo = 0 is no answer (g(0) = -w).
    if lo > 0.0 and -g_lo < g_hi:
        return lo
    return hi


@numba.njit(cache=True)
def _evolve_state(theta, s, dt, d_c, evolution):
    """The state after ``dt`` at constant slip speed ``s`` (exact solution of its ODE)."""
    x = s * dt / d_c
    if evolution == _SLIP:
        if s <= 0.0:
            return theta  # the slip law does not heal at rest
        # ln(s theta / D_c) decays as exp(-x); -expm1(-x) keeps precision for small x.
        return theta * math.exp(math.expm1(-x) * math.log(s * theta / d_c))
    # Ageing: theta e^{-x} + dt (1 - e^{-x}) / x, which is theta + dt at rest.
    relax = -math.expm1(-x) / x if x > 0.0 else 1.0
    return theta * math.exp(-x) + dt * relax


@slip_kernel
def _rate_state_kernel(w, alpha, dt, params, i, state):
    a_rs = params[0, i]
    b_rs = params[1, i]
    d_c = params[2, i]
    v0 = params[3, i]
    mu0 = params[4, i]
    evolution = params[5, i]
    theta = state[0, i]
    # ln C, C = exp(psi / a) / (2 v0): kept as a logarithm, exp(psi / a) overflows easily.
    log_c = (mu0 + b_rs * math.log(v0 * theta / d_c)) / a_rs - math.log(2.0 * v0)
    s = 0.0
    mu = 0.0
    if w > 0.0:
        s = _solve_speed(w, alpha, log_c, a_rs)
        mu = _mu_rs(s, log_c, a_rs)
    state[0, i] = _evolve_state(theta, s, dt, d_c, evolution)
    return s, mu


@dataclasses.dataclass(frozen=True, eq=False)
class RateState(FrictionLaw):
    """Dieterich-Ruina rate-and-state friction (regularised arcsinh form).

    ``mu(v, theta) = a asinh(v / (2 v0) exp((mu0 + b ln(v0 theta / D_c)) / a))`` with the
    ageing or the slip evolution law for ``theta``; see :mod:`laws.rate_state`.

    Parameters
    ----------
    a : float or array
        Direct-effect coefficient, ``> 0`` (dimensionless).
    b : float or array
        Evolution-effect coefficient, ``>= 0`` (dimensionless); ``b > a`` weakens.
    d_c : float or array
        Characteristic slip distance ``D_c``, ``> 0`` (length units).
    v0 : float or array
        Reference speed, ``> 0`` (speed units).
    mu0 : float or array
        Steady-state friction coefficient at ``v = v0``, ``> 0``.
    evolution : {"ageing", "slip"}
        State evolution law (``"aging"`` is accepted for ``"ageing"``).
    theta0 : float, array or None
        Initial state, ``> 0`` (time units); None takes the steady state at ``v0``,
        ``D_c / v0``.

    Notes
    -----
    The defaults suit the dimensionless block (``H = rho = E = 1``): ``v0`` is the paper's
    rod speed and ``D_c`` a small fraction of the rod displacements of a run.
    """

    a: float = 0.01
    b: float = 0.015
    d_c: float = 1e-5
    v0: float = 2e-5
    mu0: float = 0.3
    evolution: str = "ageing"
    theta0: float | None = None

    name = "rate-state"
    param_names = ("a", "b", "d_c", "v0", "mu0", "evolution")
    state_names = ("theta",)
    kernel = _rate_state_kernel

    def validate(self):
        check_array("a", self.a, low=0.0, low_open=True)
        check_array("b", self.b, low=0.0)
        check_array("d_c", self.d_c, low=0.0, low_open=True)
        check_array("v0", self.v0, low=0.0, low_open=True)
        check_array("mu0", self.mu0, low=0.0, low_open=True)
        if self.evolution == "aging":
            object.__setattr__(self, "evolution", "ageing")
        if self.evolution not in EVOLUTION_LAWS:
            raise ValueError(f"evolution = {self.evolution!r} is not one of "
                             f"{', '.join(map(repr, EVOLUTION_LAWS))}")
        if self.theta0 is not None:
            check_array("theta0", self.theta0, low=0.0, low_open=True)

    def kernel_params(self):
        return (self.a, self.b, self.d_c, self.v0, self.mu0, EVOLUTION_LAWS[self.evolution])

    def initial_state(self, n_nodes: int) -> np.ndarray:
        """``theta0`` (or ``D_c / v0``) at every node, shape ``(1, n_nodes)`` (time units)."""
        theta0 = self.theta_ss(self.v0) if self.theta0 is None else self.theta0
        return np.broadcast_to(np.asarray(theta0, dtype=float), (n_nodes,))[None, :].copy()

    def theta_ss(self, v):
        """Steady-state ``theta = D_c / v`` (time units; infinite at ``v = 0``)."""
        with np.errstate(divide="ignore"):
            return np.asarray(self.d_c, dtype=float) / np.abs(np.asarray(v, dtype=float))

    def mu_ss(self, v):
        """Steady-state friction ``mu(v, D_c / v)`` (regularised; ``v > 0``)."""
        return self.mu(v)

    def mu(self, v, state=None):
        """Friction coefficient at speed ``v`` and state ``theta`` (numpy, vectorised).

        Parameters
        ----------
        v : array_like
            Slip speed(s) (speed units).
        state : array_like or None
            ``theta`` (time units); None takes the steady state ``D_c / v``, so that
            ``mu(v)`` is the steady-state curve (undefined at ``v = 0``).
        """
        v = np.abs(np.asarray(v, dtype=float))
        a, b, d_c, v0, mu0 = (np.asarray(p, dtype=float) for p in self.kernel_params()[:5])
        theta = self.theta_ss(v) if state is None else np.asarray(state, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            x = np.log(v / (2.0 * v0)) + (mu0 + b * np.log(v0 * theta / d_c)) / a
            # asinh(e^x) in the overflow-safe form of the kernel for x > 0.
            big = x + np.log1p(np.sqrt(1.0 + np.exp(-2.0 * np.abs(x))))
            return a * np.where(x > 0, big, np.arcsinh(np.exp(np.minimum(x, 0.0))))

    @property
    def mu_static(self):
        """No finite static bound: a node at rest never sticks, the strength grows with
        ``ln v`` without limit. Returns ``inf`` (broadcast per node)."""
        return np.inf * np.ones_like(np.asarray(self.mu0, dtype=float))

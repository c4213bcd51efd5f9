"""Explicit 1D simulators of the simplified models, with the friction laws of :mod:`laws`.

The three models of :mod:`skfric.analysis` are one chain of P1 elements along a coordinate
``s`` (``y`` for large ``L/H`` and the 2013 model, ``x`` from the rod for large ``W/H``),
written per unit transverse length so that its nodal forces are physical forces per unit
width::

    m_i  u_i''  =  sum_e [k_e (u_j - u_i) + c_e (v_j - v_i)]            (sigma' term)
                 + k_g,i (U - u_i) + c_g,i (V_rod - v_i)                 (2013: sigma_zy)
                 - mu(v_i) N_i sign(v_i)                                 (friction)

with the lumped mass ``m_i = rho alpha H w_i`` (``w_i`` the nodal length), ``k_e = M alpha
H / ds``, ``c_e = eta alpha H / ds`` and the nodal normal force ``N_i = int phi_i p ds``:

============  =========  ======  ==========  ===================  ===================
model         length     M       eta         ground k_g, c_g      drive
============  =========  ======  ==========  ===================  ===================
large-l       ``L``      ``E1``  ``eta_t``   0                    ``u_0 = U(t)``
large-w       ``W/2``    ``E2``  ``eta1/2``  0                    ``u_0 = U(t)``
otsuki2013    ``L``      ``E1``  ``eta_t``   ``2E2/H``, ``eta1/H``  through ``k_g, c_g``
============  =========  ======  ==========  ===================  ===================

(main text eqs. 2-3 and 9-10; Supplementary Note 3 for the 2013 model, whose pressure is
``p = 2 P_ext y / L``). Time stepping is the 3D loop's central-difference scheme (velocity at
half steps, viscous force at the previous half step, see :mod:`skfric.stepping`), and friction
is the same per-node implicit update: the law's slip kernel gets ``w = |v_trial|`` and
``a = dt N_i / m_i`` and returns the new speed, whose sign is that of the trial velocity.

The run starts from the paper's state after bulk sliding (Methods): the discrete static
displacement field in which every node's static friction is exactly ``mu_K N_i`` (the
discrete counterpart of S-eqs. u0_1dl / u0_1dw), at rest, with the rod starting at
``V_rod``.

Measurements (per step, inside the kernel, so that no extreme is lost between records):
``F_T/F_N`` (rod reaction, or the total ``sigma_zy`` force in the 2013 model, over the total
normal force), the slip area ``A/A_0`` (the length where the P1 interpolant of ``|v|`` exceeds
``v_e``, the paper's definition), and the largest slip speed. A slip event starts when the
largest slip speed exceeds ``v_c``; it is bulk when the slip area then reaches the whole
interface, else arrested. The critical area of a cycle is the largest area while the speed
is still below ``v_c``, and ``mu_M`` the largest ``F_T/F_N`` of the cycle.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numba
import numpy as np
from numba import types

import laws
from laws import SLIP_KERNEL_TYPE

from . import models
from .common import PAPER, ModelParams, check_params, positive
from .models import MODEL_NAMES  # noqa: F401  (sim1d.MODEL_NAMES, as before)

# Columns of the record array: one row per ``stride`` steps (values at the row's last step
# unless the name says max/min over the row's steps).
(T, U_ROD, RATIO, RATIO_MAX, AREA, AREA_QS_MAX, VMAX, VMAX_MAX, FRICTION_RATIO, RATIO_MIN,
 AREA_AT_RATIO_MAX, AREA_SLOW_MAX, AREA_MAX) = range(13)
N_COLS = 13
COLUMNS = ("t", "U", "ratio", "ratio_max", "area", "area_qs_max", "vmax", "vmax_max",
           "friction_ratio", "ratio_min", "area_at_ratio_max", "area_slow_max", "area_max")

#: An event is bulk when the slip area reaches the whole interface (up to the round-off of
#: summing the element lengths).
BULK_AREA = 1.0 - 1e-9

_f8 = types.float64[::1]
_f8_2d = types.float64[:, :]
_rec = types.float64[:, ::1]

ADVANCE_1D_SIGNATURE = types.int64(
    types.int64, types.int64, types.float64, types.float64,  # n_steps, stride, dt, t0
    _f8, _f8, _f8, _f8, _f8, _f8,  # mass, k_el, c_el, k_gnd, c_gnd, normal
    types.boolean, types.float64, types.float64,  # driven node 0, v_rod, u0 of node 0
    _f8, _f8, _f8,  # u, v (updated), v_new (work)
    SLIP_KERNEL_TYPE, _f8_2d, _f8_2d,  # slip kernel, law params, law state
    types.float64, types.float64, types.float64,  # v_slip, v_fast, v_quasi
    types.float64, types.float64, types.float64,  # 1/F_N, 1/length, element length ds
    _rec, _f8,  # records (n_steps // stride, N_COLS), friction coefficient per node (out)
)


@numba.njit(ADVANCE_1D_SIGNATURE, cache=True)
def advance_1d(n_steps, stride, dt, t0, mass, k_el, c_el, k_gnd, c_gnd, normal,
               driven, v_rod, u_drive0, u, v, v_new, slip, law_params, law_state,
               v_slip, v_fast, v_quasi, inv_fn, inv_len, ds, records, mu_out):
    """Advance ``n_steps`` steps in place, one record row per ``stride`` steps.

    Returns the number of steps done (fewer if a velocity became non-finite).

    One function for the whole step on purpose: the per-step extremes of the records
    (largest ratio, areas, speeds between two rows) are accumulated in local variables
    inside the time loop, which a split into separately compiled pieces would have to pass
    back and forth every step.
    """
    n = u.size
    row = 0
    ratio_max = -1e300
    ratio_min = 1e300
    area_qs_max = -1.0
    area_at_max = 0.0
    area_slow_max = -1.0
    area_max = 0.0
    vmax_max = 0.0
    for step in range(n_steps):
        t = t0 + step * dt
        u_rod = v_rod * t
        f_ground = 0.0
        f_friction = 0.0
        reaction = 0.0
        for i in range(n):
            # sigma_zy coupling to the rod (2013 model; zero otherwise)
            gi = k_gnd[i] * (u_rod - u[i]) + c_gnd[i] * (v_rod - v[i])
            f_ground += gi
            fi = gi
            if i > 0:
                fi -= k_el[i - 1] * (u[i] - u[i - 1]) + c_el[i - 1] * (v[i] - v[i - 1])
            if i < n - 1:
                fi += k_el[i] * (u[i + 1] - u[i]) + c_el[i] * (v[i + 1] - v[i])
            w_trial = v[i] + dt * fi / mass[i]
            if i == 0 and driven:
                # prescribed displacement u_0 = u_drive0 + U(t + dt), as the 3D loop's rod
                vn = (u_drive0 + v_rod * (t + dt) - u[0]) / dt
                # a = 0: the kernel then returns mu at the imposed speed (s + 0 mu = w)
                s, mu = slip(abs(vn), 0.0, dt, law_params, 0, law_state)
                fr = -mu * normal[0] if vn > 0.0 else (mu * normal[0] if vn < 0.0 else 0.0)
                reaction = mass[0] * (vn - w_trial) / dt - fr
            else:
                w = abs(w_trial)
                s, mu = slip(w, dt * normal[i] / mass[i], dt, law_params, i, law_state)
                vn = s if w_trial >= 0.0 else -s
                fr = mass[i] * (vn - w_trial) / dt
            f_friction += fr
            v_new[i] = vn
            mu_out[i] = mu
        # measurements at the new half-step velocity
        vmax = 0.0
        for i in range(n):
            a_v = abs(v_new[i])
            if a_v > vmax:
                vmax = a_v
        slip_len = 0.0
        for e in range(n - 1):
            s0 = abs(v_new[e])
            s1 = abs(v_new[e + 1])
            if s0 > v_slip and s1 > v_slip:
                slip_len += ds
            elif s0 > v_slip or s1 > v_slip:
                hi = max(s0, s1)
                lo = min(s0, s1)
                slip_len += ds * (hi - v_slip) / (hi - lo)  # P1 interpolant above v_slip
        area = slip_len * inv_len
        ratio = (reaction + f_ground) * inv_fn
        if ratio > ratio_max:
            ratio_max = ratio
            area_at_max = area
        if ratio < ratio_min:
            ratio_min = ratio
        if vmax > vmax_max:
            vmax_max = vmax
        if vmax <= v_fast and area > area_qs_max:
            area_qs_max = area
        if vmax <= v_quasi and area > area_slow_max:
            area_slow_max = area
        if area > area_max:
            area_max = area
        for i in range(n):
            v[i] = v_new[i]
            u[i] += dt * v_new[i]
        if (step + 1) % stride == 0:
            rec = records[row]
            rec[0] = t + dt
            rec[1] = v_rod * (t + dt)
            rec[2] = ratio
            rec[3] = ratio_max
            rec[4] = area
            rec[5] = area_qs_max
            rec[6] = vmax
            rec[7] = vmax_max
            rec[8] = -f_friction * inv_fn
            rec[9] = ratio_min
            rec[10] = area_at_max
            rec[11] = area_slow_max
            rec[12] = area_max
            row += 1
            ratio_max = -1e300
            ratio_min = 1e300
            area_qs_max = -1.0
            area_slow_max = -1.0
            area_max = 0.0
            vmax_max = 0.0
        if not np.isfinite(vmax):
            return step + 1
    return n_steps


# ----------------------------------------------------------------- the discretised models
@dataclasses.dataclass(frozen=True, eq=False)
class Chain:
    """A discretised 1D model (arrays per unit transverse length).

    Attributes
    ----------
    model : str
        One of :data:`MODEL_NAMES`.
    s : ndarray (n,)
        Node coordinates from the rod (length units).
    mass, k_gnd, c_gnd, normal : ndarray (n,)
        Lumped mass, ground spring and damper (2013 coupling), nodal normal force.
    k_el, c_el : ndarray (n - 1,)
        Element stiffness ``M alpha H / ds`` and viscosity ``eta alpha H / ds``.
    driven : bool
        Node 0 follows the rod (large-l, large-w).
    length : float
        Length of the chain: ``A/A_0`` is the slipping length over it.
    p_ext, alpha : float
        The load and the thickness parameter it was built with.
    """

    model: str
    s: np.ndarray
    mass: np.ndarray
    k_el: np.ndarray
    c_el: np.ndarray
    k_gnd: np.ndarray
    c_gnd: np.ndarray
    normal: np.ndarray
    driven: bool
    length: float
    p_ext: float
    alpha: float

    @property
    def n_nodes(self) -> int:
        return self.s.size

    @property
    def ds(self) -> float:
        return float(self.s[1] - self.s[0])

    @property
    def normal_force(self) -> float:
        """``F_N`` per unit transverse length: ``P_ext`` times the chain length."""
        return float(self.normal.sum())

    def stiffness_rows(self):
        """Diagonal and off-diagonal of ``K + K_g`` (tridiagonal), the static operator."""
        diag = self.k_gnd.copy()
        diag[:-1] += self.k_el
        diag[1:] += self.k_el
        return diag, -self.k_el

    def stable_dt(self) -> float:
        """Largest stable time step of the central-difference scheme (friction excluded).

        Mode by mode the scheme ``v+ = v - dt (w^2 u + b v)``, ``u+ = u + dt v+`` has the
        amplification polynomial ``z^2 - (2 - b dt - w^2 dt^2) z + (1 - b dt)``, which is
        stable iff ``w^2 dt^2 + 2 b dt <= 4`` (Jury). ``K`` and ``C`` are the same chain
        Laplacian (plus mass-proportional ground terms), so they share modes; the largest
        ``w^2`` and ``b`` are bounded by the Gershgorin row sums of ``M^-1 K`` and
        ``M^-1 C``, which gives a safe ``dt`` (tight to O(1/n^2)).
        """
        def row_bound(el, gnd):
            rows = gnd.copy()
            rows[:-1] += 2.0 * el
            rows[1:] += 2.0 * el
            return float(np.max(rows / self.mass))
        w2 = row_bound(self.k_el, self.k_gnd)
        b = row_bound(self.c_el, self.c_gnd)
        if w2 == 0.0:
            return 2.0 / b
        # root of w2 dt^2 + 2 b dt - 4 = 0, written without cancellation
        return 4.0 / (b + math.sqrt(b * b + 4.0 * w2))

    def initial_displacement(self, mu_k: float) -> np.ndarray:
        """Static field with every free node's friction equal to ``mu_k N_i`` (backwards).

        Solves ``(K + K_g) u = -mu_k N`` (node 0 held at 0 when driven): the state right
        after a bulk slip in the +y direction, the discrete S-eqs. u0_1dl / u0_1dw.
        """
        from scipy.linalg import solve_banded

        diag, off = self.stiffness_rows()
        rhs = -mu_k * self.normal
        first = 1 if self.driven else 0
        d = diag[first:]
        o = off[first:]
        ab = np.zeros((3, d.size))
        ab[0, 1:] = o
        ab[1] = d
        ab[2, :-1] = o
        u = np.zeros(self.n_nodes)
        u[first:] = solve_banded((1, 1), ab, rhs[first:])
        return u


def _nodal_weights(n_el: int, ds: float) -> np.ndarray:
    w = np.full(n_el + 1, ds)
    w[0] = w[-1] = ds / 2.0
    return w


def _cells(name: str, length: float, ds: float) -> int:
    n = length / ds
    if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 2:
        raise ValueError(f"{name} / dx = {length:g} / {ds:g} = {n:g} must be a whole number "
                         ">= 2 (the chain is made of whole elements)")
    return int(round(n))


def build_chain(model: str, p_ext: float, size: float, alpha: float, dx: float,
                params: ModelParams = PAPER) -> Chain:
    """Discretise one of the simplified models.

    Parameters
    ----------
    model : str
        One of ``"large-l"``, ``"large-w"``, ``"otsuki2013"``.
    p_ext : float
        External pressure ``P_ext > 0`` (stress units).
    size : float
        ``L`` for large-l and otsuki2013, ``W`` for large-w (length units, ``> 0``).
    alpha : float
        Thickness parameter (``alpha_A``, ``alpha_B`` or the 2013 ``alpha``), ``> 0``.
    dx : float
        Element length; ``size / dx`` (``W / (2 dx)`` for large-w) must be a whole number.
    params : ModelParams

    Returns
    -------
    Chain
    """
    check_params(params)
    models.check_name(model)
    p_ext = float(positive("p_ext", p_ext))
    size = float(positive(models.SIZE_NAME[model], size))
    alpha = float(positive("alpha", alpha))
    dx = float(positive("dx", dx))
    H, rho = params.H, params.rho
    if model == "large-w":
        length, modulus, visc = size / 2.0, params.E2, params.eta1 / 2.0
        n_el = _cells("W/2", length, dx)
    else:
        length, modulus, visc = size, params.E1, params.eta_t
        n_el = _cells("L", length, dx)
    s = np.linspace(0.0, length, n_el + 1)
    ds = length / n_el
    w = _nodal_weights(n_el, ds)
    mass = rho * alpha * H * w
    k_el = np.full(n_el, modulus * alpha * H / ds)
    c_el = np.full(n_el, visc * alpha * H / ds)
    if model == "otsuki2013":
        # exact integrals of the hat functions against p = 2 P y / L (p is linear)
        slope = 2.0 * p_ext / length
        normal = slope * s * ds
        normal[0] = slope * ds * ds / 6.0
        normal[-1] = slope * (length * ds / 2.0 - ds * ds / 6.0)
        k_gnd = 2.0 * params.E2 / H * w
        c_gnd = params.eta1 / H * w
        driven = False
    else:
        normal = p_ext * w
        k_gnd = np.zeros(n_el + 1)
        c_gnd = np.zeros(n_el + 1)
        driven = True
    return Chain(model=model, s=s, mass=mass, k_el=k_el, c_el=c_el, k_gnd=k_gnd, c_gnd=c_gnd,
                 normal=normal, driven=driven, length=length, p_ext=p_ext, alpha=alpha)


# ----------------------------------------------------------------- runs and events
@dataclasses.dataclass(frozen=True)
class SlipEvent1D:
    """One stick-slip cycle, ending with a slip event: bulk (the whole interface slips) or
    arrested (the rapid slip stops before it reaches the far end), as the 3D event analysis
    (:mod:`skfric.events`) classifies them.

    Attributes
    ----------
    start_t : float
        Start of the cycle: 0, or the end of the previous slip event (time units).
    onset_t, onset_u : float
        Time and rod displacement when the largest slip speed first exceeds ``v_c``.
    end_t : float
        End of the slip event: the speed has stayed below ``v_c`` for ``quiet_time``.
    area_c : float
        Largest ``A/A_0`` of the cycle while every speed was ``<= v_c`` (this
        definition includes the dynamic growth of the front before the speed reaches
        ``v_c``, see docs/analysis.md).
    area_c_slow : float
        Largest ``A/A_0`` of the cycle, up to the slip event, while every speed was
        ``<= v_quasi`` (default ``3 V_rod``): the precursor before its final runaway.
    area_at_peak : float
        ``A/A_0`` at the step where ``F_T/F_N`` reaches ``mu_m`` (eq. 6 relates ``mu_M`` to the
        area at that instant).
    mu_m : float
        Largest ``F_T/F_N`` of the cycle (up to the end of its slip event).
    ratio_after : float
        Smallest ``F_T/F_N`` during the slip event.
    max_area : float
        Largest ``A/A_0`` during the slip event (from its onset to its end).
    bulk : bool
        True when the whole interface slipped (``max_area`` reaches 1): a bulk slip; False
        for an arrested event.
    """

    start_t: float
    onset_t: float
    onset_u: float
    end_t: float
    area_c: float
    area_c_slow: float
    area_at_peak: float
    mu_m: float
    ratio_after: float
    max_area: float
    bulk: bool


@dataclasses.dataclass(eq=False)
class Run1D:
    """The result of :func:`simulate`.

    Attributes
    ----------
    chain : Chain
    params : ModelParams
    law : laws.FrictionLaw
    dt : float
        Time step used; ``dt_stable`` the stability limit it was derived from.
    records : ndarray (n_records, N_COLS)
        Time series, columns :data:`COLUMNS`.
    events : list of SlipEvent1D
        Completed stick-slip cycles, in order.
    steps : int
    wall_s : float
        Wall time of the time stepping (seconds, compilation excluded).
    snapshots : list of dict
        Fields (``t``, ``U``, ``u``, ``v``, ``mu``) stored at the requested rod displacements.
    stopped : str
        Why the run ended.
    """

    chain: Chain
    params: ModelParams
    law: object
    dt: float
    dt_stable: float
    records: np.ndarray
    events: list
    steps: int
    wall_s: float
    snapshots: list
    stopped: str

    def column(self, name: str) -> np.ndarray:
        return self.records[:, COLUMNS.index(name)]

    @property
    def first(self) -> SlipEvent1D:
        """The first event (from the state after bulk sliding), bulk or arrested, or
        ``RuntimeError``."""
        if not self.events:
            raise RuntimeError(f"no slip event happened ({self.stopped})")
        return self.events[0]

    @property
    def first_bulk(self) -> SlipEvent1D | None:
        """The first bulk event; None when every event so far was arrested."""
        return next((e for e in self.events if e.bulk), None)

    def summary(self) -> dict:
        """JSON-ready numbers of the run."""
        return {
            "model": self.chain.model, "p_ext": self.chain.p_ext, "alpha": self.chain.alpha,
            "length": self.chain.length, "dx": self.chain.ds, "dt": self.dt,
            "dt_stable": self.dt_stable, "steps": self.steps, "wall_s": self.wall_s,
            "stopped": self.stopped,
            "events": [dataclasses.asdict(e) for e in self.events],
            "law": self.law.describe() if hasattr(self.law, "describe") else str(self.law),
        }


def _weakening_dt_limit(law, chain: Chain) -> float:
    """``dt`` below which the velocity-weakening branch of the implicit friction update has
    a unique root: ``a (mu_s - mu_k) / v_c < 1`` with ``a = dt N / m`` (see laws.amontons)."""
    if not all(hasattr(law, k) for k in ("mu_s", "mu_k", "v_c")):
        return math.inf
    slope = np.max(np.asarray(law.mu_s, float) - np.asarray(law.mu_k, float)) / np.min(
        np.asarray(law.v_c, float))
    n_over_m = float(np.max(chain.normal / chain.mass))
    if slope <= 0.0 or n_over_m == 0.0:
        return math.inf
    return 0.5 / (slope * n_over_m)


@dataclasses.dataclass(frozen=True)
class _Settings:
    """The resolved numerical settings of one :func:`simulate` call."""

    dt: float
    dt_stable: float
    t_end: float
    stride: int
    quiet_time: float
    v_slip: float
    v_fast: float
    v_quasi: float
    mu_k: float


def _settings(chain, params, law, *, safety, dt, n_events, u_end, t_end, record_dt,
              quiet_time, v_slip, v_quasi) -> _Settings:
    """Validate :func:`simulate`'s arguments and fill in the defaults its docstring gives."""
    if not (isinstance(n_events, (int, np.integer)) and n_events >= 1):
        raise ValueError(f"n_events = {n_events!r} is outside the allowed range: integers >= 1")
    if not (0.0 < safety <= 1.0):
        raise ValueError(f"safety = {safety!r} is outside the allowed range (0, 1]")
    record_dt = float(positive("record_dt", record_dt))
    dt_stable = chain.stable_dt()
    dt_limit = min(dt_stable, _weakening_dt_limit(law, chain))
    if dt is None:
        dt = safety * dt_limit
    else:
        dt = float(positive("dt", dt))
        if dt > dt_limit:
            raise ValueError(f"dt = {dt:g} is outside the allowed range (0, {dt_limit:g}] "
                             "(the explicit stability limit of this chain)")
    if u_end is not None:
        positive("u_end", u_end)
    if t_end is None:
        t_end = 1e7 if u_end is None else u_end / params.v_rod
    else:
        t_end = float(positive("t_end", t_end))
        if u_end is not None:
            t_end = min(t_end, u_end / params.v_rod)
    modulus = params.E2 if chain.model == "large-w" else params.E1
    if quiet_time is None:
        quiet_time = 4.0 * chain.length / math.sqrt(modulus / params.rho)
    if v_slip is None:
        v_e = float(np.max(np.asarray(getattr(law, "v_e", 0.0), dtype=float)))
        v_slip = v_e if v_e > 0.0 else params.ve_over_vrod * params.v_rod
        if v_slip <= 0.0:
            v_slip = 0.025 * params.v_rod
    # a slip event is the speed passing the law's own v_c (params' when the law has none)
    v_fast = (float(np.min(np.asarray(law.v_c, dtype=float))) if hasattr(law, "v_c")
              else params.v_c)
    v_quasi = 3.0 * params.v_rod if v_quasi is None else float(positive("v_quasi", v_quasi))
    return _Settings(
        dt=dt, dt_stable=dt_stable, t_end=t_end, stride=max(1, int(round(record_dt / dt))),
        quiet_time=quiet_time, v_slip=v_slip, v_fast=v_fast, v_quasi=v_quasi,
        mu_k=float(np.min(np.asarray(getattr(law, "mu_k", params.mu_k), dtype=float))))


class _EventDetector:
    """Finds the slip events in the record rows as they arrive, block by block.

    A slip event starts at the first row whose largest speed exceeds ``v_fast`` and ends at
    the first row after which the speed has stayed ``<= v_fast`` for ``quiet_time``; the
    cycle it closes runs from the end of the previous event.
    """

    def __init__(self, v_fast: float, quiet_time: float):
        self.v_fast = v_fast
        self.quiet_time = quiet_time
        self.blocks = []
        self.events: list[SlipEvent1D] = []
        self._rows_done = 0
        self._cycle_start = 0
        self._onset = None
        self._last_fast_t = None

    def records(self) -> np.ndarray:
        """All rows so far, in order."""
        return np.concatenate(self.blocks) if self.blocks else np.zeros((0, N_COLS))

    def add(self, rec: np.ndarray, complete: bool = True):
        """Store a block of rows; scan it for event boundaries when ``complete``."""
        self.blocks.append(rec)
        if not complete:
            return
        for k, row in enumerate(rec):
            r = self._rows_done + k
            fast = row[VMAX_MAX] > self.v_fast
            if self._onset is None:
                if fast:
                    self._onset = r
                    self._last_fast_t = row[T]
            elif fast:
                self._last_fast_t = row[T]
            elif row[T] - self._last_fast_t >= self.quiet_time:
                self.events.append(self._event(r))
                self._cycle_start = r + 1
                self._onset = None
        self._rows_done += rec.shape[0]

    def _event(self, end: int) -> SlipEvent1D:
        """The cycle from ``_cycle_start`` to row ``end``, its slip starting at ``_onset``."""
        allrec = self.records()
        start, onset = self._cycle_start, self._onset
        cyc = allrec[start:end + 1]
        pre = allrec[start:onset + 1]
        slip_rows = allrec[onset:end + 1]
        start_t = 0.0 if start == 0 else allrec[start - 1, T]
        return SlipEvent1D(
            start_t=float(start_t), onset_t=float(allrec[onset, T]),
            onset_u=float(allrec[onset, U_ROD]), end_t=float(allrec[end, T]),
            area_c=float(np.max(pre[:, AREA_QS_MAX])),
            area_c_slow=float(np.max(pre[:, AREA_SLOW_MAX])),
            area_at_peak=float(cyc[np.argmax(cyc[:, RATIO_MAX]), AREA_AT_RATIO_MAX]),
            mu_m=float(np.max(cyc[:, RATIO_MAX])),
            ratio_after=float(np.min(slip_rows[:, RATIO_MIN])),
            max_area=float(np.max(slip_rows[:, AREA_MAX])),
            bulk=bool(np.max(slip_rows[:, AREA_MAX]) >= BULK_AREA))


def simulate(chain: Chain, params: ModelParams = PAPER, law=None, *, safety: float = 0.5,
             dt: float | None = None, n_events: int = 1, u_end: float | None = None,
             t_end: float | None = None, record_dt: float = 0.1, quiet_time: float | None = None,
             v_slip: float | None = None, v_quasi: float | None = None, snapshot_u=(),
             chunk_records: int = 500) -> Run1D:
    """Run a chain from the state after bulk sliding until ``n_events`` slip events ended.

    Parameters
    ----------
    chain : Chain
        From :func:`build_chain`.
    params : ModelParams
        ``V_rod``, ``mu_K`` of the initial state and the default law.
    law : laws.FrictionLaw or None
        None: the paper's velocity-weakening law from ``params`` (``v_e = 0.025 V_rod``).
    safety : float
        ``dt = safety * min(stable dt, friction-branch limit)`` when ``dt`` is None; ``(0, 1]``.
    dt : float or None
        Explicit time step (refused above the stability limit).
    n_events : int
        Stop when this many slip events (bulk or arrested) have ended (``>= 1``).
    u_end, t_end : float or None
        Also stop at this rod displacement / time (see Notes for the default).
    record_dt : float
        Time between two rows of the time series (rounded to whole steps).
    quiet_time : float or None
        A slip event starts when the largest speed exceeds ``v_c`` (the law's, else
        ``params.v_c``) and ends when it has stayed ``<= v_c`` this long; None:
        ``4 length / c`` with the wave speed ``c = sqrt(M / rho)``.
    v_slip : float or None
        Speed above which a point counts as slipping; None: the law's ``v_e`` if positive,
        else ``0.025 V_rod`` (Methods' definition of the slip area).
    v_quasi : float or None
        Second speed threshold for :attr:`SlipEvent1D.area_c_slow`; None: ``3 V_rod`` (the
        quasi-static precursor moves at most at ``V_rod``, at the rod).
    snapshot_u : sequence of float
        Rod displacements at which to store the fields (to the nearest record).
    chunk_records : int
        Rows per kernel call (progress granularity only).

    Notes
    -----
    Without ``u_end`` and ``t_end`` a run stops at ``t = 1e7`` time units; set limits for
    cases that may never slip.
    """
    check_params(params)
    if law is None:
        law = params.law()
    if not isinstance(law, laws.FrictionLaw):
        raise TypeError(f"law must be a laws.FrictionLaw, got {type(law).__name__}")
    cfg = _settings(chain, params, law, safety=safety, dt=dt, n_events=n_events, u_end=u_end,
                    t_end=t_end, record_dt=record_dt, quiet_time=quiet_time, v_slip=v_slip,
                    v_quasi=v_quasi)
    n = chain.n_nodes
    u = chain.initial_displacement(cfg.mu_k)
    v = np.zeros(n)
    if chain.driven:
        v[0] = params.v_rod
    v_new = np.zeros(n)
    mu_out = np.zeros(n)
    lp = law.param_array(n)
    ls = law.initial_state(n)
    snaps = sorted(float(x) for x in snapshot_u)
    detector = _EventDetector(cfg.v_fast, cfg.quiet_time)
    t, steps, wall, snapshots = 0.0, 0, 0.0, []
    n_steps = chunk_records * cfg.stride
    while True:
        rec = np.zeros((chunk_records, N_COLS))
        t_wall = time.perf_counter()
        done = advance_1d(n_steps, cfg.stride, cfg.dt, t, chain.mass, chain.k_el, chain.c_el,
                          chain.k_gnd, chain.c_gnd, chain.normal, chain.driven, params.v_rod,
                          0.0, u, v, v_new, law.slip, lp, ls, cfg.v_slip, cfg.v_fast,
                          cfg.v_quasi, 1.0 / chain.normal_force, 1.0 / chain.length, chain.ds,
                          rec, mu_out)
        wall += time.perf_counter() - t_wall
        steps += done
        t += done * cfg.dt
        if done < n_steps:
            detector.add(rec[:done // cfg.stride], complete=False)
            stopped = f"non-finite velocity after {steps} steps (dt = {cfg.dt:g} unstable?)"
            break
        while snaps and params.v_rod * t >= snaps[0]:
            snapshots.append({"t": t, "U": params.v_rod * t, "u": u.copy(), "v": v.copy(),
                              "mu": mu_out.copy()})
            snaps.pop(0)
        detector.add(rec)
        if len(detector.events) >= n_events:
            n_bulk = sum(e.bulk for e in detector.events)
            stopped = f"{len(detector.events)} slip event(s) ended, {n_bulk} of them bulk"
            break
        if t >= cfg.t_end:
            stopped = "t_end" if u_end is None else "u_end or t_end"
            break
    return Run1D(chain=chain, params=params, law=law, dt=cfg.dt, dt_stable=cfg.dt_stable,
                 records=detector.records(), events=detector.events, steps=steps,
                 wall_s=wall, snapshots=snapshots, stopped=stopped)


def run_model(model: str, p_ext: float, size: float, alpha: float | None = None,
              dx: float = 1.0 / 40.0, params: ModelParams = PAPER, **kwargs) -> Run1D:
    """:func:`build_chain` + :func:`simulate`; ``alpha`` None takes the paper's value."""
    if alpha is None:
        alpha = models.default_alpha(model)
    chain = build_chain(model, p_ext, size, alpha, dx, params)
    return simulate(chain, params, **kwargs)

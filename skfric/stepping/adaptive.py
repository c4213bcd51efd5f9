"""The adaptive implicit contact loop (``integrator="adaptive"``).

The theta-method in the elasticity (``THETA`` = 0.52), backward Euler in the damping
(``THETA_C`` = 1) and in the friction, the contact and friction impulses ``p`` (force x
step) solved on the exactly condensed interface, the rod held at its prescribed motion::

    A (v^{n+1} - v^n) = h (f_ext - K (u^n + theta h v^n) - C v^n) + p,
    A = M + theta_c h C + (theta h)^2 K,
    u^{n+1} = u^n + h ((1 - theta) v^n + theta v^{n+1})

Why this scheme: with ``theta > 1/2`` it is A-stable (neither the elastic nor the viscous
modes bound the step); it is exact for the steady creep of a block pushed at constant speed
(``u`` linear in ``t``), so its error estimate vanishes while the interface sticks and the
step grows by orders of magnitude there. Backward Euler in the elasticity (``theta = 1``)
was tried first: its numerical damping wrongly stabilises growing modes with
``lambda h > 2``, and it put every bulk slip of a small block (1 x 1 x 1 at ``H/4``)
1.2-1.4 % too high in ``mu_M`` at the default tolerance; at ``theta = 0.52`` only modes with
``lambda h > 50`` are affected.

The damping takes the friction's weight, 1, not the elasticity's: the friction is backward
Euler (the regularised static branch ``mu_S v / v_e`` is too stiff for anything else), and a
node slipping on the weakening branch is held, over a long step, by the damping against its
friction's negative slope. With the damping at ``theta``, a mode whose weakening ``N |mu'|``
the damping ``c`` outweighs (physically stable) is amplified per long step by
``(1 - theta) c / (theta c - N |mu'|)``, which exceeds 1 in size once ``N |mu'| > (2 theta -
1) c``, 4 % of ``c``: the creeping nodes of a precursor phase rang, and steps had to stay
short to hold them. With both at 1 that factor is ``m / (m + h (c - N |mu'|))``, below 1
exactly where the physics is stable. Measured (``docs/performance.md``): ``mu_M`` of
L = 4, W = 1 went from -0.79 % to -0.35 % of the explicit loop's, with 7,385 steps instead
of 13,800; the small block's three bulk slips from +0.31, +0.16, +0.26 % to -0.01, +0.08,
+0.05 % with 6,036 steps instead of 15,089.

Steps are rejected, and taken again smaller, when the local error estimate of the
displacement exceeds ``tol_length``, when the second difference of a bottom node's slip
velocity exceeds ``speed_tol`` of its speed plus ``0.1 v_rod`` (the creep of a precursor
phase is otherwise resolved in displacement but rings in speed), when a node's friction
coefficient changes by more than ``mu_tol`` (the interface's own scale: the precursors'
slip weakens it), when the damping's backward Euler puts an error of more than
``mu_error_tol`` into a closed node's friction coefficient
(:meth:`AdaptiveLoop._damping_error`: it decides when a creeping slip front bursts, which
the other estimates let through at long steps), when the interface solve did not
converge, or when the step's interface problem is not well posed at its solution
(:func:`interface_well_posed`: a step too long for the weakening nodes, whose friction
falls with speed faster than the step's stiffness holds them); a rejection is never
accepted silently, and the counts are kept. At the smallest step (the explicit stable step,
which resolves everything the explicit loop resolves) the error estimates and the
well-posedness are not enforced, but the interface solve still is (there a node that the
solve flips every sweep between the two sides of a jump of its law is held on the jump,
and counted: ``HOLD_CYCLE_OVER_V_ROD``).

The steps lie on a geometric ladder ``h_k = h_min 2^k``, so that a few factorisations of
``A`` serve a whole run: each rung's system (:class:`StepSystem`) is built once and kept while
memory allows. It is one banded Cholesky factor of ``A`` with the bottom layer of nodes
ordered last, so the factor's trailing block ``L_bb`` is the Cholesky factor of the
bottom's Schur complement ``S = L_bb L_bb^T``. A step then costs one forward and one back
substitution: the forward one gives the bottom's free velocities, the interface is solved
with ``S`` (:func:`interface_gs`, every law's slip kernel), and the back substitution, with
the bottom's velocities put into the trailing block, gives every other velocity.

Energy: ``E = 1/2 v M v + 1/2 u K u`` changes by the works at ``v_bar = (1 - theta) v^n +
theta v^{n+1}`` minus the viscous dissipation ``h v_bar C ((1 - theta_c) v^n + theta_c
v^{n+1})`` minus the scheme's own ``(theta - 1/2) (dv M dv + du K du)``, which the loop
accumulates in ``energy[D_NUMERICAL]``; the budget closes to round-off.

Units: dimensionless, ``H = rho = E = 1``.
"""

from __future__ import annotations

import math
import os
import time
from collections import OrderedDict

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..assembly import Matrices
from ..mesh import BlockMesh
from .constraints import D_NUMERICAL, D_VISCOUS, W_CONTACT, W_FRICTION, W_PRESSURE, W_ROD
from .explicit import ContactLoop
from .implicit import _BandedCholesky

#: Weight of the step's end in the theta-method (1: backward Euler). Above 1/2 the stiff modes
#: decay, by ``(1 - theta) / theta`` per step at most (0.92); a growing mode is damped
#: wrongly only where ``lambda h > 1 / (theta - 1/2)`` (50; backward Euler: 2).
THETA = 0.52
#: Weight of the step's end in the damping: backward Euler, as the friction (see above).
THETA_C = 1.0

#: Ratio of two neighbouring rungs of the step ladder.
LADDER_RATIO = 2.0
#: The next step climbs one rung when the displacement's error estimate was below this
#: fraction of its tolerance (it grows as ``h^2``: twice the step gives four times it) and
#: the friction coefficients' change below twice it (it grows as ``h``), two steps in a row.
GROW_BELOW = 0.2
#: The friction coefficients' largest change per step over ``Numerics.tol`` (0.01 at the
#: default tolerance 1e-3).
MU_TOL_OVER_TOL = 10.0
#: The friction coefficients' largest error from the damping's backward Euler in a step
#: (:meth:`AdaptiveLoop._damping_error`) over ``Numerics.tol`` (3e-4 at the default 1e-3):
#: a precursor's arrest was measured to turn on errors of ~1e-3 in the traction of the
#: nodes ahead of its front.
MU_ERROR_OVER_TOL = 0.3
#: The slip velocities' largest second difference per step over ``Numerics.tol``, as a
#: fraction of ``|v| + SPEED_FLOOR_OVER_V_ROD v_rod`` (0.01 at the default tolerance).
#: Without it the steps of a precursor phase (64 explicit steps at ``H/10``) pass the
#: displacement's error estimate while the creeping nodes' speeds ring step to step by
#: ~0.2 ``v_rod`` around the regularised static friction's ``v_e``, and the slip area and
#: ``mu_M`` follow the ringing.
SPEED_TOL_OVER_TOL = 10.0
#: The slip velocities' second difference is measured against ``|v|`` plus this fraction of
#: ``v_rod``. Between two precursor bursts the slip front creeps at ~0.06 ``v_rod``: with the
#: earlier floor of 1 ``v_rod`` its nodes' speeds were controlled to ~20 % per step, each
#: burst came ~0.25 time units early, and the one that runs away in the explicit loop was
#: arrested (the default case from the explicit loop's state at U = 0.0557: mu_M +2.0 %, and
#: +1.6 % at a quarter of the tolerance; with 0.1: -0.01 %, 5,191 steps instead of 4,165).
SPEED_FLOOR_OVER_V_ROD = 0.1
#: The interface solve's velocities are converged to this fraction of ``v_rod`` (and to
#: ``interface_tol`` of the displacement tolerance over the step). On the regularised static
#: branch ``mu_S v / v_e`` a node's friction coefficient moves by ``mu_S / v_e`` per unit
#: of speed: at 1e-4 (the earlier value, 1.5e-3 in ``mu``) the loop at the explicit step
#: left the explicit loop's precursor burst (L = W = 1, P_ext 0.004, from its state at
#: U = 0.0143: 71 slipping nodes against 77 after 7.9 time units), at 1e-6 it follows it
#: (77, ``F_T/F_N`` within 1e-5).
SPEED_TOL = 1e-6
#: At the smallest step a failed interface solve stops the run: it may take this many times
#: ``max_sweeps`` there.
SMALLEST_STEP_SWEEPS = 10
#: At the smallest step, a node whose tangential velocity flips between two values from one
#: sweep to the next, by at most this fraction of ``v_rod``, while the rest of the state
#: repeats, is held at their mean (:func:`interface_gs`, ``hold_cycle``). Such a two-sweep
#: cycle is a node at a jump of its law: the paper's law falls by ``(mu_S - mu_K) v_e / v_c``
#: (4e-4) at ``v = v_e``, so near there a node on the static branch pushes its neighbours
#: onto a trial speed that puts it on the weakening branch, and back. Neither branch has a
#: root there, only the jump itself (speed ``v_e``, friction between the two branch values):
#: the mean of the two is within half the cycle of it. Measured: L = W = 0.5 at tol 2.5e-4,
#: U = 0.00356, one node cycling between 0.99894 and 1.00004 ``v_e`` (4.9e-10, 2.4e-5
#: ``v_rod``), which stopped the run before the hold.
HOLD_CYCLE_OVER_V_ROD = 1e-3
#: Sweeps over which :func:`interface_gs` measures its contraction before giving up.
RATE_WINDOW = 10
#: Accepted steps before a rung whose interface solve failed is tried again; doubled at
#: each failure there in a row, up to ``RETRY_WAIT_MAX`` (a precursor phase otherwise
#: alternates: every second step tries the rung above, fails, and costs its sweeps).
RETRY_WAIT = 8
RETRY_WAIT_MAX = 512
#: Rod displacement per step at most this fraction of ``dx``: the interface is resolved in
#: space as the rod moves, whatever the error estimate says.
ROD_STEP_OVER_DX = 0.01
#: The step systems kept at most, as a fraction of the memory available at the start.
MEMORY_FRACTION = 0.5


def available_memory() -> float:
    """The memory the system has available now (bytes; 4 GB where it cannot tell)."""
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 4e9


def interface_last_order(block: BlockMesh) -> np.ndarray:
    """All DOFs in an order that keeps the stiffness banded and puts the bottom layer last.

    Lexicographic on the lattice: the height slowest (top layer first, the bottom layer
    ``z = 0`` last), then the longer of the two other sides, then the shorter, the DOF's
    component fastest. The band is ``3 n_x n_y`` (a layer), and the bottom DOFs are the
    trailing ``3 n_bottom`` unknowns, so a Cholesky factor's trailing block is the Cholesky
    factor of the bottom's Schur complement.
    """
    grid = block.grid
    nodes = np.arange(grid.shape[0])
    dofs = np.arange(3 * grid.shape[0])
    g = grid[dofs // 3]
    longer, shorter = (0, 1) if grid[:, 0].max() >= grid[:, 1].max() else (1, 0)
    # np.lexsort sorts by its last key first
    order = np.lexsort((dofs % 3, g[:, shorter], g[:, longer], -g[:, 2]))
    bottom = np.zeros(nodes.size, bool)
    bottom[block.bottom_nodes] = True
    n_b = 3 * block.bottom_nodes.size
    if not bottom[order[-n_b:] // 3].all():
        raise ValueError("the bottom nodes are not the lowest layer of the lattice")
    return order


@numba.njit(cache=True)
def _set_velocity(S, i, dv, v, p):
    """``v[i] += dv`` and the impulses ``p = S (v - free)`` with it."""
    v[i] += dv
    for j in range(p.size):
        p[j] += S[i, j] * dv


@numba.njit(cache=True)
def interface_gs(h, dt_law, u_b, free_b, S, s_t, slip, law_params, law_state, state0, v, p,
                 speed, mu_out, closed, max_sweeps, tol_v, give_up, hold_cycle=0.0):
    """Gauss-Seidel on the bottom's velocities for the contact and friction.

    The impulses on the bottom DOFs are ``p = S (v - free_b)``, ``S`` the bottom's Schur
    complement of the step matrix (impulse per velocity) and ``free_b`` the velocities
    without impulses. Each sweep sets, node by node, the normal velocity by the unilateral
    rule (``u_b + h v_z >= 0``; closed: the impulse compressive) and the tangential pair
    through the law's slip kernel with the node's own stiffness ``s_t``: the trial velocity
    is ``w = v - p / s_t`` (the node's impulse taken off), the kernel gives the speed along
    ``w``. At the fixed point the kernel's balance holds with the true impulses; ``s_t``
    sets only the convergence.

    In velocity form a DOF held by its constraint (a closed contact) is set directly and a
    sticking node's friction stiffness dominates its equation, so the sweeps converge fast
    where the interface mostly sticks (in impulses,
    :func:`~skfric.stepping.implicit.interface_pgs`, the elastic compliance couples every
    node there).

    Parameters
    ----------
    h : float
        The step's weight of the new velocity (time units): ``u^{n+1} = u_b + h v``.
    dt_law : float
        The step, for the law's state variables (time units).
    u_b : ndarray, shape (n_bottom,)
        ``u_z`` of the bottom nodes at the step's end less the new velocity's part
        (length units).
    free_b : ndarray, shape (3 n_bottom,)
        Bottom velocities (x, y, z per node) without impulses (speed units).
    S : ndarray, shape (3 n_bottom, 3 n_bottom)
        Bottom Schur complement (mass units, symmetric).
    s_t : ndarray, shape (n_bottom,)
        Each node's tangential stiffness (the mean of its free tangential DOFs' diagonal
        entries of ``S``).
    slip, law_params, law_state
        The law's slip kernel, parameters and state (updated in place).
    state0 : ndarray
        The law state at the start of the step; reset before each kernel call.
    v : ndarray, shape (3 n_bottom,)
        Velocities: in, the initial guess; out, the solution.
    p : ndarray, shape (3 n_bottom,)
        Out: the impulses ``S (v - free_b)`` (force x time).
    speed, mu_out : ndarray, shape (n_bottom,)
        Out: slip speed and friction coefficient of each node.
    closed : ndarray of bool, shape (n_bottom,)
        Out: whether each node's contact is closed (its normal impulse is then the
        compressive one; an open node's is zero but for round-off).
    max_sweeps : int
    tol_v : float
        Converged when a sweep changes no velocity by more than ``tol_v``.
    give_up : bool
        Stop early, not converged, once the sweeps' observed contraction (over the last
        ``RATE_WINDOW`` sweeps) cannot reach ``tol_v`` within ``max_sweeps``: a step whose
        system has a growing mode near ``lambda theta h = 1`` stalls there, and the sweeps
        it would waste are most of a precursor phase's cost.
    hold_cycle : float
        Where positive: once the state repeats every second sweep (to ``tol_v``), each node
        whose tangential velocity flips by more than ``tol_v`` but at most ``hold_cycle``
        between the two is held at the mean of the two (``HOLD_CYCLE_OVER_V_ROD``: a node at
        a jump of its law, where the law has no root but the jump); the other nodes sweep on.
        A held node's ``speed`` and ``mu_out`` are then those its velocity and impulses
        give.

    Returns
    -------
    sweeps : int
    converged : bool
    held : int
        Nodes held at a two-sweep cycle (0 unless ``hold_cycle`` is positive).
    """
    n_bottom = u_b.size
    n = 3 * n_bottom
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += S[i, j] * (v[j] - free_b[j])
        p[i] = acc
    sweeps = 0
    converged = False
    history = np.empty(max_sweeps)
    held = np.zeros(n_bottom, dtype=np.bool_)
    n_held = 0
    # the velocities one and two sweeps ago, kept only where cycles are held
    v_last = v.copy() if hold_cycle > 0.0 else v[:0].copy()
    v_before = v_last.copy()
    last_hold = 0
    for sweep in range(max_sweeps):
        sweeps += 1
        change = 0.0
        for b in range(n_bottom):
            iz = 3 * b + 2
            wz = v[iz] - p[iz] / S[iz, iz]
            closed[b] = u_b[b] + h * wz < 0.0
            vz = -u_b[b] / h if closed[b] else wz
            dv = vz - v[iz]
            if dv != 0.0:
                _set_velocity(S, iz, dv, v, p)
            change = max(change, abs(dv))
            if held[b]:
                continue
            ix = 3 * b
            iy = ix + 1
            st = s_t[b]
            wx = v[ix] - p[ix] / st
            wy = v[iy] - p[iy] / st
            w = np.sqrt(wx * wx + wy * wy)
            for k in range(law_state.shape[0]):
                law_state[k, b] = state0[k, b]
            s, mu = slip(w, max(p[iz], 0.0) / st, dt_law, law_params, b, law_state)
            sc = s / w if w > 0.0 else 0.0
            speed[b] = s
            mu_out[b] = mu
            dvx = wx * sc - v[ix]
            dvy = wy * sc - v[iy]
            if dvx != 0.0:
                _set_velocity(S, ix, dvx, v, p)
            if dvy != 0.0:
                _set_velocity(S, iy, dvy, v, p)
            change = max(change, abs(dvx), abs(dvy))
        if change <= tol_v:
            converged = True
            break
        history[sweep] = change
        if give_up and sweep >= RATE_WINDOW:
            rate = (change / history[sweep - RATE_WINDOW]) ** (1.0 / RATE_WINDOW)
            if rate >= 1.0 or sweeps + math.log(tol_v / change) / math.log(rate) > max_sweeps:
                break
        if hold_cycle > 0.0:
            if sweep >= last_hold + 2 and np.max(np.abs(v - v_before)) <= tol_v:
                # the state repeats every second sweep
                n_held += _hold_flipping_nodes(S, v, p, v_last, held, tol_v, hold_cycle)
                last_hold = sweep
            v_before[:] = v_last
            v_last[:] = v
    for b in range(n_bottom):
        if held[b]:
            speed[b] = math.hypot(v[3 * b], v[3 * b + 1])
            normal = p[3 * b + 2]
            mu_out[b] = math.hypot(p[3 * b], p[3 * b + 1]) / normal if normal > 0.0 else 0.0
    return sweeps, converged, n_held


@numba.njit(cache=True)
def _hold_flipping_nodes(S, v, p, v_last, held, tol_v, hold_cycle):
    """Hold, at the mean of this sweep's and the last one's, every node whose tangential
    velocity flips between them by more than ``tol_v`` and at most ``hold_cycle`` (and
    whose normal velocity does not); returns how many were newly held."""
    n_new = 0
    for b in range(held.size):
        ix, iy, iz = 3 * b, 3 * b + 1, 3 * b + 2
        flip = max(abs(v[ix] - v_last[ix]), abs(v[iy] - v_last[iy]))
        if (held[b] or flip <= tol_v or flip > hold_cycle
                or abs(v[iz] - v_last[iz]) > tol_v):
            continue
        _set_velocity(S, ix, 0.5 * (v_last[ix] - v[ix]), v, p)
        _set_velocity(S, iy, 0.5 * (v_last[iy] - v[iy]), v, p)
        held[b] = True
        n_new += 1
    return n_new


@numba.njit(cache=True)
def friction_slopes(dt_law, v, p, s_t, slip, law_params, law_state, state0, closed, slope):
    """Each closed node's ``d mu / d s`` at the interface solve's solution (0 where it sticks
    exactly or is open), by the law's own slip kernel.

    The kernel is called at the node's trial speed ``w`` (:func:`interface_gs`) and at
    ``w (1 + 1e-6)``, from the step's starting law state; the slope is the ratio of the
    changes of ``mu`` and of the speed it returns. Every law has a kernel, so this needs no
    derivative from the law; a state-variable law's slope includes its state's evolution
    over the step. ``law_state`` is left as it was.

    Parameters
    ----------
    dt_law : float
        The step (time units).
    v, p : ndarray, shape (3 n_bottom,)
        The solution's velocities and impulses (:func:`interface_gs`).
    s_t : ndarray, shape (n_bottom,)
        The nodes' tangential stiffnesses used in the solve.
    slip, law_params, law_state, state0
        As for :func:`interface_gs`.
    closed : ndarray of bool, shape (n_bottom,)
    slope : ndarray, shape (n_bottom,)
        Out: ``d mu / d s`` (per speed unit).
    """
    for b in range(s_t.size):
        slope[b] = 0.0
        ix = 3 * b
        st = s_t[b]
        wx = v[ix] - p[ix] / st
        wy = v[ix + 1] - p[ix + 1] / st
        w = np.sqrt(wx * wx + wy * wy)
        if not closed[b] or w <= 0.0:
            continue
        a = max(p[ix + 2], 0.0) / st
        kept = law_state[:, b].copy()
        law_state[:, b] = state0[:, b]
        s1, mu1 = slip(w, a, dt_law, law_params, b, law_state)
        law_state[:, b] = state0[:, b]
        s2, mu2 = slip(w * (1.0 + 1e-6), a, dt_law, law_params, b, law_state)
        law_state[:, b] = kept
        if s2 > s1:
            slope[b] = (mu2 - mu1) / (s2 - s1)


def interface_well_posed(S: np.ndarray, v: np.ndarray, p: np.ndarray, speed: np.ndarray,
                         mu: np.ndarray, slope: np.ndarray) -> bool:
    """Whether the step's interface problem is well posed at its solution: the tangent of
    the impulses ``S (v - free) + friction(v)`` on the weakening nodes is positive definite.

    On a node whose friction weakens with speed (``slope < 0``) the friction impulse
    ``mu(s) N`` has the tangent ``N (mu'(s) e e^T + mu / s (1 - e e^T))`` (``e`` the slip
    direction, ``N`` the normal impulse), whose slip-direction part is negative; the step's
    problem has a unique solution near the last step's only while ``S``'s block on those
    nodes, their other neighbours held, outweighs it. Where it does not, the step is too
    long for the weakening interface: the Gauss-Seidel sweeps then stall near the solution
    that smaller steps follow and end on another one, with a different slipping set
    (measured on the default case at ``U = 0.028``: the tangent's smallest eigenvalue is
    +4.0e-4 at ``h = 0.064`` and -7.5e-5 at ``h = 0.128``, where the sweeps left 97 slipping
    nodes for 72). Holding the other nodes makes this a necessary condition: the test
    catches a step too long, never rejects one that is not.

    Parameters
    ----------
    S : ndarray, shape (3 n_bottom, 3 n_bottom)
    v, p : ndarray, shape (3 n_bottom,)
        The solution's velocities and impulses.
    speed, mu, slope : ndarray, shape (n_bottom,)
        Slip speed, friction coefficient and ``d mu / d s`` of each node.
    """
    weak = np.flatnonzero((slope < 0.0) & (speed > 0.0))
    if weak.size == 0:
        return True
    dofs = (3 * weak[:, None] + np.arange(2)).ravel()
    J = S[np.ix_(dofs, dofs)].copy()
    vt = v.reshape(-1, 3)[weak, :2]
    e = vt / np.linalg.norm(vt, axis=1)[:, None]
    normal = p[3 * weak + 2]
    along = np.einsum("ki,kj->kij", e, e)
    block = normal[:, None, None] * (slope[weak, None, None] * along + (
        mu[weak] / speed[weak])[:, None, None] * (np.eye(2) - along))
    for k in range(weak.size):
        J[2 * k:2 * k + 2, 2 * k:2 * k + 2] += block[k]
    try:
        np.linalg.cholesky(J)
    except np.linalg.LinAlgError:
        return False
    return True


class StepSystem:
    """The factorised step matrix of one step size and the bottom's Schur complement.

    Parameters
    ----------
    h : float
        Step (time units).
    theta : float
        The weight of the step's end in the elasticity (:data:`THETA`):
        ``A = M + theta_c h C + (theta h)^2 K``.
    matrices : Matrices
    order : ndarray
        :func:`interface_last_order` of the block.
    bottom_dofs : ndarray, shape (3 n_bottom,)
        The bottom DOFs, x, y, z per node.
    held : ndarray
        DOFs whose velocity change the step prescribes (the rod's while it pushes, a
        symmetry plane's normal one): their rows and columns of ``A`` become the
        identity's, and their coupling to the others moves to the right-hand side.
    theta_c : float or None
        The weight of the step's end in the damping (:data:`THETA_C`); None: ``theta``.

    Attributes
    ----------
    S : ndarray, shape (3 n_bottom, 3 n_bottom)
        The bottom's Schur complement of ``A`` (impulse per velocity, mass units).
    s_t : ndarray, shape (n_bottom,)
        Each bottom node's tangential stiffness (the mean of ``S``'s diagonal over its free
        tangential DOFs).
    setup_s : float
        Wall time of the set-up (seconds).
    nbytes : int
        Memory of the factor and ``S`` (bytes).
    """

    def __init__(self, h: float, theta: float, matrices: Matrices, order: np.ndarray,
                 bottom_dofs: np.ndarray, held: np.ndarray, theta_c: float | None = None):
        t0 = time.perf_counter()
        self.h = float(h)
        th = theta * h
        thc = th if theta_c is None else theta_c * h
        A = (sp.diags(matrices.mass) + thc * matrices.C + (th * th) * matrices.K).tocsc()
        n, n_b = A.shape[0], bottom_dofs.size
        self.held = np.asarray(held, dtype=np.int64)
        free = np.ones(n)
        free[self.held] = 0.0
        #: the held DOFs' columns, their own rows zeroed: the right-hand side's correction;
        #: transposed, their rows of the unmodified A: their impulses
        self.A_held = sp.csc_matrix(A[:, self.held])
        self._couple = sp.diags(free) @ self.A_held
        A = sp.diags(free) @ A @ sp.diags(free) + sp.diags(1.0 - free)
        self.solver = _BandedCholesky(A, perm=order)
        self.perm = self.solver.perm
        band, bw = self.solver.factor, self.solver.bandwidth
        # the factor's trailing block L_bb (the bottom, in the factor's order): S = L_bb L_bb^T
        rows, cols = np.tril_indices(n_b)
        inside = rows - cols <= bw
        self.L_bb = np.zeros((n_b, n_b))
        self.L_bb[rows[inside], cols[inside]] = band[(rows - cols)[inside],
                                                     (n - n_b + cols)[inside]]
        where = np.empty(n, np.int64)
        where[bottom_dofs] = np.arange(n_b)
        self.at = where[self.perm[n - n_b:]]  # trailing position -> bottom index
        S = np.empty((n_b, n_b))
        S[np.ix_(self.at, self.at)] = self.L_bb @ self.L_bb.T
        self.S = np.ascontiguousarray(S)
        diag = np.diag(self.S).reshape(-1, 3)[:, :2]
        free_t = free[bottom_dofs].reshape(-1, 3)[:, :2]
        self.s_t = (diag * free_t).sum(axis=1) / np.maximum(free_t.sum(axis=1), 1.0)
        self.moving = free.astype(bool)  # the DOFs whose positions the error estimate sees
        self.setup_s = time.perf_counter() - t0
        self.nbytes = int(band.nbytes + self.S.nbytes + self.L_bb.nbytes)

    def forward(self, rhs: np.ndarray, dv_held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The forward substitution of ``A dv = rhs`` with the held DOFs' ``dv_held``.

        Returns
        -------
        z : ndarray
            ``L^-1`` of the permuted right-hand side (for :meth:`back`).
        dv_free_b : ndarray, shape (3 n_bottom,)
            The bottom's velocity change without impulses, in bottom order.
        """
        b = rhs - self._couple @ dv_held
        b[self.held] = dv_held
        z, info = sla.lapack.dtbtrs(self.solver.factor, b[self.perm], uplo="L", trans="N")
        n_b = self.at.size
        y = sla.solve_triangular(self.L_bb, z[-n_b:], lower=True, trans="T",
                                 check_finite=False)
        dv_free_b = np.empty(n_b)
        dv_free_b[self.at] = y
        return z, dv_free_b

    def back(self, z: np.ndarray, dv_b: np.ndarray) -> np.ndarray:
        """The back substitution with the bottom's velocity change ``dv_b`` (bottom order)
        put into the trailing block: the whole ``dv`` (impulses on the bottom only)."""
        n_b = self.at.size
        y = z.copy()
        y[-n_b:] = self.L_bb.T @ dv_b[self.at]
        x, info = sla.lapack.dtbtrs(self.solver.factor, y, uplo="L", trans="T")
        dv = np.empty_like(x)
        dv[self.perm] = x
        return dv


class AdaptiveLoop(ContactLoop):
    """The contact loop implicit in ``K`` and ``C``, with error-controlled steps.

    Parameters
    ----------
    matrices, f_ext, bottom_nodes, rod_dofs, law, v_rod
        As for :class:`~skfric.stepping.ContactLoop`.
    dt : float
        The smallest step, the ladder's first rung (time units): the explicit stable step,
        which resolves all the explicit loop resolves.
    block : BlockMesh
        The lattice (for the banded order) and ``dx``.
    tol_length : float
        Largest local error estimate of the displacement in a step (length units).
    dt_max : float or None
        Largest step (time units); None: the step that moves the rod
        ``ROD_STEP_OVER_DX dx``.
    mu_tol : float
        Largest change of a node's friction coefficient in a step.
    speed_tol : float
        Largest second difference of a bottom node's tangential velocity over a step
        (``|dv - dv_prev h / h_prev|``), as a fraction of ``v_rod`` plus the node's speed.
    max_sweeps : int
        Gauss-Seidel sweeps per interface solve (:func:`interface_gs`); a solve that needs
        more is a rejected step.
    interface_tol : float
        The interface solve converges when its velocities' last change moves no node by
        more than ``interface_tol * tol_length`` over the step and is below
        ``SPEED_TOL v_rod``.
    memory_bytes : float or None
        The rungs' systems kept at most (least recently used dropped first); None:
        ``MEMORY_FRACTION`` of the memory available when the loop is made (a rebuilt
        system is bitwise the one dropped, so this sets only the time spent on set-ups:
        at ``H/20`` a system is 1.2 GB and takes 10-30 s to build).
    fixed_dofs : ndarray or None
        DOFs held at zero displacement and velocity (a symmetry plane's normal component);
        ``u`` must be zero there at the start.

    Attributes
    ----------
    h : float
        The step the next step tries (time units).
    rejected : int
        Rejected steps (error or interface solve) since the loop started.
    rejected_interface : int
        Of them, those whose interface solve did not converge or whose interface problem
        was not well posed.
    setups : int
        Step systems built (factorisations).
    setup_s : float
        Their wall time (seconds).
    """

    def __init__(self, matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod,
                 block: BlockMesh, tol_length: float, dt_max: float | None = None,
                 mu_tol: float = 0.01, speed_tol: float = 0.01, mu_error_tol: float = 3e-4,
                 max_sweeps: int = 200,
                 interface_tol: float = 0.01, memory_bytes: float | None = None,
                 fixed_dofs: np.ndarray | None = None):
        super().__init__(matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod)
        self.fixed_dofs = np.zeros(0, np.int64) if fixed_dofs is None else np.asarray(
            fixed_dofs, dtype=np.int64)
        if not tol_length > 0.0:
            raise ValueError(f"tol_length = {tol_length!r} is outside the allowed range "
                             "(0, inf)")
        self.tol_length = float(tol_length)
        if dt_max is None:
            dt_max = ROD_STEP_OVER_DX * block.geometry.dx / self.v_rod
        self.n_rungs = 1 + max(0, int(math.floor(math.log(dt_max / self.dt)
                                                 / math.log(LADDER_RATIO) + 1e-9)))
        self.mu_tol = float(mu_tol)
        self.speed_tol = float(speed_tol)
        self.mu_error_tol = float(mu_error_tol)
        self.max_sweeps = int(max_sweeps)
        self.interface_tol = float(interface_tol)
        self.memory_bytes = float(available_memory() * MEMORY_FRACTION if memory_bytes is None
                                  else memory_bytes)
        self._order = interface_last_order(block)
        self.b_dofs = (3 * self.bottom_nodes[:, None] + np.arange(3)).ravel()
        C = sp.csr_matrix(matrices.C)
        self._K_rod = sp.csr_matrix(matrices.K)[self.rod_dofs]
        self._C_rod = C[self.rod_dofs]
        self._C_b = C[self.b_dofs]
        # each bottom node's share of the top load (force): the scale of its normal force
        load = -float(np.sum(self.f_ext[2::3]))
        self._nominal_normal = load * block.bottom_area / np.sum(block.bottom_area)
        self._systems: OrderedDict[tuple[int, bool], StepSystem] = OrderedDict()
        self.setups = 0
        self.setup_s = 0.0
        # kept in checkpoints: the controller (rung, accepted steps in a row at it,
        # rejections: all, by the interface solve), the friction coefficients and the
        # velocity change of the last step, and its size
        self._control = np.array([self.n_rungs - 1, 0, 0, 0], dtype=np.int64)
        # the lowest rung barred since its interface solve failed, the accepted steps until
        # it is tried again, and the wait after its next failure
        self._barred = np.array([self.n_rungs, 0, RETRY_WAIT], dtype=np.int64)
        self._mu = np.zeros(self.bottom_nodes.size)
        self._dv_prev = np.zeros(self.u.size)
        self._last = np.zeros(1)
        self._state0 = self.law_state.copy()
        self.last_elapsed = 0.0
        self.sweeps_last = 0  # Gauss-Seidel sweeps of the last trial step
        self.ill_posed = 0  # trial steps not well posed since the loop was made
        self.held_at_jumps = 0  # nodes held at a law's jump (smallest steps) since then
        # steps taken at the smallest step with an error estimate over its tolerance
        self.over_tolerance_at_smallest = 0

    # ------------------------------------------------------------------ the ladder
    @property
    def rung(self) -> int:
        return int(self._control[0])

    @property
    def h(self) -> float:
        return self.dt * LADDER_RATIO ** self.rung

    @property
    def rejected(self) -> int:
        return int(self._control[2])

    @property
    def rejected_interface(self) -> int:
        return int(self._control[3])

    def system(self, rung: int, rod_on: bool) -> StepSystem:
        """The step system of ``rung`` (the rod held or free), built on first use and kept
        while memory allows."""
        key = (rung, rod_on)
        sys_ = self._systems.get(key)
        if sys_ is None:
            held = np.concatenate([self.fixed_dofs, self.rod_dofs if rod_on else []])
            sys_ = StepSystem(self.dt * LADDER_RATIO ** rung, THETA, self.matrices,
                              self._order, self.b_dofs, held.astype(np.int64), THETA_C)
            self.setups += 1
            self.setup_s += sys_.setup_s
            self._systems[key] = sys_
            while (len(self._systems) > 1
                   and sum(s.nbytes for s in self._systems.values()) > self.memory_bytes):
                self._systems.popitem(last=False)
        self._systems.move_to_end(key)
        return sys_

    def checkpoint_arrays(self) -> dict:
        """The controller, the last step's friction coefficients, velocity change and size."""
        return {"adaptive_control": self._control, "barred_rung": self._barred,
                "friction_coefficient": self._mu, "velocity_change": self._dv_prev,
                "last_step": self._last}

    def start_from(self, u: np.ndarray, normal: np.ndarray | None = None) -> None:
        """As :meth:`ContactLoop.start_from`; the controller starts from the top rung."""
        super().start_from(u, normal)
        self._control[:] = (self.n_rungs - 1, 0, 0, 0)
        self._barred[:] = (self.n_rungs, 0, RETRY_WAIT)
        self._mu[:] = 0.0
        self._dv_prev[:] = 0.0
        self._last[0] = 0.0

    # ------------------------------------------------------------------ stepping
    def advance_for(self, duration: float) -> bool:
        """Advance the loading stage until ``t`` has grown by at least ``duration``; False
        when a step could not be taken (:attr:`failure` says why)."""
        t_end = self.t + duration
        while self.t < t_end:
            if self.advance(1) == 0:
                return False
        return True

    def advance(self, n_steps: int) -> int:
        """``n_steps`` adaptive steps of the loading stage; the steps done."""
        for k in range(n_steps):
            h = self._step(self.t, True)
            if h == 0.0:
                return k
            self.t += h
            self.steps += 1
        return n_steps

    def _advance(self, n_steps: int, t0: float, rod_on: bool) -> int:
        """``n_steps`` steps from ``t0`` (the relaxation's: the rod free); the steps done,
        their time in :meth:`_time_of`."""
        t = t0
        for k in range(n_steps):
            h = self._step(t, rod_on)
            if h == 0.0:
                self.last_elapsed = t - t0
                return k
            t += h
        self.last_elapsed = t - t0
        return n_steps

    def _time_of(self, n_steps: int) -> float:
        return self.last_elapsed

    def relax_ramp(self, *args, **kwargs):
        """Not available: the ramp's stages are fixed step counts (relax="static" or
        "speed" instead)."""
        raise NotImplementedError("relax_ramp runs with the fixed-step loops; the adaptive "
                                  "loop relaxes by relax='static' or 'speed'")

    def stats(self) -> dict:
        """Rejections, factorisations and the ladder, for ``summary.json``
        (``rejected_ill_posed``, of the interface rejections those not well posed, and
        ``held_at_jumps``, the nodes that interface solves at the smallest step held at a
        jump of the law, and ``over_tolerance_at_smallest``, the steps taken at the smallest
        step although an error estimate exceeded its tolerance, count from the loop's
        making: a resumed run's from its resume)."""
        return {"rejected": self.rejected, "rejected_interface": self.rejected_interface,
                "rejected_ill_posed": self.ill_posed, "held_at_jumps": self.held_at_jumps,
                "over_tolerance_at_smallest": self.over_tolerance_at_smallest,
                "setups": self.setups, "setup_s": self.setup_s, "rungs": self.n_rungs,
                "dt_min": self.dt, "dt_max": self.dt * LADDER_RATIO ** (self.n_rungs - 1),
                "tol_length": self.tol_length, "mu_tol": self.mu_tol,
                "speed_tol": self.speed_tol, "mu_error_tol": self.mu_error_tol,
                "theta": THETA, "theta_c": THETA_C}

    def _step(self, t: float, rod_on: bool) -> float:
        """One accepted step from time ``t``; its size, or 0 when none could be taken (the
        interface solve failed at the smallest step, or the state is not finite)."""
        ctl, barred = self._control, self._barred
        while True:
            rung = int(ctl[0])
            sys_ = self.system(rung, rod_on)
            (err_u, err_mu), trial = self._try(sys_, t, rod_on)
            if trial is not None:
                break
            ctl[2] += 1
            if not np.isfinite(err_u):  # the interface solve failed or was not well posed
                ctl[3] += 1
                down = 1
                # bar this rung and those above it for a while, longer after each failure
                # in a row at it
                if rung == barred[0]:
                    barred[2] = min(2 * barred[2], RETRY_WAIT_MAX)
                elif rung < barred[0]:
                    barred[2] = RETRY_WAIT
                barred[0] = min(barred[0], rung)
                barred[1] = barred[2]
            else:  # aim at half the tolerances: the error grows as h^2, the mu change as h
                down = max(1, math.ceil(0.5 * math.log2(max(2.0 * err_u, 1.0))),
                           math.ceil(math.log2(max(2.0 * err_mu, 1.0))))
            if rung == 0:
                sweeps = SMALLEST_STEP_SWEEPS * self.max_sweeps
                self.failure = (f"the interface solve did not converge in {sweeps} "
                                f"sweeps at the smallest step h = {sys_.h:.4g} (t = {t:.6g}); "
                                "the explicit integrator runs without it")
                return 0.0
            ctl[0] = max(0, rung - down)
            ctl[1] = 0
        self._accept(sys_, *trial, rod_on)
        if not np.isfinite(self.v).all():
            return 0.0
        ctl[1] += 1
        if barred[1] > 0:
            barred[1] -= 1
        if rung >= barred[0]:  # a step at the barred rung succeeded: the bar is lifted
            barred[:] = (self.n_rungs, 0, RETRY_WAIT)
        top = self.n_rungs if barred[1] == 0 else min(self.n_rungs, barred[0])
        if (err_u < GROW_BELOW and err_mu < 2.0 * GROW_BELOW and ctl[1] >= 2
                and rung + 1 < top):
            ctl[0] = rung + 1
            ctl[1] = 0
        return sys_.h

    def _try(self, sys_: StepSystem, t: float, rod_on: bool):
        """A trial step of size ``sys_.h`` from the current state, which it leaves as it
        was (the law state included).

        Returns
        -------
        errors : tuple of float
            The larger of the displacement's error estimate over ``tol_length`` and the
            slip velocities' over ``speed_tol`` (both grow as ``h^2``), and the largest
            change of a friction coefficient over ``mu_tol``; both inf when the interface
            solve did not converge.
        trial : tuple or None
            ``(dv, p_b, speed, mu)`` of an acceptable step, None for a rejected one.
        """
        h, u, v, B = sys_.h, self.u, self.v, self.b_dofs
        th = THETA * h
        K, C = self.matrices.K, self.matrices.C
        nb = self.bottom_nodes.size
        rhs = h * (self.f_ext - K @ (u + th * v) - C @ v)
        u_pre = u + (h - th) * v  # u^{n+1} = u_pre + theta h v^{n+1}
        dv_held = np.zeros(sys_.held.size)
        if rod_on:  # the rod DOFs follow u0 + v_rod t
            rod = self.rod_dofs
            target = (self.rod_u0 + self.v_rod * (t + h) - u_pre[rod]) / th
            dv_held[self.fixed_dofs.size:] = target - v[rod]
        z, dv_free_b = sys_.forward(rhs, dv_held)
        free_b = v[B] + dv_free_b
        self._state0[:] = self.law_state
        v_b = v[B].copy()  # the last step's velocities: the new ones are close to them
        p_b = np.empty(B.size)
        speed = np.empty(nb)
        mu = np.empty(nb)
        closed = np.empty(nb, dtype=np.bool_)
        # converged: the velocities' error moves no node by interface_tol of tol_length, and
        # is below SPEED_TOL v_rod (the laws' rate dependence: the paper's regularised static
        # friction reaches mu_S at 0.025 v_rod)
        tol_v = min(self.interface_tol * self.tol_length / th, SPEED_TOL * self.v_rod)
        smallest = sys_.h == self.dt  # the explicit step: nothing but the solve is enforced
        sweeps, converged, held = interface_gs(
            th, h, u_pre[3 * self.bottom_nodes + 2], free_b, sys_.S, sys_.s_t,
            self.law.slip, self.law_params, self.law_state, self._state0, v_b, p_b, speed,
            mu, closed, self.max_sweeps * (SMALLEST_STEP_SWEEPS if smallest else 1),
            tol_v, not smallest, HOLD_CYCLE_OVER_V_ROD * self.v_rod if smallest else 0.0)
        self.sweeps_last = sweeps
        self.held_at_jumps += held if converged else 0
        slope = np.zeros(nb)
        if converged and not smallest:
            friction_slopes(h, v_b, p_b, sys_.s_t, self.law.slip, self.law_params,
                            self.law_state, self._state0, closed, slope)
            converged = interface_well_posed(sys_.S, v_b, p_b, speed, mu, slope)
            self.ill_posed += not converged
        if not converged:
            self.law_state[:] = self._state0
            return (math.inf, math.inf), None
        dv = sys_.back(z, v_b - v[B])
        moving = sys_.moving  # the held DOFs are prescribed: no error in their positions
        # the theta-method's local error in u: (theta - 1/2) h^2 a + h^3 j / 12 (a, j: the
        # acceleration and its rate), from the velocity changes of this and the last step
        h_prev = self._last[0]
        jerk = dv - (h / h_prev) * self._dv_prev if h_prev > 0.0 else dv
        err_u = float(np.max((THETA - 0.5) * h * np.abs(dv[moving])
                             + h / 12.0 * np.abs(jerk[moving]), initial=0.0)) / self.tol_length
        # the slip velocities' second difference ~ h^2 (their acceleration's rate): small
        # where a step resolves them, the oscillation's size where a lightly damped mode
        # rings (the theta-method maps it to a factor ~ -(1 - theta) / theta per step)
        jerk_t = jerk[B].reshape(nb, 3)[:, :2]
        speed_scale = SPEED_FLOOR_OVER_V_ROD * self.v_rod + np.hypot(v_b[0::3], v_b[1::3])
        err_v = float(np.max(np.hypot(jerk_t[:, 0], jerk_t[:, 1]) / speed_scale,
                             initial=0.0)) / self.speed_tol
        err_u = max(err_u, err_v)  # both grow as h^2
        err_mu = float(np.max(np.abs(mu - self._mu), initial=0.0)) / self.mu_tol
        # a node sliding on a branch of constant friction (the kinetic one) takes a force
        # error up in its speed, not in its traction: the displacement's estimate covers it
        holding = closed & ((speed == 0.0) | (slope != 0.0))
        err_mu = max(err_mu, self._damping_error(dv, h, p_b[2::3], holding, moving[B])
                     / self.mu_error_tol)
        if not (err_u <= 1.0 and err_mu <= 1.0):
            if not smallest:
                self.law_state[:] = self._state0
                return (err_u, err_mu), None
            self.over_tolerance_at_smallest += 1
        return (err_u, err_mu), (dv, rhs, dv_held, p_b, speed, mu, closed)

    def _damping_error(self, dv: np.ndarray, h: float, normal_impulse: np.ndarray,
                       holding: np.ndarray, free_b: np.ndarray) -> float:
        """The largest error of the friction coefficient of a ``holding`` bottom node (closed,
        its friction varying with its speed or sticking) that the damping's backward Euler
        makes in a step of velocity change ``dv`` (``free_b``: the bottom DOFs not held).

        Its damping impulse less the trapezoid's, ``(THETA_C - 1/2) h C dv``, is a force the
        node's friction must take up: against the normal impulse ``N h`` it is an error of
        the traction that the node mobilises, in units of ``mu``. It vanishes while the
        interface creeps steadily and is first order in ``h`` where it accelerates: before
        a precursor bursts, where the error estimates of the displacement and the slip
        speeds stay below their tolerances at steps that start the burst 1.5 time units
        early (measured, L = W = 1, P_ext 0.004; ``docs/performance.md``).
        """
        # a held DOF (a symmetry plane's u_x) takes its force up in its reaction
        cdv = np.where(free_b, self._C_b @ dv, 0.0).reshape(-1, 3)[:, :2]
        force = (THETA_C - 0.5) * h * np.hypot(cdv[:, 0], cdv[:, 1])
        # a node that carries a thousandth of its share of the load cannot set the step
        error = force / np.maximum(normal_impulse, 1e-3 * h * self._nominal_normal)
        return float(np.max(error[holding], initial=0.0))

    def _accept(self, sys_: StepSystem, dv, rhs, dv_held, p_b, speed, mu, closed,
                rod_on: bool) -> None:
        """Take the step: ``v += dv``, ``u += h ((1 - theta) v^n + theta v^{n+1})``, the
        interface forces and the works."""
        h, en, nb = sys_.h, self.energy, self.bottom_nodes.size
        v_bar = self.v + THETA * dv  # (1 - theta) v^n + theta v^{n+1}
        du = h * v_bar
        self.v += dv
        self.u += du
        pb = p_b.reshape(nb, 3)
        # an open node carries no force (its impulses are round-off of the solve)
        self.normal[:] = np.where(closed, pb[:, 2] / h, 0.0)
        self.traction[:] = np.where(closed[:, None], pb[:, :2] / h, 0.0)
        self.speed[:] = speed
        self._mu[:] = mu
        rod = self.rod_dofs
        if rod_on:
            # the rod's impulse closes its rows of the unmodified step equation
            n_fixed = self.fixed_dofs.size
            p_rod = sys_.A_held[:, n_fixed:].T @ dv - rhs[rod]
            en[W_ROD] += float(v_bar[rod] @ p_rod)
            # its reaction at the step's end from the state (the impulse over the step is
            # the force at about t + theta h: F_T would lag by (1 - theta) h dF_T/dt)
            self.rod_force[:] = (self.matrices.mass[rod] * dv[rod] / h + self._C_rod @ self.v
                                 + self._K_rod @ self.u - self.f_ext[rod])
        else:
            self.rod_force[:] = 0.0
        vb = v_bar[self.b_dofs].reshape(nb, 3)
        en[W_CONTACT] += float(vb[:, 2] @ pb[:, 2])
        en[W_FRICTION] += float(vb[:, 0] @ pb[:, 0] + vb[:, 1] @ pb[:, 1])
        en[W_PRESSURE] += h * float(v_bar @ self.f_ext)
        en[D_VISCOUS] += h * float(v_bar @ (self.matrices.C @ (self.v + (THETA_C - 1.0) * dv)))
        en[D_NUMERICAL] += (THETA - 0.5) * float(dv @ (self.matrices.mass * dv)
                                                 + du @ (self.matrices.K @ du))
        self._dv_prev[:] = dv
        self._last[0] = h

    # ------------------------------------------------------------------ observables
    @property
    def step_size(self) -> float:
        """The last accepted step (time units)."""
        return float(self._last[0])

    def discrete_energy(self) -> float:
        """``1/2 v M v + 1/2 u K u``: the theta-method's budget closes on the exact energy."""
        return self.kinetic_energy() + self.elastic_energy()

"""The adaptive implicit contact loop (``integrator="adaptive"``).

Backward Euler in the elasticity and the damping, the interface impulses ``p`` (rod, contact,
friction; force x step) solved on the exactly condensed interface::

    A(h) (v^{n+1} - v^n) = h (f_ext - K (u^n + h v^n) - C v^n) + p,   A(h) = M + h C + h^2 K
    u^{n+1} = u^n + h v^{n+1}

Why backward Euler: it is L-stable (neither the elastic nor the viscous modes bound the step),
and it is exact for the steady creep of a block pushed at constant speed (``u`` linear in
``t``), so that its error estimate vanishes while the interface sticks or creeps and the
step can grow by orders of magnitude there. Its error per step,
``(h / 2) max |v^{n+1} - v^n|`` (the difference to the explicit Euler displacement), is kept
below ``tol_length``; a step above it, or one whose interface solve did not converge, is
rejected and taken again with a smaller step, never accepted.

The steps lie on a geometric ladder ``h_k = h_min 2^k`` (``h_min`` the explicit stable step),
so that a few factorisations of ``A(h)`` serve a whole run: each rung's system is built once
(:class:`StepSystem`) and kept while memory allows. A rung's system is one banded Cholesky
factor of ``A`` with the bottom layer of nodes ordered last, whose trailing block gives the
bottom's Schur complement; the interface compliance ``G = (A^-1)_BB`` (dense) follows from it
and from one solve per rod DOF. The interface is solved by the projected Gauss-Seidel of
the implicit loop (:func:`~skfric.stepping.implicit.interface_pgs`), with every law's slip
kernel.

Energy: with the works taken at ``v^{n+1}``, ``E = 1/2 v M v + 1/2 u K u`` changes by the
works minus the viscous dissipation minus the scheme's own dissipation
``1/2 dv M dv + 1/2 du K du`` (``dv``, ``du``: the changes of the step), which the loop
accumulates in ``energy[D_NUMERICAL]``; the budget closes to round-off.

Units: dimensionless, ``H = rho = E = 1``.
"""

from __future__ import annotations

import math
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
#: decay, by ``(1 - theta) / theta`` per step at most (0.82); below 1 an unstable mode is
#: damped wrongly only where ``lambda h > 1 / (theta - 1/2)`` (20; backward Euler: 2).
THETA = 0.52

#: Ratio of two neighbouring rungs of the step ladder.
LADDER_RATIO = 2.0
#: A step is accepted when its error estimate is at most ``tol_length``; the next step
#: climbs one rung when the estimate was below this fraction of it (backward Euler's error
#: grows as ``h^2``, so twice the step gives four times the estimate) on two steps in a row.
GROW_BELOW = 0.2
#: Rod displacement per step at most this fraction of ``dx``: the interface is resolved in
#: space as the rod moves, whatever the error estimate says.
ROD_STEP_OVER_DX = 0.01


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
def interface_gs(h, dt_law, rod_on, n_bottom, n_rod, u_b, free_b, S, s_diag, s_t, slip,
                 law_params,
                 law_state, state0, rod_target, v, p, speed, mu_out, max_sweeps, tol_v):
    """Gauss-Seidel on the interface velocities for the rod, contact and friction.

    The interface impulses are ``p = S (v - free_b)`` with ``S`` the interface's Schur
    complement of the step matrix (its stiffness per unit velocity) and ``free_b`` the
    velocities without impulses. Each sweep sets, node by node, the rod DOFs to their
    prescribed velocity (``rod_on``; else their impulse to zero), the normal velocity by the
    unilateral rule (``u_z + h v_z >= 0``, the impulse compressive), and the tangential pair
    through the law's slip kernel with the node's own stiffness ``s_t = (S_xx + S_yy) / 2``:
    the trial velocity is ``w = v - p / s_t`` (the node's impulse taken off), the kernel
    gives the speed ``s`` along ``w``. At the fixed point the kernel's balance holds with
    the true impulses; ``s_t`` only sets the convergence.

    In velocity form a DOF held by its constraint (in contact, or the rod) is set directly,
    and a sticking node's friction stiffness dominates its equation, so the sweeps converge
    fast where the interface mostly sticks (in impulses,
    :func:`~skfric.stepping.implicit.interface_pgs`, the elastic compliance couples every
    node there).

    Parameters
    ----------
    h : float
        The step's weight of the new velocity (time units): ``u^{n+1} = u_b + h v``.
    dt_law : float
        The step, for the law's state variables (time units).
    rod_on : bool
        Whether the rod DOFs are prescribed.
    n_bottom, n_rod : int
    u_b : ndarray, shape (n_bottom,)
        ``u_z`` of the bottom nodes less their new velocity's part (length units).
    free_b : ndarray, shape (n,)
        Interface velocities without impulses (speed units); ``n = 3 n_bottom + n_rod``.
    S : ndarray, shape (n, n)
        Interface Schur complement (impulse per velocity, symmetric).
    s_diag : ndarray, shape (n,)
        Its diagonal.
    s_t : ndarray, shape (n_bottom,)
        Each bottom node's tangential stiffness (the mean of its free tangential DOFs'
        diagonal entries).
    slip, law_params, law_state
        The law's slip kernel, parameters and state (updated in place).
    state0 : ndarray
        The law state at the start of the step; reset before each kernel call.
    rod_target : ndarray, shape (n_rod,)
        Prescribed rod velocities.
    v : ndarray, shape (n,)
        Interface velocities: in, the initial guess; out, the solution.
    p : ndarray, shape (n,)
        Out: the impulses ``S (v - free_b)`` (force x time).
    speed, mu_out : ndarray, shape (n_bottom,)
        Out: slip speed and friction coefficient of each bottom node.
    max_sweeps : int
    tol_v : float
        Converged when a sweep changes no velocity by more than ``tol_v``.

    Returns
    -------
    sweeps : int
    converged : bool
    """
    nb3 = 3 * n_bottom
    n = nb3 + n_rod
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += S[i, j] * (v[j] - free_b[j])
        p[i] = acc
    sweeps = 0
    converged = False
    for sweep in range(max_sweeps):
        sweeps += 1
        change = 0.0
        for r in range(n_rod):
            i = nb3 + r
            target = rod_target[r] if rod_on else v[i] - p[i] / s_diag[i]
            dv = target - v[i]
            if dv != 0.0:
                _set_velocity(S, i, dv, v, p)
            change = max(change, abs(dv))
        for b in range(n_bottom):
            iz = 3 * b + 2
            wz = v[iz] - p[iz] / s_diag[iz]
            vz = -u_b[b] / h if u_b[b] + h * wz < 0.0 else wz
            dv = vz - v[iz]
            if dv != 0.0:
                _set_velocity(S, iz, dv, v, p)
            change = max(change, abs(dv))
            pz = max(p[iz], 0.0)
            ix = 3 * b
            iy = ix + 1
            st = s_t[b]
            wx = v[ix] - p[ix] / st
            wy = v[iy] - p[iy] / st
            w = np.sqrt(wx * wx + wy * wy)
            for k in range(law_state.shape[0]):
                law_state[k, b] = state0[k, b]
            s, mu = slip(w, pz / st, dt_law, law_params, b, law_state)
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
    return sweeps, converged


class StepSystem:
    """The factorised step system of one step size ``h`` and its interface compliance.

    Parameters
    ----------
    h : float
        Step (time units).
    theta : float
        The weight of the step's end (:data:`THETA`): the matrix is
        ``A = M + theta h C + (theta h)^2 K``.
    matrices : Matrices
    order : ndarray
        :func:`interface_last_order` of the block.
    b_dofs : ndarray
        Interface DOFs: ``3 n_bottom`` bottom DOFs (x, y, z per bottom node), then the rod
        DOFs.
    n_bottom : int
    fixed : ndarray or None
        DOFs held at zero (a symmetry plane's normal displacement); their rows and columns
        of ``A`` become the identity's.

    Attributes
    ----------
    S : ndarray, shape (n_B, n_B)
        The interface's Schur complement of ``A``, the inverse of its compliance
        ``G = (A^-1)_BB`` (impulse per velocity, mass units).
    s_diag : ndarray
        Diagonal of ``S``.
    setup_s : float
        Wall time of the set-up (seconds).
    nbytes : int
        Memory of the factor and the dense matrices (bytes).
    """

    def __init__(self, h: float, theta: float, matrices: Matrices, order: np.ndarray,
                 b_dofs: np.ndarray, n_bottom: int, fixed: np.ndarray | None = None):
        t0 = time.perf_counter()
        self.h = float(h)
        th = theta * h
        A = (sp.diags(matrices.mass) + th * matrices.C + (th * th) * matrices.K).tocsr()
        fixed = np.zeros(0, np.int64) if fixed is None else np.asarray(fixed, np.int64)
        if fixed.size:  # held at zero: a row and column of the identity
            keep = np.ones(A.shape[0])
            keep[fixed] = 0.0
            A = sp.diags(keep) @ A @ sp.diags(keep) + sp.diags(1.0 - keep)
        A = A.tocsc()
        self.solver = _BandedCholesky(A, perm=order)
        n, n_b = A.shape[0], 3 * n_bottom
        # the trailing block of the factor: L_bb with S_b = L_bb L_bb^T (bottom only)
        band, bw = self.solver.factor, self.solver.bandwidth
        rows, cols = np.tril_indices(n_b)
        keep = rows - cols <= bw
        L_bb = np.zeros((n_b, n_b))
        L_bb[rows[keep], cols[keep]] = band[(rows - cols)[keep], (n - n_b + cols)[keep]]
        # trailing position -> place in b_dofs (bottom part)
        where = np.empty(n, np.int64)
        where[b_dofs[:n_b]] = np.arange(n_b)
        at = where[order[n - n_b:]]
        L_B = np.zeros((n_b, n_b))
        L_B[at] = L_bb  # rows in b_dofs order: S_b = L_B L_B^T
        # (A^-1)_bb = S_b^-1 = L_B^-T L_B^-1, by two triangular solves of the identity
        Linv = sla.solve_triangular(L_bb, np.eye(n_b), lower=True)
        G_bb_trail = Linv.T @ Linv
        G = np.zeros((b_dofs.size, b_dofs.size))
        G[np.ix_(at, at)] = G_bb_trail
        for r in range(n_b, b_dofs.size):  # rod columns: A^-1 e_r
            e = np.zeros(n)
            e[b_dofs[r]] = 1.0
            col = self.solver.solve(e)[b_dofs]
            G[:, r] = col
            G[r, :] = col
        G = 0.5 * (G + G.T)
        self.S = np.ascontiguousarray(np.linalg.inv(G))
        self.s_diag = np.ascontiguousarray(np.diag(self.S))
        tangential = self.s_diag[:n_b].reshape(n_bottom, 3)[:, :2]
        free_t = ~np.isin(b_dofs[:n_b], fixed).reshape(n_bottom, 3)[:, :2]
        self.s_t = (tangential * free_t).sum(axis=1) / np.maximum(free_t.sum(axis=1), 1)
        self.setup_s = time.perf_counter() - t0
        self.nbytes = int(band.nbytes + self.S.nbytes)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^-1 b``."""
        return self.solver.solve(b)


class AdaptiveLoop(ContactLoop):
    """The contact loop with backward Euler in ``K`` and ``C`` and error-controlled steps.

    Parameters
    ----------
    matrices, f_ext, bottom_nodes, rod_dofs, law, v_rod
        As for :class:`~skfric.stepping.ContactLoop`.
    dt : float
        The smallest step, the ladder's first rung ``h_min`` (time units; the explicit
        stable step is the natural one: nothing below it is ever needed).
    block : BlockMesh
        The lattice (for the banded order) and ``dx``.
    tol_length : float
        Largest error estimate of a step (length units).
    dt_max : float or None
        Largest step (time units); None: the step that moves the rod
        ``ROD_STEP_OVER_DX dx``.
    max_sweeps : int
        Gauss-Seidel sweeps per interface solve (:func:`interface_gs`); a solve that needs
        more is a rejected step.
    interface_tol : float
        The interface solve converges when its velocities' last change moves no node by
        more than ``interface_tol * tol_length`` over the step.
    memory_bytes : float
        The rungs' systems kept at most (least recently used dropped first).
    fixed_dofs : ndarray or None
        DOFs held at zero displacement and velocity (a symmetry plane's normal component);
        ``u`` must be zero there at the start.

    Attributes
    ----------
    h : float
        The step the next step tries (time units).
    rejected : int
        Rejected steps (error or interface solve) since the loop started.
    rejected_pgs : int
        Of them, those whose interface solve did not converge.
    setups : int
        Step systems built (factorisations).
    setup_s : float
        Their wall time (seconds).
    """

    def __init__(self, matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod,
                 block: BlockMesh, tol_length: float, dt_max: float | None = None,
                 mu_tol: float = 0.01, max_sweeps: int = 200,
                 interface_tol: float = 0.01, memory_bytes: float = 4e9,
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
        self.max_sweeps = int(max_sweeps)
        self.interface_tol = float(interface_tol)
        self.mu_tol = float(mu_tol)
        self.memory_bytes = float(memory_bytes)
        self._order = interface_last_order(block)
        self._K_rod = sp.csr_matrix(matrices.K)[self.rod_dofs]
        self._C_rod = sp.csr_matrix(matrices.C)[self.rod_dofs]
        bdofs = (3 * self.bottom_nodes[:, None] + np.arange(3)).ravel()
        self.b_dofs = np.concatenate([bdofs, self.rod_dofs]).astype(np.int64)
        self._systems: OrderedDict[int, StepSystem] = OrderedDict()
        self.setups = 0
        self.setup_s = 0.0
        # controller state, kept in checkpoints: rung, accepted steps in a row at it,
        # rejections (all, by the interface solve)
        self._control = np.array([self.n_rungs - 1, 0, 0, 0], dtype=np.int64)
        self._force_B = np.zeros(self.b_dofs.size)  # interface forces of the last step
        self._mu = np.zeros(self.bottom_nodes.size)  # friction coefficients of the last step
        self._dv_prev = np.zeros(self.u.size)  # velocity change of the last step
        self._vB = np.zeros(self.b_dofs.size)
        self._state0 = self.law_state.copy()
        self._last = np.zeros(1)  # the last accepted step (kept in checkpoints)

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
    def rejected_pgs(self) -> int:
        return int(self._control[3])

    def system(self, rung: int) -> StepSystem:
        """The step system of ``rung``, built on first use and kept while memory allows."""
        sys_ = self._systems.get(rung)
        if sys_ is None:
            sys_ = StepSystem(self.dt * LADDER_RATIO ** rung, THETA, self.matrices, self._order,
                              self.b_dofs, self.bottom_nodes.size, self.fixed_dofs)
            self.setups += 1
            self.setup_s += sys_.setup_s
            self._systems[rung] = sys_
            while (len(self._systems) > 1
                   and sum(s.nbytes for s in self._systems.values()) > self.memory_bytes):
                self._systems.popitem(last=False)
        self._systems.move_to_end(rung)
        return sys_

    def checkpoint_arrays(self) -> dict:
        """The controller (rung, streak, rejections) and the Gauss-Seidel impulses."""
        return {"adaptive_control": self._control, "interface_force": self._force_B,
                "friction_coefficient": self._mu, "velocity_change": self._dv_prev,
                "last_step": self._last}

    def start_from(self, u: np.ndarray, normal: np.ndarray | None = None) -> None:
        """As :meth:`ContactLoop.start_from`; the controller starts from the top rung and
        the interface forces from ``normal``."""
        super().start_from(u, normal)
        self._control[:] = (self.n_rungs - 1, 0, 0, 0)
        self._force_B[:] = 0.0
        self._force_B[2:3 * self.bottom_nodes.size:3] = self.normal
        self._mu[:] = 0.0
        self._dv_prev[:] = 0.0
        self._last[0] = 0.0

    # ------------------------------------------------------------------ stepping
    def advance_for(self, duration: float) -> bool:
        """Advance the loading stage until ``t`` has grown by at least ``duration``; False
        on a blow-up or an interface that does not converge even at the smallest step."""
        t_end = self.t + duration
        while self.t < t_end:
            h = self._step(self.t, True)
            if h == 0.0:
                return False
            self.t += h
            self.steps += 1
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
        """Rejections, factorisations and the ladder, for ``summary.json``."""
        return {"rejected": self.rejected, "rejected_interface": self.rejected_pgs,
                "setups": self.setups, "setup_s": self.setup_s, "rungs": self.n_rungs,
                "dt_min": self.dt, "dt_max": self.dt * LADDER_RATIO ** (self.n_rungs - 1),
                "tol_length": self.tol_length}

    def _step(self, t: float, rod_on: bool) -> float:
        """One accepted step from time ``t``; its size, or 0 when none could be taken (a
        rejection at the smallest step, or a non-finite state)."""
        ctl = self._control
        while True:
            rung = int(ctl[0])
            sys_ = self.system(rung)
            (err_u, err_s), trial = self._try(sys_, t, rod_on)
            if trial is not None:
                break
            ctl[2] += 1
            if not np.isfinite(err_u):  # the interface solve did not converge
                ctl[3] += 1
                down = 1
            else:  # aim at half the tolerance: the error grows as h^2, the speeds' change
                down = max(1, math.ceil(0.5 * math.log2(max(2.0 * err_u, 1.0))),  # as h
                           math.ceil(math.log2(max(2.0 * err_s, 1.0))))
            if rung == 0:
                self.failure = (
                    f"the interface solve did not converge in {self.max_sweeps} sweeps"
                    if not np.isfinite(err_u) else
                    f"the error estimates are {err_u:.3g} and {err_s:.3g} x their "
                    "tolerances") + (
                    f" at the smallest step h = {sys_.h:.4g} (t = {t:.6g}); a larger tol "
                    "or the explicit integrator")
                return 0.0
            ctl[0] = max(0, rung - down)
            ctl[1] = 0
        self._accept(sys_, *trial, rod_on)
        if not np.isfinite(self.v).all():
            return 0.0
        ctl[1] += 1
        if (err_u < GROW_BELOW and err_s < 2.0 * GROW_BELOW and ctl[1] >= 2
                and rung + 1 < self.n_rungs):
            ctl[0] = rung + 1
            ctl[1] = 0
        return sys_.h

    def _try(self, sys_: StepSystem, t: float, rod_on: bool):
        """A trial step of size ``sys_.h`` from the current state, which it leaves as it
        was (the law state included).

        Returns
        -------
        err : float
            Error estimate over ``tol_length``; inf when the interface solve did not
            converge.
        trial : tuple or None
            ``(dv, p_true, v_B, speed)`` of an acceptable step, None for a rejected one.
        """
        h, u, v, B = sys_.h, self.u, self.v, self.b_dofs
        th = THETA * h
        K, C = self.matrices.K, self.matrices.C
        nb = self.bottom_nodes.size
        rhs = h * (self.f_ext - K @ (u + th * v) - C @ v)
        rhs[self.fixed_dofs] = 0.0
        dv_free = sys_.solve(rhs)
        free_B = v[B] + dv_free[B]
        bz = 3 * self.bottom_nodes + 2
        u_pre = u + (h - th) * v  # u^{n+1} = u_pre + theta h v^{n+1}
        self._state0[:] = self.law_state
        rod_target = (self.rod_u0 + self.v_rod * (t + h) - u_pre[self.rod_dofs]) / th
        v_B = v[B].copy()  # the last step's velocities: the new ones are close to them
        p = np.empty(B.size)
        speed = np.empty(nb)
        mu = np.empty(nb)
        # converged: the velocities' error moves the nodes by 1 % of the step's tolerance
        sweeps, converged = interface_gs(
            th, h, rod_on, nb, self.rod_dofs.size, u_pre[bz], free_B, sys_.S, sys_.s_diag,
            sys_.s_t,
            self.law.slip, self.law_params, self.law_state, self._state0, rod_target, v_B,
            p, speed, mu, self.max_sweeps, self.interface_tol * self.tol_length / th)
        self.sweeps_last = sweeps
        if not converged:
            self.law_state[:] = self._state0
            return (math.inf, math.inf), None
        if rod_on:  # exact (the sweeps leave it so but for round-off)
            v_B[3 * nb:] = rod_target
        p_true = sys_.S @ (v_B - free_B)
        impulse = np.zeros_like(u)
        impulse[B] = p_true
        dv = dv_free + sys_.solve(impulse)
        moving = np.ones(u.size, bool)
        if rod_on:
            moving[self.rod_dofs] = False  # prescribed: no error in its position
        # the theta-method's local error in u: (theta - 1/2) h^2 a + h^3 j / 12 (a, j: the
        # acceleration and its rate), both from the velocity changes of this and the last step
        h_prev = self._last[0]
        jerk = dv - (h / h_prev) * self._dv_prev if h_prev > 0.0 else dv
        err_u = float(np.max((THETA - 0.5) * h * np.abs(dv[moving])
                             + h / 12.0 * np.abs(jerk[moving]), initial=0.0)) / self.tol_length
        # the friction coefficient of a node changes by at most mu_tol per step
        err_s = float(np.max(np.abs(mu - self._mu), initial=0.0)) / self.mu_tol
        self.last_errors = (err_u, err_s)
        if not (err_u <= 1.0 and err_s <= 1.0) and not sys_.h == self.dt:
            self.law_state[:] = self._state0
            return (err_u, err_s), None
        return (err_u, err_s), (dv, p_true, v_B, speed, mu)

    def _accept(self, sys_: StepSystem, dv, p_true, v_B, speed, mu, rod_on: bool) -> None:
        """Take the step: ``v += dv``, ``u += h v``, the interface forces and the works."""
        h, en, nb = sys_.h, self.energy, self.bottom_nodes.size
        B = self.b_dofs
        v_old = self.v.copy()
        self.v += dv
        self.v[B] = v_B  # the constraint values exactly (dv gives them to round-off)
        dv = self.v - v_old
        v_bar = v_old + THETA * dv  # (1 - theta) v^n + theta v^{n+1}
        du = h * v_bar
        self.u += du
        pb = p_true[:3 * nb].reshape(nb, 3)
        self.normal[:] = pb[:, 2] / h
        self.traction[:] = pb[:, :2] / h
        # the rod's reaction at the step's end from the state (the impulse over the step
        # is the force at about t + theta h: F_T would lag by (1 - theta) h v_rod dF/dU)
        rod = self.rod_dofs
        self.rod_force[:] = (self.matrices.mass[rod] * dv[rod] / h + self._C_rod @ self.v
                             + self._K_rod @ self.u - self.f_ext[rod]) if rod_on else 0.0
        self.speed[:] = speed
        self._mu[:] = mu
        self._force_B[:] = p_true / h
        vB = v_bar[B]
        en[W_ROD] += float(vB[3 * nb:] @ p_true[3 * nb:]) if rod_on else 0.0
        en[W_CONTACT] += float(vB[2:3 * nb:3] @ pb[:, 2])
        en[W_FRICTION] += float(vB[0:3 * nb:3] @ pb[:, 0] + vB[1:3 * nb:3] @ pb[:, 1])
        en[W_PRESSURE] += h * float(v_bar @ self.f_ext)
        en[D_VISCOUS] += h * float(v_bar @ (self.matrices.C @ v_bar))
        ku_step = self.matrices.K @ du
        en[D_NUMERICAL] += (THETA - 0.5) * float(dv @ (self.matrices.mass * dv)
                                                 + du @ ku_step)
        self._dv_prev[:] = dv
        self._last[0] = h

    # ------------------------------------------------------------------ observables
    @property
    def step_size(self) -> float:
        """The last accepted step (time units)."""
        return float(self._last[0])

    def discrete_energy(self) -> float:
        """``1/2 v M v + 1/2 u K u``: backward Euler's budget closes on the exact energy."""
        return self.kinetic_energy() + self.elastic_energy()

"""The contact loop with the viscous term treated implicitly (``integrator="implicit"``).

The explicit scheme (:class:`~skfric.stepping.ContactLoop`) is limited by the Kelvin-Voigt
damping (``dt ~ 0.056 dx^2``). Here the damping force is taken at the new velocity (backward
Euler on it; L-stable in the damping, and for ``C`` proportional to ``K`` stable for
``dt^2 omega^2 <= 4 + 2 c dt`` per mode)::

    (M + dt C) dv = dt (f_ext - K u^n - C v^{n-1/2})      sparse solves, factorised once
    v^{n+1/2} = v^{n-1/2} + dv, with the rod, contact and friction impulses
    u^{n+1}   = u^n + dt v^{n+1/2}

Friction stays implicit per node through the law's slip kernel (:data:`laws.SLIP_SIGNATURE`).
The interface DOFs (bottom nodes and rod) are condensed exactly (Schur complement, dense,
computed once); the rod, contact and friction impulses are found by projected Gauss-Seidel
over the interface nodes (:func:`interface_pgs`), each node with the law's slip kernel; the
interior follows from a second solve. (Correcting the trial velocity node by node with the
lumped mass instead, as the explicit loop does, over-compresses the block at large steps:
the solve spreads a contact node's load over its neighbours and the correction takes it
back from the node only; ``docs/performance.md``.)

Units: dimensionless, ``H = rho = E = 1`` (time in ``H sqrt(rho / E)``).

``Numerics(integrator="implicit", dt_factor=F)`` (``skfric run --integrator implicit
--dt-factor F``) runs a simulation with :class:`ImplicitViscosityLoop`. Its accuracy depends
on the case and the step; the measurements, and why the step must be checked by halving it,
are in ``docs/performance.md``. ``benchmarks/implicit_variants.py`` keeps the other
options of that study (Crank-Nicolson weights, the lumped-mass interface, SuperLU).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from .constraints import D_VISCOUS, W_CONTACT, W_FRICTION, W_PRESSURE, W_ROD
from .explicit import ContactLoop


class _BandedCholesky:
    """``A x = b`` for symmetric positive definite sparse ``A`` by a banded Cholesky factor.

    The unknowns are renumbered by ``perm`` (None: reverse Cuthill-McKee), ``A`` is
    factorised once by LAPACK (``pbtrf``) in banded storage, and each solve is two banded
    triangular solves.
    """

    def __init__(self, A: sp.spmatrix, perm: np.ndarray | None = None):
        A = sp.csr_matrix(A)
        self.perm = (csgraph.reverse_cuthill_mckee(A, symmetric_mode=True) if perm is None
                     else np.asarray(perm))
        Ap = A[self.perm][:, self.perm].tocoo()
        self.bandwidth = int(np.max(np.abs(Ap.row - Ap.col)))
        lower = Ap.row >= Ap.col
        band = np.zeros((self.bandwidth + 1, A.shape[0]))
        band[(Ap.row - Ap.col)[lower], Ap.col[lower]] = Ap.data[lower]
        self.factor = sla.cholesky_banded(band, lower=True, overwrite_ab=True)

    def solve(self, b: np.ndarray) -> np.ndarray:
        y = sla.cho_solve_banded((self.factor, True), b[self.perm], overwrite_b=True,
                                 check_finite=False)
        x = np.empty_like(y)
        x[self.perm] = y
        return x


@numba.njit(cache=True)
def _add_impulse(G, i, dp, v_out):
    """``v_out += G[i] dp``: the interface velocities after impulse ``dp`` on DOF ``i``."""
    for j in range(v_out.size):
        v_out[j] += G[i, j] * dp


@numba.njit(cache=True)
def interface_pgs(dt, rod_on, n_bottom, n_rod, u_b, free_b, G, g_diag, slip, law_params,
                  law_state, state0, rod_target, p, v_out, speed, max_sweeps, tol):
    """Projected Gauss-Seidel for the rod, contact and friction impulses on the interface.

    Interface DOFs are ``3 n_bottom`` bottom DOFs (x, y, z of each bottom node) followed by
    ``n_rod`` rod DOFs. Their velocities are ``v = free_b + G p`` with the exact condensed
    compliance ``G = ((M + dt C)^-1)_BB`` of the interface (dense, velocity per impulse),
    and ``p`` the impulses (force x dt). Each sweep solves node by node: the rod DOF to its
    prescribed velocity, the normal DOF by the unilateral rule, then the tangential pair through the
    law's slip kernel with the self-compliance ``g_t = (G_xx + G_yy) / 2`` (the fixed point
    satisfies the law exactly with the true velocities; ``g_t`` only sets the convergence).
    The law state is reset to ``state0`` before each kernel call, so the state kept is that
    of the last sweep.

    ``G`` is symmetric, so its rows (contiguous) stand for its columns in the updates.
    The sweep is one loop over the rod and bottom nodes on purpose: each node's update
    reads the velocities the previous one left, so the pieces would share all the arrays.

    Parameters
    ----------
    dt : float
        Time step (time units).
    rod_on : bool
        Whether the rod DOFs are prescribed (loading) or free (relaxation, ``p = 0``).
    n_bottom, n_rod : int
        Number of bottom nodes and of rod DOFs.
    u_b : ndarray, shape (n_bottom,)
        ``u_z`` of the bottom nodes at step n (length units).
    free_b : ndarray, shape (n,)
        Interface velocities without any impulse (speed units).
    G : ndarray, shape (n, n)
        Interface compliance (speed per impulse, 1 / mass units).
    g_diag : ndarray, shape (n,)
        Its diagonal.
    slip, law_params, law_state
        The law's slip kernel, parameters and state (updated in place).
    state0 : ndarray
        The law state at the start of the step.
    rod_target : ndarray, shape (n_rod,)
        Prescribed rod velocities (speed units).
    p : ndarray, shape (n,)
        Impulses (force x time), in: initial guess, out: solution.
    v_out : ndarray, shape (n,)
        Out: interface velocities ``free_b + G p``.
    speed : ndarray, shape (n_bottom,)
        Out: slip speed of each bottom node.
    max_sweeps : int
    tol : float
        Stop when the largest impulse change of a sweep is below ``tol`` times the largest
        impulse.

    Returns
    -------
    sweeps : int
        Number of sweeps done.
    converged : bool
        Whether the last sweep met ``tol``. ``v_out``: interface velocities at the end.
    """
    nb3 = 3 * n_bottom
    n = nb3 + n_rod
    # current velocities v = free_b + G p (p from the previous step as the initial guess)
    for i in range(n):
        acc = free_b[i]
        for j in range(n):
            acc += G[i, j] * p[j]
        v_out[i] = acc
    sweeps = 0
    converged = False
    for sweep in range(max_sweeps):
        sweeps += 1
        change = 0.0
        scale = 1e-300
        for r in range(n_rod):
            i = nb3 + r
            w = v_out[i] - g_diag[i] * p[i]
            p_new = (rod_target[r] - w) / g_diag[i] if rod_on else 0.0
            dp = p_new - p[i]
            if dp != 0.0:
                _add_impulse(G, i, dp, v_out)
                p[i] = p_new
            change = max(change, abs(dp))
            scale = max(scale, abs(p_new))
        for b in range(n_bottom):
            iz = 3 * b + 2
            wz = v_out[iz] - g_diag[iz] * p[iz]
            if u_b[b] + dt * wz < 0.0:
                pz = (-u_b[b] / dt - wz) / g_diag[iz]
            else:
                pz = 0.0
            dp = pz - p[iz]
            if dp != 0.0:
                _add_impulse(G, iz, dp, v_out)
                p[iz] = pz
            change = max(change, abs(dp))
            scale = max(scale, abs(pz))
            ix = 3 * b
            iy = ix + 1
            gt = 0.5 * (g_diag[ix] + g_diag[iy])
            wx = v_out[ix] - gt * p[ix]
            wy = v_out[iy] - gt * p[iy]
            w = np.sqrt(wx * wx + wy * wy)
            for k in range(law_state.shape[0]):
                law_state[k, b] = state0[k, b]
            s, mu = slip(w, pz * gt, dt, law_params, b, law_state)
            sc = s / w if w > 0.0 else 0.0
            speed[b] = s
            px = (wx * sc - wx) / gt
            py = (wy * sc - wy) / gt
            dpx = px - p[ix]
            dpy = py - p[iy]
            if dpx != 0.0 or dpy != 0.0:
                for j in range(n):
                    v_out[j] += G[ix, j] * dpx + G[iy, j] * dpy
                p[ix] = px
                p[iy] = py
            change = max(change, abs(dpx), abs(dpy))
            scale = max(scale, abs(px), abs(py))
        if change <= tol * scale:
            converged = True
            break
    return sweeps, converged


class ImplicitViscosityLoop(ContactLoop):
    """A :class:`~skfric.stepping.ContactLoop` whose step treats ``C`` implicitly.

    Parameters
    ----------
    matrices, f_ext, bottom_nodes, rod_dofs, law, v_rod
        As for :class:`~skfric.stepping.ContactLoop`; the operator is the CSR one (the
        solves need the assembled matrices, and the explicit part of the step is a small
        share of its cost).
    dt : float
        Time step (time units); may exceed the explicit limit
        :func:`~skfric.stepping.stable_dt`.
    max_sweeps : int
        Projected Gauss-Seidel limit: at most ``max_sweeps`` sweeps per step.
    tol : float
        Projected Gauss-Seidel tolerance: stop when the largest impulse change is below
        ``tol`` times the largest impulse.

    Attributes
    ----------
    sweeps : list of int
        Gauss-Seidel sweeps of each step.
    """

    def __init__(self, matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod,
                 max_sweeps: int = 50, tol: float = 1e-6):
        super().__init__(matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod)
        self.max_sweeps = int(max_sweeps)
        self.tol = float(tol)
        self.sweeps: list[int] = []
        self._condense(self._system_matrix())

    def _system_matrix(self) -> sp.csr_matrix:
        """``M + dt C``: the matrix of the velocity update."""
        return (sp.diags(self.matrices.mass) + self.dt * self.matrices.C).tocsr()

    def _factorise(self, A):
        """A factorisation of the symmetric positive definite ``A`` with ``.solve(b)``."""
        return _BandedCholesky(sp.csc_matrix(A))

    def _damping_velocity(self, v_prev: np.ndarray) -> np.ndarray:
        """The velocity the damping force of the step was taken at: ``v^{n+1/2}``, formed as
        ``v^{n-1/2}`` plus the step's change (which can differ from ``v`` in the last bit;
        this form keeps runs bit for bit what earlier versions gave)."""
        return v_prev + (self.v - v_prev)

    def _condense(self, A) -> None:
        """Split the DOFs into interior and interface, factorise the interior block and
        compute the interface's exact compliance ``G = (A^-1)_BB``."""
        bdofs = (3 * self.bottom_nodes[:, None] + np.arange(3)).ravel()
        self.b_dofs = np.concatenate([bdofs, self.rod_dofs]).astype(np.int64)
        if np.unique(self.b_dofs).size != self.b_dofs.size:
            raise ValueError("rod DOFs on bottom nodes are not supported")
        interior = np.ones(A.shape[0], bool)
        interior[self.b_dofs] = False
        self.i_dofs = np.flatnonzero(interior)
        A_II = A[self.i_dofs][:, self.i_dofs]
        self._A_IB = A[self.i_dofs][:, self.b_dofs].tocsr()
        self._A_BI = self._A_IB.T.tocsr()
        A_BB = A[self.b_dofs][:, self.b_dofs].toarray()
        self._solver = self._factorise(A_II)
        W = self._solver.solve(self._A_IB.toarray())  # A_II^-1 A_IB
        S = A_BB - self._A_BI @ W  # Schur complement: interface "effective mass"
        self._S = np.ascontiguousarray(S)
        self._G = np.ascontiguousarray(np.linalg.inv(S))  # (A^-1)_BB: velocity per impulse
        self._g_diag = np.ascontiguousarray(np.diag(self._G))
        nB = self.b_dofs.size
        self._p = np.zeros(nB)
        self._vB = np.zeros(nB)
        self._state0 = self.law_state.copy()

    def checkpoint_arrays(self) -> dict:
        """The Gauss-Seidel impulses: the next step starts from them (warm start)."""
        return {"pgs_impulse": self._p}

    def start_from(self, u: np.ndarray, normal: np.ndarray | None = None) -> None:
        """As :meth:`ContactLoop.start_from`; the Gauss-Seidel impulses start from zero
        (``normal`` if given: its impulses ``dt N``)."""
        super().start_from(u, normal)
        self._p[:] = 0.0
        self._p[2:3 * self.bottom_nodes.size:3] = self.dt * self.normal

    def _advance(self, n_steps: int, t0: float, rod_on: bool) -> int:
        ku, cv, v_new = self.work
        mass, minv, dt = self.matrices.mass, self.minv, self.dt
        I, B = self.i_dofs, self.b_dofs
        for step in range(n_steps):
            # the explicit trial v_new = v + dt M^-1 (f - K u - C v), so that
            # M (v_new - v) = dt (f_ext - K u - C v)
            self.operator.forces(minv, self.f_ext, self.u, self.v, dt, ku, cv, v_new)
            rhs = mass * (v_new - self.v)
            r_I = rhs[I]
            y = self._solver.solve(r_I)
            g = rhs[B] - self._A_BI @ y  # condensed right-hand side on the interface
            v_old_B = self.v[B]
            vB = self._interface_velocities(t0 + step * dt, rod_on, v_old_B + self._G @ g)
            dv_B = vB - v_old_B
            dv_I = self._solver.solve(r_I - self._A_IB @ dv_B)
            p_true = self._S @ dv_B - g  # impulses that produce these velocities
            v_prev = self.v.copy()
            self.v[I] += dv_I
            self.v[B] = vB
            self._account(p_true, v_prev, rod_on, cv)
            self.u += dt * self.v
            if not np.isfinite(self.v).all():
                return step + 1
        return n_steps

    def _interface_velocities(self, t: float, rod_on: bool, free_B: np.ndarray) -> np.ndarray:
        """The interface velocities at the end of the step from ``free_B``, those without
        impulses: the Gauss-Seidel solution with the constraints then met exactly."""
        dt = self.dt
        nb = self.bottom_nodes.size
        bz = 3 * self.bottom_nodes + 2
        self._state0[:] = self.law_state
        rod_target = (self.rod_u0 + self.v_rod * (t + dt) - self.u[self.rod_dofs]) / dt
        sweeps, _ = interface_pgs(dt, rod_on, nb, self.rod_dofs.size, self.u[bz], free_B,
                               self._G, self._g_diag, self.law.slip, self.law_params,
                               self.law_state, self._state0, rod_target, self._p, self._vB,
                               self.speed, self.max_sweeps, self.tol)
        self.sweeps.append(sweeps)
        vB = self._vB.copy()
        # the exact constraint values (Gauss-Seidel leaves a residual of order tol)
        vz = vB[2:3 * nb:3]
        contact = self._p[2:3 * nb:3] > 0.0
        vz[contact] = -self.u[bz][contact] / dt
        if rod_on:
            vB[3 * nb:] = rod_target
        return vB

    def _account(self, p_true, v_prev, rod_on, cv) -> None:
        """The interface forces of the step from its impulses ``p_true``, and the works with
        the mid-step velocity; ``cv`` gets the damping force applied."""
        dt, nb, en = self.dt, self.bottom_nodes.size, self.energy
        pb = p_true[:3 * nb].reshape(nb, 3)
        self.normal[:] = pb[:, 2] / dt
        self.traction[:] = pb[:, :2] / dt
        self.rod_force[:] = p_true[3 * nb:] / dt if rod_on else 0.0
        vbar = 0.5 * (self.v + v_prev)
        vbar_B = vbar[self.b_dofs]
        en[W_ROD] += float(vbar_B[3 * nb:] @ p_true[3 * nb:]) if rod_on else 0.0
        en[W_CONTACT] += float(vbar_B[2:3 * nb:3] @ pb[:, 2])
        en[W_FRICTION] += float(vbar_B[0:3 * nb:3] @ pb[:, 0] + vbar_B[1:3 * nb:3] @ pb[:, 1])
        en[W_PRESSURE] += dt * float(vbar @ self.f_ext)
        cv[:] = self.matrices.C @ self._damping_velocity(v_prev)
        en[D_VISCOUS] += dt * float(vbar @ cv)

"""The contact loop with the viscous term treated implicitly (``integrator="implicit"``).

The explicit scheme of :mod:`skfric.kernels` is limited by the Kelvin-Voigt damping
(``dt ~ 0.056 dx^2``). Here the damping force is taken at ``v^{n-1/2} + theta dv``::

    (M + theta dt C) dv = dt (f_ext - K u^n - C v^{n-1/2})      one sparse solve per step
    v*        = v^{n-1/2} + dv
    v^{n+1/2} = v* corrected by the rod, the normal contact and friction (per node)
    u^{n+1}   = u^n + dt v^{n+1/2}

``theta = 1/2`` is Crank-Nicolson on the damping (stable for ``dt <= 2 / omega_max``,
the elastic limit); ``theta = 1`` is backward Euler on it (L-stable in the damping; for
``C`` proportional to ``K`` it is stable for ``dt^2 omega^2 <= 4 + 2 c dt`` per mode).
``M + theta dt C`` does not change while ``dt`` is constant, so it is factorised once.

Friction stays implicit per node through the law's slip kernel (:data:`laws.SLIP_SIGNATURE`);
unilateral contact and the rigid rod are unchanged. Two ways of applying them are offered
(``interface``):

* ``"split"``: :func:`skfric.kernels.constrain_and_update` on the trial velocity, called as
  is: each constrained node is corrected with its *lumped* mass, as if the effective mass
  were diagonal. With the non-diagonal ``M + theta dt C`` this is an operator split, and an
  inconsistent one: the solve spreads the load of a contact node over its neighbours and
  the correction takes it back from the node only, so at large steps the block is
  over-compressed (an O(1) error, see ``docs/performance.md``); for comparison only.
* ``"condensed"`` (the default): the interface DOFs (bottom nodes and rod) are condensed
  exactly (Schur complement, dense, computed once); the rod, contact and friction impulses
  are found by projected Gauss-Seidel over the interface nodes (:func:`interface_pgs`),
  each node with the law's slip kernel; the interior follows from a second solve.

Units: dimensionless, ``H = rho = E = 1`` (time in ``H sqrt(rho / E)``).

``Numerics(integrator="implicit", dt_factor=F)`` (``skfric run --integrator implicit
--dt-factor F``) runs a simulation with :class:`ImplicitViscosityLoop` (``theta = 1``, the
condensed interface). Its accuracy depends on the case and the step; the measurements, and
why the step must be checked by halving it, are in ``docs/performance.md``.
:func:`implicit_simulation` builds one with the other options of the study (``theta``,
``interface``, ``solver``).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from . import kernels
from .loop import ContactLoop, _largest_eigenvalue


def elastic_dt(matrices) -> float:
    """``2 / omega_max``: the undamped limit of the central-difference scheme.

    Parameters
    ----------
    matrices : skfric.assembly.Matrices

    Returns
    -------
    float
        Time step (time units), from the largest eigenvalue of ``M^-1 K``.
    """
    return 2.0 / np.sqrt(_largest_eigenvalue(matrices.K, matrices.mass))


class _BandedCholesky:
    """``A x = b`` for symmetric positive definite sparse ``A`` by a banded Cholesky factor.

    The unknowns are renumbered by reverse Cuthill-McKee, ``A`` is factorised once by
    LAPACK (``pbtrf``) in banded storage, and each solve is two banded triangular solves.
    """

    def __init__(self, A: sp.spmatrix):
        A = sp.csr_matrix(A)
        self.perm = csgraph.reverse_cuthill_mckee(A, symmetric_mode=True)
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
    compliance ``G = ((M + theta dt C)^-1)_BB`` of the interface (dense, velocity per
    impulse), and ``p`` the impulses (force x dt). Each sweep solves node by node: the rod DOF to its prescribed
    velocity, the normal DOF by the unilateral rule, then the tangential pair through the
    law's slip kernel with the self-compliance ``g_t = (G_xx + G_yy) / 2`` (the fixed point
    satisfies the law exactly with the true velocities; ``g_t`` only sets the convergence).
    The law state is reset to ``state0`` before each kernel call, so the state kept is that
    of the last sweep.

    ``G`` is symmetric, so its rows (contiguous) stand for its columns in the updates.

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
    int
        Number of sweeps done. ``v_out``: interface velocities at the end.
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
            break
    return sweeps


class ImplicitViscosityLoop(ContactLoop):
    """A :class:`skfric.loop.ContactLoop` whose step treats ``C`` implicitly.

    Parameters
    ----------
    matrices, f_ext, bottom_nodes, rod_dofs, law, v_rod
        As for :class:`skfric.loop.ContactLoop` (CSR operator only).
    dt : float
        Time step (time units); may exceed the explicit limit :func:`skfric.loop.stable_dt`.
    theta : float
        Weight of the new velocity in the damping force, in ``[1/2, 1]``.
    interface : {"condensed", "split"}
        How the rod, contact and friction corrections are applied.

        * ``"split"``: :func:`skfric.kernels.constrain_and_update` on the trial velocity,
          each node with its lumped mass (operator split, one solve per step). The
          constraint impulses never reach the neighbours within the step.
        * ``"condensed"``: the corrections are impulses on the interface DOFs (bottom nodes
          and rod) with the exact condensed compliance of ``M + theta dt C``, found by
          :func:`interface_pgs`; the interior then follows from a second solve with the
          interface velocities prescribed (two solves of the interior system per step).
    solver : {"banded", "splu"}
        Factorisation of the (interior) system: banded Cholesky after reverse
        Cuthill-McKee renumbering, or SuperLU (COLAMD ordering). Factorised once.
    max_sweeps : int
        Projected Gauss-Seidel limit of the ``"condensed"`` interface: at most
        ``max_sweeps`` sweeps.
    tol : float
        Projected Gauss-Seidel tolerance: stop when the largest impulse change is below
        ``tol`` times the largest impulse.

    Attributes
    ----------
    sweeps : list of int
        Gauss-Seidel sweeps of each step (``"condensed"`` only).
    """

    def __init__(self, matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod,
                 theta: float = 1.0, interface: str = "condensed", solver: str = "banded",
                 max_sweeps: int = 50, tol: float = 1e-6):
        super().__init__(matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod)
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta = {theta!r} is outside the allowed range [0.5, 1]")
        if interface not in ("split", "condensed"):
            raise ValueError(f"interface = {interface!r} is not one of 'split', 'condensed'")
        self.theta = float(theta)
        self.interface = interface
        self.solver = solver
        self.max_sweeps = int(max_sweeps)
        self.tol = float(tol)
        self.sweeps: list[int] = []
        A = (sp.diags(matrices.mass) + self.theta * self.dt * matrices.C).tocsr()
        ndof = A.shape[0]
        if interface == "split":
            self._solver = _factorise(A, solver)
            return
        bdofs = (3 * self.bottom_nodes[:, None] + np.arange(3)).ravel()
        self.b_dofs = np.concatenate([bdofs, self.rod_dofs]).astype(np.int64)
        if np.unique(self.b_dofs).size != self.b_dofs.size:
            raise ValueError("rod DOFs on bottom nodes are not supported")
        interior = np.ones(ndof, bool)
        interior[self.b_dofs] = False
        self.i_dofs = np.flatnonzero(interior)
        A_II = A[self.i_dofs][:, self.i_dofs]
        self._A_IB = A[self.i_dofs][:, self.b_dofs].tocsr()
        self._A_BI = self._A_IB.T.tocsr()
        A_BB = A[self.b_dofs][:, self.b_dofs].toarray()
        self._solver = _factorise(A_II, solver)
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
        return {} if self.interface == "split" else {"pgs_impulse": self._p}

    def _advance(self, n_steps: int, t0: float, rod_on: bool) -> int:
        if self.interface == "split":
            return self._advance_split(n_steps, t0, rod_on)
        return self._advance_condensed(n_steps, t0, rod_on)

    def _advance_split(self, n_steps, t0, rod_on):
        ku, cv, v_new = self._work
        indptr, indices, kblocks, cblocks = self._operator
        bottom_dofs = self._layout[2]  # node-major: the CSR loop's layout
        mass, minv, dt = self.matrices.mass, self.minv, self.dt
        for step in range(n_steps):
            # ku = K u, cv = C v and the explicit trial v_new = v + dt M^-1 (f - ku - cv)
            kernels.csr_forces(indptr, indices, kblocks, cblocks, minv, self.f_ext, self.u,
                               self.v, dt, ku, cv, v_new)
            rhs = mass * (v_new - self.v)  # = dt (f_ext - K u - C v)
            dv = self._solver.solve(rhs)
            # damping force actually applied, C (v + theta dv): theta dt C dv = rhs - M dv
            cv += (rhs - mass * dv) / dt
            np.add(self.v, dv, out=v_new)
            if not kernels.constrain_and_update(
                    dt, t0 + step * dt, minv, self.f_ext, self.u, self.v, cv, v_new,
                    bottom_dofs, self.law.slip, self.law_params, self.law_state,
                    self.normal, self.traction, self.speed, self.rod_dofs, self.rod_u0,
                    self.v_rod, rod_on, self.rod_force, self.energy):
                return step + 1
        return n_steps

    def _advance_condensed(self, n_steps, t0, rod_on):
        ku, cv, v_new = self._work
        indptr, indices, kblocks, cblocks = self._operator
        mass, minv, dt = self.matrices.mass, self.minv, self.dt
        I, B = self.i_dofs, self.b_dofs
        nb = self.bottom_nodes.size
        bz = 3 * self.bottom_nodes + 2
        en = self.energy
        for step in range(n_steps):
            t = t0 + step * dt
            kernels.csr_forces(indptr, indices, kblocks, cblocks, minv, self.f_ext, self.u,
                               self.v, dt, ku, cv, v_new)
            rhs = mass * (v_new - self.v)  # dt (f_ext - K u - C v)
            r_I, r_B = rhs[I], rhs[B]
            y = self._solver.solve(r_I)
            g = r_B - self._A_BI @ y  # condensed right-hand side on the interface
            v_old_B = self.v[B]
            free_B = v_old_B + self._G @ g  # interface velocities without impulses
            self._state0[:] = self.law_state
            rod_target = (self.rod_u0 + self.v_rod * (t + dt) - self.u[self.rod_dofs]) / dt
            sweeps = interface_pgs(dt, rod_on, nb, self.rod_dofs.size, self.u[bz], free_B,
                                   self._G, self._g_diag, self.law.slip,
                                   self.law_params, self.law_state, self._state0, rod_target,
                                   self._p, self._vB, self.speed, self.max_sweeps, self.tol)
            self.sweeps.append(sweeps)
            vB = self._vB.copy()
            # the exact constraint values (PGS leaves a residual of order tol)
            vz = vB[2:3 * nb:3]
            contact = self._p[2:3 * nb:3] > 0.0
            vz[contact] = -self.u[bz][contact] / dt
            if rod_on:
                vB[3 * nb:] = rod_target
            dv_B = vB - v_old_B
            dv_I = self._solver.solve(r_I - self._A_IB @ dv_B)
            p_true = self._S @ dv_B - g  # impulses that produce these velocities
            v_prev = self.v.copy()
            self.v[I] += dv_I
            self.v[B] = vB
            pb = p_true[:3 * nb].reshape(nb, 3)
            self.normal[:] = pb[:, 2] / dt
            self.traction[:] = pb[:, :2] / dt
            self.rod_force[:] = p_true[3 * nb:] / dt if rod_on else 0.0
            vbar = 0.5 * (self.v + v_prev)
            vbar_B = vbar[B]
            en[kernels.W_ROD] += float(vbar_B[3 * nb:] @ p_true[3 * nb:]) if rod_on else 0.0
            en[kernels.W_CONTACT] += float(vbar_B[2:3 * nb:3] @ pb[:, 2])
            en[kernels.W_FRICTION] += float(vbar_B[0:3 * nb:3] @ pb[:, 0]
                                            + vbar_B[1:3 * nb:3] @ pb[:, 1])
            en[kernels.W_PRESSURE] += dt * float(vbar @ self.f_ext)
            # the damping force applied is C v^{n+1/2} (theta = 1) or C (v + theta dv)
            cv[:] = self.matrices.C @ (v_prev + self.theta * (self.v - v_prev))
            en[kernels.D_VISCOUS] += dt * float(vbar @ cv)
            self.u += dt * self.v
            if not np.isfinite(self.v).all():
                return step + 1
        return n_steps


def _factorise(A, solver):
    A = sp.csc_matrix(A)
    if solver == "banded":
        return _BandedCholesky(A)
    if solver == "splu":
        return spla.splu(A, permc_spec="COLAMD", diag_pivot_thresh=0.0,
                         options=dict(SymmetricMode=True))
    raise ValueError(f"solver = {solver!r} is not one of 'banded', 'splu'")


def implicit_simulation(params, dt: float | None = None, dt_factor: float | None = None,
                        theta: float = 1.0, interface: str = "condensed",
                        solver: str = "banded", **kwargs):
    """A :class:`skfric.Simulation` of ``params`` whose loop is an :class:`ImplicitViscosityLoop`.

    Parameters
    ----------
    params : skfric.SimulationParams
        With the explicit integrator (its loop is replaced); ``params.numerics.dt`` is
        ignored.
    dt : float or None
        Time step (time units).
    dt_factor : float or None
        If ``dt`` is None: the step as a multiple of the explicit stable step
        ``Simulation.dt_stable``.
    theta : float
        See :class:`ImplicitViscosityLoop`.
    interface : {"condensed", "split"}
        See :class:`ImplicitViscosityLoop`.
    solver : {"banded", "splu"}
        See :class:`ImplicitViscosityLoop`.
    **kwargs
        Further arguments of :class:`ImplicitViscosityLoop` (``max_sweeps``, ``tol``).

    Returns
    -------
    skfric.Simulation
        Ready for :meth:`~skfric.Simulation.run`; ``sim.dt`` is the implicit step (records
        every ``record_du`` as usual). The summary's ``dt_stable`` stays the explicit one.
    """
    from .simulation import Simulation

    sim = Simulation(params)
    if dt is None:
        if dt_factor is None:
            raise ValueError("give dt or dt_factor")
        dt = dt_factor * sim.dt_stable
    old = sim.loop
    sim.loop = ImplicitViscosityLoop(sim.matrices, old.f_ext, old.bottom_nodes, old.rod_dofs,
                                     old.law, dt, old.v_rod, theta=theta,
                                     interface=interface, solver=solver, **kwargs)
    sim.dt = float(dt)
    return sim

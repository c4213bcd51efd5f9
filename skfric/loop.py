"""Time stepping of the block: the stable step, relaxation and driven loading.

:class:`ContactLoop` owns the state of a run (``u``, ``v``, ``t``, the law's state variables)
and the arrays the numba step kernels of :mod:`skfric.kernels` work on. It knows nothing of
recording, files or the command line.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from laws import FrictionLaw

from . import kernels
from .assembly import Matrices
from .stencil import Stencil


def _largest_eigenvalue(A: sp.csr_matrix, mass: np.ndarray) -> float:
    """Largest eigenvalue of ``M^-1 A`` (A symmetric positive semi-definite, M diagonal)."""
    s = 1.0 / np.sqrt(mass)
    sym = sp.diags(s) @ A @ sp.diags(s)
    if A.shape[0] < 200:
        return float(np.linalg.eigvalsh(sym.toarray())[-1])
    # a fixed start vector makes the step, and so a whole run, reproducible bit for bit
    start = np.ones(A.shape[0])
    return float(spla.eigsh(sym, k=1, which="LA", tol=1e-6, v0=start,
                            return_eigenvectors=False)[0])


def stable_dt(matrices: Matrices) -> float:
    """Largest stable step of the explicit scheme, from ``M^-1 K`` and ``M^-1 C``.

    A mode ``u'' + c u' + w^2 u = 0`` stepped by the scheme of :mod:`skfric.kernels` (damping
    at the previous half step) is stable for ``dt^2 w^2 + 2 c dt <= 4``. Using the largest
    ``w^2`` and ``c`` of the unconstrained block bounds every mode (contact and rod
    constraints only lower the spectrum), so this is slightly conservative.

    Returns
    -------
    float
        ``(sqrt(c^2 + 4 w^2) - c) / w^2`` (or ``2 / c``, ``2 / w`` in the limits).
    """
    w2 = _largest_eigenvalue(matrices.K, matrices.mass)
    inviscid = matrices.C.nnz == 0 or not np.any(matrices.C.data)
    c = 0.0 if inviscid else _largest_eigenvalue(matrices.C, matrices.mass)
    if w2 <= 0.0:
        return 2.0 / c
    return (np.sqrt(c * c + 4.0 * w2) - c) / w2


def _block_csr(matrices: Matrices) -> tuple:
    """K and C as 3x3-block CSR arrays on their shared pattern (one index per 9 values)."""
    kb = sp.bsr_matrix(matrices.K, blocksize=(3, 3))
    cb = sp.bsr_matrix(matrices.C, blocksize=(3, 3))
    if not (np.array_equal(kb.indptr, cb.indptr) and np.array_equal(kb.indices, cb.indices)):
        raise ValueError("K and C must share one block sparsity pattern")
    return (kb.indptr.astype(np.uint32), kb.indices.astype(np.uint32),
            np.ascontiguousarray(kb.data.reshape(-1, 9), dtype=float),
            np.ascontiguousarray(cb.data.reshape(-1, 9), dtype=float))


class ContactLoop:
    """The evolving state of a block run and the stepping that changes it.

    Parameters
    ----------
    matrices : Matrices
    f_ext : ndarray, shape (ndof,)
        Constant external force (the top pressure).
    bottom_nodes : ndarray, shape (n_bottom,)
        Nodes in unilateral contact with the substrate at z = 0.
    rod_dofs : ndarray, shape (n_rod,)
        DOFs driven by the rod (the y-DOFs of the rod nodes).
    law : laws.FrictionLaw
    dt : float
    v_rod : float
    stencil : Stencil or None
        The structured-grid operator of the box (faster, no stored matrix); None uses the
        3x3-block CSR form of ``matrices``, which works for any mesh.

    Attributes
    ----------
    u, v : ndarray, shape (ndof,)
        Displacement at step n and velocity at step n - 1/2.
    t : float
        Time of the loading stage (0 when the rod starts).
    normal, speed : ndarray, shape (n_bottom,)
        Normal force and slip speed of each bottom node at the last step.
    traction : ndarray, shape (n_bottom, 2)
        Frictional force (x, y) on each bottom node at the last step.
    rod_force : ndarray, shape (n_rod,)
        Reaction of the rod at each rod DOF at the last step (sum = F_T).
    energy : ndarray, shape (kernels.N_ENERGY,)
        Accumulated works (see :mod:`skfric.kernels`).
    steps : int
        Steps taken since the rod started.
    """

    def __init__(self, matrices: Matrices, f_ext: np.ndarray, bottom_nodes: np.ndarray,
                 rod_dofs: np.ndarray, law: FrictionLaw, dt: float, v_rod: float,
                 stencil: Stencil | None = None):
        self.matrices = matrices
        self.stencil = stencil
        ndof = matrices.K.shape[0]
        self.minv = 1.0 / matrices.mass
        self.f_ext = np.ascontiguousarray(f_ext, dtype=float)
        self.bottom_nodes = np.ascontiguousarray(bottom_nodes, dtype=np.int64)
        self.rod_dofs = np.ascontiguousarray(rod_dofs, dtype=np.int64)
        # x, y, z entries of each bottom node and the rod's entries in the kernel's layout
        # of the per-DOF arrays (with them the inverse mass and the load in that layout)
        dof = 3 * self.bottom_nodes[:, None] + np.arange(3)
        if stencil is None:
            self._operator = _block_csr(matrices)
            self._layout = (self.minv, self.f_ext, dof, self.rod_dofs)
        else:
            st = stencil
            n = ndof // 3
            comps = np.zeros((5, 3, n))  # u, v, K u, C v, v_new: see kernels.advance_stencil
            self._operator = (st.k_blocks, st.c_blocks, st.offsets, st.coupled,
                              np.array(st.shape, np.int64), st.order, comps)
            position = np.empty(n, dtype=np.int64)  # kernel-order index of each mesh node
            position[st.order] = np.arange(n)

            def component_major(node_dofs):
                return (node_dofs % 3) * n + position[node_dofs // 3]

            def reorder(values):
                return np.ascontiguousarray(values.reshape(n, 3)[st.order].T).ravel()

            self._layout = (reorder(self.minv), reorder(self.f_ext), component_major(dof),
                            component_major(self.rod_dofs))
        self._layout = tuple(np.ascontiguousarray(a) for a in self._layout)
        self.law = law
        self.dt = float(dt)
        self.v_rod = float(v_rod)
        nb = self.bottom_nodes.size
        self.law_params = law.param_array(nb)
        self.law_state = law.initial_state(nb)
        self.u = np.zeros(ndof)
        self.v = np.zeros(ndof)
        self.t = 0.0
        self.steps = 0
        self.rod_u0 = np.zeros(self.rod_dofs.size)
        self.normal = np.zeros(nb)
        self.traction = np.zeros((nb, 2))
        self.speed = np.zeros(nb)
        self.rod_force = np.zeros(self.rod_dofs.size)
        self.energy = np.zeros(kernels.N_ENERGY)
        self._work = [np.zeros(ndof) for _ in range(3)]  # ku, cv, v_new

    def checkpoint_arrays(self) -> dict:
        """State beyond the attributes above that a checkpoint must keep (name -> array,
        restored in place); none for the explicit loop."""
        return {}

    # ------------------------------------------------------------------ stepping
    def _advance(self, n_steps: int, t0: float, rod_on: bool) -> int:
        ku, cv, v_new = self._work
        minv, f_ext, bottom_dofs, rod_dofs = self._layout
        step = kernels.advance_csr if self.stencil is None else kernels.advance_stencil
        return step(
            n_steps, self.dt, t0, *self._operator, minv, f_ext, self.u, self.v, ku, cv, v_new,
            bottom_dofs, self.law.slip, self.law_params, self.law_state, self.normal,
            self.traction, self.speed, rod_dofs, self.rod_u0, self.v_rod, rod_on,
            self.rod_force, self.energy)

    def advance(self, n_steps: int) -> int:
        """Advance the loading stage by ``n_steps`` steps; return the steps done.

        Fewer steps than asked mean the state became non-finite (a blow-up).
        """
        done = self._advance(n_steps, self.t, True)
        self.steps += done
        self.t += done * self.dt
        return done

    def relax(self, v_tol: float, t_max: float, chunk: int = 200,
              on_chunk=None, on_progress=None) -> float:
        """Apply the load with the rod free and step until the block is at rest.

        Rest means every nodal speed below ``v_tol``. The rod then starts from the relaxed
        positions of its nodes (``U = 0``), and the energy accumulators are reset.
        ``on_chunk(seconds, steps)``, if given, is called after every chunk of steps, and
        ``on_progress(t, max_speed)`` with the relaxation time and the largest nodal speed.

        Returns
        -------
        float
            The relaxation time.

        Raises
        ------
        RuntimeError
            When the state becomes non-finite or rest is not reached within ``t_max``.
        """
        t = 0.0
        while True:
            t0 = time.perf_counter()
            done = self._advance(chunk, t, False)
            if on_chunk is not None:
                on_chunk(time.perf_counter() - t0, done)
            t += done * self.dt
            if done < chunk or not np.all(np.isfinite(self.v)):
                raise RuntimeError(f"relaxation blew up at t = {t:g} (dt = {self.dt:g})")
            max_speed = float(np.max(np.abs(self.v)))
            if on_progress is not None:
                on_progress(t, max_speed)
            if max_speed < v_tol:
                break
            if t >= t_max:
                raise RuntimeError(
                    f"relaxation did not reach rest (max speed {max_speed:.3g} > "
                    f"{v_tol:.3g}) within relax_t_max = {t_max:g}; raise relax_t_max")
        self.rod_u0 = self.u[self.rod_dofs].copy()
        self.energy[:] = 0.0
        self.t = 0.0
        self.steps = 0
        return t

    # ------------------------------------------------------------------ observables
    @property
    def rod_displacement(self) -> float:
        """``U = v_rod t``."""
        return self.v_rod * self.t

    @property
    def friction_force(self) -> float:
        """``F_T``: the rod's reaction along +y."""
        return float(self.rod_force.sum())

    def kinetic_energy(self) -> float:
        return 0.5 * float(np.dot(self.v * self.v, self.matrices.mass))

    def elastic_energy(self) -> float:
        return 0.5 * float(self.u @ (self.matrices.K @ self.u))

    def discrete_energy(self) -> float:
        """``1/2 v M v + 1/2 u^{n+1} K u^n``: the energy the scheme's work budget closes on."""
        ku = self._work[0]
        return self.kinetic_energy() + 0.5 * float(self.u @ ku)

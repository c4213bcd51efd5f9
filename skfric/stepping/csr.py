"""The 3x3-block CSR operator: ``K u`` and ``C v`` from the assembled matrices (any mesh).

K and C share one block sparsity pattern, so one index array serves both and the step reads
it once (the product runs at 82-94 % of the memory-bandwidth bound, ``docs/performance.md``).
The per-DOF arrays stay node-major (scikit-fem's interleaved layout).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp
from numba import types

from ..assembly import Matrices
from .constraints import (STATE_ARGS, STEP_ARGS, _f8_blocks, _u4, constrain_and_update)

#: ``advance_csr``: 3x3-block CSR operator (indptr, indices, K blocks, C blocks).
CSR_SIGNATURE = types.int64(*STEP_ARGS, _u4, _u4, _f8_blocks, _f8_blocks, *STATE_ARGS)


@numba.njit(cache=True, inline="always")
def _accumulate(kb, cb, u, v, j, k0, k1, k2, c0, c1, c2):
    """Add ``kb @ u[j:j+3]`` to ``k*`` and ``cb @ v[j:j+3]`` to ``c*`` (3x3 blocks as 9 values,
    row-major); return the six sums."""
    u0, u1, u2 = u[j], u[j + 1], u[j + 2]
    v0, v1, v2 = v[j], v[j + 1], v[j + 2]
    return (k0 + kb[0] * u0 + kb[1] * u1 + kb[2] * u2,
            k1 + kb[3] * u0 + kb[4] * u1 + kb[5] * u2,
            k2 + kb[6] * u0 + kb[7] * u1 + kb[8] * u2,
            c0 + cb[0] * v0 + cb[1] * v1 + cb[2] * v2,
            c1 + cb[3] * v0 + cb[4] * v1 + cb[5] * v2,
            c2 + cb[6] * v0 + cb[7] * v1 + cb[8] * v2)


@numba.njit(cache=True, inline="always")
def _store(node, k0, k1, k2, c0, c1, c2, minv, f_ext, v, dt, ku, cv, v_new):
    """Store ``K u``, ``C v`` of a node and its trial velocity."""
    i = 3 * node
    ku[i], ku[i + 1], ku[i + 2] = k0, k1, k2
    cv[i], cv[i + 1], cv[i + 2] = c0, c1, c2
    v_new[i] = v[i] + dt * minv[i] * (f_ext[i] - k0 - c0)
    v_new[i + 1] = v[i + 1] + dt * minv[i + 1] * (f_ext[i + 1] - k1 - c1)
    v_new[i + 2] = v[i + 2] + dt * minv[i + 2] * (f_ext[i + 2] - k2 - c2)


@numba.njit(cache=True, parallel=True)
def csr_forces(indptr, indices, kblocks, cblocks, minv, f_ext, u, v, dt, ku, cv, v_new):
    """``ku = K u``, ``cv = C v`` and the trial velocity, one node (3x3 block row) at a time.

    K and C share one block pattern, so the indices are read once for both matrices.
    """
    for node in numba.prange(indptr.size - 1):
        k0 = k1 = k2 = c0 = c1 = c2 = 0.0
        for q in range(indptr[node], indptr[node + 1]):
            k0, k1, k2, c0, c1, c2 = _accumulate(kblocks[q], cblocks[q], u, v, 3 * indices[q],
                                                 k0, k1, k2, c0, c1, c2)
        _store(node, k0, k1, k2, c0, c1, c2, minv, f_ext, v, dt, ku, cv, v_new)


@numba.njit(CSR_SIGNATURE, cache=True)
def advance_csr(n_steps, dt, t0, indptr, indices, kblocks, cblocks, minv, f_ext, u, v, ku, cv,
                v_new, bottom_dofs, slip, law_params, law_state, normal, traction, speed,
                rod_dofs, rod_u0, v_rod, rod_on, rod_force, energy):
    """Advance ``n_steps`` steps in place with the CSR operator; return the steps done.

    Stops early (returning the step count so far) when the state becomes non-finite.
    """
    for step in range(n_steps):
        csr_forces(indptr, indices, kblocks, cblocks, minv, f_ext, u, v, dt, ku, cv, v_new)
        if not constrain_and_update(dt, t0 + step * dt, minv, f_ext, u, v, cv, v_new,
                                    bottom_dofs, slip, law_params, law_state, normal,
                                    traction, speed, rod_dofs, rod_u0, v_rod, rod_on,
                                    rod_force, energy):
            return step + 1
    return n_steps




class CsrOperator:
    """K and C as 3x3-block CSR arrays on their shared pattern (one index per 9 values).

    Parameters
    ----------
    matrices : skfric.assembly.Matrices

    Attributes
    ----------
    indptr, indices : ndarray, uint32
        The block pattern (unsigned: signed indices made numba's loop 2-3x slower).
    k_blocks, c_blocks : ndarray, shape (nnz_blocks, 9)
        The 3x3 blocks of K and C, row-major.
    """

    #: The ``Numerics.operator`` this operator implements.
    name = "csr"

    def __init__(self, matrices: Matrices):
        kb = sp.bsr_matrix(matrices.K, blocksize=(3, 3))
        cb = sp.bsr_matrix(matrices.C, blocksize=(3, 3))
        if not (np.array_equal(kb.indptr, cb.indptr)
                and np.array_equal(kb.indices, cb.indices)):
            raise ValueError("K and C must share one block sparsity pattern")
        self.indptr = kb.indptr.astype(np.uint32)
        self.indices = kb.indices.astype(np.uint32)
        self.k_blocks = np.ascontiguousarray(kb.data.reshape(-1, 9), dtype=float)
        self.c_blocks = np.ascontiguousarray(cb.data.reshape(-1, 9), dtype=float)

    def kernel_values(self, dofval: np.ndarray) -> np.ndarray:
        """``dofval (ndof,)`` in the step kernel's layout: node-major, as given."""
        return np.ascontiguousarray(dofval, dtype=float)

    def kernel_dofs(self, dofs: np.ndarray) -> np.ndarray:
        """The kernel-layout entries of mesh DOFs ``dofs``: the same indices."""
        return np.ascontiguousarray(dofs, dtype=np.int64)

    def forces(self, minv, f_ext, u, v, dt, ku, cv, v_new) -> None:
        """``ku = K u``, ``cv = C v`` and the trial velocity ``v_new``, node-major."""
        csr_forces(self.indptr, self.indices, self.k_blocks, self.c_blocks, minv, f_ext, u, v,
                   dt, ku, cv, v_new)

    def advance(self, loop, n_steps: int, t0: float, rod_on: bool) -> int:
        """``n_steps`` explicit steps of ``loop`` (a :class:`~skfric.stepping.ContactLoop`
        built on this operator); return the steps done."""
        ku, cv, v_new = loop.work
        k = loop.kernel_arrays
        return advance_csr(
            n_steps, loop.dt, t0, self.indptr, self.indices, self.k_blocks, self.c_blocks,
            k.minv, k.f_ext, loop.u, loop.v, ku, cv, v_new, k.bottom_dofs, loop.law.slip,
            loop.law_params, loop.law_state, loop.normal, loop.traction, loop.speed,
            k.rod_dofs, loop.rod_u0, loop.v_rod, rod_on, loop.rod_force, loop.energy)

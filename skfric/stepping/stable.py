"""The stable step of the explicit scheme, and the undamped limit the implicit one reaches."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..assembly import Matrices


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

    A mode ``u'' + c u' + w^2 u = 0`` stepped by the scheme of :mod:`skfric.stepping` (damping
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


def elastic_dt(matrices: Matrices) -> float:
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

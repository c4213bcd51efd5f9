"""Frictionless static equilibrium of the loaded block: the start of ``relax="static"``.

Under the top pressure with the bottom in contact and no tangential force there (frictionless)
and the rod free, the block's rest state solves the linear static problem::

    K u = f_ext + r,    u_z = 0 and r_x = r_y = 0 at the bottom nodes, r = 0 elsewhere

with ``r`` the reactions of the substrate (``r_z >= 0``: compressive). The in-plane rigid
motions (translation in x and y, rotation about z) cost no energy and are left undetermined
by it. They are fixed by three pins that load nothing (a statically determinate set: ``u_x``
and ``u_y`` of one bottom node, ``u_x`` of a bottom node at another ``y``): the load and the
bottom reactions have no in-plane resultant or moment about z, so the pins' reactions vanish
to round-off. A half block (:attr:`skfric.mesh.BlockMesh.half`) holds ``u_x = 0`` on its
symmetry plane ``x = W/2``, which already fixes the translation in x and the rotation about
z: one pin (``u_y`` of a bottom node) is left. The rest of the DOFs are solved once by a
banded Cholesky factorisation (:func:`lattice_order` keeps the band narrow).

The result does not depend on the damping, the time step or the integrator, so every loop
starts its loading from the same state (:meth:`skfric.stepping.ContactLoop.start_from`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..assembly import Matrices
from ..mesh import BlockMesh
from .implicit import _BandedCholesky


class StaticEquilibrium(NamedTuple):
    """The frictionless static state of the loaded block.

    Attributes
    ----------
    u : ndarray, shape (ndof,)
        Displacement (length units), node-major; ``u_z = 0`` at the bottom nodes.
    reactions : ndarray, shape (ndof,)
        ``K u - f_ext`` (force units): the substrate's z-forces at the bottom nodes, the
        pins' forces (round-off), a half block's symmetry-plane x-forces and round-off
        elsewhere.
    pins : ndarray, shape (3,), or (1,) for a half block
        The DOFs that fix the in-plane rigid motions (besides a half block's symmetry
        plane, :attr:`skfric.mesh.BlockMesh.plane_dofs`, held at zero too).
    normal : ndarray, shape (n_bottom,)
        z-reaction of each bottom node (force units, ``>= 0``).
    """

    u: np.ndarray
    reactions: np.ndarray
    pins: np.ndarray
    normal: np.ndarray


def rigid_pins(block: BlockMesh) -> np.ndarray:
    """The DOFs that fix the block's in-plane rigid motions without loading it.

    ``u_x`` and ``u_y`` of the first bottom node (the corner ``x = y = 0``) fix the
    translations; ``u_x`` of the bottom node farthest from it along ``y`` on the same
    ``x`` line fixes the rotation about z (its lever arm is ``L``, the largest there is on
    that line, which keeps the pinned system well conditioned). A half block's symmetry
    plane (``u_x = 0`` on it) fixes the translation in x and the rotation already: its
    pin is ``u_y`` of the first bottom node alone.

    Returns
    -------
    ndarray, shape (3,), or (1,) for a half block
    """
    xy = block.bottom_xy
    first = 0
    if block.half:
        return np.array([3 * block.bottom_nodes[first] + 1], dtype=np.int64)
    same_x = np.flatnonzero(np.abs(xy[:, 0] - xy[first, 0]) < 1e-9 * block.geometry.dx)
    second = same_x[np.argmax(np.abs(xy[same_x, 1] - xy[first, 1]))]
    if second == first:
        raise ValueError("the block's bottom needs two nodes at different y to pin its "
                         "rotation")
    a, b = block.bottom_nodes[first], block.bottom_nodes[second]
    return np.array([3 * a, 3 * a + 1, 3 * b], dtype=np.int64)


def lattice_order(block: BlockMesh, dofs: np.ndarray) -> np.ndarray:
    """An order of ``dofs`` that keeps the stiffness banded: lexicographic on the lattice,
    the longest side of the block slowest and the DOF's component fastest.

    The band is then about ``3 n_a n_b`` for the two shorter sides' node counts ``n_a, n_b``:
    on the 2 x 1 x 1 block at ``H/20`` 1370, against 3742 by reverse Cuthill-McKee, which
    makes the banded Cholesky 5x faster there (3.3 s against 17.5 s; SuperLU's ``spsolve``
    took 20 s with its minimum-degree ordering, 46 s with COLAMD).
    """
    dofs = np.asarray(dofs)
    grid = block.grid[dofs // 3]
    shortest_first = np.argsort(grid.max(axis=0), kind="stable")
    # np.lexsort sorts by its last key first
    return np.lexsort((dofs % 3, *(grid[:, a] for a in shortest_first)))


def static_equilibrium(matrices: Matrices, f_ext: np.ndarray, block: BlockMesh,
                       tol: float = 1e-9) -> StaticEquilibrium:
    """Solve the frictionless static problem of the block under ``f_ext``.

    Parameters
    ----------
    matrices : Matrices
        Only ``K`` is used.
    f_ext : ndarray, shape (ndof,)
        External force (the top pressure), node-major.
    block : BlockMesh
        The bottom nodes (in contact, ``u_z = 0``), the pins (:func:`rigid_pins`) and a
        half block's symmetry plane (``u_x = 0`` on :attr:`~skfric.mesh.BlockMesh.plane_nodes`;
        its reactions are the other half's forces on it).
    tol : float
        A bottom reaction below ``-tol`` times the largest one is tension: an error.

    Returns
    -------
    StaticEquilibrium

    Raises
    ------
    ValueError
        When a bottom node would pull on the substrate (the contact assumed closed
        everywhere is then wrong, and the state is no frictionless equilibrium).
    """
    K = sp.csr_matrix(matrices.K)
    ndof = K.shape[0]
    f_ext = np.asarray(f_ext, dtype=float)
    bottom_z = 3 * np.asarray(block.bottom_nodes, dtype=np.int64) + 2
    pins = rigid_pins(block)
    fixed = np.zeros(ndof, bool)
    fixed[bottom_z] = True
    fixed[pins] = True
    fixed[block.plane_dofs] = True
    free = np.flatnonzero(~fixed)
    u = np.zeros(ndof)
    # the fixed DOFs are all zero, so the right-hand side is the load alone
    factor = _BandedCholesky(K[free][:, free], perm=lattice_order(block, free))
    u[free] = factor.solve(f_ext[free])
    reactions = K @ u - f_ext
    normal = reactions[bottom_z].copy()
    scale = max(float(np.max(np.abs(normal))), 1e-300)
    worst = int(np.argmin(normal))
    if normal[worst] < -tol * scale:
        node = int(block.bottom_nodes[worst])
        raise ValueError(f"the frictionless static state pulls bottom node {node} (at x, y = "
                         f"{block.bottom_xy[worst, 0]:g}, {block.bottom_xy[worst, 1]:g}) "
                         f"onto the substrate: its reaction {normal[worst]:.3g} < 0 "
                         "(a closed contact everywhere needs compressive reactions)")
    return StaticEquilibrium(u=u, reactions=reactions, pins=pins,
                             normal=np.maximum(normal, 0.0))

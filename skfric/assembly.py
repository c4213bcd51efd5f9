"""Stiffness K, damping C and lumped mass M of the block, assembled with scikit-fem.

Every cube of the mesh has the same six tetrahedra, so scikit-fem assembles the 24 x 24
matrices of one cube and :func:`assemble` scatters them onto all cubes (one COO -> CSR
conversion). This is ~20x faster than assembling the whole mesh with scikit-fem's default
quadrature and gives the same matrices (``tests/test_assembly.py`` checks it against
:func:`assemble_direct`). scikit-fem stays the one source of the element physics.

The viscous form ``sigma_V = eta1 epsdot + eta2 tr(epsdot) I`` is linear elasticity with
``2 mu -> eta1`` and ``lambda -> eta2``, so ``C = linear_elasticity(eta2, eta1 / 2)``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
import skfem
from skfem.models.elasticity import linear_elasticity

from .mesh import BlockMesh
from .params import Material


@dataclasses.dataclass(frozen=True, eq=False)
class Matrices:
    """Assembled system matrices.

    Attributes
    ----------
    K, C : scipy.sparse.csr_matrix, shape (ndof, ndof)
        Stiffness and Kelvin-Voigt damping, sharing one sparsity pattern.
    mass : ndarray, shape (ndof,)
        Lumped (diagonal) mass.
    """

    K: sp.csr_matrix
    C: sp.csr_matrix
    mass: np.ndarray


def _vector_basis(mesh: skfem.MeshTet) -> skfem.Basis:
    # P1 gradients are constant: one quadrature point integrates K and C exactly; the mass
    # needs order 2 (it is lumped by row sums, which equal nodal quadrature for P1).
    return skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP1()), intorder=2)


def _forms(material: Material):
    lam, mu = material.lame
    return (linear_elasticity(lam, mu), linear_elasticity(material.eta2, material.eta1 / 2),
            skfem.BilinearForm(lambda u, v, w: material.rho * skfem.helpers.dot(u, v)))


def assemble_direct(block: BlockMesh, material: Material) -> Matrices:
    """Assemble K, C, M on the whole mesh with scikit-fem (reference implementation)."""
    basis = _vector_basis(block.mesh)
    k_form, c_form, m_form = _forms(material)
    mass = np.asarray(m_form.assemble(basis).sum(axis=1)).ravel()
    return Matrices(K=k_form.assemble(basis).tocsr(), C=c_form.assemble(basis).tocsr(),
                    mass=mass)


def cube_matrices(dx: float, material: Material):
    """Element matrices of one cube of six tetrahedra, assembled by scikit-fem.

    Returns
    -------
    corners : ndarray, shape (8, 3), int
        Lattice offsets (0/1) of the cube's nodes, in the order of the matrix rows / 3.
    k_cube, c_cube : ndarray, shape (24, 24)
    m_cube : ndarray, shape (24,)
        Lumped mass of the cube's DOFs.
    """
    edge = np.array([0.0, dx])
    cube = skfem.MeshTet.init_tensor(edge, edge, edge)
    basis = _vector_basis(cube)
    k_form, c_form, m_form = _forms(material)
    corners = np.rint(cube.p / dx).astype(np.int64).T
    mass = np.asarray(m_form.assemble(basis).sum(axis=1)).ravel()
    return (corners, k_form.assemble(basis).toarray(), c_form.assemble(basis).toarray(), mass)


def assemble(block: BlockMesh, material: Material) -> Matrices:
    """Assemble K, C and the lumped mass by replicating one cube's matrices.

    Parameters
    ----------
    block : BlockMesh
    material : Material

    Returns
    -------
    Matrices
    """
    nx, ny, nz = block.geometry.cells
    corners, k_cube, c_cube, m_cube = cube_matrices(block.geometry.dx, material)
    node_at = np.full((nx + 1, ny + 1, nz + 1), -1, dtype=np.int64)
    node_at[tuple(block.grid.T)] = np.arange(block.n_nodes)
    origin = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                  indexing="ij"), axis=-1).reshape(-1, 3)
    cube_nodes = node_at[tuple((origin[:, None, :] + corners[None, :, :]).transpose(2, 0, 1))]
    cube_dofs = (3 * cube_nodes[:, :, None] + np.arange(3)).reshape(len(origin), 24)
    rows = np.repeat(cube_dofs, 24, axis=1).ravel()
    cols = np.tile(cube_dofs, (1, 24)).ravel()
    ndof = block.n_dofs
    n_cubes = len(origin)
    # Build K and C from the same (rows, cols) so that their CSR patterns are identical.
    K = sp.csr_matrix((np.tile(k_cube.ravel(), n_cubes), (rows, cols)), shape=(ndof, ndof))
    C = sp.csr_matrix((np.tile(c_cube.ravel(), n_cubes), (rows, cols)), shape=(ndof, ndof))
    mass = np.bincount(cube_dofs.ravel(), weights=np.tile(m_cube, n_cubes), minlength=ndof)
    for mat in (K, C):
        mat.sum_duplicates()
        mat.sort_indices()
    assert np.array_equal(K.indices, C.indices) and np.array_equal(K.indptr, C.indptr)
    return Matrices(K=K, C=C, mass=mass)

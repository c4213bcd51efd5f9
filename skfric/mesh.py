"""The block mesh: cubes of six tetrahedra, named boundaries, contact and rod nodes.

Built on ``skfem.MeshTet.init_tensor``, which splits every cube into six tetrahedra sharing
one diagonal, as in the paper. Degrees of freedom follow scikit-fem's
``ElementVector(ElementTetP1())`` numbering: node ``i`` owns DOFs ``3i, 3i+1, 3i+2``
(x, y, z).
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np
import skfem
from skfem.helpers import dot

from .params import Geometry, Loading


@dataclasses.dataclass(frozen=True, eq=False)
class BlockMesh:
    """A meshed block with its bottom (contact) and rod nodes.

    Attributes
    ----------
    mesh : skfem.MeshTet
        The mesh, with boundaries ``bottom`` (z = 0), ``top`` (z = H), ``rod`` (facets of
        y = 0 inside the rod square; may be empty when the rod is one cell wide) and ``free``.
    geometry : Geometry
    grid : ndarray, shape (nnode, 3), int
        Integer lattice coordinates ``round(p / dx)`` of every node.
    bottom_nodes : ndarray, shape (n_bottom,)
        Nodes on z = 0, sorted by (x, y).
    bottom_area : ndarray, shape (n_bottom,)
        Tributary area of each bottom node (integral of its P1 basis function over z = 0).
    rod_nodes : ndarray, shape (n_rod,)
        Nodes of y = 0 inside the closed rod square.
    """

    mesh: skfem.MeshTet
    geometry: Geometry
    grid: np.ndarray
    bottom_nodes: np.ndarray
    bottom_area: np.ndarray
    rod_nodes: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.mesh.p.shape[1]

    @property
    def n_dofs(self) -> int:
        return 3 * self.n_nodes

    @cached_property
    def bottom_xy(self) -> np.ndarray:
        """Coordinates ``(n_bottom, 2)`` of the bottom nodes (x, y)."""
        return self.mesh.p[:2, self.bottom_nodes].T.copy()

    def dofs(self, nodes: np.ndarray, component: int) -> np.ndarray:
        """DOF numbers of ``component`` (0 = x, 1 = y, 2 = z) at ``nodes``."""
        return 3 * np.asarray(nodes) + component


def build_mesh(geometry: Geometry, loading: Loading | None = None) -> BlockMesh:
    """Mesh the block ``[0, W] x [0, L] x [0, H]`` with cubes of side ``dx``.

    Parameters
    ----------
    geometry : Geometry
    loading : Loading or None
        Defines the rod square on y = 0; None uses the default rod (side 0.1 H, centred).
    """
    g = geometry
    nx, ny, nz = g.cells
    side, xc, zc = (loading or Loading()).rod(g)
    mesh = skfem.MeshTet.init_tensor(np.linspace(0, g.W, nx + 1), np.linspace(0, g.L, ny + 1),
                                     np.linspace(0, g.H, nz + 1))
    tol = 1e-9 * g.dx
    half = side / 2 + tol

    def on_rod(x):
        return (np.abs(x[1]) < tol) & (np.abs(x[0] - xc) <= half) & (np.abs(x[2] - zc) <= half)

    mesh = mesh.with_boundaries({
        "bottom": lambda x: np.abs(x[2]) < tol,
        "top": lambda x: np.abs(x[2] - g.H) < tol,
        "rod": on_rod,
    })
    named = np.concatenate([mesh.boundaries[k] for k in ("bottom", "top", "rod")])
    mesh = mesh.with_boundaries({"free": np.setdiff1d(mesh.boundary_facets(), named)})

    grid = np.rint(mesh.p / g.dx).astype(np.int64).T
    p = mesh.p
    bottom = np.nonzero(np.abs(p[2]) < tol)[0]
    bottom = bottom[np.lexsort((p[1, bottom], p[0, bottom]))]
    rod = np.nonzero(on_rod(p))[0]
    if rod.size == 0:
        raise ValueError(f"the rod square (side {side:g} at x = {xc:g}, z = {zc:g}) holds no "
                         f"mesh node at dx = {g.dx:g}; move or enlarge it")

    basis = skfem.FacetBasis(mesh, skfem.ElementTetP1(), facets=mesh.boundaries["bottom"])
    area = skfem.LinearForm(lambda v, w: v).assemble(basis)[bottom]
    return BlockMesh(mesh=mesh, geometry=g, grid=grid, bottom_nodes=bottom,
                     bottom_area=area, rod_nodes=rod)


def pressure_load(block: BlockMesh, p_ext: float) -> np.ndarray:
    """Nodal force vector ``(ndof,)`` of a uniform pressure ``p_ext`` on the top face.

    ``sum`` of its z-components is ``-p_ext W L``.
    """
    mesh = block.mesh
    basis = skfem.FacetBasis(mesh, skfem.ElementVector(skfem.ElementTetP1()),
                             facets=mesh.boundaries["top"])
    return skfem.LinearForm(lambda v, w: -p_ext * dot(w.n, v)).assemble(basis)

"""The block mesh: cubes of six tetrahedra, named boundaries, contact and rod nodes.

Built on ``skfem.MeshTet.init_tensor``, which splits every cube into six tetrahedra sharing
one diagonal, as in the paper. Degrees of freedom follow scikit-fem's
``ElementVector(ElementTetP1())`` numbering: node ``i`` owns DOFs ``3i, 3i+1, 3i+2``
(x, y, z).

With ``half=True`` (:class:`skfric.params.Numerics`) only ``x <= W/2`` is meshed: the plane
``x = W/2`` is then the face of the mesh that holds ``u_x = 0`` (its nodes are
:attr:`BlockMesh.plane_nodes`). How the half's results are mirrored to the whole block is
:mod:`skfric.symmetry`'s.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np
import skfem
from skfem.helpers import dot

from .params import Geometry, Loading, check_half


@dataclasses.dataclass(frozen=True, eq=False)
class BlockMesh:
    """A meshed block with its bottom (contact) and rod nodes.

    Attributes
    ----------
    mesh : skfem.MeshTet
        The mesh, with boundaries ``bottom`` (z = 0), ``top`` (z = H), ``rod`` (facets of
        y = 0 inside the rod square; may be empty when the rod is one cell wide) and ``free``.
    geometry : Geometry
        The meshed box: the block's, or for a half block the half ``x <= W/2`` (width
        ``W/2``).
    grid : ndarray, shape (nnode, 3), int
        Integer lattice coordinates ``round(p / dx)`` of every node.
    bottom_nodes : ndarray, shape (n_bottom,)
        Nodes on z = 0, sorted by (x, y).
    bottom_area : ndarray, shape (n_bottom,)
        Tributary area of each bottom node (integral of its P1 basis function over z = 0).
    rod_nodes : ndarray, shape (n_rod,)
        Nodes of y = 0 inside the closed rod square.
    plane_nodes : ndarray, shape (n_plane,)
        Nodes on the symmetry plane ``x = W/2`` of a half block, which hold ``u_x = 0``;
        empty for a whole block.
    """

    mesh: skfem.MeshTet
    geometry: Geometry
    grid: np.ndarray
    bottom_nodes: np.ndarray
    bottom_area: np.ndarray
    rod_nodes: np.ndarray
    plane_nodes: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0, np.int64))

    @property
    def half(self) -> bool:
        """Whether this is the half ``x <= W/2`` of a block symmetric about ``x = W/2``."""
        return self.plane_nodes.size > 0

    @property
    def plane_dofs(self) -> np.ndarray:
        """The DOFs held at zero by the symmetry plane: ``u_x`` of :attr:`plane_nodes`
        (empty for a whole block)."""
        return self.dofs(self.plane_nodes, 0).astype(np.int64)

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


def build_mesh(geometry: Geometry, loading: Loading | None = None,
               half: bool = False) -> BlockMesh:
    """Mesh the block ``[0, W] x [0, L] x [0, H]`` with cubes of side ``dx``.

    Parameters
    ----------
    geometry : Geometry
        The whole block.
    loading : Loading or None
        Defines the rod square on y = 0; None uses the default rod (side 0.1 H, centred).
    half : bool
        Mesh only ``[0, W/2] x [0, L] x [0, H]``, the half of a block symmetric about
        ``x = W/2`` (the rod's nodes with ``x <= W/2``).

    Raises
    ------
    ValueError
        For a rod that holds no node, or with ``half`` for ``W / (2 dx)`` not whole or a
        rod off the centre (:func:`skfric.params.check_half`).
    """
    g = geometry
    loading = loading or Loading()
    rod = loading.rod(g)
    if half:
        check_half(g, loading)
        g = dataclasses.replace(g, W=0.5 * g.W)
    nx, ny, nz = g.cells
    mesh = skfem.MeshTet.init_tensor(np.linspace(0, g.W, nx + 1), np.linspace(0, g.L, ny + 1),
                                     np.linspace(0, g.H, nz + 1))
    return block_of(mesh, g, rod, plane_x=g.W if half else None)


def block_of(mesh: skfem.MeshTet, box: Geometry, rod: tuple[float, float, float],
             plane_x: float | None = None) -> BlockMesh:
    """The :class:`BlockMesh` of a tetrahedral mesh of a lattice box: its named boundaries,
    bottom, rod and symmetry-plane nodes.

    Parameters
    ----------
    mesh : skfem.MeshTet
        Nodes on the lattice of spacing ``box.dx``, filling ``box``.
    box : Geometry
        The meshed box.
    rod : (float, float, float)
        Side and centre (x, z) of the rod square on ``y = 0`` (length units), as
        :meth:`skfric.params.Loading.rod` gives them.
    plane_x : float or None
        The symmetry plane ``x = plane_x`` of a half block (a face of ``box``), or None.

    Raises
    ------
    ValueError
        For a rod that holds no node.
    """
    g = box
    side, xc, zc = rod
    tol = 1e-9 * g.dx
    reach = side / 2 + tol

    def on_rod(x):
        return (np.abs(x[1]) < tol) & (np.abs(x[0] - xc) <= reach) & (np.abs(x[2] - zc) <= reach)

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
    rod_nodes = np.nonzero(on_rod(p))[0]
    if rod_nodes.size == 0:
        raise ValueError(f"the rod square (side {side:g} at x = {xc:g}, z = {zc:g}) holds no "
                         f"mesh node at dx = {g.dx:g}; move or enlarge it")
    plane = (np.zeros(0, np.int64) if plane_x is None
             else np.nonzero(np.abs(p[0] - plane_x) < tol)[0].astype(np.int64))

    basis = skfem.FacetBasis(mesh, skfem.ElementTetP1(), facets=mesh.boundaries["bottom"])
    area = skfem.LinearForm(lambda v, w: v).assemble(basis)[bottom]
    return BlockMesh(mesh=mesh, geometry=g, grid=grid, bottom_nodes=bottom,
                     bottom_area=area, rod_nodes=rod_nodes, plane_nodes=plane)


def pressure_load(block: BlockMesh, p_ext: float) -> np.ndarray:
    """Nodal force vector ``(ndof,)`` of a uniform pressure ``p_ext`` on the top face.

    ``sum`` of its z-components is ``-p_ext W L`` (of the meshed box: half of it for a half
    block).
    """
    mesh = block.mesh
    basis = skfem.FacetBasis(mesh, skfem.ElementVector(skfem.ElementTetP1()),
                             facets=mesh.boundaries["top"])
    return skfem.LinearForm(lambda v, w: -p_ext * dot(w.n, v)).assemble(basis)

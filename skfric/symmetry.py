"""The whole block's results from a model of its half: the one place that mirrors.

A half block (``Numerics(half=True)``, :func:`skfric.mesh.build_mesh` with ``half=True``)
meshes ``x <= W/2`` of a block whose geometry, top load and rod are symmetric about the
plane ``x = W/2``, and holds ``u_x = 0`` on that plane. Its solution, mirrored by
``x -> W - x`` (the x-components of vectors change sign), is the solution of the whole block
meshed as the half and its mirror image. A node on the plane belongs to both halves: the half
mesh gives it half its whole-block mass, stiffness, load, tributary area and forces, so that

* extensive totals of the whole block (``F_T``, the bottom reaction, slip and contact areas,
  energies, works and dissipations) are twice the half's, exactly;
* intensive nodal fields (pressure, frictional stress, slip speed, velocity, displacement)
  are the half's at the mirrored node.

:class:`WholeBlock` maps the model's bottom nodes onto the whole block's; for a whole block
it is the identity, so that the recorder has one code path. :func:`mirrored_mesh` builds
the whole block's symmetric mesh itself, the reference a half block is checked against.

Units: those of the inputs (length, area, force); nothing here is dimensional by itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
import skfem

from .assembly import Matrices
from .mesh import BlockMesh, block_of, build_mesh
from .params import Geometry, Loading
from .stepping.stable import elastic_dt, stable_dt


@dataclasses.dataclass(frozen=True, eq=False)
class WholeBlock:
    """The whole block's bottom nodes in terms of the model's.

    Attributes
    ----------
    factor : float
        Whole-block total per model total: 2 for a half block, 1 for a whole one.
    source : ndarray, shape (n_whole,), int
        For each bottom node of the whole block, the position of its model node in
        ``BlockMesh.bottom_nodes``.
    mirrored : ndarray, shape (n_whole,), bool
        The whole block's nodes that are mirror images (``x' = W - x > W/2``): their vectors'
        x-components change sign.
    xy : ndarray, shape (n_whole, 2)
        Coordinates (x, y) of the whole block's bottom nodes (length units), sorted by (x, y)
        as :attr:`skfric.mesh.BlockMesh.bottom_nodes` are.
    area : ndarray, shape (n_whole,)
        Their tributary areas (area units): a plane node's is twice its half-block area;
        they sum to ``W L``.
    """

    factor: float
    source: np.ndarray
    mirrored: np.ndarray
    xy: np.ndarray
    area: np.ndarray

    @classmethod
    def of(cls, block: BlockMesh) -> "WholeBlock":
        """The whole block of ``block``: its mirror for a half block, itself otherwise."""
        xy, area = block.bottom_xy, np.asarray(block.bottom_area, dtype=float)
        n = xy.shape[0]
        if not block.half:
            return cls(1.0, np.arange(n), np.zeros(n, bool), xy.copy(), area.copy())
        x_plane = block.geometry.W  # the half mesh's face x = W/2
        tol = 1e-9 * block.geometry.dx
        on_plane = np.abs(xy[:, 0] - x_plane) < tol
        copies = np.flatnonzero(~on_plane)
        source = np.concatenate([np.arange(n), copies])
        mirrored = np.concatenate([np.zeros(n, bool), np.ones(copies.size, bool)])
        whole_xy = np.concatenate([xy, np.column_stack([2 * x_plane - xy[copies, 0],
                                                        xy[copies, 1]])])
        whole_area = np.concatenate([np.where(on_plane, 2.0 * area, area), area[copies]])
        order = np.lexsort((whole_xy[:, 1], whole_xy[:, 0]))
        return cls(2.0, source[order], mirrored[order], whole_xy[order], whole_area[order])

    @property
    def half(self) -> bool:
        """Whether the model is a half block."""
        return self.factor != 1.0

    @property
    def n_bottom(self) -> int:
        """Bottom nodes of the whole block."""
        return int(self.source.size)

    def total(self, value: float) -> float:
        """The whole block's value of an extensive total of the model (force, area,
        energy)."""
        return self.factor * value

    def field(self, values: np.ndarray) -> np.ndarray:
        """A nodal field of the model's bottom nodes on the whole block's.

        Parameters
        ----------
        values : ndarray, shape (n_bottom,) or (n_bottom, k)
            A scalar per node, or a vector per node whose column 0 is its x-component
            (which changes sign on the mirrored nodes).

        Returns
        -------
        ndarray, shape (n_whole,) or (n_whole, k)
            A new array.
        """
        values = np.asarray(values)
        out = values[self.source].copy()
        if out.ndim == 2 and self.half:
            out[self.mirrored, 0] *= -1
        return out

    def fields(self, fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Every field of :func:`skfric.interface.interface_fields` on the whole block (the
        x-components of ``traction``, ``velocity`` and ``displacement`` mirrored)."""
        return {k: self.field(v) for k, v in fields.items()}


def whole_stable_dt(matrices: Matrices, block: BlockMesh) -> float:
    """The explicit stable step of the whole block (time units), from a half block's
    matrices (:func:`skfric.stepping.stable_dt` of the whole block's own matrices for a
    whole block).

    Every mode of the whole block is symmetric or antisymmetric about the plane; on the
    half these are the modes with ``u_x = 0`` on the plane and those with ``u_y = u_z = 0``
    there (the plane nodes' half masses and stiffnesses give the whole block's Rayleigh
    quotients). So the whole block's largest eigenvalues of ``M^-1 K`` and ``M^-1 C`` are
    the larger of the two restrictions', and the step (and the adaptive loop's ladder, which
    starts from it) is the whole block's, not that of the half with a free face.
    """
    if not block.half:
        return stable_dt(matrices)
    plane = block.plane_dofs // 3
    w2 = c = 0.0
    for held in (block.dofs(plane, 0), np.concatenate([block.dofs(plane, 1),
                                                       block.dofs(plane, 2)])):
        keep = np.setdiff1d(np.arange(block.n_dofs), held)
        K, C = (sp.csr_matrix(a)[keep][:, keep] for a in (matrices.K, matrices.C))
        mass = matrices.mass[keep]
        w2 = max(w2, _largest_eigenvalue(K, mass))
        if C.nnz and np.any(C.data):
            c = max(c, _largest_eigenvalue(C, mass))
    # stable_dt bounds every mode by one with the largest w^2 and c: that one mode's step
    one = sp.csr_matrix(np.ones((1, 1)))
    return stable_dt(Matrices(K=w2 * one, C=c * one, mass=np.ones(1)))


def _largest_eigenvalue(A: sp.csr_matrix, mass: np.ndarray) -> float:
    """Largest eigenvalue of ``M^-1 A``, by :func:`skfric.stepping.elastic_dt`'s
    ``2 / sqrt(lambda_max)`` with ``A`` as the stiffness."""
    return (2.0 / elastic_dt(Matrices(K=A, C=A, mass=mass))) ** 2


def mirrored_mesh(geometry: Geometry, loading: Loading | None = None) -> BlockMesh:
    """The whole block meshed symmetrically about ``x = W/2``: the half mesh of
    :func:`skfric.mesh.build_mesh` and its mirror image, glued at the plane.

    The six-tetrahedra split of :func:`~skfric.mesh.build_mesh`'s whole mesh is not
    symmetric about the plane; this mesh is, and a half block's mirrored results are this
    mesh's results (to round-off). Its nodes are numbered as a lattice (``grid``), its
    bottom nodes sorted by (x, y), its ``plane_nodes`` empty (nothing is held).

    Parameters
    ----------
    geometry : Geometry
        The whole block; ``W / (2 dx)`` whole.
    loading : Loading or None
        The rod (centred); None: the default rod.

    Returns
    -------
    BlockMesh
    """
    loading = loading or Loading()
    half = build_mesh(geometry, loading, half=True)
    p, t = half.mesh.p, half.mesh.t
    tol = 1e-9 * geometry.dx
    copies = np.flatnonzero(np.abs(p[0] - half.geometry.W) >= tol)
    image = np.arange(p.shape[1])  # node of the mirror image of each half node
    image[copies] = p.shape[1] + np.arange(copies.size)
    q = p[:, copies].copy()
    q[0] = geometry.W - q[0]
    points = np.concatenate([p, q], axis=1)
    t_image = image[t][[1, 0, 2, 3]]  # a mirror turns the tetrahedra: two vertices swapped
    mesh = skfem.MeshTet(points, np.concatenate([t, t_image], axis=1))
    return block_of(mesh, geometry, loading.rod(geometry))


__all__ = ["WholeBlock", "mirrored_mesh"]

"""The structured-grid operator: K and C as per-node 3x3-block stencils, no global matrix.

On a uniform box of identical cubes, the row of K (or C) at a node couples it to its 27
lattice neighbours, and the 3x3 blocks depend only on which of the node's 8 adjacent cubes
exist, i.e. on whether the node sits at the low end, inside or at the high end of each axis:
27 node types. skfric reads the blocks off the scikit-fem-assembled matrices of a block of
2 x 2 x 2 cubes, whose 27 nodes are one of each type, so scikit-fem stays the one source of
the element physics. ``tests/test_stencil.py`` checks the forces against the CSR product.

Node numbering is scikit-fem's for ``MeshTet.init_tensor``: node ``(ix, iy, iz)`` is
``(iz * Nx + ix) * Ny + iy`` with ``N* = n* + 1`` nodes per axis.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from .assembly import assemble
from .mesh import BlockMesh, build_mesh
from .params import Geometry, Loading, Material

#: The node type of an interior node (inside along every axis).
INTERIOR = 13


@dataclasses.dataclass(frozen=True, eq=False)
class Stencil:
    """Per-type stencils of K and C on a box of ``Nx x Ny x Nz`` nodes.

    Attributes
    ----------
    k_blocks, c_blocks : ndarray, shape (27, 27, 9)
        ``[node type, neighbour offset]`` 3x3 blocks (row-major); zero where the neighbour
        does not exist.
    offsets : ndarray, shape (27,), int64
        Node-number offset of each neighbour, ``oz * Nx * Ny + ox * Ny + oy`` with
        ``o* in (-1, 0, 1)``; index ``(oz + 1) * 9 + (ox + 1) * 3 + (oy + 1)``.
    neighbours : ndarray, shape (27, 27), bool
        Which neighbours a node type has.
    node_type : ndarray, shape (nnode,), int64
        ``tz * 9 + tx * 3 + ty`` with ``t* = 0`` (low end), 1 (inside), 2 (high end).
    boundary_nodes : ndarray, shape (n_boundary,), int64
        Nodes whose type is not :data:`INTERIOR`.
    shape : tuple of int
        ``(Nx, Ny, Nz)``.
    """

    k_blocks: np.ndarray
    c_blocks: np.ndarray
    offsets: np.ndarray
    neighbours: np.ndarray
    node_type: np.ndarray
    boundary_nodes: np.ndarray
    shape: tuple[int, int, int]


def _axis_type(index: np.ndarray, n_nodes: int) -> np.ndarray:
    return np.where(index == 0, 0, np.where(index == n_nodes - 1, 2, 1))


def build_stencil(block: BlockMesh, material: Material) -> Stencil:
    """Read the per-type stencils of K and C off a scikit-fem-assembled 2 x 2 x 2 block.

    Parameters
    ----------
    block : BlockMesh
        The mesh the stencil will act on (its lattice shape and node numbering).
    material : Material
    """
    dx = block.geometry.dx
    nx, ny, nz = block.geometry.cells
    shape = (nx + 1, ny + 1, nz + 1)
    Nx, Ny, Nz = shape
    expected = (block.grid[:, 2] * Nx + block.grid[:, 0]) * Ny + block.grid[:, 1]
    if not np.array_equal(expected, np.arange(block.n_nodes)):
        raise ValueError("the mesh's node numbering is not the lattice order of init_tensor")

    small = build_mesh(Geometry(L=2 * dx, W=2 * dx, H=2 * dx, dx=dx), Loading(rod_side=dx))
    mats = assemble(small, material)
    k_small, c_small = mats.K.toarray(), mats.C.toarray()
    k_blocks = np.zeros((27, 27, 3, 3))
    c_blocks = np.zeros((27, 27, 3, 3))
    neighbours = np.zeros((27, 27), dtype=bool)
    lattice3 = range(3)
    for tz, tx, ty in itertools.product(lattice3, lattice3, lattice3):
        node_t = tz * 9 + tx * 3 + ty
        row = 3 * ((tz * 3 + tx) * 3 + ty)  # the small block's lattice is 3 x 3 x 3
        for oz, ox, oy in itertools.product((-1, 0, 1), repeat=3):
            jz, jx, jy = tz + oz, tx + ox, ty + oy
            if not (0 <= jz < 3 and 0 <= jx < 3 and 0 <= jy < 3):
                continue
            col = 3 * ((jz * 3 + jx) * 3 + jy)
            o = (oz + 1) * 9 + (ox + 1) * 3 + (oy + 1)
            k_blocks[node_t, o] = k_small[row:row + 3, col:col + 3]
            c_blocks[node_t, o] = c_small[row:row + 3, col:col + 3]
            neighbours[node_t, o] = True
    offsets = np.array([oz * Nx * Ny + ox * Ny + oy
                        for oz, ox, oy in itertools.product((-1, 0, 1), repeat=3)],
                       dtype=np.int64)
    g = block.grid
    node_type = (_axis_type(g[:, 2], Nz) * 9 + _axis_type(g[:, 0], Nx) * 3
                 + _axis_type(g[:, 1], Ny)).astype(np.int64)
    return Stencil(k_blocks=k_blocks.reshape(27, 27, 9), c_blocks=c_blocks.reshape(27, 27, 9), offsets=offsets,
                   neighbours=neighbours, node_type=node_type,
                   boundary_nodes=np.nonzero(node_type != INTERIOR)[0].astype(np.int64),
                   shape=shape)

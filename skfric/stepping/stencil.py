"""The structured-grid operator: K and C as per-node 3x3-block stencils, no global matrix.

On a uniform box of identical cubes, the row of K (or C) at a node couples it to its 27
lattice neighbours, and the 3x3 blocks depend only on which of the node's 8 adjacent cubes
exist, i.e. on whether the node sits at the low end, inside or at the high end of each axis:
27 node types. skfric reads the blocks off the scikit-fem-assembled matrices of a block of
2 x 2 x 2 cubes, whose 27 nodes are one of each type, so scikit-fem stays the one source of
the element physics. ``tests/test_stencil.py`` checks the forces against the CSR product.

Node numbering is scikit-fem's for ``MeshTet.init_tensor``: node ``(ix, iy, iz)`` is
``(iz * Nx + ix) * Ny + iy`` with ``N* = n* + 1`` nodes per axis. The kernel works in its own
order, z slowest and the longer of x and y fastest, so that its SIMD runs of consecutive
nodes are as long as they can be: node ``(iz * N_mid + i_mid) * N_fast + i_fast``.
:class:`StencilOperator` steps with it (kernels in :mod:`skfric.stepping.stencil_kernels`).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from ..assembly import assemble
from ..mesh import BlockMesh, build_mesh
from ..params import Geometry, Loading, Material
from . import stencil_kernels


@dataclasses.dataclass(frozen=True, eq=False)
class Stencil:
    """Per-type stencils of K and C on a box, in the kernel's axis order (z, mid, fast).

    Attributes
    ----------
    k_blocks, c_blocks : ndarray, shape (27, 27, 9)
        ``[node type, neighbour offset]`` 3x3 blocks (row-major, components x, y, z); zero
        where the neighbour does not exist or shares no tetrahedron with the node. The type
        is ``tz * 9 + t_mid * 3 + t_fast`` with ``t* = 0`` (low end), 1 (inside), 2 (high
        end).
    offsets : ndarray, shape (27,), int64
        Kernel-order offset of each neighbour, ``oz * N_mid * N_fast + o_mid * N_fast +
        o_fast`` with ``o* in (-1, 0, 1)``; index ``(oz + 1) * 9 + (o_mid + 1) * 3 +
        (o_fast + 1)``.
    coupled : ndarray, shape (27, 27), bool
        Which neighbours a node type is coupled to: those that exist and share a
        tetrahedron with it (a nonzero block; 15 of 27 inside the box).
    shape : tuple of int
        ``(N_mid, N_fast, Nz)``: nodes per axis in the kernel's order.
    order : ndarray, shape (nnode,), int64
        The mesh node of each kernel-order node.
    fast_axis : str
        ``"x"`` or ``"y"``: the lattice axis that runs fastest in the kernel's order.
    """

    k_blocks: np.ndarray
    c_blocks: np.ndarray
    offsets: np.ndarray
    coupled: np.ndarray
    shape: tuple[int, int, int]
    order: np.ndarray
    fast_axis: str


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
    k_blocks = np.zeros((27, 27, 9))
    c_blocks = np.zeros((27, 27, 9))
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
            k_blocks[node_t, o] = k_small[row:row + 3, col:col + 3].ravel()
            c_blocks[node_t, o] = c_small[row:row + 3, col:col + 3].ravel()
    fast_axis = "x" if Nx > Ny else "y"
    n_mid, n_fast = (Ny, Nx) if fast_axis == "x" else (Nx, Ny)
    iz, i_mid, i_fast = np.meshgrid(np.arange(Nz), np.arange(n_mid), np.arange(n_fast),
                                    indexing="ij")
    ix, iy = (i_fast, i_mid) if fast_axis == "x" else (i_mid, i_fast)
    order = ((iz * Nx + ix) * Ny + iy).ravel().astype(np.int64)
    blocks = [b.reshape(3, 3, 3, 3, 3, 3, 9) for b in (k_blocks, c_blocks)]  # tz tx ty oz ox oy
    # nodes that share no tetrahedron have exact zero blocks: skipping them saves 12 of 27
    mask = (np.any(k_blocks != 0.0, axis=2) | np.any(c_blocks != 0.0, axis=2)).reshape(
        3, 3, 3, 3, 3, 3)
    if fast_axis == "x":  # swap the x and y roles of the type and offset indices
        blocks = [b.transpose(0, 2, 1, 3, 5, 4, 6) for b in blocks]
        mask = mask.transpose(0, 2, 1, 3, 5, 4)
    offsets = np.array([oz * n_mid * n_fast + om * n_fast + of
                        for oz, om, of in itertools.product((-1, 0, 1), repeat=3)],
                       dtype=np.int64)
    return Stencil(k_blocks=np.ascontiguousarray(blocks[0].reshape(27, 27, 9)),
                   c_blocks=np.ascontiguousarray(blocks[1].reshape(27, 27, 9)),
                   offsets=offsets, coupled=np.ascontiguousarray(mask.reshape(27, 27)),
                   shape=(n_mid, n_fast, Nz), order=order, fast_axis=fast_axis)


class StencilOperator:
    """The stencil's ``K u`` and ``C v``, stepped in its component-major node order.

    Parameters
    ----------
    stencil : Stencil

    Attributes
    ----------
    stencil : Stencil
    comps : ndarray, shape (5, 3, n_nodes)
        Scratch of the step kernel: u, v, K u, C v and the trial velocity, component-major
        in the stencil's node order (see :mod:`skfric.stepping.stencil_kernels`).
    """

    #: The ``Numerics.operator`` this operator implements.
    name = "stencil"

    def __init__(self, stencil: Stencil):
        self.stencil = stencil
        n = stencil.order.size
        self.comps = np.zeros((5, 3, n))
        self._shape = np.array(stencil.shape, np.int64)
        self._position = np.empty(n, dtype=np.int64)  # kernel-order index of each mesh node
        self._position[stencil.order] = np.arange(n)

    def kernel_values(self, dofval: np.ndarray) -> np.ndarray:
        """``dofval (ndof,)`` in the step kernel's layout: component-major, stencil order."""
        n = self.stencil.order.size
        return np.ascontiguousarray(dofval.reshape(n, 3)[self.stencil.order].T).ravel()

    def kernel_dofs(self, dofs: np.ndarray) -> np.ndarray:
        """The kernel-layout entries ``a * n_nodes + k`` of mesh DOFs ``dofs``."""
        n = self.stencil.order.size
        return np.ascontiguousarray((dofs % 3) * n + self._position[dofs // 3])

    def forces(self, minv, f_ext, u, v, dt, ku, cv, v_new) -> None:
        """``ku = K u``, ``cv = C v`` and the trial velocity ``v_new``, node-major in and out
        (``minv``, ``f_ext`` node-major too)."""
        st = self.stencil
        stencil_kernels.stencil_forces(st.k_blocks, st.c_blocks, st.offsets, st.coupled,
                                       self._shape, st.order, self.comps, minv, f_ext, u, v,
                                       dt, ku, cv, v_new)

    def step_forces(self, minv_c, f_ext_c, dt) -> None:
        """The step kernel's forces on the state in :attr:`comps` as it stands
        (``minv_c``, ``f_ext_c``: ``(3, n_nodes)`` in the kernel's layout)."""
        st = self.stencil
        stencil_kernels.stencil_step_forces(st.k_blocks, st.c_blocks, st.offsets, st.coupled,
                                            self._shape, self.comps, minv_c, f_ext_c, dt)

    def advance(self, loop, n_steps: int, t0: float, rod_on: bool) -> int:
        """``n_steps`` explicit steps of ``loop`` (a :class:`~skfric.stepping.ContactLoop`
        built on this operator); return the steps done."""
        st = self.stencil
        ku, cv, v_new = loop.work
        k = loop.kernel_arrays
        return stencil_kernels.advance_stencil(
            n_steps, loop.dt, t0, st.k_blocks, st.c_blocks, st.offsets, st.coupled,
            self._shape, st.order, self.comps, k.minv, k.f_ext, loop.u, loop.v, ku, cv, v_new,
            k.bottom_dofs, loop.law.slip, loop.law_params, loop.law_state, loop.normal,
            loop.traction, loop.speed, k.rod_dofs, loop.rod_u0, loop.v_rod, rod_on,
            loop.rod_force, loop.energy)

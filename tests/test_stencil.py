"""The structured-grid stencil gives the CSR forces to round-off, and the same run."""

import numpy as np
import pytest

import skfric
from skfric import Geometry, Loading, Material
from skfric.assembly import assemble
from skfric.mesh import build_mesh
from skfric.stepping import CsrOperator, StencilOperator, build_stencil

from conftest import small_params


@pytest.mark.parametrize("cells", [(4, 3, 5), (1, 1, 2), (2, 6, 2)])
def test_stencil_forces_equal_csr_forces(cells, rng):
    dx = 0.25
    nx, ny, nz = cells
    block = build_mesh(Geometry(W=nx * dx, L=ny * dx, H=nz * dx, dx=dx),
                       Loading(rod_side=dx, rod_z=dx))
    mat = Material(nu=0.3, eta1=1.3, eta2=0.4)
    mats = assemble(block, mat)
    st = build_stencil(block, mat)
    n = block.n_dofs
    u, v, f_ext = rng.standard_normal((3, n))
    minv = 1.0 / mats.mass
    dt = 1e-3
    out_csr = [np.zeros(n) for _ in range(3)]
    out_st = [np.zeros(n) for _ in range(3)]
    CsrOperator(mats).forces(minv, f_ext, u, v, dt, *out_csr)
    StencilOperator(st).forces(minv, f_ext, u, v, dt, *out_st)
    np.testing.assert_allclose(out_csr[0], mats.K @ u, rtol=0, atol=1e-12 * abs(mats.K).max())
    for a, b in zip(out_csr, out_st):
        scale = np.abs(a).max()
        assert np.abs(a - b).max() <= 1e-12 * scale


@pytest.mark.parametrize("W, fast", [(1.0, "x"), (0.5, "y")])
def test_kernel_order_runs_the_longer_axis_fastest(W, fast):
    block = build_mesh(Geometry(W=W, L=0.75, H=0.5, dx=0.25), Loading(rod_side=0.25))
    st = build_stencil(block, Material())
    assert st.fast_axis == fast
    n_mid, n_fast, nz = st.shape
    assert n_fast == max(n_mid, n_fast) and n_mid * n_fast * nz == block.n_nodes
    np.testing.assert_array_equal(np.sort(st.order), np.arange(block.n_nodes))
    along = {"x": 0, "y": 1}[fast]
    # consecutive kernel-order nodes on a line are neighbours along the fast axis
    steps = np.diff(block.grid[st.order].reshape(nz, n_mid, n_fast, 3), axis=2)
    assert (steps[..., along] == 1).all() and (np.delete(steps, along, axis=-1) == 0).all()
    # inside, a node shares a tetrahedron with 14 of its 26 lattice neighbours (the six
    # cubes' tetrahedra all contain one body diagonal); at a face or edge with fewer
    exists = np.array([[2 if t in (0, 2) else 3 for t in (tz, tm, tf)]
                       for tz in range(3) for tm in range(3) for tf in range(3)]).prod(axis=1)
    assert st.coupled[13].sum() == 15
    assert (st.coupled.sum(axis=1) <= exists).all() and st.coupled[:, 13].all()


def test_stencil_and_csr_runs_agree():
    """Same run through a slip event with both operators: mu_M within 1e-4."""
    results = [skfric.run(small_params(u_end=0.009, operator=op)) for op in ("stencil", "csr")]
    a, b = (r.mu_m for r in results)
    assert len(a) == len(b) >= 1
    np.testing.assert_allclose(a, b, atol=1e-4)
    np.testing.assert_allclose(results[0].series["ratio"], results[1].series["ratio"],
                               atol=1e-6)

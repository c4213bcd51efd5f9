"""Uniform compression on a frictionless bottom: exact for P1, by a static solve and by the
dynamic loop relaxed to rest."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import laws
from skfric import Geometry, Loading, Material
from skfric.assembly import assemble
from skfric.stepping import ContactLoop, stable_dt
from skfric.mesh import build_mesh, pressure_load

P, E, NU = 0.01, 1.0, 0.34


def exact_displacement(p, centre):
    """u = (nu P / E (x - xc), nu P / E (y - yc), -P z / E): sigma_zz = -P, others zero."""
    x, y, z = p
    return np.stack([NU * P / E * (x - centre[0]), NU * P / E * (y - centre[1]),
                     -P / E * z], axis=1).ravel()


@pytest.fixture(scope="module")
def setup():
    block = build_mesh(Geometry(L=1.0, W=0.5, H=0.5, dx=0.125), Loading(rod_side=0.125))
    return block, assemble(block, Material(E=E, nu=NU)), pressure_load(block, P)


def strains(block, u):
    """Element strains from the nodal displacement (P1: one value per tetrahedron)."""
    import skfem
    basis = skfem.Basis(block.mesh, skfem.ElementVector(skfem.ElementTetP1()), intorder=1)
    grad = basis.interpolate(u).grad  # (3, 3, nelem, nqp)
    return 0.5 * (grad + np.swapaxes(grad, 0, 1))[..., 0]


def test_static_solve_is_exact(setup):
    block, mats, f = setup
    g = block.geometry
    centre = np.array([g.W / 2, g.L / 2])
    # bottom u_z = 0 (frictionless); fix the in-plane rigid motion at the bottom-centre node
    # (u_x = u_y = 0) and one more node (u_x = 0 on the line x = W/2).
    p = block.mesh.p
    bottom = block.bottom_nodes
    mid = bottom[np.argmin(np.hypot(p[0, bottom] - centre[0], p[1, bottom] - centre[1]))]
    other = bottom[np.argmin(np.hypot(p[0, bottom] - centre[0], p[1, bottom]))]
    fixed = np.concatenate([3 * bottom + 2, [3 * mid, 3 * mid + 1, 3 * other]])
    free = np.setdiff1d(np.arange(block.n_dofs), fixed)
    u = np.zeros(block.n_dofs)
    K = mats.K.tocsc()
    u[free] = spla.spsolve(K[free][:, free], f[free])
    np.testing.assert_allclose(u, exact_displacement(p, centre), atol=1e-13)
    eps = strains(block, u)
    np.testing.assert_allclose(eps[2, 2], -P / E, rtol=1e-10)
    np.testing.assert_allclose(eps[0, 0], NU * P / E, rtol=1e-10)
    np.testing.assert_allclose(eps[1, 1], NU * P / E, rtol=1e-10)
    lam, mu = Material(E=E, nu=NU).lame
    sigma_zz = lam * (eps[0, 0] + eps[1, 1] + eps[2, 2]) + 2 * mu * eps[2, 2]
    np.testing.assert_allclose(sigma_zz, -P, rtol=1e-10)


def test_dynamic_relaxation_reaches_the_same_state(setup):
    block, mats, f = setup
    g = block.geometry
    dt = 0.9 * stable_dt(mats)
    loop = ContactLoop(mats, f, block.bottom_nodes, np.zeros(0, dtype=np.int64),
                       laws.ConstantFriction(0.0), dt, v_rod=1.0)
    loop.relax(v_tol=1e-13, t_max=500.0)
    # symmetric load from rest: no in-plane rigid motion develops
    exact = exact_displacement(block.mesh.p, (g.W / 2, g.L / 2))
    np.testing.assert_allclose(loop.u, exact, atol=1e-10 * P)
    eps = strains(block, loop.u)
    np.testing.assert_allclose(eps[2, 2], -P / E, rtol=1e-8)
    np.testing.assert_allclose(eps[0, 0], NU * P / E, rtol=1e-8)
    # every bottom node carries its tributary share of the load
    np.testing.assert_allclose(loop.normal / block.bottom_area, P, rtol=1e-8)

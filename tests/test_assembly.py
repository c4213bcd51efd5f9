"""Assembly: replication equals scikit-fem's direct assembly; rigid modes; mass; load."""

import numpy as np
import pytest

from skfric import Geometry, Loading, Material
from skfric.assembly import assemble, assemble_direct
from skfric.mesh import build_mesh, pressure_load


@pytest.fixture(scope="module")
def block():
    return build_mesh(Geometry(L=0.75, W=1.0, H=0.5, dx=0.25), Loading(rod_side=0.25))


def test_replicated_cube_matrices_equal_direct_assembly(block):
    mat = Material(nu=0.3, eta1=1.5, eta2=0.7)
    rep, ref = assemble(block, mat), assemble_direct(block, mat)
    for a, b in ((rep.K, ref.K), (rep.C, ref.C)):
        assert abs(a - b).max() <= 1e-13 * abs(b).max()
    np.testing.assert_allclose(rep.mass, ref.mass, rtol=1e-13)


def test_lumped_mass_sums_to_rho_volume(block):
    rho = 2.5
    mass = assemble(block, Material(rho=rho)).mass
    g = block.geometry
    assert mass.reshape(-1, 3).sum(axis=0) == pytest.approx([rho * g.L * g.W * g.H] * 3,
                                                            rel=1e-13)


def rigid_modes(p):
    """Three translations and three infinitesimal rotations, shape (6, ndof)."""
    x, y, z = p
    zero, one = np.zeros_like(x), np.ones_like(x)
    fields = [(one, zero, zero), (zero, one, zero), (zero, zero, one),
              (-y, x, zero), (zero, -z, y), (z, zero, -x)]
    return np.array([np.stack(f, axis=1).ravel() for f in fields])


def test_rigid_body_motions_give_zero_elastic_and_viscous_force(block):
    m = assemble(block, Material())
    modes = rigid_modes(block.mesh.p)
    scale = abs(m.K).max() * np.abs(modes).max()
    for mode in modes:
        assert np.abs(m.K @ mode).max() < 1e-12 * scale
        assert np.abs(m.C @ mode).max() < 1e-12 * scale


def test_pressure_load_sums_to_minus_p_times_area(block):
    f = pressure_load(block, 0.02).reshape(-1, 3)
    g = block.geometry
    assert f.sum(axis=0) == pytest.approx([0, 0, -0.02 * g.L * g.W], abs=1e-15)
    top = np.abs(block.mesh.p[2] - g.H) < 1e-12
    assert np.abs(f[~top]).max() < 1e-15 * 0.02 * g.dx**2
    assert np.all(f[top, :2] == 0)


def test_bottom_areas_and_rod_nodes(block):
    g = block.geometry
    assert block.bottom_area.sum() == pytest.approx(g.L * g.W, rel=1e-13)
    # integral of each P1 basis function over the triangulated face: interior dx^2, edge
    # dx^2 / 2, and a corner dx^2 / 3 or dx^2 / 6 as its square's diagonal meets it or not
    shares = sorted(set(np.round(block.bottom_area / g.dx**2, 12)))
    assert shares == pytest.approx([1 / 6, 1 / 3, 0.5, 1.0], abs=1e-12)
    p = block.mesh.p[:, block.rod_nodes]
    np.testing.assert_allclose(p[1], 0.0)
    assert np.all(np.abs(p[0] - g.W / 2) <= g.dx / 2 + 1e-12)
    assert np.all(np.abs(p[2] - g.H / 2) <= g.dx / 2 + 1e-12)

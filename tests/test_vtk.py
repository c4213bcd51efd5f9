"""VTK time series: read back with pyvista, the fields have the right shapes and values."""

import numpy as np
import pytest
import pyvista as pv

import skfric
from skfric import vtk
from skfric.mesh import build_mesh

from conftest import small_params


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A short H/4 run writing a frame every second record, with the loop state kept."""
    folder = tmp_path_factory.mktemp("vtk")
    sim = skfric.Simulation(small_params(u_end=4e-4))
    writer = vtk.VTKWriter(folder, every=2)
    states = []

    def keep(s):
        if (len(states) + 1) % 2 == 1:  # the records the writer writes (1st, 3rd, ...)
            states.append(dict(u=s.loop.u.copy(), v=s.loop.v.copy(), t=s.loop.t,
                               normal=s.loop.normal.copy(), traction=s.loop.traction.copy(),
                               speed=s.loop.speed.copy(), F_T=s.loop.friction_force))
        else:
            states.append(None)

    result = sim.run(observers=[writer, keep])
    return folder, sim, result, [s for s in states if s is not None], writer


def test_collections_open_in_pyvista_with_the_run_times(written):
    folder, sim, result, states, writer = written
    assert writer.frames == len(states) >= 3
    for name in ("block", "interface"):
        reader = pv.get_reader(str(folder / f"{name}.pvd"))
        assert np.allclose(reader.time_values, [s["t"] for s in states], rtol=1e-12)
    index = vtk.read_index(folder)
    assert np.allclose(index["U"], np.array(index["t"]) * sim.params.loading.v_rod, rtol=1e-12)


def test_interface_fields_integrate_to_the_forces(written):
    folder, sim, result, states, _ = written
    nb = sim.block.bottom_nodes.size
    nx, ny, _ = sim.params.geometry.cells
    reader = pv.get_reader(str(folder / "interface.pvd"))
    for k, state in enumerate(states):
        reader.set_active_time_value(reader.time_values[k])
        mesh = reader.read()[0]
        # two triangles per bottom square (the faces of the cubes' tetrahedra)
        assert mesh.n_points == nb and mesh.n_cells == 2 * nx * ny
        for name in ("p", "sigma_fric", "fric_over_p", "slip_speed", "slip"):
            assert mesh.point_data[name].shape == (nb,)
        for name in ("traction", "velocity", "displacement"):
            assert mesh.point_data[name].shape == (nb, 3)
        assert np.all(mesh.points[:, 2] == 0)
        integral = mesh.integrate_data()
        # the linear interpolant of p = N_i / a_i integrates to sum N_i (a_i = int phi_i)
        assert integral["p"][0] == pytest.approx(state["normal"].sum(), rel=1e-12)
        # ... which carries the top load F_N (quasi-static loading)
        assert integral["p"][0] == pytest.approx(result.series["F_N"][0], rel=1e-3)
        t = state["traction"]
        assert integral["sigma_fric"][0] == pytest.approx(np.hypot(t[:, 0], t[:, 1]).sum(),
                                                          rel=1e-12)
        assert integral["traction"][0][1] == pytest.approx(t[:, 1].sum(), rel=1e-12)
        # the substrate's friction balances the rod's push (quasi-static)
        assert integral["traction"][0][1] == pytest.approx(-state["F_T"], rel=0.02)
        p = mesh.point_data["p"]
        ratio = mesh.point_data["fric_over_p"]
        assert np.array_equal(np.isnan(ratio), p == 0)
        assert set(np.unique(mesh.point_data["slip"])) <= {0, 1}


def test_block_frames_carry_the_state(written):
    folder, sim, _, states, _ = written
    ncell = sim.block.mesh.t.shape[1]
    for k in (0, len(states) - 1):
        mesh = pv.read(str(folder / f"block_{k:05d}.vtu"))
        assert mesh.n_points == sim.block.n_nodes and mesh.n_cells == ncell
        assert np.array_equal(mesh.point_data["displacement"], states[k]["u"].reshape(-1, 3))
        assert np.array_equal(mesh.point_data["velocity"], states[k]["v"].reshape(-1, 3))
        assert mesh.cell_data["strain"].shape == (ncell, 9)
        assert mesh.cell_data["stress"].shape == (ncell, 9)
        assert mesh.cell_data["von_mises"].shape == (ncell,)
    # Discrete equilibrium makes the volume mean of sigma_zz exact: sum_e V_e sigma_e =
    # sum_i x_i (x) f_i for P1 elements, and of the nodal forces only the top load (at
    # z = H) has a z-moment, so mean sigma_zz = -P_ext up to the inertia of the decaying
    # relaxation (measured 1.1e-5 at the first frame, 4e-9 at the last). The tetrahedra all
    # have the same volume, so the plain mean is the volume mean. A wrong stress component
    # order, Lame constant or viscous term fails this.
    for k in range(len(states)):
        mesh = pv.read(str(folder / f"block_{k:05d}.vtu"))
        szz = mesh.cell_data["stress"][:, 8]
        assert np.mean(szz) == pytest.approx(-sim.params.loading.p_ext, rel=1e-4)


def test_strain_and_stress_of_an_affine_field_are_exact(tmp_path):
    """u = G x has eps = (G + G^T)/2 in every tetrahedron; sigma is the Kelvin-Voigt law."""
    params = small_params()
    block = build_mesh(params.geometry, params.loading)
    rng = np.random.default_rng(7)
    G, Gdot = 1e-3 * rng.standard_normal((3, 3)), 1e-5 * rng.standard_normal((3, 3))
    x = block.mesh.p.T
    u, v = (x @ G.T).ravel(), (x @ Gdot.T).ravel()
    nb = block.bottom_nodes.size
    frame = dict(u=u, v=v, normal=np.full(nb, 1e-3), traction=np.zeros((nb, 2)),
                 speed=np.zeros(nb), t=1.0, U=2e-5)
    vtk.write_frames(tmp_path, block, params.material, [frame], slip_threshold=5e-7)
    mesh = pv.read(str(tmp_path / "block_00000.vtu"))
    eps = 0.5 * (G + G.T)
    rate = 0.5 * (Gdot + Gdot.T)
    m = params.material
    lam, mu = m.lame
    sigma = (lam * np.trace(eps) * np.eye(3) + 2 * mu * eps + m.eta2 * np.trace(rate) * np.eye(3)
             + m.eta1 * rate)
    assert np.allclose(mesh.cell_data["strain"], eps.ravel(), rtol=0, atol=1e-15)
    assert np.allclose(mesh.cell_data["stress"], sigma.ravel(), rtol=0, atol=1e-15)
    # the interface of this frame: p = N / a with no friction
    iface = pv.read(str(tmp_path / "interface_00000.vtu"))
    assert np.allclose(iface.point_data["p"], 1e-3 / block.bottom_area)
    assert np.all(iface.point_data["slip"] == 0)
    back = vtk.read_interface_series(tmp_path)
    assert back["p"].shape == (1, nb)


@pytest.mark.parametrize("kwargs, name", [({"every": 0}, "every"),
                                          ({"block_every": -1}, "block_every"),
                                          ({"block": False, "interface": False}, "nothing")])
def test_bad_writer_settings(tmp_path, kwargs, name):
    with pytest.raises(ValueError, match=name):
        vtk.VTKWriter(tmp_path, **kwargs)

"""The half block (``Numerics(half=True)``): x <= W/2 with u_x = 0 on the plane x = W/2,
reported as the whole block.

The whole block a half block stands for is its mirror image glued at the plane
(:func:`skfric.symmetry.mirrored_mesh`); the whole mesh of :func:`skfric.mesh.build_mesh` is
not mirror-symmetric (the six tetrahedra of its cubes share one diagonal), so the half is
compared with the mirrored mesh to round-off and with the usual whole mesh to its
discretisation asymmetry. Small blocks at dx = 0.1 (``L = 0.5``, ``W = 0.4``: ``W / (2 dx)``
must be whole), seconds each.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from skfric import Simulation
from skfric.cli.run_folder import default_out
from skfric.mesh import build_mesh
from skfric.params import Geometry, Loading, Numerics
from skfric.presets import default_params, from_settings
from skfric.stepping import adaptive
from skfric.stepping.static import static_equilibrium
from skfric.sweep import settings_key
from skfric.symmetry import WholeBlock, mirrored_mesh

from conftest import assert_resumes_bit_for_bit, small_params

BLOCK = dict(L=0.5, W=0.4, dx=0.1)


def _params(half, **kwargs):
    kwargs = {**BLOCK, "integrator": "adaptive", "relax": "static", **kwargs}
    return small_params(half=half, **kwargs)


def _mirrored_simulation(params):
    """A whole-block simulation on the mirror-symmetric mesh."""
    return Simulation(params, block=mirrored_mesh(params.geometry, params.loading))


def _node_of(block_from, block_to):
    """For each node of ``block_to``, the node of ``block_from`` at the same place."""
    index = {tuple(g): i for i, g in enumerate(block_from.grid)}
    return np.array([index[tuple(g)] for g in block_to.grid])


# --------------------------------------------------------------------------- the mesh
def test_half_mesh_mirrored_is_the_whole_bottom():
    """The half's bottom nodes, mirrored, are the whole mesh's bottom nodes in its order;
    the plane nodes once, with twice their half area; the areas sum to W L and equal the
    mirror-symmetric mesh's node by node (the usual whole mesh's too, but at the corners of
    the two halves, whose areas depend on the cubes' diagonal: dx^2/3 or dx^2/6 at a
    corner, 2 dx^2/3 or dx^2/3 against dx^2/2 where the plane meets y = 0 and y = L). The
    rod's nodes are the whole block's with x <= W/2."""
    g, load = Geometry(L=0.5, W=0.6, H=0.3, dx=0.1), Loading(rod_side=0.1)
    half, full = build_mesh(g, load, half=True), build_mesh(g, load)
    whole = WholeBlock.of(half)
    assert half.geometry.W == pytest.approx(0.3) and half.half and not full.half
    np.testing.assert_allclose(whole.xy, full.bottom_xy, atol=1e-12)
    assert whole.n_bottom == full.bottom_nodes.size == 7 * 6
    assert whole.area.sum() == pytest.approx(g.W * g.L, rel=1e-12)
    np.testing.assert_allclose(whole.area, mirrored_mesh(g, load).bottom_area, rtol=1e-12)
    corner = (((whole.xy[:, 0] + 1e-9) % (g.W / 2) < 2e-9)
              & ((whole.xy[:, 1] + 1e-9) % g.L < 2e-9))
    assert corner.sum() == 6
    np.testing.assert_allclose(whole.area[~corner], full.bottom_area[~corner], rtol=1e-12)
    on_plane = np.abs(half.mesh.p[0, half.plane_nodes] - 0.3) < 1e-12
    assert on_plane.all() and half.plane_nodes.size == 6 * 4
    full_rod = full.mesh.p[:, full.rod_nodes]
    np.testing.assert_allclose(np.sort(half.mesh.p[0, half.rod_nodes]),
                               np.sort(full_rod[0, full_rod[0] <= 0.3 + 1e-12]))
    # a mirror-symmetric vector field (x - W/2, y): its mirrored copies' x-components
    # change sign, so it is x - W/2 on the whole block; a scalar is copied
    field = np.column_stack([half.bottom_xy[:, 0] - 0.3, half.bottom_xy[:, 1]])
    mirrored = whole.field(field)
    np.testing.assert_allclose(mirrored[:, 0], whole.xy[:, 0] - 0.3, atol=1e-12)
    np.testing.assert_allclose(mirrored[:, 1], whole.xy[:, 1])
    np.testing.assert_allclose(whole.field(half.bottom_xy[:, 0] - 0.3),
                               -np.abs(whole.xy[:, 0] - 0.3), atol=1e-12)


# --------------------------------------------------------------------------- statics
def test_half_static_state_is_the_whole_blocks_on_the_half():
    """The frictionless static state of the half (u_x = 0 on the plane, one pin left)
    equals the whole block's on x <= W/2, once the whole block's in-plane rigid motion
    (fixed by its own three pins) is taken off: measured 3e-14 relative. Its bottom
    reaction is half the load. The whole block's u_x on the plane is a rigid motion only
    (the state is symmetric)."""
    half, full = Simulation(_params(True)), Simulation(_params(False))
    sh = static_equilibrium(half.matrices, half.f_ext, half.block)
    sf = static_equilibrium(full.matrices, full.f_ext, full.block)
    assert sh.pins.size == 1
    node = _node_of(full.block, half.block)
    uh, uf = sh.u.reshape(-1, 3), sf.u.reshape(-1, 3)[node]
    x, y = (half.block.mesh.p[k] for k in (0, 1))
    plane = half.block.plane_nodes
    # rigid motion u_x = a - w y, u_y = b + w (x - W/2): from u_x on the plane and u_y at a node
    (a, w), *_ = np.linalg.lstsq(np.column_stack([np.ones(plane.size), -y[plane]]),
                                 uf[plane, 0], rcond=None)
    rigid = np.column_stack([a - w * y, w * (x - 0.2), np.zeros_like(x)])
    corner = half.block.bottom_nodes[0]
    rigid[:, 1] += uf[corner, 1] - rigid[corner, 1] - uh[corner, 1]
    scale = np.max(np.abs(uh))
    assert np.max(np.abs(uf - rigid - uh)) < 1e-9 * scale
    assert np.max(np.abs(uh[plane, 0])) == 0.0
    load = 0.006 * 0.5 * 0.4
    assert 2 * sh.normal.sum() == pytest.approx(load, rel=1e-9)
    assert sf.normal.sum() == pytest.approx(load, rel=1e-9)


# --------------------------------------------------------------------------- a push
#: The interface solve's tolerance of the comparison (the default is 0.01, as a fraction of
#: the step's error tolerance): the two runs' solutions differ by it, and at the default
#: that flips a step choice of the controller within the first few hundred records (F_T
#: 3e-3 apart before the first peak, mu_M 0.19 %); at 1e-7, with ``TIGHT_SPEED``, the steps
#: stay the same up to shortly before the bulk slip (F_T/F_N 5e-11 apart, mu_M 1e-5).
TIGHT_INTERFACE = 1e-7
#: The interface solves' speed tolerance of these runs over v_rod (the default 1e-4 leaves
#: the creeping nodes' speeds differing by ~1 % of the slip velocities' error estimate
#: between the half and the whole, enough to take different steps near its threshold).
TIGHT_SPEED = 1e-10
U_END = 0.014  # the first bulk slip is at U = 0.0127
SNAPSHOTS = (0.004, 0.008, 0.012)


@pytest.fixture(scope="module")
def pushed():
    """The half block and its mirror-symmetric whole block, pushed through the first bulk
    slip from the same static state, with the same step ladder."""
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setattr(adaptive, "SPEED_TOL", TIGHT_SPEED)
    runs = []
    for half in (True, False):
        params = _params(half, u_end=U_END).replace(snapshot_u=SNAPSHOTS)
        sim = (Simulation(params) if half else _mirrored_simulation(params))
        sim.loop.interface_tol = TIGHT_INTERFACE
        sim.loop.max_sweeps = 100_000
        runs.append((sim, sim.run(threads=1)))
    monkeypatch.undo()
    return runs


def _records_with_the_same_steps(half, full):
    """The records before the whole block's first peak up to the first one where the two
    runs took a different step; at least 90 % of them (an error estimate within the
    interface solves' tolerance of its threshold decides a step either way: measured
    94 %)."""
    peak = int(np.searchsorted(full.series["U"], full.summary["U_at_mu_m"][0]))
    differ = ~np.isclose(half.series["dt"][:peak], full.series["dt"][:peak], rtol=1e-9)
    first = int(np.argmax(differ)) if differ.any() else peak
    assert first > max(200, 0.9 * peak)
    return first


def test_half_push_gives_the_whole_blocks_series(pushed):
    """Before the first bulk slip, while the two take the same steps
    (:func:`_records_with_the_same_steps`), every record agrees: the same U (measured
    8e-14), F_T/F_N to 1e-6 relative (measured 5e-11), F_N, the bottom reaction, the
    elastic energy and the works to 1e-6 of their largest values (measured 5e-13 to
    7e-10; the half's doubled), the kinetic energy and the friction's dissipation, which
    the interface solves' tolerance sets, to 1e-4 and 1e-5 (measured 3e-9, 1e-9, with
    the tight speed tolerance of these runs); then mu_M of every bulk event within 0.2 %
    (measured 1e-5, the steps differing shortly before the slip) and the same count."""
    (hsim, half), (fsim, full) = pushed
    assert hsim.dt_stable == pytest.approx(fsim.dt_stable, rel=1e-10)  # the same ladder
    assert hsim.block.n_dofs < 0.7 * fsim.block.n_dofs
    a, b = half.series, full.series
    first = _records_with_the_same_steps(half, full)
    np.testing.assert_allclose(a["U"][:first], b["U"][:first], rtol=1e-9)
    np.testing.assert_array_equal(a["F_N"], b["F_N"])
    bounds = dict(ratio=1e-6, F_bottom=1e-6, elastic=1e-6, rod_work=1e-6, pressure_work=1e-6,
                  viscous_dissipation=1e-6, numerical_dissipation=1e-6, kinetic=1e-4,
                  friction_dissipation=1e-5)
    for name, bound in bounds.items():
        scale = np.max(np.abs(b[name][:first]))
        assert np.max(np.abs(a[name][:first] - b[name][:first])) < bound * scale, name
    mu, mu_ref = half.summary["mu_m_bulk"], full.summary["mu_m_bulk"]
    assert len(mu) == len(mu_ref) >= 1
    np.testing.assert_allclose(mu, mu_ref, rtol=2e-3)
    assert half.summary["n_bottom"] == full.summary["n_bottom"] == 30


def test_half_push_gives_the_whole_blocks_interface(pushed):
    """The snapshots hold the whole block's bottom nodes (the mirrored mesh's, in its
    order) with the same fields: pressure and frictional stress to 1e-6 of their largest
    values, velocities to 1e-3 of the largest speed (the interface solves' tolerance; v_x
    mirrored), and the same contact and slip areas. A node with a pressure below 1e-6 P_ext
    is counted as lifted: the loop gives a lifted node a normal force of round-off size
    (1e-12), of either sign."""
    (_, half), (_, full) = pushed
    a, b = half.interface, full.interface
    for name in ("x", "y", "area"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a["U"], b["U"], rtol=1e-9)
    for name in ("p", "sigma_fric"):
        assert np.max(np.abs(a[name] - b[name])) < 1e-6 * np.max(np.abs(b[name])), name
    speed = np.max(np.abs(b["slip_speed"]))
    for name in ("vx", "vy", "slip_speed"):
        assert np.max(np.abs(a[name] - b[name])) < 1e-3 * speed, name
    assert np.max(np.abs(b["vx"])) > 0.1 * speed  # v_x is there to be mirrored
    lifted = 1e-6 * 0.006
    for k in range(len(SNAPSHOTS)):
        contact_a, contact_b = a["p"][k] > lifted, b["p"][k] > lifted
        np.testing.assert_array_equal(contact_a, contact_b)
        np.testing.assert_array_equal(a["slip"][k] & contact_a, b["slip"][k] & contact_b)
    assert (a["slip"][-1] & (a["p"][-1] > lifted)).sum() >= 3  # a precursor by then
    # the recorded areas: the same up to those lifted nodes (at most their area)
    first = _records_with_the_same_steps(half, full)
    edge = a["area"][a["p"][-1] <= lifted].sum()
    for name in ("slip_area", "contact_area"):
        diff = np.abs(half.series[name][:first] - full.series[name][:first])
        assert diff.max() <= edge + 1e-12, name


@pytest.mark.slow  # 20 s: the usual whole mesh takes 16,000 steps through its slip here
def test_half_push_is_near_the_usual_whole_mesh():
    """Against the usual whole mesh (its cubes' diagonal breaks the mirror symmetry) the
    half is off by the discretisation asymmetry only: measured mu_M 0.3580 against 0.3565
    (+0.4 %), F_T/F_N within 1.8 % over the loading (bound 4 %: 1-2 % at this coarse
    mesh)."""
    half = Simulation(_params(True, u_end=U_END)).run(threads=1)
    full = Simulation(_params(False, u_end=U_END)).run(threads=1)
    mu, mu_ref = half.summary["mu_m_bulk"][0], full.summary["mu_m_bulk"][0]
    assert abs(mu - mu_ref) < 0.01 * mu_ref
    U = np.linspace(0.001, 0.011, 21)
    ra = np.interp(U, half.series["U"], half.series["ratio"])
    rb = np.interp(U, full.series["U"], full.series["ratio"])
    assert np.max(np.abs(ra - rb) / rb) < 0.04


# --------------------------------------------------------------------------- refused
@pytest.mark.parametrize("numerics, message", [
    (dict(half=True), r"half = True runs with integrator='adaptive' only .*'explicit'"),
    (dict(half=True, integrator="implicit", dt_factor=10.0),
     r"half = True runs with integrator='adaptive' only .*'implicit'"),
    (dict(half=1, integrator="adaptive"), "half = 1 must be True or False"),
])
def test_half_with_another_integrator_is_refused(numerics, message):
    with pytest.raises(ValueError, match=message):
        Numerics(**numerics)


@pytest.mark.parametrize("kwargs, message", [
    (dict(W=0.5), r"W / \(2 dx\) to be a whole number .*W = 0.5, dx = 0.1 give 2.5"),
    (dict(rod_x=0.15), "the rod centred at x = W/2 = 0.2; rod_x = 0.15"),
])
def test_a_block_without_the_symmetry_is_refused(kwargs, message):
    rod_x = kwargs.pop("rod_x", None)
    params = _params(False, **kwargs)
    with pytest.raises(ValueError, match=message):
        params.replace(loading__rod_x=rod_x, numerics__half=True)


# --------------------------------------------------------------------------- command line
def test_cli_runs_the_half_block(tmp_path):
    """``skfric run --half`` writes the whole block's results: half = true in the
    parameters, the whole interface (x over [0, W], areas summing to W L), F_N = P W L,
    n_bottom of the whole block; the default folder is named ``..._adaptive_half``."""
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "skfric", "run", "--half", "--integrator",
                           "adaptive", "--relax", "static", "--L", "0.5", "--W", "0.4",
                           "--dx", "0.1", "--u-end", "2e-3", "--quiet", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["numerics"]["half"] is True
    assert summary["params"]["geometry"]["W"] == 0.4
    assert summary["n_bottom"] == 5 * 6
    interface = np.load(out / "interface.npz")
    assert interface["x"].max() == pytest.approx(0.4) and interface["area"].sum() == \
        pytest.approx(0.2)
    series = np.load(out / "timeseries.npz")
    assert series["F_N"][0] == pytest.approx(0.006 * 0.2)
    assert series["F_bottom"][0] == pytest.approx(0.006 * 0.2, rel=1e-9)
    settings = {"integrator": "adaptive", "half": True}
    assert default_out(from_settings(settings), settings).name.endswith("_adaptive_half")


def test_cli_refuses_half_without_the_adaptive_integrator(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "skfric", "run", "--half", "--out",
                           str(tmp_path / "x")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "half = True runs with integrator='adaptive' only" in proc.stderr


def test_sweep_takes_a_list_of_half_values():
    from skfric.cli import build_parser
    from skfric.cli.sweep import cases_from_args
    args = build_parser().parse_args(["sweep", "--integrator", "adaptive", "--half", "false",
                                      "true", "--out", "x"])
    cases = cases_from_args(args)
    assert [c.settings["half"] for c in cases] == [False, True]
    assert [c.params().numerics.half for c in cases] == [False, True]
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "--half", "maybe", "--out", "x"])


def test_earlier_sweep_keys_stay():
    """A description written before ``half`` existed has the key of ``half=False``; a
    half block's differs."""
    description = default_params().to_dict()
    without = dict(description, numerics={k: v for k, v in description["numerics"].items()
                                          if k != "half"})
    assert "half" in description["numerics"]
    assert settings_key(without) == settings_key(description)
    adaptive = default_params().replace(numerics__integrator="adaptive").to_dict()
    halved = default_params().replace(numerics__integrator="adaptive",
                                      numerics__half=True).to_dict()
    assert settings_key(halved) != settings_key(adaptive)


def test_half_resume_is_bit_for_bit(tmp_path):
    """A half block resumed from a checkpoint gives the bits of the run without a break
    (the whole block's energies at the start, doubled, are in the checkpoint's stage)."""
    assert_resumes_bit_for_bit(_params(True, u_end=4e-3), 2e-3, tmp_path)


def test_a_given_mesh_is_refused_by_the_stencil_operator():
    """The explicit loop's stencil assumes build_mesh's cubes: a mesh made elsewhere needs
    the CSR operator."""
    params = small_params(**BLOCK, integrator="explicit", operator="stencil")
    with pytest.raises(ValueError, match="operator = 'stencil'.*operator = 'csr'"):
        Simulation(params, block=mirrored_mesh(params.geometry, params.loading))

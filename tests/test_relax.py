"""The relaxation protocols (``Numerics.relax``): static, ramp and their settings."""

import json
import re
import time

import numpy as np
import pytest

import laws
import skfric
from skfric import Numerics, Simulation
from skfric.cli import main
from skfric.presets import from_settings, preset
from skfric.stepping.static import static_equilibrium
from skfric.record import COLUMN

from test_cli import _TINY
from test_implicit import _relaxed, _without_rigid_slides

P_EXT = 0.01


@pytest.fixture(scope="module")
def tiny():
    """A 0.4 x 0.4 block at H/10 (its matrices, load and static state)."""
    sim = Simulation(preset(L=0.4, W=0.4, dx=0.1, p_ext=P_EXT))
    return sim, static_equilibrium(sim.matrices, sim.f_ext, sim.block)


def test_static_state_is_a_frictionless_equilibrium(tiny):
    """``K u = f_ext + r`` with ``r`` only the bottom z-reactions, ``r = 0`` (round-off) at
    the three pins, the z-reactions summing to ``P_ext A`` and all compressive. Catches
    pins that load the block (a wrong or overdetermined set), a wrong sign of the load or of
    the reactions, and reactions left on DOFs that should be free."""
    sim, state = tiny
    block = sim.block
    force = P_EXT * sim.params.geometry.area
    r = sim.matrices.K @ state.u - sim.f_ext
    assert np.array_equal(r, state.reactions)
    bottom_z = 3 * block.bottom_nodes + 2
    elsewhere = np.ones(r.size, bool)
    elsewhere[bottom_z] = False
    assert np.max(np.abs(r[elsewhere])) < 1e-12 * force
    assert np.max(np.abs(r[state.pins])) < 1e-12 * force
    assert r[bottom_z].sum() == pytest.approx(force, rel=1e-12)
    assert np.all(r[bottom_z] >= 0.0)
    assert np.array_equal(state.u[bottom_z], np.zeros(bottom_z.size))
    # a uniform pressure on a frictionless block gives a uniform contact pressure
    assert np.allclose(state.normal / block.bottom_area, P_EXT, rtol=1e-10)


def test_tension_at_the_bottom_is_refused(tiny):
    """A load that pulls the bottom off the substrate has no closed-contact equilibrium:
    the solve must say so instead of returning a state with tensile reactions."""
    sim, _ = tiny
    with pytest.raises(ValueError, match="onto the substrate: its reaction"):
        static_equilibrium(sim.matrices, -sim.f_ext, sim.block)


def _relax(params) -> Simulation:
    """A simulation of ``params`` after its relaxation stage (the first record taken)."""
    sim = Simulation(params)
    sim._wall_start = time.perf_counter()
    sim._relax(skfric.threads.ThreadTuner(1), False)
    return sim


def _static_run(**numerics):
    return preset(L=0.4, W=0.4, dx=0.1, p_ext=P_EXT, u_end=1e-4,
                  numerics=Numerics(relax="static", **numerics))


def test_every_integrator_starts_the_push_from_the_same_state():
    """With ``relax="static"`` the stencil, CSR, implicit and adaptive loops start from the
    same bits (u, v, rod origin, law state, works) and their first records agree to
    round-off (but for the step column, each integrator's own). Catches a loop that starts
    from its own transient, keeps a stale law state or velocity, or whose kernel layout of
    the state differs."""
    runs = {"stencil": _static_run(), "csr": _static_run(operator="csr"),
            "implicit": _static_run(integrator="implicit", dt_factor=20),
            "adaptive": _static_run(integrator="adaptive")}
    sims = {name: _relax(p) for name, p in runs.items()}
    ref = sims["stencil"].loop
    for name, sim in sims.items():
        loop = sim.loop
        for field in ("u", "v", "rod_u0", "normal", "traction", "energy", "law_state"):
            assert np.array_equal(getattr(loop, field), getattr(ref, field)), (name, field)
        assert loop.t == 0.0 and loop.steps == 0
        first = np.delete(sim.recorder.rows[0], COLUMN["dt"])
        assert np.allclose(first, np.delete(sims["stencil"].recorder.rows[0], COLUMN["dt"]),
                           rtol=1e-12, atol=1e-18), name
        assert sim._stage["relax_time"] == 0.0


def test_static_state_is_where_the_frictionless_relaxation_ends():
    """The direct solve and the explicit loop relaxed to rest without friction (t = 85,
    as in ``tests/test_implicit.py``) agree to 1e-8 after removing rigid in-plane slides
    (measured 1.2e-10 with eta1 = 1.41; at t = 60 it was 4.9e-8, the slowest mode not yet
    decayed).
    Catches a solve of another problem (wrong constraints, load or matrix) than the one
    the loop steps."""
    params = preset(L=0.2, W=0.2, dx=0.1, law=laws.ConstantFriction(0.0))
    sim = Simulation(params)
    points = sim.block.mesh.p.T
    solved = _without_rigid_slides(
        static_equilibrium(sim.matrices, sim.f_ext, sim.block).u, points)
    relaxed = _without_rigid_slides(_relaxed(sim.loop, 85.0), points)
    assert np.max(np.abs(relaxed - solved)) < 1e-8 * np.max(np.abs(solved))


def _ramp(**numerics):
    return _relax(preset(L=0.4, W=0.4, dx=0.1, p_ext=P_EXT, u_end=1e-4,
                         numerics=Numerics(relax="ramp", relax_ramp_t=5.0, relax_hold_t=20.0,
                                           **numerics)))


def test_ramp_is_a_fixed_protocol_that_ends_at_rest():
    """``relax="ramp"`` runs the stated protocol for every integrator (relax time = ramp +
    hold, no rest test), repeats bit for bit, restores the full load and leaves the block
    at rest up to the interface's creep at v_e: every nodal speed below the speed
    protocol's rest threshold ``relax_v_tol v_rod`` and the kinetic energy below that of
    the whole block at that speed. Catches a ramp that leaves the load scaled, depends on
    a speed test, or stops before the block has settled."""
    explicit, again, implicit = _ramp(), _ramp(), _ramp(integrator="implicit", dt_factor=20)
    for sim in (explicit, implicit):
        assert sim._stage["relax_time"] == 25.0
        assert np.array_equal(sim.loop.f_ext, sim.f_ext)
        assert sim.loop.t == 0.0 and not sim.loop.energy.any()
        v_tol = sim.params.numerics.relax_v_tol * sim.params.loading.v_rod
        assert np.max(np.abs(sim.loop.v)) < v_tol
        assert sim.loop.kinetic_energy() < 0.5 * sim.matrices.mass.sum() / 3 * v_tol ** 2
    assert np.array_equal(explicit.loop.u, again.loop.u)
    assert np.array_equal(explicit.loop.law_state, again.loop.law_state)


@pytest.mark.parametrize("kwargs, message", [
    (dict(relax="rest"), "relax = 'rest' is not one of speed, static, ramp"),
    (dict(relax_ramp_t=-1.0), "relax_ramp_t = -1.0 is outside the allowed range"),
    (dict(relax_hold_t=0.0), "relax_hold_t = 0.0 is outside the allowed range"),
])
def test_relax_settings_are_checked(kwargs, message):
    """A misspelt protocol or a negative time is refused naming the parameter (and the
    allowed values), also through the flat settings of the command line and sweeps."""
    with pytest.raises(ValueError, match=re.escape(message)):
        Numerics(**kwargs)
    with pytest.raises(ValueError, match=re.escape(message)):
        from_settings(kwargs)


def test_cli_run_records_the_relaxation(tmp_path):
    """``skfric run --relax static`` reaches the run and ``summary.json`` records it (a
    flag that is parsed but dropped on the way would leave "speed")."""
    out = tmp_path / "run"
    assert main(["run", *_TINY, "--relax", "static", "--u-end", "2e-5", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["numerics"]["relax"] == "static"
    assert summary["relax_time"] == 0.0

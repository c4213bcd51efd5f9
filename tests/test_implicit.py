"""The implicit integrator (skfric.stepping.implicit) on tiny blocks (seconds)."""

import re

import numpy as np
import pytest

import laws
import skfric
from skfric import Numerics, Simulation
from skfric.checkpoint import Checkpointer
from skfric.stepping import ImplicitViscosityLoop, elastic_dt
from skfric.presets import preset

from conftest import small_params


def _relaxed(loop, t_end):
    """Step ``loop`` under the load, rod free, for ``t_end``; return ``u``."""
    loop._advance(int(round(t_end / loop.dt)), 0.0, False)
    return loop.u.copy()


def _without_rigid_slides(u, points):
    """``u`` (ndof,) less its rigid in-plane motion (translation in x, y and rotation about
    z), which a frictionless block under a vertical load leaves undetermined."""
    u = u.reshape(-1, 3).copy()
    arm = points[:, :2] - points[:, :2].mean(axis=0)
    u[:, :2] -= u[:, :2].mean(axis=0)
    turn = np.stack([-arm[:, 1], arm[:, 0]], axis=1)
    u[:, :2] -= (u[:, :2] * turn).sum() / (turn * turn).sum() * turn
    return u


def test_condensed_relaxation_reaches_the_explicit_static_state():
    """Backward Euler on C at 50x the explicit step relaxes to the explicit static state.

    The static state does not depend on the damping, so both must reach the same one:
    frictionless (a unique linear static problem up to rigid in-plane slides, removed here)
    and relaxed to rest (t = 85: the slowest mode, whose decay rate is proportional to
    eta1, has decayed to about 1e-11 with the default eta1 = 1.41; t = 60 was enough for
    eta1 = 2). Measured agreement 5e-11 relative at eta1 = 2, t = 60; a wrong load, contact
    or stiffness term in either loop fails 1e-8.
    """
    frictionless = preset(L=0.2, W=0.2, dx=0.1, law=laws.ConstantFriction(0.0))
    explicit = skfric.Simulation(frictionless)
    sim = Simulation(frictionless.replace(numerics__integrator="implicit",
                                          numerics__dt_factor=50))
    assert isinstance(sim.loop, ImplicitViscosityLoop)
    assert elastic_dt(sim.matrices) > 50 * sim.dt_stable  # the viscous limit is the binding one
    points = explicit.block.mesh.p.T
    u_ex = _without_rigid_slides(_relaxed(explicit.loop, 85.0), points)
    u_im = _without_rigid_slides(_relaxed(sim.loop, 85.0), points)
    assert np.max(np.abs(u_im - u_ex)) < 1e-8 * np.max(np.abs(u_ex))


def _implicit(factor, **kwargs):
    return small_params(integrator="implicit", dt_factor=factor, **kwargs)


@pytest.mark.parametrize("kwargs, message", [
    (dict(integrator="implicit"), "dt_factor = None is outside the allowed range (1, 1000]"),
    (dict(integrator="implicit", dt_factor=1.0), "outside the allowed range (1, 1000]"),
    (dict(integrator="implicit", dt_factor=10, dt=1e-3), "dt = 0.001 is for the explicit"),
    (dict(dt_factor=10), "dt_factor = 10 is only for integrator='implicit'"),
    (dict(integrator="verlet"), "integrator = 'verlet' is not one of explicit, implicit"),
])
def test_integrator_settings_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        Numerics(**kwargs)


@pytest.fixture(scope="module")
def first_events():
    """mu_M of the first slip event of an H/4 cube: explicit, implicit at 10x and 20x."""
    runs = {"explicit": small_params(u_end=0.009), 10: _implicit(10, u_end=0.009),
            20: _implicit(20, u_end=0.009)}
    return {key: skfric.run(p).mu_m for key, p in runs.items()}


def test_implicit_integrator_matches_explicit_mu_m_within_1_percent(first_events):
    """The bar for a selectable integrator: mu_M within 1 % (measured +0.3 % at 10x,
    with 11x fewer steps)."""
    reference = first_events["explicit"][0]
    assert first_events[10][0] == pytest.approx(reference, rel=0.01)


def test_halving_the_implicit_step_bounds_its_error(first_events):
    """The check the docs prescribe (halve dt_factor and compare) must bound the error of
    the larger step: for a first-order error the difference between 20x and 10x is about
    half the error at 20x, so the error is at most 2.5 times the difference (plus 0.2 % for
    the explicit reference's own step error). Measured: 20x is 3-4 % low, 10x +0.3 %. Catches
    a step error that halving does not reveal; a more accurate integrator passes too."""
    reference = first_events["explicit"][0]
    error = abs(first_events[20][0] - reference)
    halving = abs(first_events[20][0] - first_events[10][0])
    assert error <= 2.5 * halving + 2e-3 * reference


def test_implicit_run_resumes_bit_for_bit(tmp_path):
    """The Gauss-Seidel warm start is part of the checkpoint: a resumed, extended run equals
    the run made with the larger u_end from the start."""
    params = _implicit(10, u_end=1e-3)
    sim = Simulation(params)
    sim.run(checkpointer=Checkpointer(tmp_path, every_steps=3 * round(sim.record_dt / sim.dt)))
    longer = params.replace(u_end=2e-3)
    resumed = Simulation.resume(tmp_path, longer).run()
    fresh = Simulation(longer).run()
    for name in fresh.series:
        np.testing.assert_array_equal(resumed.series[name], fresh.series[name], err_msg=name)
    assert fresh.summary["dt"] == pytest.approx(10 * fresh.summary["dt_stable"])
    assert fresh.series["viscous_dissipation"][-1] > 0.0


def test_implicit_energy_budget_closes_to_round_off():
    """With the damping work C v^{n+1/2} accumulated, dE = W_rod + W_pressure - D_viscous -
    D_friction - D_contact holds to round-off, as for the explicit loop."""
    s = skfric.run(_implicit(10, u_end=3e-3)).series
    works = (s["rod_work"] + s["pressure_work"] - s["viscous_dissipation"]
             - s["friction_dissipation"] - s["contact_dissipation"])
    error = (s["discrete_energy"] - s["discrete_energy"][0]) - (works - works[0])
    assert np.abs(error).max() < 1e-10 * np.abs(s["rod_work"]).max()


def test_the_operator_recorded_is_the_one_that_ran():
    """Catches a summary that names an operator that did not run: the implicit loop
    computes with the assembled matrices, so its summary records ``operator="csr"`` (the
    ``Numerics`` default None stands for each integrator's own), the explicit default is
    the stencil, and asking for the implicit loop on the stencil is refused naming both."""
    params = _implicit(10, u_end=2e-4)
    assert params.numerics.operator is None
    sim = Simulation(params)
    assert sim.loop.operator.name == "csr"
    numerics = sim.run().summary["params"]["numerics"]
    assert (numerics["integrator"], numerics["operator"]) == ("implicit", "csr")
    explicit = Simulation(small_params())
    assert explicit.loop.operator.name == "stencil"
    assert explicit.params.numerics.operator == "stencil"
    with pytest.raises(ValueError, match="integrator = 'implicit' cannot run with "
                                         "operator = 'stencil'"):
        Numerics(integrator="implicit", dt_factor=10, operator="stencil")

"""The adaptive implicit integrator (skfric.stepping.adaptive) on small blocks (seconds)."""

import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp

import laws
from skfric import Simulation
from skfric.record import COLUMN
from skfric.simulation import SimulationError
from skfric.stepping.adaptive import AdaptiveLoop, StepSystem, interface_last_order
from skfric.stepping.static import static_equilibrium

from conftest import assert_resumes_bit_for_bit, small_params


def _adaptive(law=None, **kwargs):
    numerics = {k: kwargs.pop(k) for k in ("tol", "dt_max", "relax") if k in kwargs}
    numerics.setdefault("relax", "static")
    return small_params(law, integrator="adaptive", **numerics, **kwargs)


def test_step_system_holds_the_exact_interface_schur_complement():
    """The bottom's Schur complement from the trailing block of the banded factor equals
    ``inv((A^-1)_bb)`` from a dense inverse of ``A`` (8 x 8 x 5 nodes), with and without the
    rod held; and one forward and one back substitution solve ``A dv = rhs + p`` for
    impulses ``p`` on the bottom. A wrong order, block or index map fails by O(1)."""
    sim = Simulation(_adaptive(L=0.7, W=0.7, dx=0.1, H=0.4))
    loop = sim.loop
    assert isinstance(loop, AdaptiveLoop)
    m, b = sim.matrices, loop.b_dofs
    rng = np.random.default_rng(1)
    for h, held in ((1e-3, loop.rod_dofs), (1.0, loop.rod_dofs), (1.0, np.zeros(0, int))):
        A = (sp.diags(m.mass) + 0.5 * h * m.C + 0.25 * h * h * m.K).toarray()
        free = np.ones(len(A), bool)
        free[held] = False
        A_mod = np.where(np.outer(free, free), A, 0.0) + np.diag(~free * 1.0)
        expected = np.linalg.inv(np.linalg.inv(A_mod)[np.ix_(b, b)])
        sys_ = StepSystem(h, 0.5, m, interface_last_order(sim.block), b, held)
        assert np.max(np.abs(sys_.S - expected)) < 1e-9 * np.max(np.abs(expected))
        rhs, dv_held = rng.standard_normal(len(A)), rng.standard_normal(held.size)
        z, dv_free_b = sys_.forward(rhs, dv_held)
        p = rng.standard_normal(b.size)
        dv_b = dv_free_b + np.linalg.solve(sys_.S, p)  # the bottom's velocities with p
        dv = sys_.back(z, dv_b)
        load = rhs.copy()
        load[b] += p
        # the held DOFs take dv_held; the others solve their rows of A dv = load
        rhs_mod = load - A[:, held] @ dv_held
        rhs_mod[held] = dv_held
        reference = np.linalg.solve(A_mod, rhs_mod)
        assert np.max(np.abs(dv - reference)) < 1e-9 * np.max(np.abs(reference))


def test_the_static_state_stays_at_rest_and_the_step_stays_at_the_top():
    """From the frictionless static state, rod free, nothing moves but by the interface
    solve's tolerance (its velocities to ``interface_tol * tol_length / h``; measured 7e-10
    after 20 steps, against 1.2e-6 allowed), so no step is rejected and the step stays at
    the ladder's top."""
    sim = Simulation(_adaptive())
    state = static_equilibrium(sim.matrices, sim.f_ext, sim.block)
    loop = sim.loop
    loop.start_from(state.u, state.normal)
    u0 = loop.u.copy()
    assert loop._advance(20, 0.0, False) == 20
    assert loop.rejected == 0 and loop.rung == loop.n_rungs - 1
    assert loop.last_elapsed == pytest.approx(20 * loop.h)
    assert np.max(np.abs(loop.u - u0)) < 20 * loop.interface_tol * loop.tol_length


@pytest.fixture(scope="module")
def pushed():
    """A small block pushed through its first slip events by the adaptive integrator."""
    params = _adaptive(u_end=0.03)
    sim = Simulation(params)
    return sim, sim.run(threads=1)


def test_energy_budget_closes_with_the_scheme_dissipation(pushed):
    """``E - E_0 = W_rod + W_pressure - D_viscous - D_friction - D_contact - D_numerical``
    at every record, ``E = 1/2 v M v + 1/2 u K u`` (backward Euler takes the works at
    ``v^{n+1}``). Measured closure 1e-12 of the rod's work; dropping the numerical
    dissipation fails by its size (a few % of it here)."""
    sim, result = pushed
    s = result.series
    energy = s["discrete_energy"]
    budget = (s["rod_work"] + s["pressure_work"] - s["viscous_dissipation"]
              - s["friction_dissipation"] - s["contact_dissipation"]
              - s["numerical_dissipation"])
    scale = np.max(np.abs(s["rod_work"]))
    assert np.max(np.abs(energy - energy[0] - budget)) < 1e-9 * scale
    assert s["numerical_dissipation"][-1] > 1e-6 * scale  # it is there to be counted


def test_steps_grow_while_sticking_and_shrink_in_the_slips(pushed):
    """The recorded step spans orders of magnitude: above 500 explicit steps while the
    block sticks (measured 920: the friction coefficients' change per step bounds it
    there), at least 100x smaller in the slips; the rejections and the set-ups are in the
    summary."""
    sim, result = pushed
    dt = result.series["dt"][1:]
    stats = result.summary["integrator_stats"]
    assert stats["dt_max"] >= dt.max() > 500 * sim.dt_stable
    assert dt.min() < 1e-2 * dt.max()
    assert stats["rejected"] >= 1 and stats["setups"] >= 2
    assert result.summary["n_bulk"] >= 1


def test_adaptive_matches_the_explicit_loop_on_a_small_block(pushed):
    """Same block, same static start: the first peak of F_T/F_N within 0.5 % of the
    explicit loop's (measured +0.2 %; the explicit loop itself moves by 0.1 % when its step
    is halved) and its U within 2 %; the later peaks within 1.5 % (measured -0.1 to +0.9 %
    over tolerances from 1e-4 to 1e-3: a later cycle carries the whole history)."""
    sim, result = pushed
    explicit = Simulation(sim.params.replace(numerics__integrator="explicit"))
    reference = explicit.run(threads=1)
    mu, mu_ref = result.summary["mu_m"], reference.summary["mu_m"]
    assert len(mu) == len(mu_ref) >= 2
    assert abs(mu[0] / mu_ref[0] - 1) < 5e-3
    assert np.allclose(mu[1:], mu_ref[1:], rtol=1.5e-2)
    u, u_ref = result.summary["U_at_mu_m"][0], reference.summary["U_at_mu_m"][0]
    assert abs(u - u_ref) < 0.02 * u_ref


def test_constant_friction_slides_at_its_coefficient():
    """Amontons for the block as a whole: with ``mu_s = mu_k = 0.3`` everywhere, once the
    whole interface slides the rod force is 0.3 F_N (to the viscous and inertial forces of
    the slow push, < 1e-3 here)."""
    params = _adaptive(laws.ConstantFriction(0.3), u_end=0.01)
    result = Simulation(params).run(threads=1)
    ratio = result.series["ratio"]
    assert abs(ratio[-1] - 0.3) < 1e-3
    assert result.series["slip_area"][-1] == pytest.approx(result.series["contact_area"][-1])


@pytest.mark.parametrize("name", sorted(laws.registered()))
def test_every_law_runs(name):
    """Each registered law (state-variable laws included) runs a short push to the end with
    a finite state."""
    law = laws.from_spec(name, v_rod=2e-5)
    result = Simulation(_adaptive(law, u_end=2e-3)).run(threads=1)
    assert result.summary["status"] == "completed"
    assert np.isfinite(result.series["F_T"]).all()


def test_an_interface_solve_that_does_not_converge_is_never_accepted():
    """With one Gauss-Seidel sweep and a tolerance no sweep that changes anything can meet,
    no solve converges while the rod pushes: every step is rejected down to the smallest
    one, and the run stops there with the reason."""
    sim = Simulation(_adaptive(u_end=1e-3))
    sim.loop.max_sweeps = 1
    sim.loop.interface_tol = 1e-300
    with pytest.raises(SimulationError, match="did not converge in 1 sweeps at the smallest"):
        sim.run(threads=1)
    assert sim.loop.rejected_interface == sim.loop.rejected >= sim.loop.n_rungs - 1
    assert sim.loop.steps == 0


def test_resume_is_bit_for_bit(tmp_path):
    """A run resumed from a checkpoint in the middle of its loading gives the same bits as
    the run without a break (the controller's rung, streak and the last interface forces
    are in the checkpoint)."""
    assert_resumes_bit_for_bit(_adaptive(u_end=6e-3), 3e-3, tmp_path)


@pytest.mark.parametrize("kwargs, message", [
    (dict(integrator="adaptive", dt=1e-4), "dt = 0.0001 is for the explicit integrator"),
    (dict(integrator="adaptive", relax="ramp"), "with integrator='adaptive' use 'static'"),
    (dict(integrator="adaptive", tol=0.0), r"tol = 0.0 is outside the allowed range \(0, 1\)"),
    (dict(integrator="adaptive", dt_max=-1.0), "dt_max = -1.0 is outside"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        small_params(**kwargs)


def test_cli_refuses_tol_without_the_adaptive_integrator(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "skfric", "run", "--tol", "1e-3", "--out",
                           str(tmp_path / "x")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "tol = 0.001 is only for integrator='adaptive'" in proc.stderr


def test_cli_runs_the_adaptive_integrator(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "skfric", "run", "--integrator", "adaptive",
                           "--relax", "static", "--L", "0.5", "--W", "0.5", "--dx", "0.1",
                           "--u-end", "1e-3", "--quiet", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["numerics"]["integrator"] == "adaptive"
    assert summary["integrator_stats"]["setups"] >= 1
    assert summary["steps"] < 2000  # the explicit loop takes 100,000 steps here
    row = np.load(out / "timeseries.npz")["dt"]
    assert row[-1] > 10 * summary["dt"]
    assert (out / "step_vs_U.png").stat().st_size > 1000
    assert "factorisations" in proc.stdout


def test_a_sweep_of_adaptive_cases_sees_them_completed(tmp_path):
    """A finished adaptive case counts as completed (its end U is recorded: steps x the
    smallest step is not how far a run of varying steps went), so a second call of the
    same sweep runs nothing."""
    pytest.importorskip("distributed")
    command = [sys.executable, "-m", "skfric", "sweep", "--out", str(tmp_path), "--L", "0.4",
               "--W", "0.4", "--integrator", "adaptive", "--relax", "static", "--u-end",
               "1e-3", "--tol", "1e-3", "2e-3", "--quiet"]
    first = subprocess.run(command, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    summaries = sorted(tmp_path.glob("cases/*/summary.json"))
    assert len(summaries) == 2
    for path in summaries:
        assert json.loads(path.read_text())["U_end"] >= 1e-3
    stamps = [path.stat().st_mtime_ns for path in summaries]
    second = subprocess.run(command, capture_output=True, text=True)
    assert second.returncode == 0, second.stderr
    assert "2 completed" in second.stdout + second.stderr
    assert [path.stat().st_mtime_ns for path in summaries] == stamps

"""The adaptive implicit integrator (skfric.stepping.adaptive) on small blocks (seconds)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import laws
from skfric import Simulation
from skfric.record import COLUMN
from skfric.simulation import SimulationError
from skfric.stepping import adaptive
from skfric.stepping.adaptive import (AdaptiveLoop, StepSystem, friction_slopes, interface_gs,
                                      interface_last_order, interface_well_posed)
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
    solve's tolerance (its velocities to ``interface_tol * tol_length / h``; measured 2e-15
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
    ``v^{n+1}``). Measured closure 1e-13 of the rod's work; dropping the numerical
    dissipation fails by its size (6e-4 of the rod's work here)."""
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
    block sticks (measured 922: the friction coefficients' change per step bounds it
    there), at least 100x smaller in the slips; the rejections and the set-ups are in the
    summary."""
    sim, result = pushed
    dt = result.series["dt"][1:]
    stats = result.summary["integrator_stats"]
    assert stats["dt_max"] >= dt.max() > 500 * sim.dt_stable
    assert dt.min() < 1e-2 * dt.max()
    assert stats["rejected"] >= 1 and stats["setups"] >= 2
    assert result.summary["n_bulk"] >= 1


@pytest.fixture(scope="module")
def explicit_reference(pushed):
    """The explicit loop on the same block from the same static state."""
    sim, _ = pushed
    return Simulation(sim.params.replace(numerics__integrator="explicit")).run(threads=1)


def test_adaptive_matches_the_explicit_loop_on_a_small_block(pushed, explicit_reference):
    """Same block, same static start: the first peak of F_T/F_N within 0.5 % of the
    explicit loop's (measured +0.17 %; the explicit loop itself moves by 0.1 % when its step
    is halved) and its U within 2 %; the later peaks within 1.5 % (measured +0.19 and
    -0.03 %; -0.1 to +0.9 % over tolerances from 1e-4 to 1e-3 with an earlier scheme: a
    later cycle carries the whole history)."""
    sim, result = pushed
    reference = explicit_reference
    mu, mu_ref = result.summary["mu_m"], reference.summary["mu_m"]
    assert len(mu) == len(mu_ref) >= 2
    assert abs(mu[0] / mu_ref[0] - 1) < 5e-3
    assert np.allclose(mu[1:], mu_ref[1:], rtol=1.5e-2)
    u, u_ref = result.summary["U_at_mu_m"][0], reference.summary["U_at_mu_m"][0]
    assert abs(u - u_ref) < 0.02 * u_ref


def test_the_creeping_interface_follows_the_explicit_loop_without_ringing(
        pushed, explicit_reference):
    """While the block is loaded towards its first peak (U from 0.1 to 0.95 of the peak's)
    the largest slip speed of each record is that of the explicit loop at the same U:
    median deviation below 4e-4 v_rod (measured 1.8e-4). Without the slip velocities'
    error estimate the steps there were longer: 5.6e-4 with an earlier scheme (and, with
    the damping at ``theta = 0.52`` instead of backward Euler, the creeping nodes' speeds
    rang step to step: 0.1 v_rod)."""
    sim, result = pushed
    s, r = result.series, explicit_reference.series
    u_peak = explicit_reference.summary["U_at_mu_m"][0]
    loading = (s["U"] > 0.1 * u_peak) & (s["U"] < 0.95 * u_peak)
    expected = np.interp(s["U"][loading], r["U"], r["max_slip_speed"])
    deviation = np.abs(s["max_slip_speed"][loading] - expected)
    assert loading.sum() > 100
    assert np.median(deviation) < 4e-4 * sim.params.loading.v_rod


@pytest.mark.parametrize("tol, counted", [(1e-9, 30), (1e-1, 0)])
def test_steps_over_their_tolerance_at_the_smallest_step_are_counted(tol, counted):
    """With the ladder cut to its smallest step (``dt_max`` below it) every step is taken,
    and each whose error estimate exceeds its tolerance is counted: all 30 pushed steps
    from the static state at ``tol = 1e-9`` (the rod alone moves the displacement's estimate
    to ~1e-8 against ``tol_length = 6e-12``), none at ``1e-1``."""
    sim = Simulation(_adaptive(tol=tol, dt_max=1e-9))
    loop = sim.loop
    state = static_equilibrium(sim.matrices, sim.f_ext, sim.block)
    loop.start_from(state.u, state.normal)
    assert loop.n_rungs == 1
    assert loop.advance(30) == 30
    assert loop.over_tolerance_at_smallest == counted
    assert loop.stats()["over_tolerance_at_smallest"] == counted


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
    """With one Gauss-Seidel sweep (ten at the smallest step) and a tolerance no sweep can
    meet, no solve converges while the rod pushes: every step is rejected down to the
    smallest one, and the run stops there with the reason."""
    sim = Simulation(_adaptive(u_end=1e-3))
    sim.loop.max_sweeps = 1
    sim.loop.interface_tol = -1.0
    with pytest.raises(SimulationError, match="did not converge in 10 sweeps at the smallest"):
        sim.run(threads=1)
    assert sim.loop.rejected_interface == sim.loop.rejected >= sim.loop.n_rungs - 1
    assert sim.loop.steps == 0


def _gauss_seidel_on(S, free, max_sweeps, give_up):
    """:func:`interface_gs` with every node open and no friction: plain Gauss-Seidel on
    ``S v = S free``."""
    n_b = free.size // 3
    law = laws.Coulomb(mu_s=0.5, mu_k=0.5)
    state = law.initial_state(n_b)
    v = np.zeros(free.size)
    out = [np.empty(free.size), np.empty(n_b), np.empty(n_b), np.empty(n_b, bool)]
    s_t = np.ones(n_b)
    sweeps, converged, _ = interface_gs(1.0, 1.0, np.ones(n_b), free, S, s_t, law.slip,
                                        law.param_array(n_b), state, state.copy(), v, *out,
                                        max_sweeps, 1e-12, give_up)
    return sweeps, converged, v


@pytest.mark.parametrize("coupling, converges", [(0.3, True), (0.99, False)])
def test_the_interface_solve_gives_up_only_when_it_cannot_converge(coupling, converges):
    """Two open nodes coupled by ``c`` in each component: Gauss-Seidel contracts by ``c^2``
    per sweep, so ``c = 0.3`` converges to 1e-12 in about 13 sweeps (the same sweeps and
    bits whether or not it may give up), while ``c = 0.99`` needs about 1,400: it gives
    up once its measured rate (0.98, from the last ``RATE_WINDOW`` sweeps) shows it, a
    few sweeps after the first ``RATE_WINDOW``, instead of running all 200."""
    S = np.kron(np.array([[1.0, coupling], [coupling, 1.0]]), np.eye(3))
    free = np.random.default_rng(3).standard_normal(6)
    runs = [_gauss_seidel_on(S, free, 200, give_up) for give_up in (True, False)]
    (sweeps, converged, v), (sweeps_all, converged_all, v_all) = runs
    assert converged is converged_all is converges
    if converges:
        assert sweeps == sweeps_all < 20
        np.testing.assert_array_equal(v, v_all)
        np.testing.assert_allclose(v, free, atol=1e-11)
    else:
        assert adaptive.RATE_WINDOW < sweeps <= adaptive.RATE_WINDOW + 5
        assert sweeps_all == 200


def test_a_node_at_the_laws_jump_is_held_there_at_the_smallest_step():
    """The interface problem of a step at the smallest rung where a run stopped (L = W = 0.5,
    tol 2.5e-4, U = 0.00356; stored in ``tests/data/interface_cycle_at_jump.npz``). One node
    sits at the paper's law's jump at ``v = v_e`` (``mu`` falls by ``(mu_S - mu_K) v_e /
    v_c`` = 4.1e-4): Gauss-Seidel flips it between the two branches every sweep
    (0.99894 and 1.00004 ``v_e``) and never converges. Held at the mean of the two, the
    solve converges; that node's speed is ``v_e`` to within half the cycle (5.5e-4 ``v_e``)
    and its friction coefficient lies on the jump, between the two branches' values; every
    other node satisfies the law (``|p_t| = mu(s) p_z``, to the solve's tolerance)."""
    d = np.load(Path(__file__).parent / "data" / "interface_cycle_at_jump.npz")
    mu_s, mu_k, v_c, v_e = (float(d[k]) for k in ("mu_s", "mu_k", "v_c", "v_e"))
    law = laws.VelocityWeakening(mu_s=mu_s, mu_k=mu_k, v_c=v_c, v_e=v_e)
    n_b = d["u_b"].size

    def solve(hold_cycle):
        state = law.initial_state(n_b)
        v = d["v"].copy()
        out = [np.empty(3 * n_b), np.empty(n_b), np.empty(n_b), np.empty(n_b, bool)]
        sweeps, converged, held = interface_gs(
            float(d["h"]), float(d["dt_law"]), d["u_b"], d["free_b"], d["S"], d["s_t"],
            law.slip, law.param_array(n_b), state, state.copy(), v, *out, 2000,
            float(d["tol_v"]), False, hold_cycle)
        return converged, held, v, *out

    converged, held, *_ = solve(0.0)
    assert not converged and held == 0
    converged, held, v, p, speed, mu, closed = solve(
        adaptive.HOLD_CYCLE_OVER_V_ROD * float(d["v_rod"]))
    assert converged and held == 1
    np.testing.assert_allclose(p, d["S"] @ (v - d["free_b"]), rtol=0, atol=1e-20)
    on_law = np.abs(law.mu(speed) - mu) < 1e-9
    (node,) = np.flatnonzero(~on_law)  # the held node, the only one off either branch
    assert abs(speed[node] / v_e - 1.0) < 5.5e-4
    assert mu_s - (mu_s - mu_k) * v_e / v_c - 1e-9 < mu[node] < mu_s
    traction = np.hypot(p[0::3], p[1::3])
    np.testing.assert_allclose(traction[closed], (mu * p[2::3])[closed], rtol=1e-6, atol=0)


def test_friction_slopes_are_the_laws_own_on_each_branch():
    """Through the slip kernel, ``d mu / d s`` is the velocity-weakening law's own slope on
    each branch: ``mu_S / v_e`` (regularised static), ``-(mu_S - mu_K) / v_c`` (weakening),
    0 (kinetic), and 0 at an open node. The branches are linear, so the difference
    quotient is exact but for round-off over the relative step 1e-6 (~1e-10)."""
    law = laws.VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=3.4e-4, v_e=5e-7)
    trial = np.array([1e-7, 1e-4, 1e-3, 1e-4])  # trial speeds: static, weak, kinetic; open
    a = 1e-6  # the normal impulse over the tangential stiffness
    n_b = trial.size
    s_t = np.full(n_b, 2.0)
    v = np.zeros(3 * n_b)
    p = np.zeros(3 * n_b)
    p[0::3] = -trial * s_t  # the trial velocity is v - p / s_t
    p[2::3] = a * s_t
    closed = np.array([True, True, True, False])
    state = law.initial_state(n_b)
    slope = np.empty(n_b)
    friction_slopes(1.0, v, p, s_t, law.slip, law.param_array(n_b), state, state.copy(),
                    closed, slope)
    expected = [0.38 / 5e-7, -(0.38 - 0.1) / 3.4e-4, 0.0, 0.0]
    np.testing.assert_allclose(slope, expected, rtol=1e-8, atol=1e-6)


@pytest.mark.parametrize("coupling, stiffness, well_posed", [
    (0.0, 1.01, True), (0.0, 0.99, False),  # one node: S against N |mu'|
    (0.5, 1.10, True), (0.5, 0.90, False),  # coupled: the soft mode S (1 - c)
])
def test_a_step_too_long_for_a_weakening_interface_is_not_well_posed(coupling, stiffness,
                                                                     well_posed):
    """Two nodes slipping along x on the weakening branch, ``N |mu'| = 1`` each, and
    ``S = stiffness / (1 - c) [[1, c], [c, 1]]`` in each component: the tangent's softest
    mode, the two moving together along x, is ``stiffness - 1``. With ``c = 0.5`` each
    node's diagonal outweighs its own weakening (1.8 > 1 at ``stiffness = 0.9``), but the
    pair does not: the test sees the coupling."""
    scale = 1.0 / (1.0 - coupling)
    S = np.kron(stiffness * scale * np.array([[1.0, coupling], [coupling, 1.0]]), np.eye(3))
    speed = np.array([1e-4, 1e-4])
    v = np.array([1e-4, 0.0, 0.0, 1e-4, 0.0, 0.0])
    normal = 1e-3
    p = np.array([0.0, 0.0, normal, 0.0, 0.0, normal])
    mu = np.array([0.3, 0.3])
    slope = np.full(2, -1.0 / normal)
    assert interface_well_posed(S, v, p, speed, mu, slope) is well_posed


def test_the_damping_error_is_backward_eulers_force_against_the_normal_force():
    """The damping's error in a node's friction coefficient, ``(1/2) h |(C dv)_t| / (N h)``:
    zero for a rigid slide of the whole block (``C`` has the rigid motions in its null
    space, so a block sliding steadily or accelerating as one costs nothing), and for a
    velocity change of one bottom node's x DOF its own damping force (column ``x`` of
    ``C`` at its x and y rows) over its normal impulse ``N h``: the same at any ``h`` for
    a given ``dv`` (in a step ``dv`` grows with ``h``, so the error is first order)."""
    sim = Simulation(_adaptive(u_end=1e-3))
    loop = sim.loop
    nb = loop.bottom_nodes.size
    holding = np.ones(nb, dtype=bool)
    free_b = np.ones(3 * nb, dtype=bool)
    normal = 0.004 * np.ones(nb)  # a force per node, the impulse N h below
    slide = np.zeros(loop.u.size)
    slide[0::3] = 1e-6
    for h in (0.01, 1.0):
        assert loop._damping_error(slide, h, normal * h, holding, free_b) < 1e-12
    b = nb // 2
    i = 3 * loop.bottom_nodes[b]
    dv = np.zeros(loop.u.size)
    dv[i] = 1e-6
    holding[:] = False
    holding[b] = True
    C = sim.matrices.C.tocsr()
    force = np.hypot(C[i, i], C[i + 1, i]) * 1e-6
    errors = [loop._damping_error(dv, h, normal * h, holding, free_b) for h in (0.01, 0.02)]
    assert errors[0] == pytest.approx(0.5 * force / 0.004, rel=1e-12)
    assert errors[1] == pytest.approx(errors[0], rel=1e-12)
    held = free_b.copy()
    held[3 * b] = False  # the node's x DOF held (a symmetry plane): its force is a reaction
    assert loop._damping_error(dv, 0.01, normal * 0.01, holding, held) < errors[0]


def test_a_rung_whose_interface_solve_failed_waits_longer_after_each_failure():
    """An interface solve that fails at rung 3 and above (forced): rung 3 is tried again
    after ``RETRY_WAIT`` accepted steps, then after twice, four times as many, never in
    between, and the loop stays at rung 2."""
    sim = Simulation(_adaptive(u_end=1e-3))
    loop = sim.loop
    loop.mu_error_tol = np.inf  # the damping's error would hold the loop below rung 2 here
    state = static_equilibrium(sim.matrices, sim.f_ext, sim.block)
    loop.start_from(state.u, state.normal)
    tried = []
    real_try = loop._try

    def failing_above_2(sys_, t, rod_on):
        rung = int(round(np.log2(sys_.h / loop.dt)))
        tried.append((rung, loop.steps))
        return ((np.inf, np.inf), None) if rung >= 3 else real_try(sys_, t, rod_on)

    loop._try = failing_above_2
    w = adaptive.RETRY_WAIT
    loop.advance(7 * w + 3)
    retries = [steps for rung, steps in tried if rung == 3][1:]  # after the first descent
    assert np.diff(retries).tolist() == [2 * w, 4 * w]
    assert retries[0] == tried[[r for r, _ in tried].index(2)][1] + w
    assert loop.rung == 2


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

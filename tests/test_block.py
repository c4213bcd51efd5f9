"""The block on the substrate: Amontons' limit, the paper's law, the energy budget, lift-off."""

import numpy as np
import pytest

import laws
import skfric
from skfric import Material

from conftest import small_params


@pytest.fixture(scope="module")
def paper_run():
    """H/4 block with the paper's law, pushed through several stick-slip cycles (~15 s)."""
    return skfric.run(small_params(u_end=0.02))


def test_amontons_limit_for_a_nearly_rigid_block():
    """P_ext/E = 6e-5 and velocity-independent mu: the block slides at F_T = mu F_N.

    Steady sliding makes the answer exact, so it is held tightly: a friction force off by a
    factor (a wrong nodal area or normal force, a traction not capped at mu p) fails.
    """
    mu = 0.3
    r = skfric.run(small_params(laws.ConstantFriction(mu), material=Material(E=100.0),
                                u_end=6e-4))
    s = r.series
    # the onset of sliding rings and decays: 3e-5 at U = 2e-4, 5e-8 beyond U = 5e-4
    steady = s["U"] > 5e-4
    assert np.abs(s["ratio"][steady] / mu - 1).max() < 1e-6
    # the bottom carries the top load: quasi-static to 6e-10 here
    assert np.abs(s["F_bottom"][steady] / s["F_N"][steady] - 1).max() < 1e-8
    assert s["ratio"].max() == pytest.approx(mu, rel=1e-4)  # measured overshoot 5e-5
    # steady sliding: every loaded node slips
    loaded = s["contact_area"][-1]
    assert s["slip_area"][-1] == pytest.approx(loaded, rel=1e-12)


def test_paper_law_first_peak_between_mu_k_and_mu_s_and_drop_near_mu_k(paper_run):
    s, law = paper_run.series, paper_run.summary["params"]["law"]
    mu_s, mu_k = law["mu_s"], law["mu_k"]
    mu_m = paper_run.mu_m
    assert len(mu_m) >= 2  # stick-slip repeats
    assert mu_k < mu_m[0] < mu_s
    assert paper_run.summary["mu_m_first"] == mu_m[0]
    # the values of this mesh: the CSR operator gives them to 1e-12, halving the time step
    # moves them by 4e-4 and 2.5e-3 (relative), the implicit integrator at 5x by 3e-3; a
    # wrong law, nodal area or mass moves them by more than these bounds
    assert mu_m[0] == pytest.approx(0.26866, rel=2e-3)
    assert mu_m[1] == pytest.approx(0.35233, rel=5e-3)
    first = np.searchsorted(s["U"], paper_run.summary["U_at_mu_m"][0])
    second = np.searchsorted(s["U"], paper_run.summary["U_at_mu_m"][1])
    low = s["ratio"][first:second].min()
    # the drop ends near mu_K (dynamic overshoot takes it somewhat below): closer to mu_K
    # than to the peak
    assert abs(low - mu_k) < 0.5 * (mu_m[0] - mu_k)
    # before the first peak F_T/F_N rises linearly with U (quasi-static loading)
    early = (s["U"] > 0) & (s["U"] < s["U"][first]) & (s["ratio"] < 0.5 * mu_m[0])
    slope, intercept = np.polyfit(s["U"][early], s["ratio"][early], 1)
    fit = slope * s["U"][early] + intercept
    assert np.abs(fit - s["ratio"][early]).max() < 0.02 * mu_m[0]


def test_energy_budget_closes_over_slip_events(paper_run):
    """rod + pressure work = d(kinetic + elastic) + viscous + frictional (+ contact) losses."""
    s = paper_run.series
    assert len(paper_run.mu_m) >= 2  # the run contains slip events
    losses = s["viscous_dissipation"] + s["friction_dissipation"] + s["contact_dissipation"]
    supplied = s["rod_work"] + s["pressure_work"]
    scale = np.abs(supplied).max()
    # the scheme's own energy (1/2 v M v + 1/2 u^{n+1} K u^n) balances to round-off
    discrete = s["discrete_energy"] - s["discrete_energy"][0]
    assert np.abs(supplied - discrete - losses).max() < 1e-9 * scale
    # the physical energy (1/2 v M v + 1/2 u K u) within 1 %
    physical = s["kinetic"] + s["elastic"] - s["kinetic"][0] - s["elastic"][0]
    assert np.abs(supplied - physical - losses).max() < 0.01 * scale
    assert s["friction_dissipation"][-1] > 0 and s["viscous_dissipation"][-1] > 0


def test_lift_off_where_the_rod_tips_the_block():
    """A tall block pushed at mid-height with mu = 1 (no sliding): the moment F_T H/2 exceeds
    what the pressure can hold near y = 0 once F_T/F_N > L / (3 H) (rigid-block estimate),
    so the bottom lifts there: p = 0 and u_z > 0, and p is nowhere negative."""
    p = small_params(laws.ConstantFriction(1.0), L=0.5, W=0.5, H=1.0, dx=0.125,
                     p_ext=0.004, material=Material(E=20.0), u_end=6e-4)
    p = p.replace(snapshot_u=(6e-4,))
    sim = skfric.Simulation(p)
    r = sim.run()
    s = r.series
    assert s["ratio"][-1] > 2 * p.geometry.L / (3 * p.geometry.H)  # twice the estimate
    snap = r.interface
    pressure = snap["p"][-1]
    assert np.all(pressure >= 0)
    assert s["contact_area"][-1] < 0.9 * p.geometry.area
    y = snap["y"]
    lifted = pressure == 0
    # the rod side lifts, the far side carries the load
    assert lifted.any() and y[lifted].max() < y[~lifted].min() + 1e-12
    assert not lifted[np.isclose(y, p.geometry.L)].any()
    uz = sim.loop.u[3 * sim.block.bottom_nodes + 2]
    assert np.all(uz[lifted] > 0) and np.all(uz[~lifted] == 0)
    # the normal load is still carried: bottom reaction = F_N (quasi-static)
    assert s["F_bottom"][-1] == pytest.approx(s["F_N"][-1], rel=0.01)


def test_blow_up_stops_with_step_time_and_u_and_keeps_the_record(tmp_path):
    sim = skfric.Simulation(small_params(u_end=1e-3))
    # Bypass the validated step to force an instability after the relaxation.
    relax = sim.loop.relax

    def relax_then_destabilise(*args, **kwargs):
        t = relax(*args, **kwargs)
        sim.loop.dt *= 3.0
        return t

    sim.loop.relax = relax_then_destabilise
    with pytest.raises(skfric.SimulationError, match=r"step \d+, t = .*, U = ") as err:
        sim.run(out=tmp_path)
    partial = err.value.result
    assert partial.summary["status"] == "blew-up"
    saved = skfric.Result.load(tmp_path)
    assert saved.summary["status"] == "blew-up"
    assert saved.series["U"].size == partial.series["U"].size >= 1

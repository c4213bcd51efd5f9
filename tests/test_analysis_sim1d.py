"""The 1D simulators of the simplified models (coarse grids; the dx = H/40 table is slow)."""

import json

import numpy as np
import pytest

import laws
from skfric.analysis import CORRECTED, PAPER, large_l, large_w, otsuki2013, plots, sim1d
from skfric.cli import theory as theory_cli


def _advance(chain, law, dt, u, v, n_steps, v_rod=0.0, stride=None):
    stride = stride or n_steps
    rec = np.zeros((n_steps // stride, sim1d.N_COLS))
    done = sim1d.advance_1d(n_steps, stride, dt, 0.0, chain.mass, chain.k_el, chain.c_el,
                            chain.k_gnd, chain.c_gnd, chain.normal, chain.driven, v_rod, 0.0,
                            u, v, np.zeros_like(u), law.slip, law.param_array(u.size),
                            law.initial_state(u.size), 1e-9, PAPER.v_c, 3 * PAPER.v_rod,
                            1.0 / chain.normal_force, 1.0 / chain.length, chain.ds, rec,
                            np.zeros_like(u))
    return done, rec


# ----------------------------------------------------------------- numerics
@pytest.mark.parametrize("model", sim1d.MODEL_NAMES)
def test_stable_dt_is_the_blow_up_limit(model, rng):
    """Frictionless free vibration from a rough field: bounded at 0.98 dt_stable, blows up
    at 1.05 dt_stable (the Jury bound of the central-difference scheme is tight)."""
    chain = sim1d.build_chain(model, 0.01, 2.0, 0.2, 0.1)
    dt = chain.stable_dt()
    free = laws.ConstantFriction(0.0)
    u0 = 1e-3 * rng.standard_normal(chain.n_nodes)
    if chain.driven:
        u0[0] = 0.0
    u = u0.copy()
    done, _ = _advance(chain, free, 0.98 * dt, u, np.zeros_like(u), 20000)
    assert done == 20000 and np.max(np.abs(u)) < 10 * np.max(np.abs(u0))
    u = u0.copy()
    done, _ = _advance(chain, free, 1.05 * dt, u, np.zeros_like(u), 20000)
    assert done < 20000 or not np.all(np.isfinite(u)) or np.max(np.abs(u)) > 1e6


def test_stable_dt_is_viscous():
    """At dx = H/40 the viscous term sets dt ~ rho dx^2 / (2 eta_t) (not the wave speed)."""
    chain = sim1d.build_chain("large-l", 0.01, 2.0, 0.2, 1 / 40)
    dx = 1 / 40
    assert chain.stable_dt() == pytest.approx(PAPER.rho * dx ** 2 / (2 * PAPER.eta_t), rel=0.01)
    assert chain.stable_dt() < 0.01 * dx / np.sqrt(PAPER.E1 / PAPER.rho)


@pytest.mark.parametrize("model, mod, size", [("large-l", large_l, 2.0),
                                              ("large-w", large_w, 4.0)])
def test_initial_state_is_the_discrete_u_y0(model, mod, size):
    """P1 elements with lumped (here exact) loads are nodally exact for S-eqs. u0_1dl/u0_1dw."""
    chain = sim1d.build_chain(model, 0.012, size, 0.2, 0.05)
    u = chain.initial_displacement(PAPER.mu_k)
    np.testing.assert_allclose(u, mod.u_y0(chain.s, 0.012, size, 0.2), rtol=1e-10,
                               atol=1e-14)


def test_initial_state_of_the_2013_model_converges_to_u_y0():
    errs = []
    for dx in (0.1, 0.05):
        chain = sim1d.build_chain("otsuki2013", 0.012, 2.0, 0.05, dx)
        u = chain.initial_displacement(PAPER.mu_k)
        ref = otsuki2013.u_y0(chain.s, 0.012, 2.0, 0.05)
        errs.append(np.max(np.abs(u - ref)) / np.max(np.abs(ref)))
    assert errs[1] < 2e-3 and errs[0] / errs[1] == pytest.approx(4.0, rel=0.2)  # O(dx^2)


def test_state_after_bulk_sliding_is_static():
    """With exact static friction the mu_K state does not move, and F_T/F_N = mu_K."""
    law = laws.VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=3.4e-4, v_e=0.0)
    for model in sim1d.MODEL_NAMES:
        chain = sim1d.build_chain(model, 0.012, 2.0, 0.2, 0.1)
        u = chain.initial_displacement(0.1)
        u_start = u.copy()
        v = np.zeros_like(u)
        done, rec = _advance(chain, law, 0.5 * chain.stable_dt(), u, v, 5000)
        assert done == 5000 and np.all(v == 0.0)
        np.testing.assert_allclose(u, u_start, rtol=0, atol=1e-18)
        # total static friction of the free nodes is mu_K N (the rod node carries no load
        # in the driven models when it does not move)
        n_free = chain.normal[1:].sum() if chain.driven else chain.normal.sum()
        assert rec[-1, sim1d.FRICTION_RATIO] == pytest.approx(0.1 * n_free / chain.normal_force,
                                                              rel=1e-12)


# ----------------------------------------------------------------- physics
def test_large_l_precursor_follows_the_quasi_static_solution():
    p, L = 0.02, 2.0
    run = sim1d.run_model("large-l", p, L, dx=0.05)
    U = run.column("U")
    onset = run.first.onset_u
    sel = (U > 0.3 * onset) & (U < 0.8 * onset)
    # the speed-based area is resolved to a fraction of a cell: compare on average
    area = run.column("area")[sel]
    theory = large_l.area_ratio(U[sel], p, L)
    assert np.mean(area / theory) == pytest.approx(1.0, abs=0.03)
    np.testing.assert_allclose(run.column("ratio")[sel],
                               large_l.friction_ratio(U[sel], p, L), rtol=0.01)


@pytest.mark.parametrize("model, mod, size, p", [("large-l", large_l, 2.0, 0.02),
                                                 ("large-w", large_w, 4.0, 0.012)])
def test_first_cycle_against_eqs_4_6_on_a_coarse_grid(model, mod, size, p):
    run = sim1d.run_model(model, p, size, dx=0.05)
    e = run.first
    assert e.mu_m == pytest.approx(mod.mu_m(p, size), rel=0.03)
    assert e.area_c_slow == pytest.approx(mod.critical_area(p, size), rel=0.08)
    # this definition (largest area while v <= v_c) includes the dynamic growth of the
    # front before the speed reaches v_c: ~20 % above A_c (docs/analysis.md)
    assert 1.1 < e.area_c / mod.critical_area(p, size) < 1.3
    assert e.onset_u < mod.critical_displacement(p, size)  # oscillation bursts trigger it early


def test_otsuki2013_precursor_follows_the_derived_solution():
    """Derived (not printed) quasi-static solution of the 2013 model against the 1D run; the
    stick region's viscous coupling eta1 V_rod / H acts as a shift U -> U + eta1 V/(2 E2)."""
    p, L, alpha = 0.012, 2.0, 0.05
    run = sim1d.run_model("otsuki2013", p, L, alpha, dx=0.05)
    U = run.column("U")
    onset = run.first.onset_u
    sel = (U > 0.3 * onset) & (U < 0.9 * onset)
    u_eff = U[sel] + PAPER.eta1 * PAPER.v_rod / (2 * PAPER.E2)
    np.testing.assert_allclose(run.column("ratio")[sel],
                               otsuki2013.friction_ratio(u_eff, p, L, alpha), rtol=0.01)
    area = run.column("area")[sel]
    assert np.mean(area / otsuki2013.area_ratio(u_eff, p, L, alpha)) == pytest.approx(1, abs=0.03)
    # the printed single-mode criterion overestimates the onset area of this model
    assert run.first.area_c_slow < 0.9 * otsuki2013.critical_area(p, L, alpha)


def test_constant_friction_keeps_amontons_law():
    """mu_S = mu_K: no precursor, the block slides as a whole and F_T/F_N stays mu."""
    run = sim1d.run_model("large-l", 0.012, 2.0, dx=0.1, law=laws.ConstantFriction(0.1),
                          t_end=100.0)
    assert not run.events
    ratio = run.column("ratio")[run.column("t") > 50]
    np.testing.assert_allclose(ratio, 0.1, rtol=0.01)


def test_coulomb_law_runs_through_the_same_interface():
    """Any laws.FrictionLaw plugs in; Coulomb (v_c -> 0) slips at a smaller area."""
    run = sim1d.run_model("large-l", 0.02, 2.0, dx=0.1, law=laws.Coulomb(0.38, 0.1),
                          t_end=2000.0)
    assert run.events
    assert run.first.mu_m < large_l.mu_m(0.02, 2.0)


def test_stationary_cycles_are_recorded():
    run = sim1d.run_model("large-w", 0.012, 4.0, dx=0.1, n_events=3)
    assert len(run.events) >= 3
    starts = [e.start_t for e in run.events]
    assert starts[0] == 0.0 and np.all(np.diff(starts) > 0)
    s = run.summary()
    assert json.loads(json.dumps(s))["events"][0]["mu_m"] == run.first.mu_m


# ----------------------------------------------------------------- arguments
@pytest.mark.parametrize("args, match", [
    (("large-x", 0.01, 2.0, 0.2, 0.1), "model"),
    (("large-l", 0.01, 2.05, 0.2, 0.1), "L / dx"),
    (("large-w", 0.01, 0.3, 0.2, 0.1), "W/2 / dx"),
    (("large-l", -0.01, 2.0, 0.2, 0.1), "p_ext"),
    (("large-l", 0.01, 2.0, 0.0, 0.1), "alpha"),
    (("otsuki2013", 0.01, 2.0, 0.05, 0.0), "dx"),
])
def test_build_chain_refuses_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        sim1d.build_chain(*args)


def test_simulate_refuses_bad_arguments():
    chain = sim1d.build_chain("large-l", 0.01, 2.0, 0.2, 0.1)
    with pytest.raises(ValueError, match="dt"):
        sim1d.simulate(chain, dt=2 * chain.stable_dt())
    with pytest.raises(ValueError, match="safety"):
        sim1d.simulate(chain, safety=1.5)
    with pytest.raises(ValueError, match="n_events"):
        sim1d.simulate(chain, n_events=0)
    with pytest.raises(TypeError, match="law"):
        sim1d.simulate(chain, law="coulomb")


# ----------------------------------------------------------------- CLI and plots
def _cli(argv):
    import argparse
    parser = argparse.ArgumentParser()
    theory_cli.add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["theory", *argv])


def test_theory_command_json(capsys):
    assert theory_cli.main(_cli(["--model", "large-l", "--L", "4", "--p-ext", "0.004",
                                 "0.012", "--json"])) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["p_ext"] for r in rows] == [0.004, 0.012]
    # the default preset is the corrected one
    assert rows[1]["area_c"] == pytest.approx(large_l.critical_area(0.012, 4.0,
                                                                    params=CORRECTED))
    assert rows[1]["mu_m_asymptotic"] == pytest.approx(
        large_l.mu_m_asymptotic(0.012, 4.0, params=CORRECTED))
    assert rows[1]["area_c"] != pytest.approx(large_l.critical_area(0.012, 4.0), rel=1e-3)


def test_theory_command_table_simulate_and_plot(capsys, tmp_path):
    out = tmp_path / "theory.png"
    paper = tmp_path / "fig2_3.png"
    assert theory_cli.main(_cli(["--model", "large-w", "--W", "2", "--p-ext", "0.001", "0.02",
                                 "--simulate", "--dx", "0.1", "--plot", str(out),
                                 "--paper-figure", str(paper)])) == 0
    text = capsys.readouterr().out
    assert "whole interface slips" in text and "sim mu_M" in text
    assert out.stat().st_size > 1000 and paper.stat().st_size > 1000


def test_a_1d_run_that_never_slips_stops_at_u_end(capsys):
    """Catches a --simulate run without a bound: with the corrected parameters the large-W
    chain at W/H = 2, P_ext/E = 0.001 slides steadily below v_c and never makes an event (it
    ran on towards t = 1e7, gigabytes of records)."""
    assert theory_cli.main(_cli(["--model", "large-w", "--W", "2", "--p-ext", "0.001",
                                 "--simulate", "--dx", "0.1", "--u-end", "0.05",
                                 "--json"])) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row["sim_stopped"] == "u_end or t_end" and "sim_mu_m" not in row
    with pytest.raises(ValueError, match="--u-end"):
        theory_cli.main(_cli(["--simulate", "--u-end", "0"]))


def test_theory_command_otsuki_columns(capsys):
    theory_cli.main(_cli(["--model", "otsuki2013", "--L", "2", "--p-ext", "0.012"]))
    text = capsys.readouterr().out
    assert "A_c limit" in text and "force bal." in text


@pytest.mark.parametrize("argv, match", [(["--alpha-a", "0"], "--alpha-a"),
                                         (["--alpha-b", "-1"], "--alpha-b"),
                                         (["--alpha-2013", "nan"], "--alpha-2013"),
                                         (["--p-ext", "-0.01"], "p_ext"),
                                         (["--L", "0"], "L")])
def test_theory_command_bad_values(argv, match):
    with pytest.raises(ValueError, match=match):
        theory_cli.main(_cli(argv))


def test_figures(tmp_path):
    plots.theory_figure(tmp_path / "fig2_3.png",
                        sim_points={("large-l", 4.0): [(0.012, 0.156, 0.21)]})
    plots.otsuki_figure(tmp_path / "s3.png")
    run = sim1d.run_model("large-l", 0.02, 2.0, dx=0.1)
    plots.run_figure(run, tmp_path / "run.png")
    for name in ("fig2_3.png", "s3.png", "run.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_arrested_events_are_told_from_bulk_slips():
    """Catches a 1D event analysis that calls every slip event bulk: at L/H = 3, P_ext/E =
    0.007 the first two events stop before the far end (an independent 1D code: slip area
    0.65 and 0.94 of the interface, F_T/F_N falling only to 0.14) and only the third slides
    the whole interface. dx = 0.1 keeps it under a second; the areas are within 0.03 of the
    dx = 1/40 values (slow test)."""
    run = sim1d.run_model("large-l", 0.007, 3.0, dx=0.1, n_events=3)
    assert [e.bulk for e in run.events] == [False, False, True]
    assert run.events[0].max_area == pytest.approx(0.65, abs=0.03)
    assert run.events[1].max_area == pytest.approx(0.94, abs=0.03)
    assert run.events[2].max_area == pytest.approx(1.0, abs=1e-9)
    # an arrested event does not bring F_T/F_N down to mu_K = 0.1; a bulk slip does
    assert all(e.ratio_after > 0.13 for e in run.events[:2])
    assert run.events[2].ratio_after < 0.1
    assert run.first is run.events[0] and run.first_bulk is run.events[2]
    assert "1 of them bulk" in run.stopped


def test_theory_command_reports_first_event_and_first_bulk_apart(capsys):
    """Catches ``skfric theory --simulate`` reporting an arrested first event as the bulk
    slip's mu_M (the 2023 text's parameters: arrested, arrested, then bulk)."""
    assert theory_cli.main(_cli(["--model", "large-l", "--L", "3", "--p-ext", "0.007",
                                 "--simulate", "--dx", "0.1", "--stop-after-events", "3",
                                 "--preset", "iwashita2023", "--json"])) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row["sim_bulk"] is False and row["sim_bulk_cycles"] == [False, False, True]
    assert row["sim_mu_m"] == row["sim_mu_m_cycles"][0]
    assert row["sim_mu_m_first_bulk"] == row["sim_mu_m_cycles"][2] > row["sim_mu_m"]

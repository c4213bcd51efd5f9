"""Figures and ``skfric figures``: every promised file from a stored small run."""

import argparse
import csv
import json

import numpy as np
import pytest

from skfric import Result, events, figures
from skfric.cli import figures as figures_cli
from skfric.analysis import large_l

from test_events import stick_slip_result

PER_RUN_WITH_SNAPSHOTS = ("fig2a", "fig3b", "fig3a", "fig5", "figS12")
PER_RUN = ("fig2a", "fig3b")
COLLECTIVE = ("fig2b", "fig2c", "fig3c", "fig3d", "fig4", "figS3", "cycles")


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """The shared H/4 run stored twice: with its snapshots, and without (``bare``)."""
    root = tmp_path_factory.mktemp("runs")
    r = stick_slip_result()
    r.save(root / "withsnap")
    Result(summary=r.summary, series=r.series,
           interface={k: r.interface[k] for k in ("x", "y", "area")}).save(root / "nested" / "bare")
    return root, r


def _figures(argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    figures_cli.add_parser(sub)
    return figures_cli.main(parser.parse_args(["figures", *argv]))


def test_skfric_figures_writes_every_promised_file(stored, tmp_path, capsys):
    root, r = stored
    out = tmp_path / "figs"
    assert _figures(["--from", str(root), "--out", str(out), "--pyvista", "--animate",
                     "--animate-every", "60"]) == 0
    expected = {f"map_withsnap_{field}.png" for field in ("slip", "fric_over_p", "p")}
    expected.add("anim_withsnap.gif")
    for fmt in ("png", "pdf"):
        expected |= {f"{name}_withsnap.{fmt}" for name in PER_RUN_WITH_SNAPSHOTS}
        expected |= {f"{name}_nested__bare.{fmt}" for name in PER_RUN}
        expected |= {f"{name}.{fmt}" for name in COLLECTIVE}
    manifest = json.loads((out / "figures.json").read_text())
    written = {p.split("/")[-1] for p in manifest["files"]}
    assert written == expected
    for name in expected:
        assert (out / name).stat().st_size > 5000, name
    # the bare run gets the --snapshot-u values that would give its maps
    text = capsys.readouterr().out
    assert "nested__bare: no snapshot at the records of U_1..U_4" in text
    assert "for exact maps rerun with --snapshot-u" in text
    sugg = manifest["snapshot_suggestions"]
    t = events.snapshot_targets(events.analyse(r))
    du = r.summary["params"]["geometry"]["dx"] / 5000
    # a run with snapshots gets them too unless one lies on each target's own record
    # (its snapshots are 1e-4 apart, its records du)
    missed = any(np.abs(np.asarray(r.interface["U"]) - u).min() > du / 2 for u in t.values())
    assert set(sugg) == ({"nested__bare", "withsnap"} if missed else {"nested__bare"})
    for key, u in t.items():
        assert sugg["nested__bare"][key] == pytest.approx(u - du / 2, rel=1e-12)
    # the table holds the event analysis' numbers
    rows = list(csv.DictReader((out / "runs.csv").open()))
    a = events.analyse(r)
    assert [row["run"] for row in rows] == ["nested__bare", "withsnap"]
    for row in rows:
        assert float(row["mu_M"]) == pytest.approx(a.stationary.mu_m, rel=1e-12)
        assert float(row["A_c/A_0"]) == pytest.approx(a.stationary.area_c, rel=1e-12)
        assert row["stationary"] == "True"


def test_a_result_folder_is_its_own_collection(stored):
    root, _ = stored
    assert figures_cli.find_runs(root / "withsnap") == [root / "withsnap"]
    assert figures_cli.find_runs(root) == [root / "nested" / "bare", root / "withsnap"]


@pytest.mark.parametrize("argv, name", [(["--from", "/nonexistent"], "--from"),
                                        (["--alpha-a", "-1"], "--alpha-a"),
                                        (["--formats", "gif"], "--formats")])
def test_bad_arguments_name_the_option(stored, tmp_path, argv, name):
    root, _ = stored
    base = ["--from", str(root), "--out", str(tmp_path)]
    with pytest.raises(ValueError, match=name):
        _figures(base + argv)


def test_model_params_follow_the_run_and_theory_is_the_papers(stored):
    _, r = stored
    mp = figures.model_params(r.summary["params"])
    p = r.summary["params"]
    assert mp.v_c == p["law"]["v_c"] and mp.eta1 == p["material"]["eta1"]
    assert mp.ve_over_vrod == pytest.approx(0.025)
    # at this pressure the large-L model gives a precursor shorter than L = 4 H
    mu = large_l.mu_m(0.012, 4.0, figures.ALPHA_A, mp)
    assert mp.mu_k < mu < mp.mu_s


def test_plot_ratio_keeps_its_signature(stored, tmp_path):
    _, r = stored
    path = figures.plot_ratio(r, tmp_path / "ratio.png", title="t")
    assert path.suffix == ".png" and path.stat().st_size > 5000
    assert not (tmp_path / "ratio.pdf").exists()


def test_map_targets_pick_the_nearest_snapshots(stored):
    _, r = stored
    t = list(events.snapshot_targets(events.analyse(r)).values())
    idx = figures.pick_snapshots(r, t)
    U = r.interface["U"]
    for k, u in zip(idx, t):
        assert np.abs(U[k] - u) == np.abs(U - u).min()


def test_a_summary_alone_counts_in_the_collective_figures_as_the_full_run(stored, tmp_path):
    """Catches a kept case (summary.json without its series, as the campaign keeps them)
    that is skipped, or whose point differs from the full run's: the summary's recorded
    events must give the same mu_M, A_c/A_0 and spread as the analysis of the series."""
    _, r = stored
    kept = tmp_path / "kept" / "cases" / "a"
    kept.mkdir(parents=True)
    (kept / "summary.json").write_text(json.dumps(r.summary))
    assert figures_cli.find_runs(tmp_path / "kept") == [kept]
    full, alone = figures.run_point(r), figures.kept_point(r.summary)
    for name in ("mu_m", "area_c", "mu_m_std", "area_c_std"):
        assert getattr(alone, name) == pytest.approx(getattr(full, name), rel=1e-12), name
    assert (alone.stationary, alone.family) == (full.stationary, full.family)
    out = tmp_path / "figs"
    assert _figures(["--from", str(tmp_path / "kept"), "--out", str(out),
                     "--formats", "png"]) == 0
    assert {f.name for f in out.glob("*.png")} == {f"{n}.png" for n in COLLECTIVE}
    row, = csv.DictReader((out / "runs.csv").open())
    assert float(row["mu_M"]) == pytest.approx(full.mu_m, rel=1e-12)
    assert int(row["n_bulk"]) == len(events.analyse(r).bulk)
    with pytest.raises(ValueError, match="--drop"):
        _figures(["--from", str(tmp_path / "kept"), "--out", str(out), "--drop", "0.5"])


def test_several_sources_give_their_runs_together_each_once(stored, tmp_path):
    """Catches --from taking only its last folder (two campaign families in one Fig. 2(c)),
    a run counted twice where the sources overlap, or tags that collide between sources
    (both families here have a case named "a")."""
    _, r = stored
    for family in ("W", "L"):
        kept = tmp_path / family / "cases" / "a"
        kept.mkdir(parents=True)
        (kept / "summary.json").write_text(json.dumps(r.summary))
    out = tmp_path / "figs"
    assert _figures(["--from", str(tmp_path / "W"), str(tmp_path / "L"),
                     str(tmp_path / "L" / "cases" / "a"), "--out", str(out),
                     "--formats", "png"]) == 0
    tags = [row["run"] for row in csv.DictReader((out / "runs.csv").open())]
    assert tags == ["W__cases__a", "L__cases__a"]


def _with_params(r, **changes):
    """The run ``r`` with its recorded parameters changed (``"geometry.dx": 0.125``)."""
    summary = json.loads(json.dumps(r.summary))
    for path, value in changes.items():
        part, name = path.split(".")
        summary["params"][part][name] = value
    return Result(summary=summary, series=r.series,
                  interface={k: r.interface[k] for k in ("x", "y", "area")})


def test_a_case_at_two_mesh_sizes_gets_one_figure_of_both(stored, tmp_path):
    """Catches a resolution figure that groups runs of different physics (another P_ext),
    misses a pair whose rod is given once as its default and once as its value, or is
    drawn for a case run at one dx only."""
    _, r = stored
    g = r.summary["params"]["geometry"]
    runs = {"coarse": r, "fine": _with_params(r, **{"geometry.dx": g["dx"] / 2}),
            "other_p": _with_params(r, **{"loading.p_ext": 0.004}),
            "other_p_fine": _with_params(r, **{"loading.p_ext": 0.004,
                                               "geometry.dx": g["dx"] / 2})}
    assert r.summary["params"]["loading"]["rod_x"] is None
    runs["fine"] = _with_params(runs["fine"], **{"loading.rod_x": 0.5 * g["W"]})
    for name, run in runs.items():
        run.save(tmp_path / "runs" / name)
    out = tmp_path / "figs"
    assert _figures(["--from", str(tmp_path / "runs"), "--out", str(out),
                     "--formats", "png"]) == 0
    written = sorted(p.name for p in out.glob("fig2a_dx_*"))
    assert written == ["fig2a_dx_coarse.png", "fig2a_dx_other_p.png"]
    assert (out / "fig2a_dx_coarse.png").stat().st_size > 5000
    # a single run is no comparison
    (tmp_path / "alone").mkdir()
    r.save(tmp_path / "alone" / "coarse")
    assert _figures(["--from", str(tmp_path / "alone"), "--out", str(tmp_path / "f1"),
                     "--formats", "png"]) == 0
    assert not list((tmp_path / "f1").glob("fig2a_dx_*"))


def test_a_lifted_node_is_white_in_the_slip_map_and_the_map_has_its_key():
    """Catches a slip map that paints lifted nodes (p = 0) as stuck: they are in no contact,
    and the sigma/p map beside it leaves them white. The key names the three states."""
    import matplotlib.pyplot as plt
    summary = {"params": {"geometry": {"L": 1.0, "W": 1.0, "H": 1.0}}}
    interface = {"x": np.array([0.0, 1.0, 0.0, 1.0]), "y": np.array([0.0, 0.0, 1.0, 1.0]),
                 "p": np.array([[0.0, 0.01, 0.01, 0.01]]),
                 "slip": np.array([[True, True, False, False]])}
    fig, ax = plt.subplots()
    im = figures._map(ax, Result(summary=summary, series={}, interface=interface), "slip", 0,
                      "viridis", 0, 1, 1.0)
    shown = im.get_array()
    assert shown.mask.ravel().tolist() == [True, False, False, False]
    assert shown.ravel()[1:].tolist() == [1.0, 0.0, 0.0]
    figures._slip_legend(fig)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        r"slipping ($v > v_\mathrm{e}$)", "stuck", "lifted ($p = 0$)"]
    plt.close(fig)


def test_the_2013_alpha_is_fitted_to_the_runs_the_paper_fitted_it_to(stored):
    """The paper fits alpha to L/H = 2 (W/H = 1) at P_ext/E > 0.01. Catches a fit over the
    wrong runs, the wrong model or the wrong size (W for L): two such runs whose mu_M is the
    2013 model's at alpha = 0.03 give back 0.03, and runs far off the model at another L/H,
    at P_ext/E <= 0.01 or at W/H = 2 do not move it."""
    import dataclasses
    from skfric.analysis import otsuki2013
    _, r = stored
    base = figures.run_point(r)
    mp = figures.model_params(r.summary["params"])

    def run(L, W, p, mu_m=None):
        mu = float(otsuki2013.mu_m(p, L * base.H, 0.03, mp)) if mu_m is None else mu_m
        return dataclasses.replace(base, L=L * base.H, W=W * base.H, p_ext=p, mu_m=mu)

    made = [run(2, 1, 0.012), run(2, 1, 0.016)]
    strays = [run(4, 1, 0.012, 0.1), run(2, 1, 0.008, 0.1), run(2, 1, 0.01, 0.1),
              run(2, 2, 0.012, 0.1)]
    fit = figures.fit_alpha_2013([*made, *strays])
    assert fit.alpha == pytest.approx(0.03, rel=1e-5) and fit.at_bound is None
    assert fit.residuals.size == 2
    assert figures.fit_alpha_2013(strays[:2]) is None


def test_a_2013_alpha_at_the_end_of_the_fit_interval_is_reported_as_such(stored):
    """A run far below the 2013 model at any alpha pulls the fit to the lower end of its
    interval: skfric figures says the run does not determine alpha, in its log and its
    manifest, instead of printing the end as a fitted value."""
    import dataclasses
    from skfric.cli.figures import _alpha_2013
    _, r = stored
    base = figures.run_point(r)
    low = [dataclasses.replace(base, L=2 * base.H, W=base.H, p_ext=0.012, mu_m=0.1)]
    lines = []
    got = _alpha_2013(low, "fit", lines.append)
    assert got["fitted"] and got["at_bound"] == "lower"
    assert got["alpha"] == pytest.approx(1e-4, rel=1e-6)
    assert any("lower end" in line and "do not determine" in line for line in lines)


def test_bulk_cycles_are_the_bulk_slips_in_order_with_the_stationary_ones_marked(stored):
    """The data of the ``cycles`` figure: arrested events left out, and the slips marked
    stationary exactly those the stationary means are over."""
    summary = {"events": [{"bulk": True, "cycle": 0, "mu_m": 0.30},
                          {"bulk": False, "cycle": 1, "mu_m": 0.20},
                          {"bulk": True, "cycle": 2, "mu_m": 0.33},
                          {"bulk": True, "cycle": 3, "mu_m": 0.34}],
               "stationary_cycles": [2, 3]}
    mu, averaged = figures.bulk_cycles(summary)
    np.testing.assert_array_equal(mu, [0.30, 0.33, 0.34])
    np.testing.assert_array_equal(averaged, [False, True, True])
    _, r = stored
    mu, averaged = figures.bulk_cycles(r.summary)
    assert list(mu) == r.summary["mu_m_bulk"]
    assert averaged.sum() == len(r.summary["stationary_cycles"])

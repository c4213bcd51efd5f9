"""``skfric sweep`` through ``skfric.cli.main``: list syntax, checks before any work, reruns
with changed settings (stale folders refused, a larger u_end extended), failed cases."""

import json
import shutil

import numpy as np
import pytest

from skfric import cli, sweep
from skfric.cli import sweep as sweep_cli
from skfric.sweep import Case

pytest.importorskip("distributed")

# a 0.5 x 0.5 x 1 box at dx = H/10 (1,188 DOFs): about 20,000 steps, a second or two per case
TINY = ["--L", "0.5", "--W", "0.5", "--dx", "0.1", "--u-end", "0.0002"]
QUIET = ["--quiet", "--workers", "1", "--threads-per-case", "1"]


def _sweep(out, *flags):
    """``skfric sweep --out OUT FLAGS``; the exit status (an argparse exit counts too)."""
    try:
        return cli.main(["sweep", "--out", str(out), *flags, *QUIET])
    except SystemExit as stop:
        return stop.code


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def _series(folder):
    with np.load(folder / "timeseries.npz") as f:
        return {k: f[k] for k in f.files}


def _parse(*flags):
    import argparse
    parser = argparse.ArgumentParser()
    sweep_cli.add_parser(parser.add_subparsers())
    return parser.parse_args(["sweep", "--out", "unused", *flags])


@pytest.fixture(scope="module")
def completed(tmp_path_factory):
    """A sweep folder with one completed default-named case of the TINY settings."""
    out = tmp_path_factory.mktemp("sweep") / "done"
    assert _sweep(out, *TINY) == 0
    assert _summary(out / "cases" / "default")["status"] == "completed"
    return out


@pytest.fixture
def copy(completed, tmp_path):
    """A private copy of the completed sweep folder."""
    return shutil.copytree(completed, tmp_path / "copy")


def _stamps(out):
    return {p: p.stat().st_mtime_ns for p in (out / "cases").rglob("*") if p.is_file()}


def test_list_flags_take_spaces_and_commas_and_laws_take_spaces():
    """Catches the old list syntax: commas only, and laws separated by ';' (so that a law
    spec, which has commas, could not share the syntax of the other flags)."""
    spaced = sweep_cli.cases_from_args(_parse("--p-ext", "0.004", "0.012", "--W", "1,2"))
    commas = sweep_cli.cases_from_args(_parse("--p-ext", "0.004,0.012", "--W", "1", "2"))
    assert spaced == commas
    assert [c.name for c in spaced] == ["W1_P0.004", "W1_P0.012", "W2_P0.004", "W2_P0.012"]
    laws = sweep_cli.cases_from_args(
        _parse("--law", "coulomb", "velocity-weakening:mu_s=0.4,v_c=1e-3"))
    assert [c.settings["law"] for c in laws] == ["coulomb", "velocity-weakening:mu_s=0.4,v_c=1e-3"]


def test_order_runs_every_shape_at_the_lowest_pressure_first(tmp_path):
    """Catches --order renaming the cases (a campaign run by pressure would no longer find
    its folders) or being ignored: the names stay those of the grid, and one worker runs
    the cases in the order asked (their summaries are written one after the other)."""
    grid_order = sweep_cli.cases_from_args(_parse("--W", "0.5", "0.6", "--p-ext", "0.004",
                                                  "0.002"))
    by_p = sweep_cli.cases_from_args(_parse("--W", "0.5", "0.6", "--p-ext", "0.004",
                                            "0.002", "--order", "p_ext"))
    assert sorted(c.name for c in by_p) == sorted(c.name for c in grid_order)
    assert [c.name for c in by_p] == ["W0.5_P0.002", "W0.6_P0.002", "W0.5_P0.004",
                                      "W0.6_P0.004"]
    out = tmp_path / "sweep"
    assert _sweep(out, *TINY, "--W", "0.5", "0.6", "--p-ext", "0.004", "0.002",
                  "--order", "p-ext") == 0
    written = sorted((out / "cases").iterdir(),
                     key=lambda f: (f / "summary.json").stat().st_mtime_ns)
    assert [f.name for f in written] == [c.name for c in by_p]


def test_order_by_a_setting_the_sweep_does_not_set_exits_2(tmp_path, capsys):
    assert _sweep(tmp_path / "sweep", *TINY, "--order", "rod_side") == 2
    err = capsys.readouterr().err
    assert "--order rod_side" in err and "not a setting of this sweep" in err
    assert not (tmp_path / "sweep").exists()


def test_a_setting_not_given_keeps_the_presets_default():
    """Catches defaults copied into the sweep's flags (they drifted from the preset's, e.g.
    u_end): a setting not on the command line is not passed at all."""
    from skfric import presets
    (case,) = sweep_cli.cases_from_args(_parse())
    assert case.settings == {}
    assert case.params().to_dict() == presets.preset().to_dict()
    (case,) = sweep_cli.cases_from_args(_parse("--preset", "iwashita2023-corrected"))
    assert case.params().to_dict() == presets.preset("iwashita2023-corrected").to_dict()


@pytest.mark.parametrize("flags, words", [
    (["--integrator", "implicitt"], ["--integrator implicitt", "integrator = 'implicitt'"]),
    (["--L", "1", "--dx", "0.3"], ["--dx 0.3", "L / dx"]),
    (["--p-ext", "0.004", "-0.01"], ["--p-ext -0.01", "p_ext"]),
    (["--law", "coulomb", "coulomb:mu_q=1"], ["--law coulomb:mu_q=1", "mu_q"]),
    (["--p-ext", "0.004", "x"], ["--p-ext", "float"]),
])
def test_an_invalid_value_exits_2_before_any_case_runs(tmp_path, capsys, flags, words):
    """Catches sweep values checked only inside a worker: the sweep used to start, run the
    valid cases and record the invalid one as failed. Now it exits 2 at once, naming the
    flag and the value, and writes nothing."""
    out = tmp_path / "sweep"
    assert _sweep(out, *TINY, *flags) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert not out.exists()


def test_a_rerun_with_another_p_ext_is_refused_then_recomputed(tmp_path, capsys):
    """Catches a stale result reported as completed: the folder is named by the settings that
    vary, so a rerun with another single-valued --p-ext used to say "completed" (and write
    p_ext = 0.01 to sweep.csv) for the folder of the 0.006 run."""
    out = tmp_path / "sweep"
    assert _sweep(out, *TINY, "--p-ext", "0.006") == 0
    folder = out / "cases" / "default"
    before = _stamps(out)

    assert _sweep(out, *TINY, "--p-ext", "0.01") == 2
    err = capsys.readouterr().err
    assert "default: p_ext stored 0.006, asked 0.01" in err
    assert "--recompute" in err and "--out" in err
    assert _stamps(out) == before  # refused before any change

    assert _sweep(out, *TINY, "--p-ext", "0.01", "--recompute") == 0
    assert _summary(folder)["params"]["loading"]["p_ext"] == 0.01
    assert _summary(folder)["resumed_from"] is None  # computed again, not resumed
    record = json.loads((folder / "case.json").read_text())
    assert record["params"]["loading"]["p_ext"] == 0.01
    assert record["key"] == Case("default", record["settings"]).key()
    (row,) = sweep.read_table(out / "sweep.csv")
    assert row["status"] == "completed" and float(row["p_ext"]) == 0.01


@pytest.mark.parametrize("flags, difference", [
    (["--dx", "0.05"], "dx stored 0.1, asked 0.05"),
    (["--law", "coulomb"], "law.name stored 'velocity-weakening', asked 'coulomb'"),
    (["--preset", "iwashita2023"], "material.eta1 stored 1.41, asked 2.0"),
])
def test_a_rerun_with_another_setting_is_refused(copy, capsys, flags, difference):
    """Catches a changed single-valued setting (--dx, --law, --preset) that left the case
    folder's name alone and so reported the old run as the new one."""
    before = _stamps(copy)
    assert _sweep(copy, *TINY, *flags) == 2
    assert difference in capsys.readouterr().err
    assert _stamps(copy) == before


def test_snapshots_a_completed_run_passed_are_refused(copy, capsys):
    """Catches a rerun asking for snapshots inside a completed run that took none: a resume
    adds snapshots only after its end, so the run cannot be reported as covering them."""
    assert _sweep(copy, *TINY, "--snapshot-du", "0.0001") == 2
    err = capsys.readouterr().err
    assert "snapshot_u: the stored run passed U = 0.0001, 0.0002 without a snapshot" in err


def test_a_folder_of_an_earlier_skfric_is_refused(copy, capsys):
    """Catches folders without a settings key (written before case.json had one) taken as
    completed whatever they hold."""
    folder = copy / "cases" / "default"
    (folder / "case.json").write_text(json.dumps({"name": "default", "settings": {}}))
    assert _sweep(copy, *TINY) == 2
    err = capsys.readouterr().err
    assert "earlier skfric" in err and "--recompute" in err


def test_a_larger_u_end_extends_the_completed_case(copy):
    """Catches a larger --u-end that either recomputed the case from scratch or was refused as
    stale: the completed run resumes from its final checkpoint and goes on, keeping its record."""
    folder = copy / "cases" / "default"
    first, series0 = _summary(folder), _series(folder)
    flags = [f if f != "0.0002" else "0.0004" for f in TINY]
    assert _sweep(copy, *flags) == 0
    second, series1 = _summary(folder), _series(folder)
    assert second["status"] == "completed" and second["resumed_from"] is not None
    assert second["steps"] > first["steps"] and second["params"]["u_end"] == 0.0004
    n = len(series0["U"])
    assert len(series1["U"]) > n
    for name in series0:
        np.testing.assert_array_equal(series1[name][:n], series0[name], err_msg=name)
    (row,) = sweep.read_table(copy / "sweep.csv")
    assert row["status"] == "completed" and float(row["u_end"]) == 0.0004

    # a smaller u_end is covered by the longer run: nothing runs, nothing is rewritten
    before = _stamps(copy)
    assert _sweep(copy, *TINY) == 0
    assert _stamps(copy) == before


def test_a_failed_case_runs_again_once_its_settings_are_fixed(tmp_path):
    """Catches a failed case that stayed failed after the cause was fixed: a case whose stored
    settings differ from the asked ones holds nothing worth keeping and runs again."""
    out = tmp_path / "sweep"
    assert _sweep(out, *TINY, "--dt", "1") == 1  # above the stability limit of the mesh
    folder = out / "cases" / "default"
    assert "exceeds the stability limit" in json.loads((folder / "failed.json").read_text())[
        "error"]
    before = _stamps(out)
    assert _sweep(out, *TINY, "--dt", "1") == 1  # same settings: still failed, no work
    assert _stamps(out) == before

    assert _sweep(out, *TINY) == 0
    assert not (folder / "failed.json").exists()
    assert _summary(folder)["status"] == "completed"


def test_retry_failed_runs_a_failed_case_of_unchanged_settings(tmp_path):
    """Catches --retry-failed and failed cases of unchanged settings (no test ran them): a
    case recorded as failed by the sweep itself (its worker died too often) stays failed on a
    plain rerun and runs with --retry-failed."""
    out = tmp_path / "sweep"
    (case,) = sweep_cli.cases_from_args(_parse(*TINY))
    folder = out / "cases" / case.name
    # what the sweep writes when a case's worker died more often than --retries allows
    sweep.write_case_record(folder, case, case.params())
    (folder / "failed.json").write_text(json.dumps({"error": "KilledWorker: died 3 times"}))

    assert _sweep(out, *TINY) == 1
    assert sweep.read_table(out / "sweep.csv")[0]["status"] == "failed"
    assert _sweep(out, *TINY, "--retry-failed") == 0
    assert _summary(folder)["status"] == "completed"
    assert not (folder / "failed.json").exists()


def test_a_list_of_laws_runs_one_case_per_law(tmp_path):
    """Catches the law list: each space-separated spec (commas inside) is one case, and each
    case runs with its own law."""
    out = tmp_path / "sweep"
    assert _sweep(out, *TINY, "--law", "coulomb", "velocity-weakening:mu_s=0.4,v_c=1e-3") == 0
    names = sorted(p.name for p in (out / "cases").iterdir())
    assert names == ["law-coulomb", "law-velocity-weakening-mu_s=0.4-v_c=1e-3"]
    law = _summary(out / "cases" / names[1])["params"]["law"]
    assert (law["name"], law["mu_s"], law["v_c"]) == ("velocity-weakening", 0.4, 1e-3)
    assert _summary(out / "cases" / names[0])["params"]["law"]["name"] == "coulomb"


def test_a_sweep_without_the_sweep_extra_names_it(tmp_path, monkeypatch, capsys):
    """Catches a sweep that fails with a bare ImportError (or a traceback) when dask is not
    installed, instead of naming the extra that installs it, or that fails only after
    writing case folders."""
    import sys
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now fails
    with pytest.raises(SystemExit) as exc:
        cli.main(["sweep", "--out", str(tmp_path / "s"), "--L", "0.2", "--W", "0.2",
              "--u-end", "1e-5", "--quiet"])
    assert exc.value.code == 2
    assert "pip install 'skfric[sweep]'" in capsys.readouterr().err
    assert not (tmp_path / "s" / "cases").exists()


def test_sweep_progress_off_a_terminal_is_plain_lines(tmp_path, capsys):
    """Catches a sweep progress bar that writes carriage-return updates into a log."""
    out = tmp_path / "sweep"
    assert cli.main(["sweep", "--out", str(out), *TINY, "--workers", "1",
                     "--threads-per-case", "1"]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("sweep cases: ")]
    assert "\r" not in err and lines and lines[-1].startswith("sweep cases: 1/1")


def test_only_runs_the_named_cases_and_tabulates_the_others(tmp_path, capsys):
    """Catches --only renaming the cases or dropping the others from the table (a campaign
    that runs one case first must keep its family's table whole)."""
    out = tmp_path / "sweep"
    grid = ["--W", "0.5", "0.6"]
    assert _sweep(out, *TINY, *grid, "--only", "W0.6") == 0
    rows = {r["case"]: r["status"] for r in sweep.read_table(out / "sweep.csv")}
    assert rows == {"W0.5": "pending", "W0.6": "completed"}
    assert not (out / "cases" / "W0.5" / "summary.json").exists()
    capsys.readouterr()
    assert _sweep(out, *TINY, *grid, "--only", "W0.7") == 2
    err = capsys.readouterr().err
    assert "only: W0.7 not among this sweep's cases (W0.5, W0.6)" in err


def test_status_reads_the_folder_and_changes_nothing(copy, capsys):
    """Catches a --status that runs, rewrites or deletes anything (it must be safe beside a
    running sweep) or that shows other values than the case's summary."""
    before = _stamps(copy)
    table = (copy / "sweep.csv").read_bytes()
    assert _sweep(copy, *TINY, "--status") == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("default "))
    s = _summary(copy / "cases" / "default")
    assert line.split()[1:5] == ["completed", f"{s['U_end']:.4f}", "/", f"{s['params']['u_end']:g}"]
    assert _stamps(copy) == before and (copy / "sweep.csv").read_bytes() == table


def test_status_tells_a_running_case_from_one_a_killed_worker_left(tmp_path):
    """Catches a stale progress.json (left by a killed worker) shown as a running case, or
    the running case's U, bulk slips and time left not read from it."""
    import time
    case = Case("W0.5", {"W": 0.5, "L": 0.5, "dx": 0.1, "until_stationary": 8})
    folder = tmp_path / "cases" / case.name
    folder.mkdir(parents=True)
    sweep.write_case_record(folder, case, case.params())  # as run_case does before it runs
    written = time.time()
    (folder / "progress.json").write_text(json.dumps(
        {"U": 0.0123, "u_end": 0.01, "left_s": 5400.0, "time": written, "events": 3,
         "mu_m_bulk": [0.21, 0.19], "until_stationary": 8}))
    [fresh] = sweep.status_rows([case], tmp_path, now=written + 10)
    assert (fresh["status"], fresh["U"], fresh["left_s"], fresh["n_bulk"],
            fresh["mu_m_bulk"]) == ("running", 0.0123, 5400.0, 2, [0.21, 0.19])
    [left] = sweep.status_rows([case], tmp_path,
                               now=written + sweep.RUNNING_WITHIN_S + 1)
    assert (left["status"], left["U"], left["left_s"]) == ("pending", 0.0123, None)


def test_status_of_a_folder_that_is_not_there_exits_2(tmp_path, capsys):
    assert _sweep(tmp_path / "none", *TINY, "--status") == 2
    assert "no sweep folder there" in capsys.readouterr().err
    assert not (tmp_path / "none").exists()


def test_status_with_only_shows_those_cases_and_refuses_a_name_not_among_them(tmp_path,
                                                                             capsys):
    """Catches --only being ignored by --status (the whole family printed) or a misspelt
    case name printing nothing instead of an error."""
    out = tmp_path / "sweep"
    out.mkdir()
    grid = ["--W", "0.5", "0.6"]
    assert _sweep(out, *TINY, *grid, "--status", "--only", "W0.6") == 0
    rows = [x.split()[0] for x in capsys.readouterr().out.splitlines()[1:-1]]
    assert rows == ["W0.6"]
    assert _sweep(out, *TINY, *grid, "--status", "--only", "W0.7") == 2
    assert "only: W0.7 not among this sweep's cases (W0.5, W0.6)" in capsys.readouterr().err

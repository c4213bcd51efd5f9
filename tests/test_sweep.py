"""Sweeps on a local dask cluster: completion, fault isolation, worker death, no double work."""

import json
import os
import signal
import time
from pathlib import Path
from types import MethodType, SimpleNamespace

import pytest

from skfric import events, sweep
from skfric.simulation import Simulation
from skfric.sweep import Case, grid

pytest.importorskip("distributed")

# small boxes at dx = H/10 (1,188 and 2,178 DOFs), 2,000 steps per record
FIXED = {"L": 0.5, "dx": 0.1, "u_end": 0.0008}


def test_grid_names_cases_by_the_settings_that_vary():
    cases = grid({"W": [0.5, 1.0], "p_ext": [0.004, 0.006], "L": [0.5]}, fixed={"dx": 0.1})
    assert [c.name for c in cases] == ["W0.5_P0.004", "W0.5_P0.006", "W1_P0.004", "W1_P0.006"]
    assert cases[3].settings == {"dx": 0.1, "W": 1.0, "p_ext": 0.006, "L": 0.5}
    p = cases[3].params()
    assert (p.geometry.W, p.loading.p_ext, p.geometry.L) == (1.0, 0.006, 0.5)


def test_case_settings_are_checked_with_clear_errors():
    with pytest.raises(ValueError, match="unknown sweep setting.*nu"):
        Case("a", {"nu": 0.3}).params()
    with pytest.raises(ValueError, match="p_ext"):
        Case("a", {"p_ext": -1.0}).params()
    with pytest.raises(ValueError, match="snapshot_du"):
        Case("a", {"snapshot_du": 0.0}).params()
    snaps = Case("a", {"u_end": 1e-3, "snapshot_du": 2.5e-4}).params().snapshot_u
    assert snaps == pytest.approx((2.5e-4, 5e-4, 7.5e-4, 1e-3))
    with pytest.raises(ValueError, match="retries"):
        sweep.run_sweep([], "unused", retries=-1)


def _kill_a_worker_with_a_checkpoint(root, killed):
    """on_started hook: SIGKILL the worker of the first case that has written a checkpoint."""
    def hook(client):
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            for folder in sorted((root / "cases").glob("*")):
                ckpts = list((folder / "checkpoints").glob("ckpt-*.npz"))
                progress = folder / "progress.json"
                if ckpts and progress.exists() and not (folder / "summary.json").exists():
                    try:
                        pid = json.loads(progress.read_text())["pid"]
                    except (OSError, ValueError):
                        continue
                    os.kill(pid, signal.SIGKILL)
                    killed.append(folder.name)
                    return
            time.sleep(0.05)
    return hook


def test_sweep_survives_a_killed_worker_isolates_a_bad_case_and_never_works_twice(tmp_path):
    cases = grid({"W": [0.5, 1.0], "p_ext": [0.004, 0.006]}, fixed=FIXED)
    # valid parameters, but a time step above the stability limit of its mesh: it fails on
    # its worker, once the mesh is built
    cases.append(Case("unstable", {**FIXED, "W": 0.5, "dt": 1.0}))
    killed = []
    rows = sweep.run_sweep(cases, tmp_path, workers=2, checkpoint_every_steps=4000,
                           progress=False,
                           on_started=_kill_a_worker_with_a_checkpoint(tmp_path, killed))
    by_name = {r["case"]: r for r in rows}
    assert killed, "no worker was killed"
    for case in cases[:4]:
        assert by_name[case.name]["status"] == "completed", by_name[case.name]
    assert by_name["unstable"]["status"] == "failed"
    assert "dt = 1 exceeds the stability limit" in by_name["unstable"]["error"]
    # the killed case went on from its checkpoint, not from the start
    summary = json.loads((tmp_path / "cases" / killed[0] / "summary.json").read_text())
    assert summary["resumed_from"] is not None and by_name[killed[0]]["resumed"] is True

    # the table matches the per-case summary files
    table = {r["case"]: r for r in sweep.read_table(tmp_path / "sweep.csv")}
    assert set(table) == set(by_name)
    for case in cases[:4]:
        s = json.loads((tmp_path / "cases" / case.name / "summary.json").read_text())
        assert int(table[case.name]["steps"]) == s["steps"]
        assert float(table[case.name]["wall_s"]) == s["wall_s"]
        assert float(table[case.name]["p_ext"]) == s["params"]["loading"]["p_ext"]

    # the same sweep again: nothing runs, nothing is rewritten
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "cases").rglob("summary.json")}
    again = sweep.run_sweep(cases, tmp_path, workers=2, progress=False,
                            on_started=lambda client: pytest.fail("a cluster was started"))
    assert again == rows
    assert stamps == {p: p.stat().st_mtime_ns for p in (tmp_path / "cases").rglob("summary.json")}

    # the table feeds skfric figures: its completed cases, by folder or by the csv itself
    from skfric.cli import figures as figures_cli
    completed = [tmp_path / "cases" / c.name for c in cases[:4]]
    assert figures_cli.find_runs(tmp_path) == completed
    assert figures_cli.find_runs(tmp_path / "sweep.csv") == completed
    assert figures_cli._tag(completed[0], tmp_path) == cases[0].name


def test_the_key_covers_every_setting_but_the_extendable_ones():
    """Catches a case keyed on its folder name only (the settings that vary): every setting
    changes the key, except u_end, stop_after_events and snapshots, which a resume extends,
    and a rod given as its default (rod_side None and 0.1 H were once two keys, so a case
    copied between the W family and the rod family was stale)."""
    base = {"L": 0.5, "dx": 0.1}
    key = Case("a", base).key()
    assert Case("other-name", base).key() == key
    # the rod's default side is the value it stands for (0.1 H)
    for same in ({"u_end": 0.5}, {"stop_after_events": 2}, {"snapshot_du": 1e-3},
                 {"rod_side": 0.1}):
        assert Case("a", {**base, **same}).key() == key, same
    for changed in ({"p_ext": 0.01}, {"dx": 0.05}, {"law": "coulomb"}, {"W": 1.0},
                    {"preset": "iwashita2023"}, {"record_du": 1e-4}, {"rod_side": 0.2}):
        assert Case("a", {**base, **changed}).key() != key, changed
    assert sweep.differences(Case("a", base).params().to_dict(),
                             Case("a", {**base, "p_ext": 0.01}).params().to_dict()) == [
        ("p_ext", 0.006, 0.01)]
    assert sweep.differences(Case("a", base).params().to_dict(),
                             Case("a", {**base, "rod_side": 0.2}).params().to_dict()) == [
        ("rod_side", 0.1, 0.2)]


def test_an_invalid_case_stops_the_sweep_before_any_work(tmp_path):
    """Catches invalid settings found only on a worker: run_sweep raises at once, naming the
    case and the setting, and writes nothing."""
    cases = [Case("good", FIXED), Case("bad", {**FIXED, "p_ext": -0.006})]
    with pytest.raises(ValueError, match="invalid sweep case bad.*p_ext"):
        sweep.run_sweep(cases, tmp_path / "sweep", workers=1, progress=False)
    assert not (tmp_path / "sweep").exists()


def test_a_stopped_sweep_stops_its_running_case_at_a_checkpoint_and_resumes_it(tmp_path):
    """Catches a SIGTERM (a batch system's stop, a session's end) that loses what the
    running cases computed since their last periodic checkpoint: the sweep exits 130, the
    case has its interrupted record and a checkpoint of its last step, the table says
    ``unfinished``, and the same command finishes it as an uninterrupted run would have."""
    import subprocess
    import sys

    import numpy as np

    from skfric import checkpoint
    from skfric.results import Result

    command = [sys.executable, "-m", "skfric.cli", "sweep", "--out", str(tmp_path / "grid"),
               "--L", "0.5", "--W", "0.5", "--p-ext", "0.004", "--dx", "0.1",
               "--u-end", "0.0008", "--checkpoint-every", "4000", "--checkpoint-every-s", "0",
               "--workers", "1", "--threads-per-case", "1", "--quiet"]
    folder = tmp_path / "grid" / "cases" / "default"  # the one case: nothing varies
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while not (list((folder / "checkpoints").glob("ckpt-*.npz"))
                   and (folder / "progress.json").exists()) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stdout.read().decode()
            time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        out = proc.communicate(timeout=120)[0].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out
    assert "the same command resumes them" in out
    stopped = Result.load(folder).summary
    assert stopped["status"] == "interrupted"
    assert checkpoint.latest(folder / "checkpoints")["meta"]["steps"] == stopped["steps"]
    assert not (tmp_path / "grid" / sweep.STOP_FILE).exists()
    assert sweep.read_table(tmp_path / "grid" / "sweep.csv")[0]["status"] == "unfinished"

    assert subprocess.run(command, capture_output=True, timeout=300).returncode == 0
    done = Result.load(folder)
    assert done.summary["status"] == "completed" and done.summary["resumed_from"] is not None
    reference = Case("default", {**FIXED, "W": 0.5, "p_ext": 0.004})
    sweep.run_case(reference, tmp_path / "reference", checkpoint_every_steps=4000)
    expected = Result.load(tmp_path / "reference" / "cases" / "default")
    for name in expected.series:
        np.testing.assert_array_equal(done.series[name], expected.series[name], err_msg=name)


def _stub_run(u, u_end, until_stationary, finished_events):
    """What :class:`sweep.ProgressFile` reads of a running simulation, at ``U = u``, with
    the simulation's own estimate of where it ends."""
    loop = SimpleNamespace(rod_displacement=u, steps=0, friction_force=1.0)
    sim = SimpleNamespace(loop=loop, f_n=4.0, finished_events=finished_events,
                          params=SimpleNamespace(u_end=u_end, until_stationary=until_stationary))
    sim.expected_end = MethodType(Simulation.expected_end, sim)
    return sim


def _progress_after(folder, monkeypatch, sim, u_later, seconds=100.0):
    """``progress.json`` once the run has moved from its ``U`` to ``u_later`` in ``seconds``."""
    clock = [1000.0]
    monkeypatch.setattr(sweep.time, "monotonic", lambda: clock[0])
    observer = sweep.ProgressFile(folder, every_s=0.0)
    observer(sim)
    clock[0] += seconds
    sim.loop.rod_displacement = u_later
    observer(sim)
    return json.loads((Path(folder) / "progress.json").read_text())


def test_the_time_left_of_a_resumed_case_is_from_its_rate_since_the_resume(tmp_path,
                                                                          monkeypatch):
    """Catches a time left taken from ``U / u_end`` over the process's wall time: a case
    resumed at U = 0.3 of u_end = 0.4 that moves 0.01 in 100 s has 0.09 / 0.01 x 100 s
    left, not 0.1 / 0.3 x 100 s."""
    info = _progress_after(tmp_path, monkeypatch, _stub_run(0.3, 0.4, None, ()), 0.31)
    assert info["left_s"] == pytest.approx(900.0) and info["ratio"] == 0.25
    assert "mu_m_bulk" not in info  # no event analysis without until_stationary


def test_the_time_left_of_a_capped_case_is_to_its_expected_last_bulk_slip(tmp_path,
                                                                          monkeypatch):
    """Catches a time left to ``u_end`` for a run that the cap of bulk slips ends far
    earlier (a campaign case: cap 8, ``u_end`` 0.4, cycles of 0.03): bulk peaks at 0.04,
    0.07, 0.10 give a cycle of 0.03 and the eighth slip at 0.10 + 5 x 0.03 = 0.25, so at
    0.01 in U per 100 s, at U = 0.12, (0.25 - 0.12) / 0.01 x 100 s = 1300 s are left."""
    peaks = [SimpleNamespace(U_peak=u, bulk=True, mu_m=0.2) for u in (0.04, 0.07, 0.10)]
    arrested = SimpleNamespace(U_peak=0.085, bulk=False, mu_m=0.19)
    finished = (*peaks[:2], arrested, peaks[2])
    info = _progress_after(tmp_path, monkeypatch, _stub_run(0.11, 0.4, 8, finished), 0.12)
    assert info["left_to"] == "bulk_cap" and info["U_left_to"] == pytest.approx(0.25)
    assert info["left_s"] == pytest.approx(1300.0)
    # where the cap's slip would come after u_end, the time left is to u_end
    info = _progress_after(tmp_path, monkeypatch, _stub_run(0.11, 0.2, 8, finished), 0.12)
    assert info["left_to"] == "u_end" and info["left_s"] == pytest.approx(0.08 / 0.01 * 100)
    # one bulk slip: its U stands for the cycle; none: no estimate of the cap
    assert events.expected_u_of_cap([0.05], 4) == pytest.approx(0.2)
    assert events.expected_u_of_cap([], 4) is None


def test_a_case_run_to_its_first_event_goes_on_when_asked_for_more(tmp_path):
    """What ``--only CASE --stop-after-events 1`` leaves is resumed by the sweep that asks
    for more events (the setting does not change the key), and ends as a run asked for the
    two events from the start did, bit for bit."""
    import numpy as np

    from skfric.results import Result
    base = {"L": 1.0, "W": 1.0, "dx": 0.25, "rod_side": 0.25, "u_end": 0.05}
    first = sweep.run_case(Case("c", {**base, "stop_after_events": 1}), tmp_path / "a")
    assert first["status"] == "completed" and first["n_events"] == 1
    record = {name: (tmp_path / "a" / "cases" / "c" / name).read_bytes()
              for name in ("case.json", "summary.json")}  # what a campaign keeps
    more = Case("c", {**base, "stop_after_events": 2})
    assert sweep.case_state(more, tmp_path / "a").status == "unfinished"
    again = sweep.run_case(more, tmp_path / "a")
    assert again["status"] == "completed" and again["n_events"] == 2 and again["resumed"]
    sweep.run_case(more, tmp_path / "b")
    # the kept record alone (no checkpoints, as on a new machine): the case starts over
    kept = tmp_path / "kept" / "cases" / "c"
    kept.mkdir(parents=True)
    for name, data in record.items():
        (kept / name).write_bytes(data)
    assert sweep.case_state(more, tmp_path / "kept").status == "pending"
    anew = sweep.run_case(more, tmp_path / "kept")
    assert anew["status"] == "completed" and anew["n_events"] == 2 and not anew["resumed"]
    a, b, c = (Result.load(tmp_path / r / "cases" / "c") for r in ("a", "b", "kept"))
    for name in b.series:
        np.testing.assert_array_equal(a.series[name], b.series[name], err_msg=name)
        np.testing.assert_array_equal(c.series[name], b.series[name], err_msg=name)

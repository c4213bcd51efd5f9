"""``until_stationary``: a run ends once its bulk cycles are stationary, or at its cap.

The H/4 block of ``test_events.stick_slip_result`` (P_ext/E = 0.003) has the later bulk
mu_M 0.3631, 0.3666, 0.3665, 0.3657, 0.3668: stationary (by the 0.5 % and no-trend test)
only after its sixth event, so a cap of four stops it first.
"""

import json

import numpy as np
import pytest

from skfric import Simulation
from skfric.checkpoint import Checkpointer
from skfric.sweep import ProgressFile, _covers

from conftest import small_params

PARAMS = small_params(u_end=0.05, p_ext=0.003)


@pytest.fixture(scope="module")
def stationary_folder(tmp_path_factory):
    """Where the stationary run wrote its last checkpoint (its final state)."""
    return tmp_path_factory.mktemp("stationary")


@pytest.fixture(scope="module")
def stationary_run(stationary_folder):
    return Simulation(PARAMS.replace(until_stationary=10)).run(
        threads=1, checkpointer=Checkpointer(stationary_folder, every_steps=10 ** 9))


def test_the_run_stops_once_the_bulk_cycles_are_stationary(stationary_run):
    s = stationary_run.summary
    assert s["stopped_by"] == "stationary" and s["status"] == "completed"
    assert s["stationary"] and s["stationary_cycles"] == [3, 4, 5]
    assert s["n_bulk"] == 6 and s["U_end"] < 0.05
    # it stopped at the first record where the sixth drop was over: the ratio has climbed
    # back by the drop (0.01) from its minimum, and one record earlier it had not
    ratio = stationary_run.series["ratio"]
    after = ratio[stationary_run.series["U"] > s["U_at_mu_m"][-1]]
    assert after[-1] > after.min() + 0.01 >= after[-2]


def test_a_cap_stops_a_run_that_is_not_stationary_yet_and_a_resume_goes_on(
        tmp_path, stationary_run, capsys):
    """The capped run, resumed with a larger cap, is the uncapped run bit for bit."""
    capped = Simulation(PARAMS.replace(until_stationary=4))
    r = capped.run(threads=1, progress=True,
                   checkpointer=Checkpointer(tmp_path, every_steps=10 ** 9))
    assert r.summary["stopped_by"] == "bulk_cap" and r.summary["n_bulk"] == 4
    assert not r.summary["stationary"]
    # the progress line's last state counts the slip that stopped the run
    last = [line for line in capsys.readouterr().err.splitlines() if line.startswith("U:")][-1]
    assert "bulk 4/4" in last, last
    # what a sweep's progress.json shows of a running case: its bulk slips against the cap
    ProgressFile(tmp_path, every_s=0.0)(capped)
    shown = json.loads((tmp_path / "progress.json").read_text())
    assert shown["mu_m_bulk"] == r.summary["mu_m_bulk"] and shown["until_stationary"] == 4
    assert shown["events"] == r.summary["n_events"]
    assert shown["left_s"] is None  # one call: no rate yet
    resumed = Simulation.resume(tmp_path, PARAMS.replace(until_stationary=10)).run(threads=1)
    assert resumed.summary["stopped_by"] == "stationary"
    for name, data in stationary_run.series.items():
        np.testing.assert_array_equal(resumed.series[name], data, err_msg=name)
    with pytest.raises(ValueError, match="until_stationary = 3 .* >= 4"):
        PARAMS.replace(until_stationary=3)


def test_a_run_stopped_at_stationary_cycles_resumes_for_one_more_event(
        stationary_folder, stationary_run):
    """Catches a resume that stops at once because the events of the checkpoint are
    stationary: a stationary cycle could then not be recorded again with snapshots. The
    resumed run goes on to its next event, with the record of the first run unchanged."""
    s = stationary_run.summary
    u_next = s["U_end"] + 0.5 * (s["U_at_mu_m"][-1] - s["U_at_mu_m"][-2])
    more = Simulation.resume(stationary_folder, PARAMS.replace(
        until_stationary=10, snapshot_u=(u_next,))).run(threads=1)
    m = more.summary
    assert m["stopped_by"] == "stationary" and m["n_events"] == s["n_events"] + 1
    assert m["stationary_cycles"] == [4, 5, 6]
    n = stationary_run.series["U"].size
    for name, data in stationary_run.series.items():
        np.testing.assert_array_equal(more.series[name][:n], data, err_msg=name)
    (u_snap,) = more.interface["U"]  # at the first record past u_next
    assert u_next <= u_snap < u_next + np.diff(more.series["U"][-2:])[0] * 1.01
    # the cap stays a cap: resumed with the stationary run's six bulk slips as the cap, it
    # stops at once
    capped = Simulation.resume(stationary_folder, PARAMS.replace(until_stationary=6))
    c = capped.run(threads=1).summary
    assert c["stopped_by"] == "bulk_cap" and c["steps"] == s["steps"]


def _summary(stopped_by, end_u, u_end=0.05, events=None, cap=None):
    params = {"u_end": u_end, "stop_after_events": events, "until_stationary": cap}
    return {"stopped_by": stopped_by, "U_end": end_u, "params": params}


def _asked(u_end=0.05, events=None, cap=None):
    return {"u_end": u_end, "stop_after_events": events, "until_stationary": cap}


def test_a_sweep_skips_a_case_only_where_the_stored_run_went_as_far_as_asked():
    """Catches a sweep that reuses a run stopped early for a case that asks for more."""
    stationary = _summary("stationary", 0.03, cap=8)
    assert _covers(stationary, _asked(cap=8)) and _covers(stationary, _asked(cap=20))
    assert not _covers(stationary, _asked())  # asked to run to u_end
    assert _covers(stationary, _asked(u_end=0.02))  # went past the asked u_end
    capped = _summary("bulk_cap", 0.03, cap=6)
    assert _covers(capped, _asked(cap=6)) and _covers(capped, _asked(cap=5))
    assert not _covers(capped, _asked(cap=7))
    by_events = _summary("events", 0.03, events=2)
    assert _covers(by_events, _asked(events=2)) and not _covers(by_events, _asked(events=3))
    assert not _covers(by_events, _asked(cap=8))
    to_end = _summary("u_end", 0.05)
    assert _covers(to_end, _asked(cap=8)) and not _covers(to_end, _asked(u_end=0.06))
    # a summary written before "stopped_by": told from how far the run went
    old = {"U_end": 0.03, "params": {"u_end": 0.05, "stop_after_events": 2}}
    assert _covers(old, _asked(events=2)) and not _covers(old, _asked(cap=8))

"""Stick-slip event analysis: exact on synthetic saw-tooth records, consistent on a real run."""

import functools
import json

import numpy as np
import pytest

import skfric
from skfric import events

from conftest import small_params

V_SLOW, V_FAST, V_QUASI = 1e-6, 1e-3, 1e-5


def _sawtooth(cycles, area0=2.0, du=1e-4):
    """A record built from cycles ``(peak, floor, area_c, n_rise, kind)``.

    Each cycle: F_T/F_N rises linearly from the previous floor to ``peak`` in ``n_rise``
    records while the precursor area grows linearly to ``area_c * A_0`` (slow slip), then the
    fast phase: ``kind`` "bulk" (every contact node slips, two records), "early" (bulk, but
    the fast phase starts one record before the peak) or "arrested" (half the contact slips),
    then F_T/F_N sits at ``floor`` with no slip.
    """
    ratio, slip, speed = [0.0], [0.0], [V_SLOW]
    contact = area0 * 0.9  # part of the bottom lifted: "every node" means every node in contact
    expect = []
    level = 0.0
    for peak, floor, area_c, n_rise, kind in cycles:
        rise = np.linspace(level, peak, n_rise + 1)[1:]
        area = np.linspace(0, area_c * area0, n_rise + 1)[1:]
        ratio += list(rise)
        slip += list(area)
        speed += [V_SLOW] * n_rise
        i_peak = len(ratio) - 1
        fast_area = contact if kind in ("bulk", "early") else 0.5 * contact
        if kind == "early":  # rapid propagation one record before F_T/F_N peaks
            slip[i_peak] = fast_area
            speed[i_peak] = V_FAST
        ratio += [0.5 * (peak + floor), floor, floor]
        slip += [fast_area, fast_area, 0.0]
        speed += [V_FAST, V_FAST, V_SLOW]
        expect.append(dict(i_peak=i_peak, i_min=i_peak + 2, mu_m=peak, drop=peak - floor,
                           bulk=kind != "arrested",
                           area_c=(area[-2] if kind == "early" else area[-1]) / area0,
                           i_fast=i_peak if kind == "early" else i_peak + 1))
        level = floor
    n = len(ratio)
    U = du * np.arange(n)
    series = {"U": U, "t": U / 2e-5, "ratio": np.array(ratio), "slip_area": np.array(slip),
              "contact_area": np.full(n, contact), "max_slip_speed": np.array(speed)}
    return series, expect


CYCLES = [(0.30, 0.10, 0.40, 60, "bulk"),      # first cycle: loaded from rest, excluded
          (0.25, 0.10, 0.30, 40, "bulk"),
          (0.20, 0.17, 0.12, 30, "arrested"),  # a precursor burst that stops
          (0.25, 0.10, 0.30, 20, "early"),
          (0.25, 0.10, 0.30, 50, "bulk")]


def test_sawtooth_events_peaks_drops_kinds_and_areas_exact():
    series, expect = _sawtooth(CYCLES)
    a = events.analyse_series(series, area0=2.0, v_quasi=V_QUASI, drop=0.01)
    assert len(a.events) == len(expect)
    for e, x in zip(a.events, expect):
        assert e.i_peak == x["i_peak"] and e.i_min == x["i_min"] and e.i_fast == x["i_fast"]
        assert e.mu_m == x["mu_m"]
        assert e.drop == pytest.approx(x["drop"], abs=1e-15)
        assert e.bulk == x["bulk"]
        assert e.area_c == pytest.approx(x["area_c"], rel=1e-14)
        # the cycle's largest F_T/F_N is its mu_M
        assert e.mu_m == series["ratio"][a.cycle_slice(e)].max()
    assert [e.max_slip_fraction for e in a.events] == pytest.approx([1, 1, 0.5, 1, 1])
    # cycles are contiguous: each starts where the previous ended
    assert [e.i_start for e in a.events[1:]] == [e.i_min for e in a.events[:-1]]
    st = a.stationary
    assert st is not None and st.cycles == (1, 3, 4)
    assert st.mu_m == pytest.approx(0.25, abs=1e-15) and st.mu_m_std < 1e-15
    # the "early" cycle's A_c is its last slow record, one before the peak
    assert st.area_c == pytest.approx(np.mean([expect[k]["area_c"] for k in (1, 3, 4)]),
                                      rel=1e-14)
    assert expect[3]["area_c"] == pytest.approx(0.30 * 19 / 20)
    s = a.summary()
    json.dumps(s)  # JSON-ready
    assert s["n_events"] == 5 and s["n_bulk"] == 4 and s["mu_m_stationary"] == st.mu_m
    assert s["A_c_over_A0"] == pytest.approx([x["area_c"] for x in expect if x["bulk"]])
    # the saw-tooth's speed jumps from V_SLOW to V_FAST across V_QUASI a third of the way in
    # log speed: the crossing's area is a third of the way from the last slow record's area
    for k in (1, 3, 4):
        e = a.events[k]
        i = e.i_fast - 1
        area = series["slip_area"] / 2.0
        assert e.area_c_crossing == pytest.approx(area[i] + (area[i + 1] - area[i]) / 3,
                                                  rel=1e-12)
    assert s["A_c_crossing_stationary"] == pytest.approx(
        np.mean([a.events[k].area_c_crossing for k in (1, 3, 4)]), rel=1e-14)


def _stationary_of(peaks):
    """The stationary cycle of bulk events with these mu_M (each cycle 30 records)."""
    series, _ = _sawtooth([(mu, 0.1, 0.4, 30, "bulk") for mu in peaks])
    return events.analyse_series(series, 2.0, V_QUASI, drop=0.01).stationary


def test_a_ratcheting_sequence_is_not_stationary_until_it_stops_drifting():
    """0.5 % and 0.1 % are the defaults (``DEFAULT_STATIONARY_RTOL``, ``TREND_RTOL``)."""
    ratchet = [0.30, 0.33, 0.280, 0.281, 0.282]
    # neighbours 0.36 % apart, but rising by 0.7 % of their mean over three cycles: a trend
    # (the earlier criterion, two events within 0.01 of their mean, took it as stationary)
    assert _stationary_of(ratchet) is None
    # once it turns, the last three (0.282, 0.2815, 0.2818) show no trend: their mean (not
    # that of the earlier 0.280 and 0.281, also within 0.5 % of it)
    st = _stationary_of(ratchet + [0.2815, 0.2818])
    assert st.cycles == (4, 5, 6)
    assert st.mu_m == pytest.approx(np.mean([0.282, 0.2815, 0.2818]), rel=1e-12)
    # a monotone change below 0.1 % of the mean over the three is no trend
    assert _stationary_of([0.30, 0.28, 0.28001, 0.28002]).cycles == (1, 2, 3)
    # 0.283 is 0.71 % from the mean of (0.280, 0.283, 0.280): outside 0.5 %
    assert _stationary_of([0.30, 0.28, 0.283, 0.280]) is None
    # but inside 1 %
    series, _ = _sawtooth([(mu, 0.1, 0.4, 30, "bulk") for mu in [0.30, 0.28, 0.283, 0.280]])
    assert events.analyse_series(series, 2.0, V_QUASI, stationary_rtol=0.01).stationary.cycles \
        == (1, 2, 3)
    # two equal events after the first are not three
    assert _stationary_of([0.30, 0.28, 0.28]) is None
    assert _stationary_of([0.30, 0.28, 0.28, 0.28]).period == 1


def test_an_alternating_sequence_is_stationary_with_period_two():
    """The default case at H/10 (corrected preset) alternates: its later bulk mu_M are
    0.2976, 0.2938, 0.2976, 0.2938, 0.86 % from the mean of the last three (outside 0.5 %)."""
    st = _stationary_of([0.2607, 0.2976, 0.2938, 0.2976, 0.2938])
    assert st.period == 2 and st.cycles == (1, 2, 3, 4)
    assert st.mu_m == pytest.approx(0.2957, abs=1e-12) and st.mu_m_std == pytest.approx(0.0019)
    # one period is not enough, and a ratchet in steps of 0.1 % is a trend, not a period
    assert _stationary_of([0.2607, 0.2976, 0.2938, 0.2976]) is None
    assert _stationary_of([0.30, 0.2800, 0.2803, 0.2806, 0.2809]) is None
    # alternating values drifting apart by more than 0.5 % over a period are not stationary
    assert _stationary_of([0.2607, 0.2976, 0.2938, 0.2996, 0.2918]) is None
    series, _ = _sawtooth([(mu, 0.1, 0.4, 30, "bulk") for mu in [0.30, 0.33]])
    a = events.analyse_series(series, 2.0, V_QUASI)
    assert a.stationary is None
    assert a.best_mu_m() == (0.33, pytest.approx(0.4), False)


def test_kept_values_take_the_stationary_means_else_the_last_bulk_slip():
    """The rule the figures and the campaign's tables share: an arrested event after the
    last bulk slip does not replace it; without a bulk slip the last event stands, marked."""
    def kept(cycles):
        series, _ = _sawtooth(cycles)
        return events.kept_values(events.analyse_series(series, 2.0, V_QUASI).summary())
    k = kept([(0.30, 0.1, 0.4, 30, "bulk"), (0.33, 0.1, 0.5, 30, "bulk"),
              (0.25, 0.2, 0.2, 30, "arrested")])
    assert (k["mu_m"], k["stationary"], k["bulk"]) == (0.33, False, True)
    assert k["area_c"] == pytest.approx(0.5) and k["mu_m_std"] == 0.0
    k = kept([(0.25, 0.2, 0.2, 30, "arrested"), (0.26, 0.2, 0.3, 30, "arrested")])
    assert (k["mu_m"], k["bulk"]) == (0.26, False)
    k = kept([(mu, 0.1, 0.4, 30, "bulk") for mu in [0.30, 0.2960, 0.2962, 0.2961]])
    assert k["stationary"] and k["bulk"]
    assert k["mu_m"] == pytest.approx(0.2961, abs=2e-4) and k["area_c"] == pytest.approx(0.4)
    assert kept([]) is None


def test_the_area_at_the_crossing_is_interpolated_in_log_speed():
    """The largest slip speed goes 1e-5, 1e-4 across ``v_quasi = 10**-4.5``: halfway in
    log speed, so the area is halfway between the two records' (0.6 and 0.8); a speed that
    never crosses gives NaN, one already above at the first record that record's area, and
    a record before without any slip interpolates linearly in speed."""
    speed = np.array([1e-6, 2e-6, 1e-5, 1e-4, 1e-3])
    area = np.array([0.1, 0.5, 0.6, 0.8, 1.0])
    assert events.area_at_crossing(area, speed, 1, 5, 10 ** -4.5) == pytest.approx(0.7,
                                                                                  rel=1e-12)
    assert np.isnan(events.area_at_crossing(area, speed, 1, 5, 1.0))
    assert np.isnan(events.area_at_crossing(area, speed, 1, 3, 10 ** -4.5))  # stop exclusive
    assert events.area_at_crossing(area, speed, 3, 5, 1e-5) == 0.8
    assert events.area_at_crossing(area, np.array([0.0, 4e-5]), 0, 2, 1e-5) == \
        pytest.approx(0.1 + 0.25 * 0.4, rel=1e-12)


def _runaway(phase, area0=2.0, du=1e-4):
    """One bulk slip whose precursor area grows linearly in log speed, ``0.12 A_0`` per
    decade from 1e-7 (``0.24 A_0`` at ``V_QUASI = 1e-5``), the speed a decade every four
    records; the records fall at ``U = du (k + phase)``."""
    n = 24
    U = du * (np.arange(n) + phase)
    log_speed = -7.0 + U / (4 * du)
    contact = 0.9 * area0
    series = {"U": np.append(U, U[-1] + du * np.arange(1, 4)),
              "ratio": np.append(0.2 + 10 * U, [0.05, 0.04, 0.04]),
              "slip_area": np.append(0.12 * (log_speed + 7.0) * area0, [contact, contact, 0]),
              "contact_area": np.full(n + 3, contact),
              "max_slip_speed": np.append(10 ** log_speed, [1e-1, 1e-1, V_SLOW])}
    series["t"] = series["U"] / 2e-5
    return series


def test_the_area_at_the_crossing_does_not_depend_on_the_record_phase():
    """Shifting the records by a quarter and three quarters of their interval moves the
    recorder's ``A_c`` (the last quasi-static record: 0.2175 and 0.2325) but not the area at
    the crossing of ``v_quasi``, exact here (0.24) because the area is linear in log speed."""
    found = []
    for phase in (0.25, 0.75):
        a = events.analyse_series(_runaway(phase), area0=2.0, v_quasi=V_QUASI)
        (e,) = a.events
        assert e.bulk
        found.append((e.area_c, e.area_c_crossing))
        assert a.summary()["A_c_crossing_over_A0"] == [pytest.approx(0.24, rel=1e-12)]
    assert [f[0] for f in found] == pytest.approx([0.12 * 7.25 / 4, 0.12 * 7.75 / 4],
                                                  rel=1e-12)
    assert [f[1] for f in found] == pytest.approx([0.24, 0.24], rel=1e-12)


def test_an_event_without_a_crossing_records_none():
    """A drop without any fast record (too coarse a record): no crossing, None in JSON."""
    series, _ = _sawtooth([(0.30, 0.10, 0.40, 60, "arrested")])
    series["max_slip_speed"][:] = V_SLOW
    a = events.analyse_series(series, area0=2.0, v_quasi=V_QUASI)
    assert np.isnan(a.events[0].area_c_crossing)
    assert a.events[0].as_dict()["area_c_crossing"] is None
    json.dumps(a.summary(), allow_nan=False)


def test_snapshot_targets_follow_the_paper_instants():
    series, expect = _sawtooth(CYCLES)
    a = events.analyse_series(series, 2.0, V_QUASI)
    t = events.snapshot_targets(a)
    last = expect[-1]
    U = series["U"]
    # U1: first record of the last cycle with a precursor (the previous cycle's minimum is
    # still sliding, the record after it is at rest, the next one has a precursor); U3 at A_c
    # (the last quasi-static record), U4 in the bulk slip
    assert t["U1"] == U[expect[-2]["i_min"] + 2]
    assert t["U3"] == U[last["i_peak"]]
    assert t["U4"] == U[last["i_peak"] + 1]
    assert t["U1"] < t["U2"] < t["U3"] < t["U4"]


@pytest.mark.parametrize("change, name", [({"v_quasi": 0.0}, "v_quasi"),
                                          ({"drop": -1.0}, "drop"),
                                          ({"area0": float("nan")}, "area0")])
def test_bad_settings_name_the_parameter(change, name):
    series, _ = _sawtooth(CYCLES[:2])
    kw = dict(area0=2.0, v_quasi=V_QUASI, drop=0.01) | change
    with pytest.raises(ValueError, match=name):
        events.analyse_series(series, **kw)


def test_a_blown_up_tail_makes_no_event():
    series, expect = _sawtooth(CYCLES[:2])
    for k in ("ratio", "slip_area", "max_slip_speed"):
        series[k] = np.concatenate([series[k], [np.nan, np.inf]])
    for k in ("U", "t", "contact_area"):
        series[k] = np.concatenate([series[k], series[k][-1:], series[k][-1:]])
    a = events.analyse_series(series, 2.0, V_QUASI)
    assert [e.i_peak for e in a.events] == [x["i_peak"] for x in expect]
    assert all(np.isfinite(e.ratio_min) for e in a.events)


def test_missing_column_is_named():
    series, _ = _sawtooth(CYCLES[:2])
    del series["max_slip_speed"]
    with pytest.raises(ValueError, match="max_slip_speed"):
        events.analyse_series(series, 2.0, V_QUASI)


@functools.cache
def stick_slip_result():
    """H/4 block, paper's law, six stick-slip cycles, a snapshot every 1e-4 of U (~10 s).

    P_ext/E = 0.003: the stick phase (F_T from ~mu_K F_N to mu_M F_N at a fixed stiffness)
    lasts half as long in U as at 0.006. Six cycles because the later mu_M are 0.3631,
    0.3666, 0.3665, 0.3657, 0.3668: the fifth cycle's three fall monotonically by 0.23 %
    (a trend), the sixth's do not. Shared with test_figures (imported from there), so the
    run is done once per session.
    """
    p = small_params(u_end=0.0235, p_ext=0.003)
    return skfric.run(p.replace(snapshot_u=tuple(np.arange(1e-4, 0.0235, 1e-4))))


def test_real_run_mu_m_is_the_cycle_maximum_and_events_are_bulk():
    r = stick_slip_result()
    a = events.analyse(r)
    law = r.summary["params"]["law"]
    ratio = r.series["ratio"]
    assert len(a.events) >= 2
    for e in a.events:
        # mu_M is max F_T/F_N over the cycle, exactly, and the simulation's own peak
        assert e.mu_m == ratio[a.cycle_slice(e)].max()
        assert law["mu_k"] < e.mu_m < law["mu_s"]
        assert e.bulk and e.max_slip_fraction == pytest.approx(1.0)
        assert 0 < e.area_c < 1
        # the fall ends near mu_K (dynamic overshoot takes it below)
        assert e.ratio_min < law["mu_k"] + 0.05
    assert [e.mu_m for e in a.events] == r.summary["mu_m"]
    # the first cycle is loaded from rest and peaks lower; later ones repeat (the
    # stationary cycle: the second, at 0.3631, is 0.9 % below the rest) to well within the
    # tolerance
    assert a.events[0].mu_m < a.events[1].mu_m - 0.02
    assert len(a.events) == 6
    assert a.stationary is not None and a.stationary.cycles == (3, 4, 5)
    assert a.stationary.mu_m_std < 1e-3
    entries = events.summary_entries(r)
    assert entries["mu_m_stationary"] == a.stationary.mu_m
    json.dumps(entries)
    # the run put the same entries into its summary (and so into summary.json)
    assert r.summary["events"] == entries["events"]
    assert r.summary["mu_m_stationary"] == entries["mu_m_stationary"]
    annotated = events.annotate(r, drop=0.02)
    assert annotated.summary["event_settings"]["drop"] == 0.02
    assert r.summary["event_settings"]["drop"] == 0.01
    U, area = events.precursor_area(r)
    assert area.max() == pytest.approx(1.0) and np.all(area >= 0)

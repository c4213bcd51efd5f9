"""A result folder written by skfric 0.1.0 still loads, analyses and rebuilds its parameters.

``tests/data/result_0.1.0/`` was written before the package was split into layers; the
format of ``summary.json``, ``timeseries.npz`` and ``interface.npz`` is the contract that
keeps old runs usable.
"""

from pathlib import Path

import numpy as np

import skfric
from skfric import events, record
from skfric.interface import SNAPSHOT_FIELDS
from skfric.params import SimulationParams

OLD = Path(__file__).parent / "data" / "result_0.1.0"


def test_old_result_loads():
    result = skfric.Result.load(OLD)
    assert set(result.series) == set(record.SERIES)
    n = result.series["U"].size
    assert n > 1 and all(v.shape == (n,) for v in result.series.values())
    nb = result.summary["n_bottom"]
    for name in ("x", "y", "area"):
        assert result.interface[name].shape == (nb,)
    for name in SNAPSHOT_FIELDS:
        if name in result.interface:
            assert result.interface[name].shape[1:] == (nb,)


def test_old_result_analyses_as_it_did():
    result = skfric.Result.load(OLD)
    analysis = events.analyse(result)
    assert analysis.U.shape == result.series["U"].shape
    # the entries the run stored are the ones the analysis gives today
    entries = events.summary_entries(result)
    for key in ("n_events", "n_bulk"):
        assert entries[key] == result.summary[key], key
    # the stationarity test became relative (0.5 %, no trend) after this run was written
    assert entries["event_settings"] == {"drop": 0.01, "v_quasi": result.summary[
        "event_settings"]["v_quasi"], "stationary_rtol": 0.005}
    assert result.summary["event_settings"]["stationary_tol"] == 0.01
    assert [e["mu_m"] for e in entries["events"]] == [e["mu_m"] for e in
                                                      result.summary["events"]]


def test_old_parameters_rebuild():
    summary = skfric.Result.load(OLD).summary
    params = SimulationParams.from_dict(summary["params"])
    assert SimulationParams.from_dict(params.to_dict()) == params
    g = summary["params"]["geometry"]
    assert (params.geometry.L, params.geometry.W, params.geometry.dx) == (g["L"], g["W"],
                                                                           g["dx"])
    assert params.law.describe() == summary["params"]["law"]
    assert np.isclose(params.loading.p_ext, summary["params"]["loading"]["p_ext"])

"""The accuracy benchmark picks the right explicit reference from its stored records.

``benchmarks/adaptive_vs_explicit.py`` compares runs with an explicit record of the same
case, dx and U; since explicit runs at other steps (``--explicit-safety``) are stored in
the same files, a wrong choice would silently measure a table against the wrong run.
"""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "adaptive"


def _benchmark(name):
    """The script ``benchmarks/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _benchmark("adaptive_vs_explicit")


def _record(integrator, safety, mu, tol=None):
    return {"case": "c", "dx": 0.1, "u_end": 0.06, "integrator": integrator, "tol": tol,
            "safety": safety, "bulk": [{"mu_m": mu}]}


def test_the_reference_is_the_explicit_run_at_the_asked_step(bench):
    records = [_record("explicit", 0.9, 1.0), _record("explicit", 0.45, 2.0),
               _record("adaptive", 0.9, 3.0, tol=1e-3), _record("explicit", 0.225, 4.0)]
    assert bench._reference(records, "c", 0.1, 0.06)["bulk"][0]["mu_m"] == 1.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.45)["bulk"][0]["mu_m"] == 2.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.9)["bulk"][0]["mu_m"] == 1.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.1) is None
    assert bench._reference(records, "c", 0.1, 0.07) is None


def test_records_without_a_safety_are_at_the_default_step(bench):
    """The records stored before ``--explicit-safety`` carry no ``safety``."""
    old = _record("explicit", None, 1.0)
    del old["safety"]
    assert bench._safety_label(old) == ""
    assert bench._reference([old], "c", 0.1, 0.06)["bulk"][0]["mu_m"] == 1.0
    assert bench._safety_label(_record("explicit", 0.45, 1.0)) == "s0.45"
    assert bench._safety_label(_record("adaptive", 0.45, 1.0, tol=1e-3)) == ""


def test_the_stored_half_step_records_are_at_half_the_step():
    """Every record of the half-step file ran at 0.45 of the stable step, so that the docs'
    table of the reference's own step is what its title says."""
    records = [json.loads(line) for line in open(RESULTS / "explicit_half_step.jsonl")]
    assert {r["case"] for r in records} == {"small", "L0.5_W0.5_P0.006", "L1_W1_P0.012",
                                            "L1_W1_P0.004", "default"}
    assert all(r["integrator"] == "explicit" and r["safety"] == 0.45 for r in records)


def test_the_halving_table_pairs_each_tolerance_with_its_half(bench):
    """``--halving`` compares a run with the run at half its tolerance, slip by slip, and
    with no other: 1e-3 with 5e-4 and 5e-4 with 2.5e-4, never 1e-3 with 2.5e-4 or an
    explicit run."""
    runs = [_record("adaptive", None, 0.2704, tol=1e-3),
            _record("adaptive", None, 0.2717, tol=5e-4),
            _record("adaptive", None, 0.2715, tol=2.5e-4), _record("explicit", 0.9, 0.3)]
    for r, steps in zip(runs, (15357, 24315, 38279, 1)):
        r.update(steps=steps, bulk=[{"mu_m": r["bulk"][0]["mu_m"], "area_c": 0.4}])
    lines = bench.halvings(runs)
    assert len(lines) == 2
    assert "tol 0.001 -> 0.0005: d mu_M +0.48 %" in lines[0]
    assert "tol 0.0005 -> 0.00025: d mu_M -0.07 %" in lines[1]


def test_the_precursor_area_is_interpolated_to_the_speed_crossing():
    """``benchmarks/precursor_area.py``: the largest slip speed goes 1e-5, 1e-4 across
    ``v_quasi = 10**-4.5`` halfway in log speed, so the area is halfway between the two
    records' (0.6 and 0.8: 0.7, over ``A_0 = 2``: 0.35); no crossing gives None."""
    module = _benchmark("precursor_area")

    class Event:
        i_c = 1

    series = {"max_slip_speed": np.array([1e-6, 2e-6, 1e-5, 1e-4, 1e-3]),
              "slip_area": np.array([0.1, 0.5, 0.6, 0.8, 1.0])}
    area, before, after = module.area_at_crossing(series, Event, 10 ** -4.5, 2.0)
    assert (before, after) == (0.3, 0.4)
    assert area == pytest.approx(0.35, rel=1e-12)
    assert module.area_at_crossing(series, Event, 1.0, 2.0) is None

"""Acceptance runs of the 1D simulators at dx = H/40 and their convergence (slow: minutes).

Run with ``NUMBA_NUM_THREADS=1 python -m pytest -m slow tests/test_analysis_slow.py``. The
numbers and wall times are tabulated in docs/analysis.md
(``python -m skfric.analysis.validate --table --convergence``).
"""

import pytest

from skfric.analysis import sim1d, validate

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("model, size, p_ext", validate.ACCEPTANCE)
def test_first_cycle_reproduces_eq_4_and_6_at_h40(model, size, p_ext):
    row = validate.validation_row(model, size, p_ext, dx=1 / 40)
    assert abs(row["err_mu_m"]) < 0.03, row
    # the precursor before its final runaway (largest area while every speed <= 3 V_rod)
    assert abs(row["err_area_c_slow"]) < 0.05, row
    # this definition (every speed <= v_c) also counts the dynamic growth of the front
    # before the speed reaches v_c: measured 18-24 % above A_c, resolution-independent
    # (docs/analysis.md); pinned here so that a change in it is noticed
    assert 0.10 < row["err_area_c"] < 0.30, row


@pytest.mark.parametrize("model, size, p_ext", validate.CONVERGENCE)
def test_grid_and_time_step_convergence(model, size, p_ext):
    h40 = validate.validation_row(model, size, p_ext, dx=1 / 40)
    h80 = validate.validation_row(model, size, p_ext, dx=1 / 80)
    dt2 = validate.validation_row(model, size, p_ext, dx=1 / 40, safety=0.25)
    # measured (docs/analysis.md): H/40 -> H/80 moves mu_M by <= 0.84 % and the areas by
    # <= 1.8 %; dt/2 moves mu_M by <= 0.35 % (the peak falls in an oscillation burst) and the
    # areas by <= 0.14 %. Tolerances are about twice that.
    for key, tol_dx, tol_dt in (("mu_m", 0.015, 0.007), ("area_c_slow", 0.035, 0.005),
                                ("area_c", 0.035, 0.005)):
        assert h80[key] == pytest.approx(h40[key], rel=tol_dx), (key, h40, h80)
        assert dt2[key] == pytest.approx(h40[key], rel=tol_dt), (key, h40, dt2)


@pytest.mark.slow
def test_arrested_events_at_the_reference_resolution():
    """The L/H = 3, P_ext/E = 0.007 case at dx = 1/40 against an independent 1D code: peaks
    0.2000, 0.2178, 0.2322 (printed to 4 digits: 5e-4 relative), the first two events arrested
    at slip areas 0.65 and 0.94 (to 0.01); ~20 s."""
    run = sim1d.run_model("large-l", 0.007, 3.0, dx=0.025, n_events=3)
    assert [e.bulk for e in run.events] == [False, False, True]
    assert [e.mu_m for e in run.events] == pytest.approx([0.2000, 0.2178, 0.2322], rel=5e-4)
    assert [e.max_area for e in run.events[:2]] == pytest.approx([0.65, 0.94], abs=0.01)

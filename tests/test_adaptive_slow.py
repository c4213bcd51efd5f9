"""The adaptive integrator against the explicit loop on the H/10 cases of its accuracy goal
(slow: 40 s to 25 minutes each on a loaded machine; run with ``-m slow``).

The explicit references are the stored records of ``benchmarks/adaptive_vs_explicit.py``
(``benchmarks/results/adaptive/``): the explicit loop is not rerun here. Each case runs
from the frictionless static state at the default tolerance, one numba thread. The goals
(every bulk slip): ``mu_M`` within 0.5 %, the ``U`` of its peak within 2 %, the smallest
``F_T/F_N`` after the drop within 0.01. ``A_c/A_0`` is not asserted: it is a count of nodes
and misses 0.02 on some slips (docs: "Performance", "The adaptive integrator").
"""

import json
from pathlib import Path

import pytest

import skfric
from skfric.stepping.static import static_equilibrium

#: the preset of the stored records (the 2023 text's values)
PRESET = "iwashita2023"

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "adaptive"

#: case name of the records -> (block and pressure, U to run to, records file)
CASES = {
    "L0.5_W0.5_P0.006": (dict(L=0.5, W=0.5), 0.03, "L0.5_W0.5_P0.006_side_by_side.jsonl"),
    "L1_W1_P0.012": (dict(W=1.0, p_ext=0.012), 0.06, "L1_W1_side_by_side.jsonl"),
    "default": (dict(), 0.07, "default_explicit_to_0.07.jsonl"),
    "L1_W1_P0.004": (dict(W=1.0, p_ext=0.004), 0.06, "L1_W1_side_by_side.jsonl"),
}


def _explicit_record(name: str, u_end: float, filename: str) -> dict:
    for line in open(RESULTS / filename):
        record = json.loads(line)
        if (record["integrator"] == "explicit" and record["case"] == name
                and record["u_end"] == u_end and record["dx"] == 0.1):
            return record
    raise LookupError(f"no explicit record of {name} to U = {u_end} in {filename}")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["L0.5_W0.5_P0.006", "L1_W1_P0.012", "L1_W1_P0.004", "default"])
def test_every_bulk_slip_is_within_the_goal_of_the_explicit_loop(name):
    case, u_end, filename = CASES[name]
    reference = _explicit_record(name, u_end, filename)["bulk"]
    params = skfric.preset(PRESET, **case, u_end=u_end).replace(
        numerics__relax="static", numerics__integrator="adaptive")
    summary = skfric.Simulation(params).run(threads=1).summary
    bulk = [e for e in summary["events"] if e["bulk"]]
    assert len(bulk) == len(reference)
    for event, ref in zip(bulk, reference):
        assert event["mu_m"] == pytest.approx(ref["mu_m"], rel=5e-3)
        assert event["U_peak"] == pytest.approx(ref["U_peak"], rel=2e-2)
        assert event["ratio_min"] == pytest.approx(ref["ratio_min"], abs=1e-2)


@pytest.mark.slow
def test_the_default_cases_critical_burst_runs_away_from_the_explicit_state():
    """From the explicit loop's state at U = 0.0557 (made here; 10 minutes in all, loaded),
    the adaptive loop goes through the default case's last precursor bursts before its second
    slip. Every burst must come at the right time for the critical one to run away where the
    explicit loop's does: with the slip speeds' floor at ``V_rod`` (before
    ``SPEED_FLOOR_OVER_V_ROD``) each came ~0.25 time units early, the critical one was
    arrested and mu_M came 2.0 % high."""
    params = skfric.preset(PRESET, u_end=0.0602).replace(numerics__relax="static")
    explicit = skfric.Simulation(params)
    state = static_equilibrium(explicit.matrices, explicit.f_ext, explicit.block)
    source = explicit.loop
    source.start_from(state.u, state.normal)
    while source.t * source.v_rod < 0.0557:
        source.advance(2000)
    loop = skfric.Simulation(params.replace(numerics__integrator="adaptive")).loop
    loop.start_from(source.u, source.normal)
    loop.v[:] = source.v
    loop.rod_u0[:] = source.rod_u0
    loop.t = source.t
    peak = (0.0, 0.0)
    while loop.t * loop.v_rod < 0.0602:
        assert loop.advance_for(0.5)
        ratio = float(loop.rod_force.sum() / loop.normal.sum())
        peak = max(peak, (ratio, loop.t * loop.v_rod))
    second = _explicit_record("default", 0.07, "default_explicit_to_0.07.jsonl")["bulk"][1]
    assert peak[0] == pytest.approx(second["mu_m"], rel=5e-3)
    assert peak[1] == pytest.approx(second["U_peak"], rel=2e-2)

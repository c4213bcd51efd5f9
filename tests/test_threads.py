"""Runs do not depend on the numba thread count: 1 and 2 threads give the same bits.

The parallel loops of the step kernels write disjoint entries and sum their partial works in
a fixed chunk order (``skfric.stepping.constraints.N_CHUNKS``, the stencil's work items), so a run must
not change by a single bit with the thread count. A reduction whose grouping follows the
threads (a ``prange`` sum, per-thread partial sums) breaks that, and these tests see it.
"""

import numba
import numpy as np
import pytest

import skfric

from conftest import small_params

needs_two_threads = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                       reason="needs 2 numba threads")

# A fast rod (50 x the paper's speed) brings the H/4 block through its first bulk slip in
# ~2,900 loading steps after ~2,800 relaxation steps: with friction in stick, in slip and at
# the regularised branch, and affordable with 2 threads on a busy 2-core machine (where
# every parallel region can stall for milliseconds). Measured (explicit): stick at U = 0,
# precursor slip on 19-38 % of the interface for 1e-3 < U < 4.5e-3, the whole interface
# slips at U = 5e-3. The implicit step (10 x) is coarse for this fast rod: its bulk slip
# comes at U = 5.8e-3, so it runs a little further (260 steps).
V_ROD = 1e-3

#: numerics and u_end of each case
CASES = {
    "stencil": (dict(operator="stencil"), 5.5e-3),
    "csr": (dict(operator="csr"), 5.5e-3),
    "implicit": (dict(integrator="implicit", dt_factor=10), 6.5e-3),
}


def run_with_threads(case: str, threads: int):
    """Run ``case`` with ``threads`` numba threads; return the result, the final ``u``, ``v``
    and the thread counts seen at the records."""
    numerics, u_end = CASES[case]
    sim = skfric.Simulation(small_params(v_rod=V_ROD, u_end=u_end, **numerics))
    seen = []
    before = numba.get_num_threads()
    try:
        result = sim.run(threads=threads,
                         observers=[lambda s: seen.append(numba.get_num_threads())])
    finally:
        numba.set_num_threads(before)
    return result, sim.loop.u.copy(), sim.loop.v.copy(), seen


@needs_two_threads
@pytest.mark.parametrize("case", list(CASES))
def test_one_and_two_threads_give_the_same_bits(case):
    """Every series column and the final ``u``, ``v`` are bitwise equal with 1 and 2 threads.

    Catches a parallel reduction whose summation order depends on the thread count (the
    works, hence the energy columns, change in their last bits) and any race between threads
    (the state itself changes).
    """
    one, u1, v1, seen1 = run_with_threads(case, 1)
    two, u2, v2, seen2 = run_with_threads(case, 2)
    assert set(seen1) == {1} and set(seen2) == {2}  # the counts were really used
    assert numba.get_num_threads() == 1  # restored (conftest runs with one thread)
    s = one.series
    # the case reaches friction in stick and in slip, and a bulk slip
    assert s["slip_area"].min() < 0.5 and s["slip_area"].max() == pytest.approx(1.0)
    assert one.summary["status"] == two.summary["status"] == "completed"
    for name in s:
        assert np.array_equal(s[name], two.series[name]), name
    assert np.array_equal(u1, u2) and np.array_equal(v1, v2)

"""Shared helpers: small blocks that run in seconds."""

import numba
import numpy as np
import pytest

import laws
from skfric import Geometry, Loading, Material, Numerics, SimulationParams


# The test meshes are small: a second thread buys nothing, and on a shared machine each
# parallel region can stall for milliseconds while another process holds the other core.
numba.set_num_threads(1)


def small_params(law=None, *, L=1.0, W=1.0, H=1.0, dx=0.25, p_ext=0.006, v_rod=2e-5,
                 u_end=1e-3, material=None, rod_side=None, **numerics):
    """A coarse block (H/4 by default) with the rod one cell wide."""
    return SimulationParams(
        geometry=Geometry(L=L, W=W, H=H, dx=dx),
        material=material or Material(),
        loading=Loading(p_ext=p_ext, v_rod=v_rod, rod_side=rod_side or dx),
        law=law or laws.VelocityWeakening(v_e=0.025 * v_rod),
        numerics=Numerics(**numerics),
        u_end=u_end,
    )


def assert_resumes_bit_for_bit(params, u_break, folder):
    """Run ``params`` without a break, and again to ``u_break`` with a final checkpoint in
    ``folder`` resumed to ``params.u_end``: every time series must have the same bits."""
    from skfric import Simulation
    from skfric.checkpoint import Checkpointer
    whole = Simulation(params).run(threads=1)
    first = Simulation(params.replace(u_end=u_break))
    first.run(threads=1, checkpointer=Checkpointer(folder, every_steps=10 ** 9))
    resumed = Simulation.resume(folder, params).run(threads=1)
    for name, data in whole.series.items():
        np.testing.assert_array_equal(resumed.series[name], data, err_msg=name)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)

"""The implicit-viscosity prototype (skfric.implicit) on a tiny block (a few seconds)."""

import numpy as np
import pytest

import skfric
from skfric.implicit import elastic_dt, implicit_simulation
from skfric.presets import preset


@pytest.fixture(scope="module")
def params():
    return preset(L=0.3, W=0.3, dx=0.1)


def _relaxed(loop, t_end):
    loop._advance(int(round(t_end / loop.dt)), 0.0, False)
    return loop.u.copy()


def test_condensed_relaxation_matches_explicit(params):
    """Backward Euler on C at 50x the explicit step relaxes to the explicit static state."""
    t_end = 6.0
    u_ex = _relaxed(skfric.Simulation(params).loop, t_end)
    sim = implicit_simulation(params, dt_factor=50, theta=1.0)
    assert elastic_dt(sim.matrices) > 50 * sim.dt_stable  # the viscous limit is the binding one
    u_im = _relaxed(sim.loop, t_end)
    assert np.all(np.isfinite(u_im))
    assert np.max(np.abs(u_im - u_ex)) < 1e-2 * np.max(np.abs(u_ex))


def test_split_interface_is_inconsistent(params):
    """The per-node operator split loses the constraint impulses on the neighbours: at a
    large step it over-compresses the block (documented in docs/performance.md)."""
    t_end = 6.0
    u_ex = _relaxed(skfric.Simulation(params).loop, t_end)
    u_sp = _relaxed(implicit_simulation(params, dt_factor=50, theta=1.0,
                                        interface="split").loop, t_end)
    assert np.max(np.abs(u_sp - u_ex)) > 5e-2 * np.max(np.abs(u_ex))

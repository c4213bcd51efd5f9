"""The implicit-viscosity prototype (skfric.implicit) on a tiny block (a few seconds)."""

import numpy as np
import pytest

import skfric
from skfric.implicit import elastic_dt, implicit_simulation
from skfric.presets import preset

T_END = 6.0  # relaxation time (time units H sqrt(rho / E))


@pytest.fixture(scope="module")
def params():
    return preset(L=0.3, W=0.3, dx=0.1)


def _relaxed(loop, t_end=T_END):
    """Step ``loop`` under the load, rod free, for ``t_end``; return ``u``."""
    loop._advance(int(round(t_end / loop.dt)), 0.0, False)
    return loop.u.copy()


@pytest.fixture(scope="module")
def u_explicit(params):
    return _relaxed(skfric.Simulation(params).loop)


def test_condensed_relaxation_matches_explicit(params, u_explicit):
    """Backward Euler on C at 50x the explicit step relaxes to the explicit static state."""
    sim = implicit_simulation(params, dt_factor=50, theta=1.0)
    assert elastic_dt(sim.matrices) > 50 * sim.dt_stable  # the viscous limit is the binding one
    u_im = _relaxed(sim.loop)
    assert np.all(np.isfinite(u_im))
    assert np.max(np.abs(u_im - u_explicit)) < 1e-2 * np.max(np.abs(u_explicit))


def test_split_interface_is_inconsistent(params, u_explicit):
    """The per-node operator split loses the constraint impulses on the neighbours: at a
    large step it over-compresses the block (documented in docs/performance.md)."""
    sim = implicit_simulation(params, dt_factor=50, theta=1.0, interface="split")
    u_sp = _relaxed(sim.loop)
    assert np.max(np.abs(u_sp - u_explicit)) > 5e-2 * np.max(np.abs(u_explicit))

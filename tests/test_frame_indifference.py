"""Friction in the 3D contact kernel does not depend on the orientation of the x-y frame.

The kernel the explicit loops run at the bottom nodes (``skfric.stepping.constraints.constrain``, here
through ``constrain_and_update``, which the CSR loop calls every step) must treat the
tangential plane as isotropic: rotating the trial tangential velocity of a node by any angle
rotates its new velocity and its traction by the same angle and leaves its slip speed
unchanged. The block runs slip almost along y, so a bug that treats x and y differently
(a component-wise friction update, a wrong norm, swapped components) barely shows there.
"""

import numpy as np
import pytest

import laws
import skfric
from skfric.stepping import constraints
from skfric.presets import VE_OVER_VROD

from conftest import small_params

V_ROD = 2e-5

#: Every law ``laws.from_spec`` knows (the paper's v_e = 0.025 v_rod where it applies),
#: the exact static limit v_e = 0 and the slip evolution law of rate-and-state.
LAWS = {name: laws.from_spec(name, v_rod=V_ROD) for name in laws.spec_names()}
LAWS["velocity-weakening:v_e=0"] = laws.from_spec("velocity-weakening:v_e=0")
LAWS["rate-state:evolution=slip"] = laws.from_spec("rate-state:evolution=slip")

#: Relative tolerance: rotating the input changes |w| by a few ulps, and the laws solve
#: their balance to a few ulps (rate-and-state brackets its root to 8 ulps), so outputs of
#: the two frames agree to ~1e-15 of |w| (velocities) and of m |w| / dt (tractions); 1e-12
#: leaves a margin of 1000, while treating x and y differently gives O(1) differences.
RTOL = 1e-12


def interface_inputs(loop, rng):
    """Random trial tangential velocities ``(n_bottom, 2)`` and normal forces ``(n_bottom,)``
    at the bottom nodes of ``loop``: speeds over four decades above the slip threshold, the
    friction strength from 1/30 to 30 times what stops them in one step, a few nodes lifted
    off (no normal force)."""
    nb = loop.bottom_nodes.size
    minv, _, bottom_dofs, _ = loop.kernel_arrays
    m = 1.0 / minv[bottom_dofs[:, 0]]
    mu_s = np.where(np.isfinite(loop.law.mu_static), loop.law.mu_static, 0.3)
    speed = 10.0 ** rng.uniform(-6, -2, nb)
    angle = rng.uniform(0, 2 * np.pi, nb)
    w_xy = speed[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    a = speed * 10.0 ** rng.uniform(-1.5, 1.5, nb) / mu_s  # dt N / m
    normal = a * m / loop.dt
    normal[rng.random(nb) < 0.1] = 0.0
    return w_xy, normal


def constrain(loop, w_xy, normal):
    """Apply the loop's contact and friction kernel to bottom nodes at ``u = 0`` with trial
    tangential velocities ``w_xy`` and trial normal velocities that the normal forces
    ``normal`` stop (upward where zero); return the new tangential velocities, the
    tractions, the slip speeds and the normal forces."""
    minv, _, bottom_dofs, rod_dofs = loop.kernel_arrays
    ndof = minv.size
    nb = bottom_dofs.shape[0]
    m = 1.0 / minv[bottom_dofs[:, 0]]
    u, v, cv, v_new = (np.zeros(ndof) for _ in range(4))
    v_new[bottom_dofs[:, 0]] = w_xy[:, 0]
    v_new[bottom_dofs[:, 1]] = w_xy[:, 1]
    v_new[bottom_dofs[:, 2]] = np.where(normal > 0, -loop.dt * normal / m, 1e-3)
    out_normal, speed = np.zeros(nb), np.zeros(nb)
    traction = np.zeros((nb, 2))
    state = loop.law.initial_state(nb)
    constraints.constrain_and_update(
        loop.dt, 0.0, minv, np.zeros(ndof), u, v, cv, v_new, bottom_dofs, loop.law.slip,
        loop.law_params, state, out_normal, traction, speed, rod_dofs, loop.rod_u0,
        loop.v_rod, False, np.zeros(rod_dofs.size), np.zeros(constraints.N_ENERGY))
    v_xy = np.column_stack([v[bottom_dofs[:, 0]], v[bottom_dofs[:, 1]]])  # v = v_new now
    return v_xy, traction, speed, out_normal


def rotate(xy, angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])


@pytest.mark.parametrize("name", list(LAWS))
def test_rotating_the_trial_velocity_rotates_velocity_and_traction(name, rng):
    """Random angle per node, 8 draws of the 25 bottom nodes of an H/4 block: the outputs of
    the rotated inputs are the rotated outputs, in stick and in slip.

    Catches a friction update that treats the x and y components differently (a
    component-wise law, a norm other than the Euclidean, swapped or mis-signed components).
    """
    loop = skfric.Simulation(small_params(LAWS[name], v_rod=V_ROD, operator="csr")).loop
    minv, _, bottom_dofs, _ = loop.kernel_arrays
    m = 1.0 / minv[bottom_dofs[:, 0]]
    threshold = VE_OVER_VROD * V_ROD  # the recorder's slip threshold
    seen_stick = seen_slip = 0
    for _ in range(8):
        w_xy, normal = interface_inputs(loop, rng)
        angle = rng.uniform(0, 2 * np.pi, w_xy.shape[0])
        v_xy, traction, speed, n_out = constrain(loop, w_xy, normal)
        v_rot, t_rot, speed_rot, n_rot = constrain(loop, rotate(w_xy, angle), normal)
        w = np.hypot(w_xy[:, 0], w_xy[:, 1])[:, None]
        assert np.all(np.abs(v_rot - rotate(v_xy, angle)) <= RTOL * w)
        assert np.all(np.abs(t_rot - rotate(traction, angle))
                      <= RTOL * m[:, None] * w / loop.dt)
        np.testing.assert_allclose(speed_rot, speed, rtol=RTOL, atol=0)
        np.testing.assert_array_equal(n_rot, n_out)  # the normal inputs are the same
        np.testing.assert_allclose(n_out, normal, rtol=1e-12, atol=0)
        contact = n_out > 0
        seen_stick += np.sum(contact & (speed <= threshold))
        seen_slip += np.sum(contact & (speed > threshold) & (speed < 0.999 * w[:, 0]))
    assert seen_stick >= 10 and seen_slip >= 10  # both regimes were covered

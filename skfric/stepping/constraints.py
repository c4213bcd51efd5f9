"""The per-step work both operators share: rod, contact and friction, and the update.

After an operator has computed the trial velocity ``v*`` (see :mod:`skfric.stepping`), the
rod, the normal contact and friction correct it per node (:func:`constrain`), and the
update ``v = v^{n+1/2}``, ``u += dt v`` adds the works of pressure and viscosity
(:func:`update_positions`, :func:`add_works`).

* Rod DOFs (y at the rod nodes) are driven to ``u = u0 + v_rod t``; their reaction is F_T.
* A bottom node whose predicted ``u_z`` would become negative is projected onto ``u_z = 0``;
  the projection force is its normal force ``N >= 0``. Otherwise it is free (lift-off).
* Friction: the law's slip kernel solves the implicit balance for the new tangential speed
  (see :mod:`laws.base`); the loop applies it along the trial velocity.

The works are accumulated with the mid-step velocity ``(v^{n+1/2} + v^{n-1/2}) / 2``; with
the discrete energy ``E^{n+1/2} = 1/2 v M v + 1/2 u^{n+1} K u^n`` the budget closes to
round-off: ``dE = W_rod + W_pressure + W_friction + W_contact - D_viscous``.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from laws import SLIP_KERNEL_TYPE

#: Indices of the energy accumulator; ``D_NUMERICAL`` is the dissipation of a scheme that has
#: one (backward Euler's, :mod:`skfric.stepping.adaptive`), zero for the others.
W_ROD, W_PRESSURE, D_VISCOUS, W_FRICTION, W_CONTACT, D_NUMERICAL = range(6)
N_ENERGY = 6

_f8 = types.float64[::1]
_u4 = types.uint32[::1]
_i8 = types.int64[::1]
_f8_2d = types.float64[:, :]
_f8_blocks = types.float64[:, ::1]
_f8_3d = types.float64[:, :, ::1]
_b1_2d = types.boolean[:, ::1]
_i8_2d = types.int64[:, ::1]

#: Arguments shared by the step kernels of both operators, after their operator arrays:
#: the per-DOF arrays, the contact and friction arrays, the rod and the works.
STATE_ARGS = (
    _f8, _f8,  # inverse lumped mass, external force
    _f8, _f8, _f8, _f8, _f8,  # u, v (updated), work arrays: ku, cv, v_new
    _i8_2d, SLIP_KERNEL_TYPE, _f8_2d, _f8_2d,  # bottom DOFs (n, 3), slip kernel, law params, state
    _f8, _f8_2d, _f8,  # out per bottom node: normal force, traction (n, 2), slip speed
    _i8, _f8, types.float64, types.boolean, _f8,  # rod DOFs, rod u0, v_rod, rod on, rod force
    _f8,  # energy accumulator (N_ENERGY,)
)

#: ``n_steps, dt, t0``: the leading arguments of the step kernels.
STEP_ARGS = (types.int64, types.float64, types.float64)

#: ``constrain_and_update``: dt, t and the state arguments without ``ku``. Declared, so that
#: a call from Python (as the implicit loop makes) converts the law's kernel to the
#: first-class function type instead of compiling a second specialisation per law.
CONSTRAIN_SIGNATURE = types.boolean(types.float64, types.float64, *STATE_ARGS[:4],
                                    *STATE_ARGS[5:])


#: Fixed number of chunks of the all-DOF loops: the position update adds its partial sums of
#: the works in chunk order, so the works do not depend on the thread count.
N_CHUNKS = 64


@numba.njit(cache=True, inline="always")
def _update_run(dt, f_ext, cv, v_new, v, u, start, stop, works):
    """``v = v_new``, ``u += dt v_new`` for entries ``start <= i < stop``; return ``works``
    (pressure, viscous) plus their sums of ``vbar f_ext`` and ``vbar cv``, ``vbar`` the
    mid-step velocity."""
    w_pressure, d_viscous = works
    for k in range(start, stop):
        i = numba.uint64(k)
        vbar = 0.5 * (v_new[i] + v[i])
        w_pressure += vbar * f_ext[i]
        d_viscous += vbar * cv[i]
        v[i] = v_new[i]
        u[i] += dt * v_new[i]
    return w_pressure, d_viscous


@numba.njit(parallel=True, cache=True)
def update_positions(dt, f_ext, cv, v_new, v, u, partial):
    """``v = v_new``, ``u += dt v_new``, and per chunk of DOFs the sums of
    ``vbar f_ext`` and ``vbar cv`` (``vbar`` the mid-step velocity) into ``partial (2, N)``."""
    n = u.size
    n_chunks = partial.shape[1]
    for c in numba.prange(n_chunks):
        partial[0, c], partial[1, c] = _update_run(dt, f_ext, cv, v_new, v, u, c * n // n_chunks,
                                                   (c + 1) * n // n_chunks, (0.0, 0.0))


@numba.njit(cache=True)
def constrain(dt, t, minv, u, v, v_new, bottom_dofs, slip, law_params, law_state, normal,
              traction, speed, rod_dofs, rod_u0, v_rod, rod_on, rod_force, energy):
    """Rod, contact and friction corrections of ``v_new`` and their works (serial: a few
    hundred nodes).

    The per-DOF arrays may be in any layout: ``bottom_dofs[b]`` gives the x, y, z entries of
    bottom node ``b`` and ``rod_dofs`` the rod's entries in it (node-major for the CSR loop,
    component-major for the stencil loop).
    """
    # Rigid rod: prescribed y-displacement at the rod nodes.
    if rod_on:
        for r in range(rod_dofs.size):
            d = rod_dofs[r]
            vr = (rod_u0[r] + v_rod * (t + dt) - u[d]) / dt
            force = (vr - v_new[d]) / (dt * minv[d])
            rod_force[r] = force
            energy[W_ROD] += dt * 0.5 * (vr + v[d]) * force
            v_new[d] = vr
    # Bottom: unilateral normal contact, then friction through the law.
    for b in range(bottom_dofs.shape[0]):
        dx, dy, dz = bottom_dofs[b, 0], bottom_dofs[b, 1], bottom_dofs[b, 2]
        m = 1.0 / minv[dx]
        vz_trial = v_new[dz]
        vz = vz_trial
        n_force = 0.0
        if u[dz] + dt * vz_trial < 0.0:
            vz = -u[dz] / dt
            n_force = m * (vz - vz_trial) / dt
        v_new[dz] = vz
        wx = v_new[dx]
        wy = v_new[dy]
        w = np.sqrt(wx * wx + wy * wy)
        s, mu = slip(w, dt * n_force / m, dt, law_params, b, law_state)
        scale = s / w if w > 0.0 else 0.0
        vx = wx * scale
        vy = wy * scale
        tx = m * (vx - wx) / dt
        ty = m * (vy - wy) / dt
        v_new[dx] = vx
        v_new[dy] = vy
        normal[b] = n_force
        traction[b, 0] = tx
        traction[b, 1] = ty
        speed[b] = s
        energy[W_FRICTION] += 0.5 * dt * ((vx + v[dx]) * tx + (vy + v[dy]) * ty)
        energy[W_CONTACT] += 0.5 * dt * (vz + v[dz]) * n_force


@numba.njit(cache=True)
def add_works(dt, partial, energy):
    """Add the per-chunk sums of :func:`update_positions` (or
    :func:`update_stencil_positions`) to the works, in chunk order; False if non-finite."""
    w_pressure = 0.0
    d_viscous = 0.0
    for c in range(partial.shape[1]):
        w_pressure += partial[0, c]
        d_viscous += partial[1, c]
    energy[W_PRESSURE] += dt * w_pressure
    energy[D_VISCOUS] += dt * d_viscous
    return np.isfinite(d_viscous)


@numba.njit(CONSTRAIN_SIGNATURE, cache=True)
def constrain_and_update(dt, t, minv, f_ext, u, v, cv, v_new, bottom_dofs, slip, law_params,
                         law_state, normal, traction, speed, rod_dofs, rod_u0, v_rod, rod_on,
                         rod_force, energy):
    """:func:`constrain`, then the works of pressure and viscosity and the ``u, v`` update of
    all DOFs (:func:`update_positions`). Returns False when the state became non-finite."""
    constrain(dt, t, minv, u, v, v_new, bottom_dofs, slip, law_params, law_state, normal,
              traction, speed, rod_dofs, rod_u0, v_rod, rod_on, rod_force, energy)
    partial = np.empty((2, N_CHUNKS))
    update_positions(dt, f_ext, cv, v_new, v, u, partial)
    return add_works(dt, partial, energy)



"""numba kernels of the explicit contact loop.

One call of :func:`advance_csr` or :func:`advance_stencil` performs ``n_steps`` steps of the
central-difference scheme (velocity at half steps, viscous force at the previous half step)::

    v*        = v^{n-1/2} + dt M^-1 (f_ext - K u^n - C v^{n-1/2})
    v^{n+1/2} = v* corrected by the rod, the normal contact and friction (per node, exact)
    u^{n+1}   = u^n + dt v^{n+1/2}

* Rod DOFs (y at the rod nodes) are driven to ``u = u0 + v_rod t``; their reaction is F_T.
* A bottom node whose predicted ``u_z`` would become negative is projected onto ``u_z = 0``;
  the projection force is its normal force ``N >= 0``. Otherwise it is free (lift-off).
* Friction: the law's slip kernel solves the implicit balance for the new tangential speed
  (see :mod:`laws.base`); the loop applies it along the trial velocity.

The kernel also accumulates the work of every force with the mid-step velocity
``(v^{n+1/2} + v^{n-1/2}) / 2``; with the discrete energy
``E^{n+1/2} = 1/2 v M v + 1/2 u^{n+1} K u^n`` the budget then closes to round-off:
``dE = W_rod + W_pressure + W_friction + W_contact - D_viscous``.

The two step kernels differ in how they compute ``K u`` and ``C v``, and so in the layout
of the per-DOF arrays they step: a 3x3-block CSR product (any mesh) on the node-major
arrays, or the structured-grid stencil of :mod:`skfric.stencil` (the box, no stored matrix)
on a component-major copy in the stencil's node order, in which runs of nodes are
contiguous for SIMD loops. :func:`constrain` serves both through DOF maps. Each
is compiled once for all friction laws (they arrive as first-class functions) and cached on
disk by numba.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from laws import SLIP_KERNEL_TYPE

# The step kernels are non-parallel functions that call parallel ones. Loading them from
# numba's cache links against the thread scheduler's symbols ("allocate_sched"), which exist
# only once the threading layer is up, so start it before the eager compilations below.
numba.np.ufunc.parallel._launch_threads()

#: Indices of the energy accumulator.
W_ROD, W_PRESSURE, D_VISCOUS, W_FRICTION, W_CONTACT = range(5)
N_ENERGY = 5

_f8 = types.float64[::1]
_u4 = types.uint32[::1]
_i8 = types.int64[::1]
_f8_2d = types.float64[:, :]
_f8_blocks = types.float64[:, ::1]
_f8_3d = types.float64[:, :, ::1]
_b1_2d = types.boolean[:, ::1]
_i8_2d = types.int64[:, ::1]

#: Arguments shared by both step kernels, after their operator arrays.
_STATE_ARGS = (
    _f8, _f8,  # inverse lumped mass, external force
    _f8, _f8, _f8, _f8, _f8,  # u, v (updated), work arrays: ku, cv, v_new
    _i8_2d, SLIP_KERNEL_TYPE, _f8_2d, _f8_2d,  # bottom DOFs (n, 3), slip kernel, law params, state
    _f8, _f8_2d, _f8,  # out per bottom node: normal force, traction (n, 2), slip speed
    _i8, _f8, types.float64, types.boolean, _f8,  # rod DOFs, rod u0, v_rod, rod on, rod force
    _f8,  # energy accumulator (N_ENERGY,)
)
_STEP_ARGS = (types.int64, types.float64, types.float64)  # n_steps, dt, t0

#: ``advance_csr``: 3x3-block CSR operator (indptr, indices, K blocks, C blocks).
CSR_SIGNATURE = types.int64(*_STEP_ARGS, _u4, _u4, _f8_blocks, _f8_blocks, *_STATE_ARGS)

#: ``advance_stencil``: structured-grid operator (see :mod:`skfric.stencil`).
STENCIL_SIGNATURE = types.int64(*_STEP_ARGS, _f8_3d, _f8_3d, _i8, _b1_2d, _i8, _i8, _f8_3d,
                                *_STATE_ARGS)

#: ``constrain_and_update``: dt, t and the state arguments without ``ku``. Declared, so that
#: a call from Python (as the implicit loop makes) converts the law's kernel to the
#: first-class function type instead of compiling a second specialisation per law.
CONSTRAIN_SIGNATURE = types.boolean(types.float64, types.float64, *_STATE_ARGS[:4],
                                    *_STATE_ARGS[5:])


@numba.njit(cache=True, inline="always")
def _accumulate(kb, cb, u, v, j, k0, k1, k2, c0, c1, c2):
    """Add ``kb @ u[j:j+3]`` to ``k*`` and ``cb @ v[j:j+3]`` to ``c*`` (3x3 blocks as 9 values,
    row-major); return the six sums."""
    u0, u1, u2 = u[j], u[j + 1], u[j + 2]
    v0, v1, v2 = v[j], v[j + 1], v[j + 2]
    return (k0 + kb[0] * u0 + kb[1] * u1 + kb[2] * u2,
            k1 + kb[3] * u0 + kb[4] * u1 + kb[5] * u2,
            k2 + kb[6] * u0 + kb[7] * u1 + kb[8] * u2,
            c0 + cb[0] * v0 + cb[1] * v1 + cb[2] * v2,
            c1 + cb[3] * v0 + cb[4] * v1 + cb[5] * v2,
            c2 + cb[6] * v0 + cb[7] * v1 + cb[8] * v2)


@numba.njit(cache=True, inline="always")
def _store(node, k0, k1, k2, c0, c1, c2, minv, f_ext, v, dt, ku, cv, v_new):
    """Store ``K u``, ``C v`` of a node and its trial velocity."""
    i = 3 * node
    ku[i], ku[i + 1], ku[i + 2] = k0, k1, k2
    cv[i], cv[i + 1], cv[i + 2] = c0, c1, c2
    v_new[i] = v[i] + dt * minv[i] * (f_ext[i] - k0 - c0)
    v_new[i + 1] = v[i + 1] + dt * minv[i + 1] * (f_ext[i + 1] - k1 - c1)
    v_new[i + 2] = v[i + 2] + dt * minv[i + 2] * (f_ext[i + 2] - k2 - c2)


@numba.njit(cache=True, parallel=True)
def csr_forces(indptr, indices, kblocks, cblocks, minv, f_ext, u, v, dt, ku, cv, v_new):
    """``ku = K u``, ``cv = C v`` and the trial velocity, one node (3x3 block row) at a time.

    K and C share one block pattern, so the indices are read once for both matrices.
    """
    for node in numba.prange(indptr.size - 1):
        k0 = k1 = k2 = c0 = c1 = c2 = 0.0
        for q in range(indptr[node], indptr[node + 1]):
            k0, k1, k2, c0, c1, c2 = _accumulate(kblocks[q], cblocks[q], u, v, 3 * indices[q],
                                                 k0, k1, k2, c0, c1, c2)
        _store(node, k0, k1, k2, c0, c1, c2, minv, f_ext, v, dt, ku, cv, v_new)


#: Fixed number of chunks of the all-DOF loops: the position update adds its partial sums of
#: the works in chunk order, so the works do not depend on the thread count.
N_CHUNKS = 64


#: Parts each z-plane is split into (along the mid axis) for the threads of
#: :func:`stencil_forces`.
PLANE_PARTS = 2


@numba.njit(cache=True, parallel=True)
def to_components(u, v, order, comps):
    """``comps[0, a, k] = u[3 order[k] + a]``, ``comps[1, a, k] = v[3 order[k] + a]``:
    node-major to component-major in the stencil's node order, so that runs of consecutive
    nodes are contiguous for SIMD loops."""
    n_nodes = comps.shape[2]
    for c in numba.prange(N_CHUNKS):
        for k in range(c * n_nodes // N_CHUNKS, (c + 1) * n_nodes // N_CHUNKS):
            i = 3 * order[k]
            for a in range(3):
                comps[0, a, k] = u[i + a]
                comps[1, a, k] = v[i + a]


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def _block_run(out, x, block, n0, n1, offset, add):
    """``out[:, n] (+)= block @ x[:, n + offset]`` for the nodes ``n0 <= n < n1``: added to
    ``out`` if ``add``, else stored.

    ``out``, ``x``: ``(3, n_nodes)``. Unsigned indices spare numba's negative-index check,
    which would keep LLVM from vectorising the loop.
    """
    o0, o1, o2 = out[0], out[1], out[2]
    x0, x1, x2 = x[0], x[1], x[2]
    if add:
        for n in range(n0, n1):
            i = numba.uint64(n)
            j = numba.uint64(n + offset)
            y0, y1, y2 = x0[j], x1[j], x2[j]
            o0[i] += block[0] * y0 + block[1] * y1 + block[2] * y2
            o1[i] += block[3] * y0 + block[4] * y1 + block[5] * y2
            o2[i] += block[6] * y0 + block[7] * y1 + block[8] * y2
    else:
        for n in range(n0, n1):
            i = numba.uint64(n)
            j = numba.uint64(n + offset)
            y0, y1, y2 = x0[j], x1[j], x2[j]
            o0[i] = block[0] * y0 + block[1] * y1 + block[2] * y2
            o1[i] = block[3] * y0 + block[4] * y1 + block[5] * y2
            o2[i] = block[6] * y0 + block[7] * y1 + block[8] * y2


@numba.njit(cache=True, inline="always")
def _run_forces(k_blocks, c_blocks, offsets, coupled, t, comps, n0, n1):
    """K u and C v into ``comps[2]``, ``comps[3]`` for a run ``n0 <= n < n1`` of nodes of
    one type ``t``."""
    add = False
    for o in range(27):
        if coupled[t, o]:
            _block_run(comps[2], comps[0], k_blocks[t, o], n0, n1, offsets[o], add)
            _block_run(comps[3], comps[1], c_blocks[t, o], n0, n1, offsets[o], add)
            add = True


@numba.njit(cache=True, inline="always")
def _node_forces(k_blocks, c_blocks, offsets, coupled, t, comps, node):
    """K u and C v of one node of type ``t`` into ``comps[2]``, ``comps[3]`` (scalar)."""
    k0 = k1 = k2 = c0 = c1 = c2 = 0.0
    u0, u1, u2 = comps[0, 0], comps[0, 1], comps[0, 2]
    v0, v1, v2 = comps[1, 0], comps[1, 1], comps[1, 2]
    for o in range(27):
        if coupled[t, o]:
            j = numba.uint64(node + offsets[o])
            kb = k_blocks[t, o]
            cb = c_blocks[t, o]
            y0, y1, y2 = u0[j], u1[j], u2[j]
            w0, w1, w2 = v0[j], v1[j], v2[j]
            k0 += kb[0] * y0 + kb[1] * y1 + kb[2] * y2
            k1 += kb[3] * y0 + kb[4] * y1 + kb[5] * y2
            k2 += kb[6] * y0 + kb[7] * y1 + kb[8] * y2
            c0 += cb[0] * w0 + cb[1] * w1 + cb[2] * w2
            c1 += cb[3] * w0 + cb[4] * w1 + cb[5] * w2
            c2 += cb[6] * w0 + cb[7] * w1 + cb[8] * w2
    comps[2, 0, node], comps[2, 1, node], comps[2, 2, node] = k0, k1, k2
    comps[3, 0, node], comps[3, 1, node], comps[3, 2, node] = c0, c1, c2


@numba.njit(cache=True, inline="always")
def _store_forces(comps, order, minv, f_ext, v, dt, ku, cv, v_new, first, last):
    """``ku``, ``cv`` (node-major) and the trial velocity of the kernel-order nodes
    ``first <= k < last`` from ``comps[2]``, ``comps[3]``. One-dimensional views and unsigned
    indices keep the loop free of numba's negative-index checks (this pass took 21 of the
    90 us of the default case's forces with one thread, 13 us now)."""
    kx, ky, kz = comps[2, 0], comps[2, 1], comps[2, 2]
    cx, cy, cz = comps[3, 0], comps[3, 1], comps[3, 2]
    one = numba.uint64(1)
    for k in range(first, last):
        j = numba.uint64(k)
        i0 = numba.uint64(3 * order[j])
        i1 = i0 + one
        i2 = i1 + one
        k0, k1, k2 = kx[j], ky[j], kz[j]
        c0, c1, c2 = cx[j], cy[j], cz[j]
        ku[i0], ku[i1], ku[i2] = k0, k1, k2
        cv[i0], cv[i1], cv[i2] = c0, c1, c2
        v_new[i0] = v[i0] + dt * minv[i0] * (f_ext[i0] - k0 - c0)
        v_new[i1] = v[i1] + dt * minv[i1] * (f_ext[i1] - k1 - c1)
        v_new[i2] = v[i2] + dt * minv[i2] * (f_ext[i2] - k2 - c2)


@numba.njit(cache=True, inline="always")
def _part(item, shape):
    """Work item ``item`` of the stencil loops: its z-plane ``iz`` and mid-axis lines
    ``ma <= i_mid < mb`` (kernel-order nodes ``(iz * N_mid + ma) * N_fast`` up to
    ``(iz * N_mid + mb) * N_fast``)."""
    iz = item // PLANE_PARTS
    part = item % PLANE_PARTS
    return iz, part * shape[0] // PLANE_PARTS, (part + 1) * shape[0] // PLANE_PARTS


@numba.njit(cache=True, inline="always")
def _part_forces(item, k_blocks, c_blocks, offsets, coupled, shape, comps):
    """K u and C v into ``comps[2]``, ``comps[3]`` for work item ``item`` (a part of a
    z-plane); return its kernel-order node range ``first, last``.

    Every z-plane is split along the mid axis into :data:`PLANE_PARTS` parts. In a part, the
    nodes inside along the mid axis (and the fast-axis faces between them) form one
    contiguous run that gets the stencil of the type "inside along mid and fast" as SIMD
    loops; the mid-axis face lines get theirs the same way; then the fast-axis face nodes,
    which got wrong values in the first run, are recomputed one by one. Every node's forces
    are stored (no zeroing pass): its first coupled block is stored, the others added.
    """
    n_mid, n_fast, nz = shape[0], shape[1], shape[2]
    iz, ma, mb = _part(item, shape)
    tz = 0 if iz == 0 else (2 if iz == nz - 1 else 1)
    ia, ib = max(ma, 1), min(mb, n_mid - 1)
    if ia < ib:  # lines inside along mid: one run, fast-axis faces included (redone below)
        _run_forces(k_blocks, c_blocks, offsets, coupled, tz * 9 + 4, comps,
                    (iz * n_mid + ia) * n_fast + 1, (iz * n_mid + ib) * n_fast - 1)
    for im, tm in ((0, 0), (n_mid - 1, 2)):  # the mid-axis face lines
        if ma <= im < mb:
            _run_forces(k_blocks, c_blocks, offsets, coupled, tz * 9 + tm * 3 + 1,
                        comps, (iz * n_mid + im) * n_fast + 1,
                        (iz * n_mid + im + 1) * n_fast - 1)
    for im in range(ma, mb):  # the fast-axis face nodes, one by one
        tm = 0 if im == 0 else (2 if im == n_mid - 1 else 1)
        for i_fast, tf in ((0, 0), (n_fast - 1, 2)):
            node = (iz * n_mid + im) * n_fast + i_fast
            t = tz * 9 + tm * 3 + tf
            _node_forces(k_blocks, c_blocks, offsets, coupled, t, comps, node)
    return (iz * n_mid + ma) * n_fast, (iz * n_mid + mb) * n_fast


@numba.njit(cache=True, parallel=True)
def stencil_forces(k_blocks, c_blocks, offsets, coupled, shape, order, comps, minv, f_ext, u,
                   v, dt, ku, cv, v_new):
    """Same results as :func:`csr_forces` from the per-type stencils of :mod:`skfric.stencil`.

    ``k_blocks``, ``c_blocks``: ``(27 types, 27 offsets, 9)``, ``shape`` ``(N_mid, N_fast,
    Nz)`` and ``order`` in the stencil's node order; ``comps``: ``(5, 3, n_nodes)`` scratch,
    component-major in that order (see :func:`stencil_step_forces`). Node-major in and out,
    so it copies ``u``, ``v`` in and the results out; the loop's step does not.
    """
    to_components(u, v, order, comps)
    for item in numba.prange(shape[2] * PLANE_PARTS):
        first, last = _part_forces(item, k_blocks, c_blocks, offsets, coupled, shape, comps)
        _store_forces(comps, order, minv, f_ext, v, dt, ku, cv, v_new, first, last)


@numba.njit(cache=True, parallel=True)
def stencil_step_forces(k_blocks, c_blocks, offsets, coupled, shape, comps, minv, f_ext, dt):
    """The stencil's ``K u``, ``C v`` and trial velocity, all component-major in the
    stencil's node order: ``comps[0]`` u, ``comps[1]`` v in; ``comps[2]`` K u, ``comps[3]``
    C v, ``comps[4]`` the trial velocity out; ``minv``, ``f_ext`` ``(3, n_nodes)``."""
    for item in numba.prange(shape[2] * PLANE_PARTS):
        first, last = _part_forces(item, k_blocks, c_blocks, offsets, coupled, shape, comps)
        for a in range(3):
            ka, ca, va, wa = comps[2, a], comps[3, a], comps[1, a], comps[4, a]
            ma, fa = minv[a], f_ext[a]
            for k in range(first, last):
                j = numba.uint64(k)
                wa[j] = va[j] + dt * ma[j] * (fa[j] - ka[j] - ca[j])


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


@numba.njit(cache=True, parallel=True)
def update_stencil_positions(dt, shape, comps, f_ext, partial):
    """:func:`update_positions` on the stencil loop's component-major state (``comps[0]`` u,
    ``[1]`` v, ``[3]`` C v, ``[4]`` v_new; ``f_ext`` ``(3, n_nodes)``), by the work items of
    :func:`stencil_step_forces`, so that each thread updates the nodes whose forces it
    computed (they are in its cache). ``partial``: ``(2, n_items)``, a fixed partition."""
    n_mid, n_fast = shape[0], shape[1]
    for item in numba.prange(shape[2] * PLANE_PARTS):
        iz, ma, mb = _part(item, shape)
        works = (0.0, 0.0)
        for a in range(3):
            works = _update_run(dt, f_ext[a], comps[3, a], comps[4, a], comps[1, a],
                                comps[0, a], (iz * n_mid + ma) * n_fast,
                                (iz * n_mid + mb) * n_fast, works)
        partial[0, item], partial[1, item] = works


@numba.njit(cache=True, parallel=True)
def from_components(comps, order, u, v, ku, cv, v_new):
    """Copy ``comps[0..4]`` (u, v, K u, C v, trial velocity; component-major in the
    stencil's node order) back to the node-major ``u``, ``v``, ``ku``, ``cv``, ``v_new``."""
    n_nodes = comps.shape[2]
    for c in numba.prange(N_CHUNKS):
        for k in range(c * n_nodes // N_CHUNKS, (c + 1) * n_nodes // N_CHUNKS):
            i = 3 * order[k]
            for a in range(3):
                u[i + a] = comps[0, a, k]
                v[i + a] = comps[1, a, k]
                ku[i + a] = comps[2, a, k]
                cv[i + a] = comps[3, a, k]
                v_new[i + a] = comps[4, a, k]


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


@numba.njit(CSR_SIGNATURE, cache=True)
def advance_csr(n_steps, dt, t0, indptr, indices, kblocks, cblocks, minv, f_ext, u, v, ku, cv,
                v_new, bottom_dofs, slip, law_params, law_state, normal, traction, speed,
                rod_dofs, rod_u0, v_rod, rod_on, rod_force, energy):
    """Advance ``n_steps`` steps in place with the CSR operator; return the steps done.

    Stops early (returning the step count so far) when the state becomes non-finite.
    """
    for step in range(n_steps):
        csr_forces(indptr, indices, kblocks, cblocks, minv, f_ext, u, v, dt, ku, cv, v_new)
        if not constrain_and_update(dt, t0 + step * dt, minv, f_ext, u, v, cv, v_new,
                                    bottom_dofs, slip, law_params, law_state, normal,
                                    traction, speed, rod_dofs, rod_u0, v_rod, rod_on,
                                    rod_force, energy):
            return step + 1
    return n_steps


@numba.njit(STENCIL_SIGNATURE, cache=True)
def advance_stencil(n_steps, dt, t0, k_blocks, c_blocks, offsets, coupled, shape, order,
                    comps, minv, f_ext, u, v, ku, cv, v_new, bottom_dofs, slip, law_params,
                    law_state, normal, traction, speed, rod_dofs, rod_u0, v_rod, rod_on,
                    rod_force, energy):
    """Advance ``n_steps`` steps in place with the stencil operator; return the steps done.

    The steps run on the component-major copy of the state in ``comps`` (no per-step
    reordering): ``minv``, ``f_ext``, ``bottom_dofs`` and ``rod_dofs`` come in that layout
    (flat, ``a * n_nodes + k``), while ``u``, ``v`` and the work arrays are node-major and are
    copied in at the start and out at the end of the call.
    """
    n = comps.shape[2]
    to_components(u, v, order, comps)
    minv_c = minv.reshape((3, n))
    f_ext_c = f_ext.reshape((3, n))
    u_c, v_c = comps[0].reshape(3 * n), comps[1].reshape(3 * n)
    v_new_c = comps[4].reshape(3 * n)
    partial = np.empty((2, shape[2] * PLANE_PARTS))
    done = n_steps
    for step in range(n_steps):
        stencil_step_forces(k_blocks, c_blocks, offsets, coupled, shape, comps, minv_c,
                            f_ext_c, dt)
        constrain(dt, t0 + step * dt, minv, u_c, v_c, v_new_c, bottom_dofs, slip, law_params,
                  law_state, normal, traction, speed, rod_dofs, rod_u0, v_rod, rod_on,
                  rod_force, energy)
        update_stencil_positions(dt, shape, comps, f_ext_c, partial)
        if not add_works(dt, partial, energy):
            done = step + 1
            break
    from_components(comps, order, u, v, ku, cv, v_new)
    return done

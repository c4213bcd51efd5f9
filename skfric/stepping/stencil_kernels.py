"""numba kernels of the structured-grid operator (:mod:`skfric.stepping.stencil`).

The step runs on a component-major copy of the state in the stencil's node order
(``comps``, shape ``(5, 3, n_nodes)``: u, v, K u, C v, trial velocity), in which runs of
consecutive nodes are contiguous for SIMD loops; :func:`advance_stencil` copies the
node-major state in at the start of a call and out at its end, not every step.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from .constraints import (N_CHUNKS, STATE_ARGS, STEP_ARGS, _b1_2d, _f8_3d, _i8, _update_run,
                          add_works, constrain)

#: ``advance_stencil``: structured-grid operator (see :mod:`skfric.stepping.stencil`).
STENCIL_SIGNATURE = types.int64(*STEP_ARGS, _f8_3d, _f8_3d, _i8, _b1_2d, _i8, _i8, _f8_3d,
                                *STATE_ARGS)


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

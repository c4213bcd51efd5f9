"""Mirror symmetry about x = W/2 of a block pushed by a centred rod.

The continuum problem is symmetric under x -> W - x, but the six-tetrahedra split of each
cube is not (its shared diagonal goes one way), so the discrete solution is symmetric only
up to a discretisation error, which must be small and shrink with dx. Measured at the
precursor stage (U = 1e-3, 20-40 % of the interface slipping) on the unit cube pushed by a
rod of side H/2 (a whole number of cells at every dx used), area-weighted L1 norms over the
interface:

=====  ================  ================================  =============  ===============
dx     asymmetry of v_y  antisymmetry of v_x (over |v_y|)  slipping area  |F_x| / |F_y|
=====  ================  ================================  =============  ===============
H/4    0.086             0.121                             0.28           7.3e-5
H/8    0.040             0.048                             0.17           8.7e-5
H/10   0.028             0.039                             0.13           4.7e-5
=====  ================  ================================  =============  ===============

``F_x``, ``F_y``: the total interface tractions, largest ratio over the loading up to U.
The total x-traction stays at ~1e-4 of the friction force at every dx without a trend (a
sum of nearly cancelling nodal values); it is bounded, not required to shrink. The
pressure asymmetry (~2 % in L1) does not shrink from H/4 to H/10 and is not tested.
"""

import numpy as np
import pytest

import skfric

from conftest import small_params

U_SNAP = 1e-3

#: Bounds on the asymmetries at each dx: about 1.5 x the values measured above, so that a
#: change of the discretisation that doubles the asymmetry, or a mirror-breaking bug in the
#: rod or the friction (of order 1), fails.
BOUNDS = {0.25: (0.15, 0.2), 0.125: (0.07, 0.08), 0.1: (0.05, 0.06)}

#: Bound on |F_x| / |F_y| at every dx: 10 x the largest measured (8.7e-5); friction with x
#: and y mixed up, or one-sided, gives order 1.
FX_OVER_FY = 1e-3


def mirror_index(x, y, dx, width):
    """For every bottom node, the index of the node at ``(W - x, y)``."""
    key = {(round(a / dx), round(b / dx)): i for i, (a, b) in enumerate(zip(x, y))}
    n = round(width / dx)
    return np.array([key[(n - round(a / dx), round(b / dx))] for a, b in zip(x, y)])


def run_centred(dx):
    """The unit cube with a centred rod of side H/2 pushed to ``U_SNAP``; return the result
    and the largest ``|sum t_x| / |sum t_y|`` of the interface tractions over the records
    after the start (the rod's push has built up a y friction force)."""
    p = small_params(dx=dx, rod_side=0.5, u_end=U_SNAP).replace(snapshot_u=(U_SNAP,))
    ratios = []

    def total_traction(sim):
        tx, ty = sim.loop.traction.sum(axis=0)
        if sim.loop.rod_displacement > 0.1 * U_SNAP:
            ratios.append(abs(tx) / abs(ty))
    result = skfric.Simulation(p).run(threads=1, observers=[total_traction])
    return result, max(ratios)


def asymmetry(result, dx, width=1.0):
    """Area-weighted L1 asymmetry of ``v_y`` and antisymmetry of ``v_x`` (relative to
    ``|v_y|``) of the interface snapshot, and its slipping area fraction."""
    it = result.interface
    area = it["area"]
    mirror = mirror_index(it["x"], it["y"], dx, width)
    vx, vy, slip = it["vx"][-1], it["vy"][-1], it["slip"][-1]
    scale = np.sum(area * np.abs(vy))
    return (np.sum(area * np.abs(vy - vy[mirror])) / scale,
            np.sum(area * np.abs(vx + vx[mirror])) / scale,
            np.sum(area * slip) / np.sum(area))


def test_mirror_map_pairs_the_bottom_nodes():
    r, _ = run_centred(0.25)
    it = r.interface
    mirror = mirror_index(it["x"], it["y"], 0.25, 1.0)
    assert np.array_equal(np.sort(mirror), np.arange(mirror.size))
    assert np.array_equal(mirror[mirror], np.arange(mirror.size))
    np.testing.assert_allclose(it["x"][mirror], 1.0 - it["x"], atol=1e-12)


def test_the_interface_is_nearly_symmetric_at_h4():
    """At H/4 the slip map is mirror symmetric within the measured bounds, and the total
    x-traction is a small fraction of the total y friction force.

    Catches a bug that breaks the mirror symmetry at order 1: x and y components of the
    friction mixed up, the rod placed off centre, a sign error on one side.
    """
    r, fx_over_fy = run_centred(0.25)
    vy_asym, vx_anti, slipping = asymmetry(r, 0.25)
    assert 0.2 < slipping < 0.6  # the precursor has grown, the block is not sliding
    assert vy_asym < BOUNDS[0.25][0] and vx_anti < BOUNDS[0.25][1]
    # measured 7.3e-5 over the loading up to U_SNAP
    assert fx_over_fy < FX_OVER_FY


@pytest.mark.slow
def test_the_asymmetry_shrinks_with_dx():
    """H/4, H/8, H/10 (about 20 s): both asymmetries fall monotonically with dx and stay
    within the bounds at each dx, as a discretisation error must."""
    measured = {}
    for dx in (0.25, 0.125, 0.1):
        result, fx_over_fy = run_centred(dx)
        assert fx_over_fy < FX_OVER_FY, dx
        measured[dx] = asymmetry(result, dx)
    for dx, (vy_asym, vx_anti, slipping) in measured.items():
        assert 0.1 < slipping < 0.6
        assert vy_asym < BOUNDS[dx][0] and vx_anti < BOUNDS[dx][1], (dx, measured[dx])
    for k in (0, 1):
        values = [measured[dx][k] for dx in (0.25, 0.125, 0.1)]
        assert values[0] > values[1] > values[2], values

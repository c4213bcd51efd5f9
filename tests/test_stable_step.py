"""The stable step of the explicit 3D scheme is tight, and mu_M converges with the mesh.

``skfric.loop.stable_dt`` bounds every mode by ``dt^2 w^2 + 2 c dt <= 4`` with the largest
``w^2`` of ``M^-1 K`` and the largest ``c`` of ``M^-1 C``. With the default viscosities
(``eta2 / eta1 = 1`` against ``lambda / (2 mu) = 1.06``) C is nearly proportional to K, so one
mode nearly has both and the bound is nearly the true limit: 5 % above it the scheme must
blow up, 5 % below it must not. Past the limit the fastest mode, which is viscous
(``c dt ~ 2``), is multiplied by about ``-(1 + c dt - 2) = -1.1`` per step at 1.05 x, i.e.
its energy by 1.21: from round-off (1e-32 of the energy) to a million times the energy in
about 500 steps, from a random field (a share ~1/n_dof of the energy) in about 100.
"""

import numpy as np
import pytest

import laws
import skfric
from skfric import Geometry, Loading, Material
from skfric.assembly import assemble
from skfric.loop import ContactLoop, stable_dt
from skfric.mesh import build_mesh
from skfric.record import COLUMN
from skfric.stencil import build_stencil

from conftest import small_params

#: Steps within which 1.05 x dt_stable must blow up (energy x 1e6): four times the ~500
#: steps the growth factor 1.21 per step needs from round-off (see the module docstring).
N_STEPS = 2000
RUNAWAY = 1e6


def energy(loop) -> float:
    return loop.kinetic_energy() + loop.elastic_energy()


def energy_growth(loop, n_steps=N_STEPS, chunk=100) -> float:
    """Largest ``(kinetic + elastic) / initial`` over ``n_steps`` steps (inf once the state
    is non-finite)."""
    e0 = energy(loop)
    worst = 1.0
    for _ in range(n_steps // chunk):
        done = loop.advance(chunk)
        e = energy(loop)
        if done < chunk or not np.isfinite(e):
            return np.inf
        worst = max(worst, e / e0)
    return worst


@pytest.mark.parametrize("operator", ["stencil", "csr"])
def test_free_vibration_blows_up_just_above_dt_stable(operator, rng):
    """A free H/4 block (no contact, no rod, no load) from a random displacement field:
    energy x 1e6 within 200 steps at 1.05 x dt_stable, no growth at all over 2000 steps at
    0.95 x (measured: 0.89 of the initial energy at most, viscosity dissipates).

    Catches a ``stable_dt`` that is too large (a run at its step would blow up) or far too
    conservative (a factor 1.05 above it would still be stable), e.g. a dropped factor 2 in
    ``c`` or a missing square root.
    """
    block = build_mesh(Geometry(L=1.0, W=1.0, H=1.0, dx=0.25), Loading(rod_side=0.25))
    material = Material()
    matrices = assemble(block, material)
    dt = stable_dt(matrices)
    stencil = build_stencil(block, material) if operator == "stencil" else None
    u0 = 1e-3 * rng.standard_normal(block.n_dofs)
    none = np.zeros(0, dtype=np.int64)
    growth = {}
    for factor, n_steps in ((1.05, 200), (0.95, N_STEPS)):
        loop = ContactLoop(matrices, np.zeros(block.n_dofs), none, none,
                           laws.ConstantFriction(0.0), factor * dt, 1.0, stencil=stencil)
        loop.u[:] = u0
        growth[factor] = energy_growth(loop, n_steps, chunk=50)
    assert growth[1.05] > RUNAWAY
    assert growth[0.95] <= 1.0


def loop_at(sim, dt):
    """A copy of ``sim``'s loop (its state, mid-run) stepping at ``dt``."""
    old = sim.loop
    loop = ContactLoop(sim.matrices, old.f_ext, old.bottom_nodes, old.rod_dofs, old.law, dt,
                       old.v_rod, stencil=old.stencil)
    for name in ("u", "v", "rod_u0", "law_state"):
        getattr(loop, name)[...] = getattr(old, name)
    loop.t = old.t
    return loop


def test_a_block_run_blows_up_just_above_dt_stable():
    """The H/4 block relaxed under its load and pushed until friction acts, then continued
    at 1.05 and at 0.95 x dt_stable: contact, friction (implicit per node) and the rod do
    not raise the limit, so the first blows up (energy x 1e6 or non-finite) within 2000
    steps from round-off alone, and the second stays within twice the energy over the same
    steps (the rod's work over 2000 steps is a few per cent of it).

    Catches a ``stable_dt`` that is too large or too conservative, and a contact or friction
    treatment that would make the loop less stable than the free block.
    """
    sim = skfric.Simulation(small_params(u_end=2e-4))
    sim.run(threads=1)
    assert sim.recorder.rows[-1][COLUMN["slip_area"]] > 0  # friction is active
    fast = energy_growth(loop_at(sim, 1.05 * sim.dt_stable))
    slow = energy_growth(loop_at(sim, 0.95 * sim.dt_stable))
    assert fast > RUNAWAY
    assert slow < 2.0

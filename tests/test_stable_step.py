"""The stable step of the explicit 3D scheme is tight, and mu_M converges with the mesh.

``skfric.stepping.stable_dt`` bounds every mode by ``dt^2 w^2 + 2 c dt <= 4`` with the largest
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
from skfric.stepping import ContactLoop, StencilOperator, build_stencil, stable_dt
from skfric.mesh import build_mesh
from skfric.record import COLUMN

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

    def operator_object():  # None: the CSR operator
        return StencilOperator(stencil) if stencil is not None else None
    u0 = 1e-3 * rng.standard_normal(block.n_dofs)
    none = np.zeros(0, dtype=np.int64)
    growth = {}
    for factor, n_steps in ((1.05, 200), (0.95, N_STEPS)):
        loop = ContactLoop(matrices, np.zeros(block.n_dofs), none, none,
                           laws.ConstantFriction(0.0), factor * dt, 1.0,
                           operator=operator_object())
        loop.u[:] = u0
        growth[factor] = energy_growth(loop, n_steps, chunk=50)
    assert growth[1.05] > RUNAWAY
    assert growth[0.95] <= 1.0


def loop_at(sim, dt):
    """A copy of ``sim``'s loop (its state, mid-run) stepping at ``dt``."""
    old = sim.loop
    loop = ContactLoop(sim.matrices, old.f_ext, old.bottom_nodes, old.rod_dofs, old.law, dt,
                       old.v_rod, operator=old.operator)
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


#: mu_M (first peak of F_T / F_N) of the unit cube pushed by a centred rod of side H/2,
#: measured: 0.2727 (H/4), 0.2972 (H/8), 0.3015 (H/10). The changes, 0.0245 and 0.0043,
#: follow first-order convergence: O(dx) predicts a ratio (1/8 - 1/10) / (1/4 - 1/8) = 0.2
#: between them (measured 0.18).
MU_M_MEASURED = {0.25: 0.2727, 0.125: 0.2972, 0.1: 0.3015}


@pytest.mark.slow
def test_mu_m_converges_with_the_mesh():
    """mu_M at H/4, H/8 and H/10 (about a minute): it rises towards a limit, the change from
    H/8 to H/10 is less than half the change from H/4 to H/8 (first order predicts 0.2), and
    the first-order (Richardson) estimate of the limit from H/8 and H/10 is within 10 % of
    the H/10 value (measured: 0.319, 5.7 % above it).

    Catches a mesh-dependent error in the interface (tributary areas, nodal masses or the
    friction scaling with dx) that would make mu_M drift instead of converge.
    """
    mu = {}
    for dx in MU_M_MEASURED:
        p = small_params(dx=dx, rod_side=0.5, u_end=0.02).replace(stop_after_events=1)
        mu[dx] = skfric.run(p, threads=1).summary["mu_m_first"]
    d1 = mu[0.125] - mu[0.25]
    d2 = mu[0.1] - mu[0.125]
    assert d1 > 0 and d2 > 0
    assert d2 < 0.5 * d1, mu
    # first order: mu(dx) = mu_0 - k dx, from the two finest meshes
    limit = mu[0.1] + d2 * 0.1 / (0.125 - 0.1)
    assert abs(limit / mu[0.1] - 1) < 0.1, (mu, limit)
    # the runs are deterministic; 5e-3 (a fifth of the H/4 -> H/8 change) allows for other
    # platforms and harmless changes of the loop, not for a change of the converged answer
    for dx, value in MU_M_MEASURED.items():
        assert mu[dx] == pytest.approx(value, abs=5e-3)

"""Variants of the implicit-viscosity loop kept for the measurements of docs/performance.md.

The library's :class:`skfric.stepping.ImplicitViscosityLoop` is backward Euler on the
damping, with the interface condensed exactly and a banded Cholesky solver. The study that
chose it compared:

* ``theta`` in ``[1/2, 1]``: the damping taken at ``v^{n-1/2} + theta dv`` (1/2 is
  Crank-Nicolson on the damping, stable up to the elastic limit ``2 / omega_max``);
* ``interface="split"``: the rod, contact and friction corrections applied to the trial
  velocity node by node with the lumped mass, as the explicit loop does (one solve per
  step, but an inconsistent operator split: the block is over-compressed at large steps);
* ``solver="splu"``: SuperLU (COLAMD ordering) instead of the banded Cholesky factor.

:func:`variant_simulation` sets up a :class:`skfric.Simulation` with one of them. Its
summary records ``integrator="implicit"`` and ``dt_factor`` but not the variant: the
benchmark scripts print the variant beside their numbers.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import skfric
from skfric.stepping import ImplicitViscosityLoop
from skfric.stepping.constraints import constrain_and_update


class VariantImplicitLoop(ImplicitViscosityLoop):
    """:class:`~skfric.stepping.ImplicitViscosityLoop` with the study's other options.

    Parameters
    ----------
    matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod, max_sweeps, tol
        As for :class:`~skfric.stepping.ImplicitViscosityLoop`.
    theta : float
        Weight of the new velocity in the damping force, in ``[1/2, 1]``.
    interface : {"condensed", "split"}
    solver : {"banded", "splu"}
    """

    def __init__(self, matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod,
                 theta: float = 1.0, interface: str = "condensed", solver: str = "banded",
                 **kwargs):
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta = {theta!r} is outside the allowed range [0.5, 1]")
        if interface not in ("split", "condensed"):
            raise ValueError(f"interface = {interface!r} is not one of 'split', 'condensed'")
        if solver not in ("banded", "splu"):
            raise ValueError(f"solver = {solver!r} is not one of 'banded', 'splu'")
        self.theta = float(theta)
        self.interface = interface
        self.solver = solver
        super().__init__(matrices, f_ext, bottom_nodes, rod_dofs, law, dt, v_rod, **kwargs)

    def _system_matrix(self):
        return (sp.diags(self.matrices.mass) + self.theta * self.dt * self.matrices.C).tocsr()

    def _factorise(self, A):
        if self.solver == "banded":
            return super()._factorise(A)
        return spla.splu(sp.csc_matrix(A), permc_spec="COLAMD", diag_pivot_thresh=0.0,
                         options=dict(SymmetricMode=True))

    def _damping_velocity(self, v_prev):
        return v_prev + self.theta * (self.v - v_prev)

    def _condense(self, A):
        if self.interface == "split":  # no interface system: one factorisation of A
            self._solver = self._factorise(A)
        else:
            super()._condense(A)

    def checkpoint_arrays(self):
        return {} if self.interface == "split" else super().checkpoint_arrays()

    def _advance(self, n_steps, t0, rod_on):
        if self.interface == "condensed":
            return super()._advance(n_steps, t0, rod_on)
        ku, cv, v_new = self.work
        k = self.kernel_arrays  # node-major: the CSR operator's layout
        mass, minv, dt = self.matrices.mass, self.minv, self.dt
        for step in range(n_steps):
            self.operator.forces(minv, self.f_ext, self.u, self.v, dt, ku, cv, v_new)
            rhs = mass * (v_new - self.v)  # = dt (f_ext - K u - C v)
            dv = self._solver.solve(rhs)
            # damping force actually applied, C (v + theta dv): theta dt C dv = rhs - M dv
            cv += (rhs - mass * dv) / dt
            np.add(self.v, dv, out=v_new)
            if not constrain_and_update(
                    dt, t0 + step * dt, minv, self.f_ext, self.u, self.v, cv, v_new,
                    k.bottom_dofs, self.law.slip, self.law_params, self.law_state,
                    self.normal, self.traction, self.speed, self.rod_dofs, self.rod_u0,
                    self.v_rod, rod_on, self.rod_force, self.energy):
                return step + 1
        return n_steps


def variant_simulation(params, dt_factor: float, **options) -> skfric.Simulation:
    """A :class:`skfric.Simulation` of ``params`` at ``dt_factor`` x the explicit stable
    step whose loop is a :class:`VariantImplicitLoop` with ``options`` (``theta``,
    ``interface``, ``solver``, ``max_sweeps``, ``tol``).

    Set up as an explicit run (which builds no implicit system), then given the implicit
    numerics, step and loop, so that its summary records the implicit integrator.
    """
    implicit = params.replace(numerics__integrator="implicit", numerics__dt_factor=dt_factor,
                              numerics__dt=None, numerics__operator="csr")
    sim = skfric.Simulation(params.replace(numerics__operator="csr"))
    sim.params = implicit
    sim.dt = dt_factor * sim.dt_stable
    old = sim.loop
    sim.loop = VariantImplicitLoop(sim.matrices, old.f_ext, old.bottom_nodes, old.rod_dofs,
                                   old.law, sim.dt, old.v_rod, **options)
    return sim

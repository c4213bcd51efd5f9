"""The explicit contact loop: the state of a run, relaxation and driven loading.

:class:`ContactLoop` owns the state of a run (``u``, ``v``, ``t``, the law's state variables)
and steps it with its operator (:class:`~skfric.stepping.CsrOperator` or
:class:`~skfric.stepping.StencilOperator`), whose numba kernel runs many steps per call. It
knows nothing of recording, files or the command line.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from laws import FrictionLaw

from ..assembly import Matrices
from .constraints import N_ENERGY
from .csr import CsrOperator
from .stencil import StencilOperator


class KernelArrays(NamedTuple):
    """The loop's constant per-DOF arrays and DOF maps in its operator's kernel layout
    (node-major for the CSR operator, component-major in the stencil's node order for the
    stencil)."""

    #: Inverse lumped mass, (ndof,).
    minv: np.ndarray
    #: External force (the top pressure), (ndof,).
    f_ext: np.ndarray
    #: The x, y, z entries of each bottom node, (n_bottom, 3).
    bottom_dofs: np.ndarray
    #: The entries of the rod DOFs, (n_rod,).
    rod_dofs: np.ndarray


class ContactLoop:
    """The evolving state of a block run and the stepping that changes it.

    Parameters
    ----------
    matrices : Matrices
    f_ext : ndarray, shape (ndof,)
        Constant external force (the top pressure).
    bottom_nodes : ndarray, shape (n_bottom,)
        Nodes in unilateral contact with the substrate at z = 0.
    rod_dofs : ndarray, shape (n_rod,)
        DOFs driven by the rod (the y-DOFs of the rod nodes).
    law : laws.FrictionLaw
    dt : float
    v_rod : float
    operator : CsrOperator, StencilOperator or None
        How a step computes ``K u`` and ``C v``: the structured-grid stencil of the box
        (faster, no stored matrix) or the 3x3-block CSR form of ``matrices`` (any mesh);
        None makes the CSR one.

    Attributes
    ----------
    u, v : ndarray, shape (ndof,)
        Displacement at step n and velocity at step n - 1/2.
    t : float
        Time of the loading stage (0 when the rod starts).
    normal, speed : ndarray, shape (n_bottom,)
        Normal force and slip speed of each bottom node at the last step.
    traction : ndarray, shape (n_bottom, 2)
        Frictional force (x, y) on each bottom node at the last step.
    rod_force : ndarray, shape (n_rod,)
        Reaction of the rod at each rod DOF at the last step (sum = F_T).
    energy : ndarray, shape (N_ENERGY,)
        Accumulated works (indices in :mod:`skfric.stepping.constraints`).
    operator : CsrOperator or StencilOperator
    kernel_arrays : KernelArrays
        ``minv``, ``f_ext`` and the bottom and rod DOFs in the operator's kernel layout.
    steps : int
        Steps taken since the rod started.
    failure : str or None
        Why a step could not be taken, where the loop knows more than "not finite".
    """

    def __init__(self, matrices: Matrices, f_ext: np.ndarray, bottom_nodes: np.ndarray,
                 rod_dofs: np.ndarray, law: FrictionLaw, dt: float, v_rod: float,
                 operator: CsrOperator | StencilOperator | None = None):
        self.matrices = matrices
        self.operator = CsrOperator(matrices) if operator is None else operator
        ndof = matrices.K.shape[0]
        self.minv = 1.0 / matrices.mass
        self.f_ext = np.array(f_ext, dtype=float)  # its own: relax_ramp scales it in place
        self.bottom_nodes = np.ascontiguousarray(bottom_nodes, dtype=np.int64)
        self.rod_dofs = np.ascontiguousarray(rod_dofs, dtype=np.int64)
        op = self.operator
        bottom_dofs = 3 * self.bottom_nodes[:, None] + np.arange(3)
        self.kernel_arrays = KernelArrays(
            op.kernel_values(self.minv), op.kernel_values(self.f_ext),
            op.kernel_dofs(bottom_dofs), op.kernel_dofs(self.rod_dofs))
        self.law = law
        self.dt = float(dt)
        self.v_rod = float(v_rod)
        nb = self.bottom_nodes.size
        self.law_params = law.param_array(nb)
        self.law_state = law.initial_state(nb)
        self.u = np.zeros(ndof)
        self.v = np.zeros(ndof)
        self.t = 0.0
        self.steps = 0
        self.rod_u0 = np.zeros(self.rod_dofs.size)
        self.normal = np.zeros(nb)
        self.traction = np.zeros((nb, 2))
        self.speed = np.zeros(nb)
        self.rod_force = np.zeros(self.rod_dofs.size)
        self.energy = np.zeros(N_ENERGY)
        self.work = [np.zeros(ndof) for _ in range(3)]  # ku, cv, v_new
        self.failure: str | None = None  # why the last step could not be taken, if known

    def checkpoint_arrays(self) -> dict:
        """State beyond the attributes above that a checkpoint must keep (name -> array,
        restored in place); none for the explicit loop."""
        return {}

    # ------------------------------------------------------------------ stepping
    def _advance(self, n_steps: int, t0: float, rod_on: bool) -> int:
        """``n_steps`` steps from time ``t0`` (rod driven if ``rod_on``); the steps done."""
        return self.operator.advance(self, n_steps, t0, rod_on)

    def advance(self, n_steps: int) -> int:
        """Advance the loading stage by ``n_steps`` steps; return the steps done.

        Fewer steps than asked mean the state became non-finite (a blow-up).
        """
        done = self._advance(n_steps, self.t, True)
        self.steps += done
        self.t += done * self.dt
        return done

    def _time_of(self, n_steps: int) -> float:
        """The time that the last :meth:`_advance` of ``n_steps`` steps took."""
        return n_steps * self.dt

    def advance_for(self, duration: float) -> bool:
        """Advance the loading stage by the whole number of steps nearest ``duration`` (at
        least one); False when the state became non-finite."""
        n = max(1, int(round(duration / self.dt)))
        return self.advance(n) == n

    def stats(self) -> dict:
        """JSON-ready figures of the stepping for ``summary.json`` (none for a fixed step)."""
        return {}

    def relax(self, v_tol: float, t_max: float, chunk: int = 200,
              on_chunk=None, on_progress=None) -> float:
        """Apply the load with the rod free and step until the block is at rest.

        Rest means every nodal speed below ``v_tol``. The rod then starts from the relaxed
        positions of its nodes (``U = 0``), and the energy accumulators are reset.
        ``on_chunk(seconds, steps)``, if given, is called after every chunk of steps, and
        ``on_progress(t, max_speed)`` with the relaxation time and the largest nodal speed.

        Returns
        -------
        float
            The relaxation time.

        Raises
        ------
        RuntimeError
            When the state becomes non-finite or rest is not reached within ``t_max``.
        """
        t = 0.0
        while True:
            t0 = time.perf_counter()
            done = self._advance(chunk, t, False)
            if on_chunk is not None:
                on_chunk(time.perf_counter() - t0, done)
            t += self._time_of(done)
            if done < chunk or not np.all(np.isfinite(self.v)):
                raise RuntimeError(f"relaxation blew up at t = {t:g} (dt = {self.dt:g})")
            max_speed = float(np.max(np.abs(self.v)))
            if on_progress is not None:
                on_progress(t, max_speed)
            if max_speed < v_tol:
                break
            if t >= t_max:
                raise RuntimeError(
                    f"relaxation did not reach rest (max speed {max_speed:.3g} > "
                    f"{v_tol:.3g}) within relax_t_max = {t_max:g}; raise relax_t_max")
        self._start_loading()
        return t

    def start_from(self, u: np.ndarray, normal: np.ndarray | None = None) -> None:
        """Start the loading stage from the rest state ``u``.

        ``v = 0``, the interface forces zero (the normal force ``normal`` if given: the
        contact reactions of ``u``), the law's initial state, ``t = 0`` and no steps; the
        rod starts from the positions of its nodes in ``u`` (``U = 0``) and the energy
        accumulators are reset, as after :meth:`relax`. Every loop starts from the same
        bits for the same ``u``.

        Parameters
        ----------
        u : ndarray, shape (ndof,)
            Displacement (length units), node-major.
        normal : ndarray, shape (n_bottom,) or None
            Normal force of each bottom node in ``u`` (force units); None leaves zeros.
        """
        self.u[:] = u
        self.v[:] = 0.0
        self.normal[:] = 0.0 if normal is None else normal
        self.traction[:] = 0.0
        self.speed[:] = 0.0
        self.rod_force[:] = 0.0
        self.law_state[...] = self.law.initial_state(self.bottom_nodes.size)
        # the work arrays as a step would leave them at rest: K u, C v = 0, v_new = 0
        self.work[0][:] = self.matrices.K @ self.u
        self.work[1][:] = 0.0
        self.work[2][:] = 0.0
        self._start_loading()

    def _start_loading(self) -> None:
        """The rod from the current positions (``U = 0``), works, ``t`` and steps reset."""
        self.rod_u0 = self.u[self.rod_dofs].copy()
        self.energy[:] = 0.0
        self.t = 0.0
        self.steps = 0

    def scale_load(self, factor: float, f_ext: np.ndarray) -> None:
        """Set the external force to ``factor * f_ext`` (node-major ``f_ext``), in the loop
        and in its kernel layout (the ramp of ``relax="ramp"``); ``factor = 1`` gives
        ``f_ext``'s own bits."""
        scaled = f_ext if factor == 1.0 else factor * f_ext
        self.f_ext[:] = scaled
        self.kernel_arrays.f_ext[:] = self.operator.kernel_values(self.f_ext)

    def relax_ramp(self, ramp_t: float, hold_t: float, n_ramp: int = 20,
                   on_chunk=None, on_progress=None, chunk: int = 200) -> float:
        """Apply the load over a fixed protocol with the rod free; no rest test.

        The top pressure rises in ``n_ramp`` equal steps of ``P_ext / n_ramp`` (piecewise
        constant, each held ``ramp_t / n_ramp``), then stays at ``P_ext`` for ``hold_t``.
        Each stage takes the whole number of steps nearest its duration (at least one).
        The rod then starts from the positions of its nodes (``U = 0``) and the energy
        accumulators are reset. ``on_chunk(seconds, steps)`` and ``on_progress(t,
        max_speed)`` as for :meth:`relax`.

        Returns
        -------
        float
            The protocol's time ``ramp_t + hold_t`` (the steps' time differs by less than
            ``(n_ramp + 1) dt / 2``).

        Raises
        ------
        RuntimeError
            When the state becomes non-finite.
        """
        f_full = self.f_ext.copy()
        stages = [(k / n_ramp, ramp_t / n_ramp) for k in range(1, n_ramp + 1)]
        stages.append((1.0, hold_t))
        t = 0.0
        try:
            for factor, duration in stages:
                self.scale_load(factor, f_full)
                left = max(1, int(round(duration / self.dt)))
                while left > 0:
                    n = min(chunk, left)
                    t0 = time.perf_counter()
                    done = self._advance(n, t, False)
                    if on_chunk is not None:
                        on_chunk(time.perf_counter() - t0, done)
                    t += done * self.dt
                    left -= n
                    if done < n or not np.all(np.isfinite(self.v)):
                        raise RuntimeError(f"relaxation blew up at t = {t:g} "
                                           f"(dt = {self.dt:g})")
                    if on_progress is not None:
                        on_progress(t, float(np.max(np.abs(self.v))))
        finally:
            self.scale_load(1.0, f_full)
        self._start_loading()
        return ramp_t + hold_t

    # ------------------------------------------------------------------ observables
    @property
    def rod_displacement(self) -> float:
        """``U = v_rod t``."""
        return self.v_rod * self.t

    @property
    def friction_force(self) -> float:
        """``F_T``: the rod's reaction along +y."""
        return float(self.rod_force.sum())

    def kinetic_energy(self) -> float:
        return 0.5 * float(np.dot(self.v * self.v, self.matrices.mass))

    def elastic_energy(self) -> float:
        return 0.5 * float(self.u @ (self.matrices.K @ self.u))

    @property
    def step_size(self) -> float:
        """The step the last step took (time units)."""
        return self.dt

    def discrete_energy(self) -> float:
        """``1/2 v M v + 1/2 u^{n+1} K u^n``: the energy the scheme's work budget closes on."""
        ku = self.work[0]
        return self.kinetic_energy() + 0.5 * float(self.u @ ku)

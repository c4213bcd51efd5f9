"""The loop a run's numerics ask for: :func:`make_loop`."""

from __future__ import annotations

import numpy as np

from ..assembly import Matrices
from ..mesh import BlockMesh
from ..params import OPERATORS_OF, SimulationParams
from .csr import CsrOperator
from .explicit import ContactLoop
from .adaptive import MU_ERROR_OVER_TOL, MU_TOL_OVER_TOL, SPEED_TOL_OVER_TOL, AdaptiveLoop
from .implicit import ImplicitViscosityLoop
from .stencil import StencilOperator, build_stencil


def make_loop(params: SimulationParams, block: BlockMesh, matrices: Matrices,
              f_ext: np.ndarray, dt: float) -> ContactLoop:
    """The contact loop of ``params.numerics`` (its integrator and operator) on ``block``.

    Parameters
    ----------
    params : SimulationParams
    block : BlockMesh
    matrices : Matrices
        Assembled on ``block`` with ``params.material``.
    f_ext : ndarray, shape (ndof,)
        Constant external force (the top pressure).
    dt : float
        Time step (time units).

    Returns
    -------
    ContactLoop
        An :class:`ImplicitViscosityLoop` for ``integrator="implicit"``, an
        :class:`~skfric.stepping.adaptive.AdaptiveLoop` for ``"adaptive"`` (its tolerances:
        ``tol`` times the displacement scale ``P_ext H / E``, ``MU_TOL_OVER_TOL tol`` for
        the friction coefficients' change per step, ``MU_ERROR_OVER_TOL tol`` for their
        error from the damping and ``SPEED_TOL_OVER_TOL tol`` for the slip velocities;
        on a half block it holds the symmetry plane's ``u_x`` at zero,
        :attr:`skfric.mesh.BlockMesh.plane_dofs`).

    ``params.numerics`` has checked that its integrator runs with its operator; an
    operator of None is the integrator's own (:data:`skfric.params.OPERATORS_OF`).
    """
    num = params.numerics
    if block.half != num.half:
        raise ValueError(f"half = {num.half} but the mesh is "
                         f"{'a half' if block.half else 'a whole'} block")
    operator = num.operator or OPERATORS_OF[num.integrator][0]
    args = (matrices, f_ext, block.bottom_nodes, block.dofs(block.rod_nodes, 1), params.law,
            dt, params.loading.v_rod)
    if num.integrator == "implicit":
        return ImplicitViscosityLoop(*args)
    if num.integrator == "adaptive":
        scale = params.loading.p_ext * params.geometry.H / params.material.E
        return AdaptiveLoop(*args, block=block, tol_length=num.tol * scale,
                            mu_tol=MU_TOL_OVER_TOL * num.tol,
                            speed_tol=SPEED_TOL_OVER_TOL * num.tol,
                            mu_error_tol=MU_ERROR_OVER_TOL * num.tol, dt_max=num.dt_max,
                            fixed_dofs=block.plane_dofs if block.half else None)
    return ContactLoop(*args, operator=StencilOperator(build_stencil(block, params.material))
                       if operator == "stencil" else CsrOperator(matrices))

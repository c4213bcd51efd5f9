"""The loop a run's numerics ask for: :func:`make_loop`."""

from __future__ import annotations

import numpy as np

from ..assembly import Matrices
from ..mesh import BlockMesh
from ..params import SimulationParams
from .csr import CsrOperator
from .explicit import ContactLoop
from .implicit import ImplicitViscosityLoop
from .stencil import StencilOperator, build_stencil

#: The operators each integrator can run with (``Numerics.integrator -> operators``). The
#: implicit loop solves with the assembled matrices, so it computes its explicit part with
#: them too.
OPERATORS_OF = {"explicit": ("stencil", "csr"), "implicit": ("csr",)}


def operator_for(integrator: str, operator: str) -> str:
    """The operator a run of ``integrator`` uses when its numerics name ``operator``.

    ``Numerics`` defaults to ``operator="stencil"`` whatever the integrator, so with the
    implicit integrator that default stands for the one operator the implicit loop has,
    ``"csr"``; a run records the operator returned here.
    """
    if integrator == "implicit" and operator == "stencil":
        return "csr"
    return operator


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
        An :class:`ImplicitViscosityLoop` for ``integrator="implicit"``.

    Raises
    ------
    ValueError
        When the integrator cannot run with the operator (naming both).
    """
    num = params.numerics
    allowed = OPERATORS_OF.get(num.integrator)
    if allowed is None or num.operator not in allowed:
        raise ValueError(f"integrator = {num.integrator!r} cannot run with operator = "
                         f"{num.operator!r} (its operators: {', '.join(allowed or ())})")
    args = (matrices, f_ext, block.bottom_nodes, block.dofs(block.rod_nodes, 1), params.law,
            dt, params.loading.v_rod)
    if num.integrator == "implicit":
        return ImplicitViscosityLoop(*args)
    operator = (StencilOperator(build_stencil(block, params.material))
                if num.operator == "stencil" else CsrOperator(matrices))
    return ContactLoop(*args, operator=operator)

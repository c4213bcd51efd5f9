"""Everything that advances the state of a run: operators, constraints and loops.

Modules, by concept:

* :mod:`~skfric.stepping.stable`: the stable step of the explicit scheme;
* :mod:`~skfric.stepping.csr`, :mod:`~skfric.stepping.stencil` (kernels in
  :mod:`~skfric.stepping.stencil_kernels`): the two operators, ``K u`` and ``C v`` from the
  assembled block-CSR matrices (any mesh) or from the box's per-node-type stencils;
* :mod:`~skfric.stepping.constraints`: the rod, contact and friction corrections and the
  update that both operators' step kernels share;
* :mod:`~skfric.stepping.explicit`, :mod:`~skfric.stepping.implicit`: the loops (state,
  relaxation, loading steps);
* :mod:`~skfric.stepping.static`: the frictionless static equilibrium under the load, the
  start of ``relax="static"`` for every loop;
* :mod:`~skfric.stepping.factory`: :func:`make_loop`, the loop that a run's numerics name.

The explicit scheme (central differences, velocity at half steps, viscous force at the
previous half step)::

    v*        = v^{n-1/2} + dt M^-1 (f_ext - K u^n - C v^{n-1/2})      the operator
    v^{n+1/2} = v* corrected by the rod, the normal contact and friction (per node, exact)
    u^{n+1}   = u^n + dt v^{n+1/2}

Each step kernel is compiled once for all friction laws (they arrive as first-class
functions) and cached on disk by numba. Nothing here imports the simulation, recording,
files or the command line.
"""

import numba

# The step kernels are non-parallel functions that call parallel ones. Loading them from
# numba's cache links against the thread scheduler's symbols ("allocate_sched"), which exist
# only once the threading layer is up, so start it before any kernel below is compiled.
numba.np.ufunc.parallel._launch_threads()

from .constraints import N_ENERGY  # noqa: E402
from .csr import CsrOperator  # noqa: E402
from .explicit import ContactLoop, KernelArrays  # noqa: E402
from .factory import make_loop  # noqa: E402
from .implicit import ImplicitViscosityLoop  # noqa: E402
from .stable import elastic_dt, stable_dt  # noqa: E402
from .stencil import Stencil, StencilOperator, build_stencil  # noqa: E402

__all__ = ["ContactLoop", "CsrOperator", "ImplicitViscosityLoop", "KernelArrays", "N_ENERGY",
           "Stencil", "StencilOperator", "build_stencil", "elastic_dt", "make_loop",
           "stable_dt"]

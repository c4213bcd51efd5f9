"""The stepping layer: the loop the numerics name, its layouts, the recorder's threshold."""

import numpy as np
import pytest

import laws
from skfric import Simulation
from skfric.simulation import SLIP_OVER_VROD, slip_threshold
from skfric.stepping import ContactLoop, CsrOperator, StencilOperator

from conftest import small_params


@pytest.mark.parametrize("operator", ["stencil", "csr"])
def test_chunks_of_steps_give_the_same_bits(operator):
    """40 steps in one kernel call or in four give bit-equal states: the stencil's copy into
    its component-major order and back, done once per call, is exact. Catches a layout
    round trip that loses or moves a value (a wrong DOF map of the bottom or rod nodes)."""
    sim = Simulation(small_params(operator=operator))
    loop = sim.loop
    assert loop.operator.name == operator
    assert isinstance(loop.operator, {"stencil": StencilOperator, "csr": CsrOperator}[operator])
    twin = ContactLoop(sim.matrices, sim.f_ext, loop.bottom_nodes, loop.rod_dofs, loop.law,
                       loop.dt, loop.v_rod, operator=type(loop.operator)(
                           loop.operator.stencil if operator == "stencil" else sim.matrices))
    for lp in (loop, twin):  # under the load, the rod free: a moving, loaded state
        lp._advance(200, 0.0, False)
    assert np.array_equal(loop.u, twin.u)
    # rod free, so that the time of a step (t0 + k dt, which depends on the chunks) is unused
    loop._advance(40, 0.0, False)
    for _ in range(4):
        twin._advance(10, 0.0, False)
    for name in ("u", "v", "normal", "traction", "speed", "law_state", "energy"):
        assert np.array_equal(getattr(loop, name), getattr(twin, name)), name
    assert np.abs(loop.traction).sum() > 0


def test_the_recorders_slip_threshold_comes_from_the_law():
    """Catches a slip threshold taken from a preset constant: a law's own positive ``v_e``
    is what "slipping" means; without one (Coulomb, exact static friction ``v_e = 0``,
    per-node values) it is ``SLIP_OVER_VROD * v_rod``."""
    import laws
    v_rod = 2e-5
    assert slip_threshold(laws.VelocityWeakening(v_e=3e-7), v_rod) == 3e-7
    fallback = SLIP_OVER_VROD * v_rod
    assert slip_threshold(laws.Coulomb(), v_rod) == fallback
    assert slip_threshold(laws.VelocityWeakening(v_e=0.0), v_rod) == fallback
    assert slip_threshold(laws.VelocityWeakening(v_e=[1e-7, 2e-7]), v_rod) == fallback

"""skfric: frictional sliding of a 3D viscoelastic block on a rigid substrate (FEM).

Reproduces Iwashita, Matsukawa & Otsuki, "Static friction coefficient depends on the external
pressure and block shape due to precursor slip", Sci. Rep. 13, 2511 (2023).
"""

__version__ = "0.1.0"

from .params import Geometry, Loading, Material, Numerics, SimulationParams  # noqa: E402
from .presets import PRESETS, default_params, preset  # noqa: E402
from .results import Result  # noqa: E402
from .simulation import Simulation, SimulationError, run  # noqa: E402

__all__ = ["Geometry", "Loading", "Material", "Numerics", "SimulationParams", "PRESETS",
           "default_params", "preset", "Result", "Simulation", "SimulationError", "run"]

"""skfric: frictional sliding of a 3D viscoelastic block on a rigid substrate (FEM).

Reproduces Iwashita, Matsukawa & Otsuki, "Static friction coefficient depends on the external
pressure and block shape due to precursor slip", Sci. Rep. 13, 2511 (2023).

The top-level names are loaded on first use (PEP 562), so that ``import skfric.analysis``
or ``import skfric.results`` does not compile the 3D kernels that :class:`Simulation` needs.
"""

import importlib
import importlib.util

__version__ = "0.1.0"

#: Public name -> the submodule that defines it.
_LAZY = {
    "Geometry": "params", "Loading": "params", "Material": "params", "Numerics": "params",
    "SimulationParams": "params",
    "PRESETS": "presets", "default_params": "presets", "preset": "presets",
    "Result": "results",
    "Simulation": "simulation", "SimulationError": "simulation", "run": "simulation",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
    elif not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}"):
        # a submodule, as ``skfric.presets`` after a plain ``import skfric``
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    # cache it: later look-ups no longer reach __getattr__
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

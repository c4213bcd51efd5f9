"""The simplified models by name.

One table from a model's name (as on the command line and in result rows) to its theory
module, the paper's value of its thickness parameter, and the block dimension its ``size``
argument stands for. Every module of :mod:`skfric.analysis` looks models up here.
"""

from __future__ import annotations

from types import ModuleType

from . import large_l, large_w, otsuki2013

#: Model name -> theory module.
MODELS = {"large-l": large_l, "large-w": large_w, "otsuki2013": otsuki2013}

#: The model names, in the paper's order.
MODEL_NAMES = tuple(MODELS)

#: The paper's thickness parameter of each model (each value defined once, in its module).
ALPHA = {"large-l": large_l.ALPHA_A, "large-w": large_w.ALPHA_B,
         "otsuki2013": otsuki2013.ALPHA}

#: The block dimension a model's ``size`` is: ``L`` along the push, ``W`` across it.
SIZE_NAME = {"large-l": "L", "large-w": "W", "otsuki2013": "L"}


def check_name(name: str) -> str:
    """``name`` if it is a model name, else ``ValueError`` listing the allowed names."""
    if name not in MODELS:
        raise ValueError(f"model = {name!r} is not one of {', '.join(MODEL_NAMES)}")
    return name


def model(name: str) -> ModuleType:
    """The theory module of the model ``name`` (``ValueError`` for an unknown name)."""
    return MODELS[check_name(name)]


def default_alpha(name: str) -> float:
    """The paper's thickness parameter of the model ``name``."""
    return ALPHA[check_name(name)]


__all__ = ["MODELS", "MODEL_NAMES", "ALPHA", "SIZE_NAME", "check_name", "model",
           "default_alpha"]

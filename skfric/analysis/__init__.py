"""Theory of the paper's simplified 1D models and 1D simulators that test it.

* :mod:`.common` -- ``E1``, ``E2``, ``eta_t`` and :class:`ModelParams` (the paper's values);
* :mod:`.large_l` -- the model for large ``L/H`` (main text eqs. 2-7, Supplementary Note 2.1);
* :mod:`.large_w` -- the model for large ``W/H`` (eqs. 8-13, Supplementary Note 2.2);
* :mod:`.otsuki2013` -- the non-uniform-pressure model of Otsuki & Matsukawa 2013
  (Supplementary Note 3);
* :mod:`.models` -- the models by name (:data:`MODELS`, :func:`model`, the paper's ``alpha``);
* :mod:`.fit` -- least-squares fit of the thickness parameter to ``(P_ext, mu_M)`` data;
* :mod:`.sim1d` -- explicit 1D simulators of the three models with the ``laws`` kernels;
* :mod:`.checks` -- the algebra checks (closed forms, asymptotic limits);
* :mod:`.validate` -- the validation runs tabulated in docs/analysis.md;
* :mod:`.plots` -- figures (the ``skfric theory`` command is :mod:`skfric.cli.theory`).
"""

from . import large_l, large_w, otsuki2013
from .common import CORRECTED, PAPER, E1, E2, ModelParams, eta_t
from .models import MODELS, model

__all__ = ["E1", "E2", "eta_t", "ModelParams", "PAPER", "CORRECTED", "MODELS", "model",
           "large_l", "large_w", "otsuki2013"]

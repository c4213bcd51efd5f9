"""Friction laws for skfric's contact loops (imports nothing from ``skfric``).

See :mod:`laws.base` for the interface a law implements and :mod:`laws.spec` for building a
law from a command-line spec such as ``"coulomb:mu_s=0.38,mu_k=0.1"``.
"""

from .amontons import Coulomb, ConstantFriction, VelocityWeakening, otsuki2013
from .base import (SLIP_KERNEL_TYPE, SLIP_SIGNATURE, FrictionLaw, check_array, check_range,
                   slip_kernel)
from .rate_state import EVOLUTION_LAWS, RateState
from .spec import from_spec, spec_help, spec_names, to_spec

#: Laws by command-line name -> class (named parameter sets such as ``otsuki2013`` are in
#: :data:`laws.spec.NAMED_SETS`; :func:`from_spec` accepts both).
REGISTRY = {cls.name: cls for cls in (VelocityWeakening, Coulomb, ConstantFriction, RateState)}

__all__ = ["FrictionLaw", "VelocityWeakening", "Coulomb", "ConstantFriction", "RateState",
           "EVOLUTION_LAWS", "otsuki2013", "slip_kernel", "check_array", "check_range", "SLIP_SIGNATURE",
           "SLIP_KERNEL_TYPE", "REGISTRY", "from_spec", "to_spec", "spec_help", "spec_names"]

"""Friction laws for skfric's contact loops (imports nothing from ``skfric``).

See :mod:`laws.base` for the interface a law implements, :mod:`laws.registry` for the table
of laws by name (and how other packages add theirs), and :mod:`laws.spec` for building a law
from a command-line spec such as ``"coulomb:mu_s=0.38,mu_k=0.1"``.
"""

from .amontons import Coulomb, ConstantFriction, VelocityWeakening, otsuki2013
from .base import (SLIP_KERNEL_TYPE, SLIP_SIGNATURE, FrictionLaw, check_array, check_range,
                   range_text, slip_kernel)
from .rate_state import EVOLUTION_LAWS, RateState
from .registry import ENTRY_POINT_GROUP, from_dict, register, registered
from .spec import from_spec, spec_help, spec_keys, spec_names, to_spec

for _law in (VelocityWeakening, Coulomb, ConstantFriction, RateState, otsuki2013):
    register(_law)
del _law

__all__ = ["FrictionLaw", "VelocityWeakening", "Coulomb", "ConstantFriction", "RateState",
           "EVOLUTION_LAWS", "otsuki2013", "slip_kernel", "check_array", "check_range",
           "range_text", "SLIP_SIGNATURE", "SLIP_KERNEL_TYPE", "register", "registered", "from_dict",
           "ENTRY_POINT_GROUP", "from_spec", "to_spec", "spec_help", "spec_keys", "spec_names"]

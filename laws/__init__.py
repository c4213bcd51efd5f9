"""Friction laws for skfric's contact loops (imports nothing from ``skfric``).

See :mod:`laws.base` for the interface a law implements.
"""

from .amontons import Coulomb, ConstantFriction, VelocityWeakening, otsuki2013
from .base import SLIP_KERNEL_TYPE, SLIP_SIGNATURE, FrictionLaw, check_array, slip_kernel

#: Laws by command-line name -> class.
REGISTRY = {cls.name: cls for cls in (VelocityWeakening, Coulomb, ConstantFriction)}

__all__ = ["FrictionLaw", "VelocityWeakening", "Coulomb", "ConstantFriction", "otsuki2013",
           "slip_kernel", "check_array", "SLIP_SIGNATURE", "SLIP_KERNEL_TYPE", "REGISTRY"]

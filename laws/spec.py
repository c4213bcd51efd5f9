"""Friction laws from short text specs, as typed on a command line.

A spec is a law's name, optionally followed by a colon and comma-separated ``key=value``
pairs::

    velocity-weakening
    velocity-weakening:mu_s=0.4,v_c=1e-3
    coulomb:mu_s=0.38,mu_k=0.1
    constant:coefficient=0.3
    otsuki2013
    rate-state:a=0.01,b=0.015,d_c=1e-5,evolution=slip

The names are those of the registry (:mod:`laws.registry`): the built-in laws and any law
registered with :func:`laws.register` or installed through the ``skfric.laws`` entry points.
Names and keys are case-insensitive and ``_`` may stand for ``-`` in names, so ``mu_S`` and
``D_c`` (the paper's spelling) work. Values are numbers, except the rate-and-state
``evolution``. Parameters not given keep the law's defaults, or those of a law passed as
``defaults`` when the spec names its class (skfric's presets pass their velocity-weakening
law, so that ``velocity-weakening:mu_k=0.12`` keeps the preset's ``v_c``), with one
exception: a velocity-weakening law (and ``otsuki2013``) without ``v_e`` gets the paper's
``v_e = 0.025 v_rod`` when the rod speed is known.
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np

from . import registry
from .amontons import VelocityWeakening
from .base import FrictionLaw

#: The paper's regularisation speed of static friction, in units of the rod speed (Methods).
#: (skfric.presets keeps the same number for its presets; laws cannot import skfric.)
VE_OVER_VROD = 0.025

# Laws whose v_e follows the rod speed when the spec does not set it.
_VE_FROM_ROD = {VelocityWeakening.name, "otsuki2013"}


def spec_names() -> tuple[str, ...]:
    """Every name :func:`from_spec` accepts: the registered laws (:func:`laws.register`)."""
    return registry.names()


def spec_keys(name: str) -> dict:
    """The keys a spec of law ``name`` accepts, with their defaults.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the allowed ones).
    """
    obj = registry.lookup(name)
    if registry.is_law_class(obj):
        return {f.name: f.default for f in dataclasses.fields(obj)}
    return {p.name: p.default for p in inspect.signature(obj).parameters.values()}


def spec_help() -> str:
    """One line per law, ``name: key=default, ...``: text for a command-line ``--help``."""
    lines = []
    for name in spec_names():
        keys = ", ".join(f"{k}={v}" for k, v in spec_keys(name).items())
        lines.append(f"{name}: {keys}")
    return "\n".join(lines)


def from_spec(text: str, v_rod: float | None = None,
              defaults: FrictionLaw | None = None) -> FrictionLaw:
    """Build a friction law from a spec such as ``"coulomb:mu_s=0.38,mu_k=0.1"``.

    Parameters
    ----------
    text : str
        ``NAME`` or ``NAME:key=value,key=value``; see :mod:`laws.spec`.
    v_rod : float or None
        Rod speed of the run (speed units). When given, a velocity-weakening law without an
        explicit ``v_e`` gets ``v_e = 0.025 v_rod``, the paper's choice; when None it keeps
        its default ``v_e = 0`` (exact static friction).
    defaults : FrictionLaw or None
        Where the spec names this law's class, its parameters stand for the keys the spec
        leaves out (``v_e`` still follows ``v_rod``); a spec of another law ignores it.

    Returns
    -------
    FrictionLaw

    Raises
    ------
    ValueError
        For an unknown name or key (listing the allowed ones), a malformed pair, a value that
        is not a number, a repeated key, or parameters the law rejects.
    """
    if not isinstance(text, str):
        raise ValueError(f"law spec must be a string, got {text!r}")
    head, _, tail = text.strip().partition(":")
    make = registry.lookup(head.strip())
    name = registry.normalise_name(head)
    keys = spec_keys(name)
    kwargs = {}
    for item in filter(None, (part.strip() for part in tail.split(","))):
        key, eq, value = (s.strip() for s in item.partition("="))
        key = key.lower()
        if not eq or not key or not value:
            raise ValueError(f"malformed {item!r} in law spec {text!r}: expected key=value")
        if key not in keys:
            raise ValueError(f"unknown parameter {key!r} for law {name!r}; allowed: "
                             f"{', '.join(keys)}")
        if key in kwargs:
            raise ValueError(f"parameter {key!r} given twice in law spec {text!r}")
        kwargs[key] = _parse_value(name, key, value, keys[key])
    if name in _VE_FROM_ROD and "v_e" not in kwargs and v_rod is not None:
        kwargs["v_e"] = VE_OVER_VROD * float(v_rod)
    if defaults is not None and type(defaults) is make:
        for field in dataclasses.fields(defaults):
            kwargs.setdefault(field.name, getattr(defaults, field.name))
    return make(**kwargs)


def to_spec(law: FrictionLaw) -> str:
    """The spec of a law with scalar parameters (``from_spec(to_spec(law))`` rebuilds it).

    Raises
    ------
    ValueError
        For per-node (array) parameters, which a spec cannot express, or a law whose class is
        not registered under its ``name``.
    """
    try:
        cls = registry.lookup(law.name)
    except ValueError:
        cls = None
    if type(law) is not cls:
        raise ValueError(f"law {law!r} is not registered under its name {law.name!r} "
                         "(see laws.register); a spec cannot name it")
    pairs = []
    for f in dataclasses.fields(law):
        val = getattr(law, f.name)
        if val is None:
            continue
        if isinstance(val, str):
            pairs.append(f"{f.name}={val}")
            continue
        arr = np.asarray(val, dtype=float)
        if arr.ndim:
            raise ValueError(f"{f.name} is a per-node array; a spec holds scalars only")
        pairs.append(f"{f.name}={float(arr)!r}")  # repr round-trips the float exactly
    return law.name + (":" + ",".join(pairs) if pairs else "")


def _parse_value(name: str, key: str, value: str, default):
    if isinstance(default, str):  # a choice among words (rate-state's evolution)
        return value.lower()
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"parameter {key} = {value!r} of law {name!r} is not a number") \
            from None

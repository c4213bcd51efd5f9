"""The one table of friction laws by name.

Every name a spec (:func:`laws.from_spec`), a result file (:func:`laws.from_dict`) or a
listing (:func:`laws.spec_names`) uses is looked up here. An entry is either

* a :class:`laws.FrictionLaw` subclass, registered under its class attribute ``name`` (the
  name its :meth:`~laws.FrictionLaw.describe` writes, so a description finds its class
  again), or
* a factory: a function of keyword parameters that returns a law, such as
  :func:`laws.otsuki2013`, registered under its function name or the name given.

Laws of other packages join the table in one of two ways: by calling :func:`register` (enough
within one process), or by declaring an entry point in the group :data:`ENTRY_POINT_GROUP`
of their ``pyproject.toml``::

    [project.entry-points."skfric.laws"]
    mylaw = "mypkg.module:MyLaw"

The entry points are loaded once, the first time a name is looked up or the names are
listed. That is how a law is found by name in a process that never imported its package
(a sweep case in a dask worker, a resumed checkpoint, the command line). An entry point that
fails to load is skipped with a warning naming it.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import inspect
import warnings

import numpy as np

from .base import FrictionLaw

#: Entry-point group through which installed packages provide friction laws.
ENTRY_POINT_GROUP = "skfric.laws"

# Characters that separate the parts of a spec ("name:key=value,key=value"), so no name may
# contain them.
_SPEC_SEPARATORS = frozenset(":,=")

_LAWS: dict[str, object] = {}
_entry_points_loaded = False


def normalise_name(name: str) -> str:
    """The registry key of ``name``: stripped, lower case, ``_`` read as ``-``."""
    return name.strip().lower().replace("_", "-")


def _is_law_class(obj) -> bool:
    return isinstance(obj, type) and issubclass(obj, FrictionLaw)


def _default_name(obj) -> str:
    if _is_law_class(obj):
        return obj.name
    return getattr(obj, "__name__", "")


def register(obj, name: str | None = None):
    """Add a friction law (a class or a factory) to the registry.

    Parameters
    ----------
    obj : type or callable
        A :class:`laws.FrictionLaw` subclass, or a function of keyword parameters returning
        a law (a named parameter set).
    name : str or None
        The spec name. None takes the class attribute ``name`` of a class, the function name
        of a factory. A class can only be registered under its own ``name`` (the name its
        descriptions carry).

    Returns
    -------
    obj
        Unchanged, so that ``@laws.register`` can decorate a class or a function.

    Raises
    ------
    ValueError
        For an object that is neither a law class nor callable, a name that is empty or
        contains one of ``: , =`` or white space, a class registered under another name than
        its own, or a name already taken by a different object. Registering the same object
        under the same name again does nothing; a new definition from the same module and
        with the same qualified name (a module imported again, e.g. by ``importlib.reload``)
        replaces the old one.
    """
    if not (_is_law_class(obj) or (callable(obj) and not isinstance(obj, type))):
        raise ValueError(f"law = {obj!r} must be a laws.FrictionLaw subclass or a function "
                         "returning a law")
    given = _default_name(obj) if name is None else name
    if not isinstance(given, str):
        raise ValueError(f"law name = {given!r} must be a string")
    key = normalise_name(given)
    if not key or any(c in _SPEC_SEPARATORS or c.isspace() for c in key):
        raise ValueError(f"law name = {given!r} must be non-empty and contain none of "
                         "':', ',', '=' or white space")
    if _is_law_class(obj) and key != normalise_name(obj.name):
        raise ValueError(f"law name = {given!r} differs from the class attribute name = "
                         f"{obj.name!r} of {obj.__qualname__}; a law class is registered "
                         "under its own name")
    taken = _LAWS.get(key)
    if taken is not None and taken is not obj and not _redefinition(taken, obj):
        raise ValueError(f"law name {key!r} is already registered for {_qualname(taken)}; "
                         f"choose another name for {_qualname(obj)}")
    _LAWS[key] = obj
    return obj


def lookup(name: str):
    """The class or factory registered as ``name`` (case-insensitive, ``_`` for ``-``).

    Raises
    ------
    ValueError
        For an unknown name; the message lists the registered ones.
    """
    _load_entry_points()
    key = normalise_name(name) if isinstance(name, str) else name
    try:
        return _LAWS[key]
    except (KeyError, TypeError):
        raise ValueError(f"unknown friction law {name!r}; allowed: {', '.join(names())}") \
            from None


def names() -> tuple[str, ...]:
    """Every registered name, in registration order (built-in laws first)."""
    _load_entry_points()
    return tuple(_LAWS)


def registered() -> dict:
    """A copy of the registry: name -> law class or factory."""
    _load_entry_points()
    return dict(_LAWS)


def is_law_class(obj) -> bool:
    """True for a :class:`laws.FrictionLaw` subclass, False for a factory."""
    return _is_law_class(obj)


def _redefinition(old, new) -> bool:
    """True when ``new`` is ``old`` defined again (its module executed a second time)."""
    def where(obj):
        return (getattr(obj, "__module__", None), getattr(obj, "__qualname__", None))
    return where(old) == where(new) and None not in where(new)


def _qualname(obj) -> str:
    module = getattr(obj, "__module__", None)
    qual = getattr(obj, "__qualname__", repr(obj))
    return f"{module}.{qual}" if module else qual


def _load_entry_points() -> None:
    """Register the laws of the entry-point group, once per process."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    # Set first: a law module that looks a name up while it is being imported must not
    # start the loading again.
    _entry_points_loaded = True
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            register(ep.load(), name=ep.name)
        except Exception as err:  # a broken plug-in must not break the built-in laws
            warnings.warn(f"friction law entry point {ep.name!r} = {ep.value!r} (group "
                          f"{ENTRY_POINT_GROUP!r}) was not loaded: {err}", RuntimeWarning,
                          stacklevel=3)


def from_dict(description) -> FrictionLaw:
    """Rebuild a law from its :meth:`~laws.FrictionLaw.describe` output.

    Parameters
    ----------
    description : mapping
        ``{"name": NAME, PARAMETER: VALUE, ...}`` as written into result files: numbers,
        lists (per-node arrays, rebuilt as float arrays), strings or None. Parameters left
        out keep the law's defaults.

    Returns
    -------
    FrictionLaw
        ``from_dict(law.describe()).describe() == law.describe()``.

    Raises
    ------
    ValueError
        Without a ``name``, for an unknown name (listing the registered ones), an unknown
        parameter (listing the allowed ones) or a value the law rejects.
    """
    if not hasattr(description, "items") or "name" not in description:
        raise ValueError(f"law description = {description!r} must be a mapping with a "
                         "'name' entry")
    make = lookup(description["name"])
    allowed = _parameter_names(make)
    kwargs = {}
    for key, value in description.items():
        if key == "name":
            continue
        if key not in allowed:
            raise ValueError(f"unknown parameter {key!r} for law {description['name']!r}; "
                             f"allowed: {', '.join(allowed)}")
        kwargs[key] = _from_json_value(value)
    return make(**kwargs)


def _parameter_names(make) -> tuple[str, ...]:
    if _is_law_class(make):
        return tuple(f.name for f in dataclasses.fields(make))
    return tuple(inspect.signature(make).parameters)


def _from_json_value(value):
    # describe() writes per-node arrays as lists; the laws take them as float arrays.
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=float)
    return value

"""Imports of the optional dependencies, with a message that names the extra to install.

The core install (``pip install skfric``) runs simulations and writes results, VTK frames and
matplotlib figures. The heavier parts are extras:

* ``skfric[viz]`` -- pyvista (VTK) renderings, :mod:`skfric.viz`;
* ``skfric[sweep]`` -- dask.distributed for parameter sweeps, :mod:`skfric.sweep`;
* ``skfric[all]`` -- both.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingExtraError(ImportError):
    """An optional package is missing; the message says which extra installs it."""


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import an optional module, or say which extra provides it.

    Parameters
    ----------
    module : str
        Module to import, e.g. ``"pyvista"`` or ``"distributed"``.
    extra : str
        The skfric extra that installs it, e.g. ``"viz"``.
    what : str
        What needs it, for the message, e.g. ``"skfric.viz"``.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingExtraError
        An ``ImportError`` raised when the module (or one of its own dependencies) is
        missing; the message names the package and the ``pip install 'skfric[extra]'``
        command.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        package = module.split(".")[0]
        raise MissingExtraError(f"{what} needs the optional package {package!r}: "
                          f"pip install 'skfric[{extra}]'") from err

"""The friction-law interface shared by every law and every contact loop.

A contact loop (the 3D loop in ``skfric``, the 1D simulators of ``skfric.analysis``) knows
nothing of the law it runs. At each contact node and time step it computes

* ``w``  : the magnitude of the *trial* tangential velocity, i.e. the velocity the node would
  have after the step without friction (speed units),
* ``a``  : ``dt * N / m``, the speed that a friction coefficient of 1 would remove from the node
  in one step (normal force ``N >= 0``, nodal mass ``m``),

and asks the law's *slip kernel* for the new speed ``s`` and the friction coefficient ``mu``
that satisfy the implicit (backward Euler) friction balance

    s + a * mu(s) = w,   s > 0          (slip: traction  mu * N, opposite to the slip)
    s = 0,  w <= a * mu_static          (stick: traction m w / dt <= mu_static * N)

The loop then sets the new tangential velocity to ``w_vec * s / w`` (friction is collinear
with the trial velocity) and the traction to ``m (v_new - w_vec) / dt``. Solving the balance
implicitly removes the time-step limit that the stiff regularised branch ``mu_S v / v_e``
would impose on an explicit treatment.

Kernels are numba functions of one fixed signature (:data:`SLIP_SIGNATURE`), so that the
loop receives them as first-class function values: it is compiled once for all laws, and
numba's on-disk cache keeps it between runs. Parameters arrive as a ``(n_params, n_nodes)``
array (scalars are broadcast), state variables as a ``(n_state, n_nodes)`` array that the
kernel updates in place.
"""

from __future__ import annotations

import dataclasses
import json
from typing import ClassVar

import numba
import numpy as np
from numba import types

#: ``(w, a, dt, params, node, state) -> (s, mu)``; see the module docstring.
SLIP_SIGNATURE = types.UniTuple(types.float64, 2)(
    types.float64,  # w: trial tangential speed |w| >= 0
    types.float64,  # a: dt * N / m >= 0
    types.float64,  # dt: time step
    types.float64[:, :],  # params (n_params, n_nodes)
    types.int64,  # node index
    types.float64[:, :],  # state (n_state, n_nodes), updated in place
)

#: The numba type of a compiled slip kernel, for loops that take one as an argument.
SLIP_KERNEL_TYPE = types.FunctionType(SLIP_SIGNATURE)


def slip_kernel(func):
    """Compile ``func`` as a slip kernel (eagerly, with :data:`SLIP_SIGNATURE`, cached)."""
    return numba.njit(SLIP_SIGNATURE, cache=True)(func)


def range_text(low: float | None = None, high: float | None = None, low_open: bool = False,
               high_open: bool = False) -> str:
    """The interval ``[low, high]`` as error messages write it, e.g. ``(0, inf)``."""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return ("(" if low_open or low is None else "[") + f"{lo}, {hi}" + (
        ")" if high_open or high is None else "]")


def check_range(name: str, value, *, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False) -> np.ndarray:
    """``value`` (any shape) as a float array, or ``ValueError`` naming it and its range.

    Every entry must be finite and within ``[low, high]`` (an end left out is unbounded, an
    open end excluded). The message reads ``NAME = VALUE is outside the allowed range
    RANGE`` with the first offending entry as ``VALUE``.
    """
    arr = np.asarray(value, dtype=float)
    bad = ~np.isfinite(arr)
    if low is not None:
        bad |= (arr <= low) if low_open else (arr < low)
    if high is not None:
        bad |= (arr >= high) if high_open else (arr > high)
    if np.any(bad):
        shown = float(np.ravel(arr[bad] if arr.ndim else arr)[0])
        raise ValueError(f"{name} = {shown!r} is outside the allowed range "
                         f"{range_text(low, high, low_open, high_open)}")
    return arr


def check_array(name: str, value, **bounds) -> np.ndarray:
    """Validate a law parameter: a scalar or a 1D per-node array within ``bounds``.

    ``bounds`` are those of :func:`check_range`. Returns a float64 array (0-d for scalars).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a scalar or a 1D per-node array, got shape {arr.shape}")
    return check_range(name, arr, **bounds)


@dataclasses.dataclass(frozen=True, eq=False)
class FrictionLaw:
    """Base class of a friction law.

    A subclass is a frozen dataclass whose fields are the law's parameters (scalars or per-node
    1D arrays). It sets the class attributes below and implements :meth:`mu` and
    :attr:`mu_static`; :meth:`validate` is called after construction.

    Attributes
    ----------
    name : str
        Short name used on the command line and in result files.
    param_names : tuple of str
        Rows of the parameter array handed to the kernel, in order.
    state_names : tuple of str
        Rows of the state array (empty for laws without state variables).
    kernel : numba first-class function
        The slip kernel, compiled with :func:`slip_kernel`.
    """

    name: ClassVar[str] = "law"
    param_names: ClassVar[tuple[str, ...]] = ()
    state_names: ClassVar[tuple[str, ...]] = ()
    kernel: ClassVar = None

    def __post_init__(self):
        self.validate()

    # ----------------------------------------------------------------- to override
    def validate(self) -> None:
        """Raise ``ValueError`` for invalid parameters."""

    def mu(self, v, state=None) -> np.ndarray:
        """Friction coefficient at slip speed(s) ``v`` (numpy, vectorised)."""
        raise NotImplementedError

    @property
    def mu_static(self):
        """Largest friction coefficient a sticking node can mobilise (scalar or per node)."""
        raise NotImplementedError

    def kernel_params(self) -> tuple:
        """Values of the kernel's parameter rows, in :attr:`param_names` order."""
        return tuple(getattr(self, n) for n in self.param_names)

    def initial_state(self, n_nodes: int) -> np.ndarray:
        """Initial state variables, shape ``(n_state, n_nodes)``."""
        return np.zeros((len(self.state_names), n_nodes))

    # ----------------------------------------------------------------- provided
    @property
    def slip(self):
        """The compiled slip kernel (read from the class: numba dispatchers bind as methods)."""
        return type(self).kernel

    def param_array(self, n_nodes: int) -> np.ndarray:
        """Kernel parameters broadcast to shape ``(n_params, n_nodes)``."""
        rows = [np.broadcast_to(np.asarray(p, dtype=float), (n_nodes,))
                for p in self.kernel_params()]
        out = np.empty((len(rows), n_nodes))
        for k, row in enumerate(rows):
            out[k] = row
        return out

    def describe(self) -> dict:
        """JSON-ready description: ``{"name": name, field: value, ...}``.

        Numbers become floats, per-node arrays lists of floats; strings and None stay as
        they are. :func:`laws.from_dict` rebuilds the law from it.
        """
        out = {"name": self.name}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if val is None or isinstance(val, str):
                out[f.name] = val
            else:
                arr = np.asarray(val, dtype=float)
                out[f.name] = arr.tolist() if arr.ndim else float(arr)
        return out

    # Laws compare by value (the dataclass equality would compare per-node arrays
    # element-wise and fail), so parameters rebuilt from a result file equal the original.
    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return self.describe() == other.describe()

    def __hash__(self):
        return hash((type(self), json.dumps(self.describe(), sort_keys=True)))

    def update(self, w_vec, normal_force: float, mass: float, dt: float, node: int = 0,
               state: np.ndarray | None = None, params: np.ndarray | None = None):
        """One per-node friction update in plain Python (for tests, theory and plots).

        Parameters
        ----------
        w_vec : array_like, shape (2,) or (1,)
            Trial tangential velocity (speed units).
        normal_force : float
            Normal force ``N >= 0`` on the node (force units).
        mass : float
            Nodal mass (mass units).
        dt : float
            Time step (time units).

        Returns
        -------
        v_new : ndarray
            New tangential velocity, parallel to ``w_vec`` or zero.
        traction : ndarray
            Frictional force on the node, ``mass * (v_new - w_vec) / dt``.
        stuck : bool
            True when the node sticks.
        """
        w_vec = np.asarray(w_vec, dtype=float)
        n = node + 1
        if params is None:
            params = self.param_array(n)
        if state is None:
            state = self.initial_state(n)
        w = float(np.linalg.norm(w_vec))
        s, _ = self.slip(w, dt * normal_force / mass, dt, params, node, state)
        v_new = w_vec * (s / w) if w > 0.0 else np.zeros_like(w_vec)
        return v_new, mass * (v_new - w_vec) / dt, s == 0.0

"""Parameters of a block simulation as frozen, validated dataclasses.

Units are free but consistent; the paper's dimensionless choice is ``H = rho = E = 1`` (time
unit ``H sqrt(rho/E)``, speed unit ``sqrt(E/rho)``, stress unit ``E``). Every invalid value
raises ``ValueError`` naming the parameter, its value and the allowed range.

A number may be any real number (Python or numpy ints and floats, not bool); it is stored as a
Python float (an int for counts such as ``stop_after_events``), so that
:meth:`SimulationParams.to_dict` is plain JSON and :meth:`SimulationParams.from_dict`
rebuilds equal parameters from it.
"""

from __future__ import annotations

import dataclasses
import numbers

import numpy as np

import laws
from laws import FrictionLaw, VelocityWeakening

_WHOLE_TOL = 1e-9

#: Implementations of the step's ``K u + C v`` (see :class:`Numerics`).
OPERATORS = ("csr", "stencil")

#: Time integrators (see :class:`Numerics`).
INTEGRATORS = ("explicit", "implicit", "adaptive")

#: The operators each integrator runs with, its default first. The implicit and adaptive
#: loops solve with the assembled matrices, so they compute their explicit parts with them.
OPERATORS_OF = {"explicit": ("stencil", "csr"), "implicit": ("csr",), "adaptive": ("csr",)}

#: Default ``Numerics.tol`` of the adaptive integrator (see :class:`Numerics`).
ADAPTIVE_TOL = 1e-3

#: Numerics fields added after sweep keys and checkpoints were first written: a key leaves
#: each out while it has its default (so earlier sweep folders still match their cases).
ADDED_NUMERICS = {"tol": ADAPTIVE_TOL, "dt_max": None, "half": False}

#: Bulk events (after the first cycle) whose mu_M must agree for the cycles to be stationary
#: (:func:`skfric.events.stationary`); ``until_stationary`` is at least one more.
STATIONARY_CYCLES = 3

#: Relaxation protocols (see :class:`Numerics`).
RELAXATIONS = ("speed", "static", "ramp")

#: Default ramp and hold of ``relax="ramp"`` (time units; see :class:`Numerics`). Measured
#: on the default case at H/10 with a 10 ramp: the kinetic energy peaks (1.1e-7) at the end
#: of the ramp and stays below 1e-6 of the peak from 18.5 after it; then it levels off at
#: 2.3e-7 of the peak, the interface creeping at v_e (largest nodal speed 0.025 v_rod).
#: The hold of 30 leaves a margin over the 18.5.
RAMP_T, HOLD_T = 10.0, 30.0

#: Largest ``Numerics.dt_factor`` accepted (300 was measured within 0.1 % on the default case).
MAX_DT_FACTOR = 1000.0


def _is_real(value) -> bool:
    """A real number: Python or numpy ints and floats, not bool (a flag is no quantity)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real(name: str, value, **limits) -> float:
    """``value`` as a Python float, or ``ValueError`` unless it is a real number within
    ``limits`` (``low``, ``high``, ``low_open``, ``high_open`` of :func:`laws.check_range`,
    whose message it gives: ``NAME = VALUE is outside the allowed range RANGE``)."""
    if not _is_real(value):
        raise ValueError(f"{name} = {value!r} is outside the allowed range "
                         f"{laws.range_text(**limits)}")
    return float(laws.check_range(name, value, **limits))


def count(name: str, value, minimum: int, *, none: bool = False) -> int | None:
    """``value`` as an int, or ``ValueError`` unless it is an integer ``>= minimum`` (or None,
    when ``none``)."""
    if value is None and none:
        return None
    if not (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
            and value >= minimum):
        raise ValueError(f"{name} = {value!r} is outside the allowed range: integers "
                         f">= {minimum}" + (" or None" if none else ""))
    return int(value)


def _positive(name: str, value) -> float:
    """``value`` as a Python float, or ``ValueError`` unless it is a finite number ``> 0``."""
    return real(name, value, low=0.0, low_open=True)


def _nonnegative(name: str, value) -> float:
    """``value`` as a Python float, or ``ValueError`` unless it is a finite number ``>= 0``."""
    return real(name, value, low=0.0)


def _store(obj, **values) -> None:
    """Set fields of a frozen dataclass (its validated, normalised values)."""
    for name, value in values.items():
        object.__setattr__(obj, name, value)


def whole_cells(name: str, length: float, dx: float) -> int:
    """``length / dx`` as an int, or ``ValueError`` if it is not a whole number >= 1."""
    n = length / dx
    if abs(n - round(n)) > _WHOLE_TOL * max(1.0, n) or round(n) < 1:
        raise ValueError(f"{name} / dx = {length:g} / {dx:g} = {n:g} must be a whole number >= 1 "
                         "(the block is meshed with cubes of side dx)")
    return int(round(n))


@dataclasses.dataclass(frozen=True)
class Geometry:
    """Block size and mesh spacing.

    Parameters
    ----------
    L : float
        Length of the block along y, the pushing direction.
    W : float
        Width of the block along x.
    H : float
        Height of the block along z.
    dx : float
        Side of the cubes (each split into six tetrahedra); ``L/dx``, ``W/dx``, ``H/dx`` whole.
    """

    L: float = 1.0
    W: float = 2.0
    H: float = 1.0
    dx: float = 0.1

    def __post_init__(self):
        for name in ("L", "W", "H", "dx"):
            _store(self, **{name: _positive(name, getattr(self, name))})
        for name in ("L", "W", "H"):
            whole_cells(name, getattr(self, name), self.dx)

    @property
    def cells(self) -> tuple[int, int, int]:
        """Number of cubes along x, y, z."""
        return (whole_cells("W", self.W, self.dx), whole_cells("L", self.L, self.dx),
                whole_cells("H", self.H, self.dx))

    @property
    def area(self) -> float:
        """Nominal contact area ``A_0 = L W``."""
        return self.L * self.W


@dataclasses.dataclass(frozen=True)
class Material:
    """Isotropic Kelvin-Voigt viscoelastic solid (Methods, eqs. sigma_E and sigma_V).

    Parameters
    ----------
    E : float
        Young's modulus (stress units), ``> 0``.
    nu : float
        Poisson's ratio, in ``(-1, 0.5)``.
    rho : float
        Density, ``> 0``.
    eta1, eta2 : float
        Viscosities of ``sigma_V = eta1 epsdot + eta2 tr(epsdot) I``, ``>= 0``.
    """

    E: float = 1.0
    nu: float = 0.34
    rho: float = 1.0
    eta1: float = 2.0
    eta2: float = 2.0

    def __post_init__(self):
        _store(self, E=_positive("E", self.E), rho=_positive("rho", self.rho),
               eta1=_nonnegative("eta1", self.eta1), eta2=_nonnegative("eta2", self.eta2))
        _store(self, nu=real("nu", self.nu, low=-1.0, high=0.5, low_open=True,
                                 high_open=True))

    @property
    def lame(self) -> tuple[float, float]:
        """Lame constants ``(lambda, mu)``."""
        lam = self.nu * self.E / ((1 + self.nu) * (1 - 2 * self.nu))
        return lam, self.E / (2 * (1 + self.nu))


@dataclasses.dataclass(frozen=True)
class Loading:
    """Top pressure and the rigid rod pushing the side face ``y = 0``.

    Parameters
    ----------
    p_ext : float
        External pressure on the top face, ``> 0`` (stress units); :class:`SimulationParams`
        also requires ``p_ext / E < 0.1`` (:data:`MAX_PRESSURE_STRAIN`).
    v_rod : float
        Rod speed along +y, ``> 0``; the rod displacement is ``U = v_rod t``.
    rod_side : float or None
        Side of the square rod; None means ``0.1 H``. ``rod_side / dx`` must be whole.
    rod_x, rod_z : float or None
        Centre of the rod on the face ``y = 0``; None means ``W/2`` and ``H/2``.
    """

    p_ext: float = 0.006
    v_rod: float = 2e-5
    rod_side: float | None = None
    rod_x: float | None = None
    rod_z: float | None = None

    def __post_init__(self):
        _store(self, p_ext=_positive("p_ext", self.p_ext), v_rod=_positive("v_rod", self.v_rod))
        if self.rod_side is not None:
            _store(self, rod_side=_positive("rod_side", self.rod_side))
        for name in ("rod_x", "rod_z"):  # their range depends on the block: see rod()
            if getattr(self, name) is not None:
                _store(self, **{name: real(name, getattr(self, name))})

    def rod(self, geometry: Geometry) -> tuple[float, float, float]:
        """``(side, x_centre, z_centre)`` of the rod, validated against the block."""
        g = geometry
        side = 0.1 * g.H if self.rod_side is None else self.rod_side
        xc = 0.5 * g.W if self.rod_x is None else self.rod_x
        zc = 0.5 * g.H if self.rod_z is None else self.rod_z
        whole_cells("rod_side", side, g.dx)
        tol = 1e-9 * g.dx
        if not (side / 2 - tol <= xc <= g.W - side / 2 + tol):
            raise ValueError(f"rod_x = {xc:g} with rod_side = {side:g}: the rod must lie on the "
                             f"face, allowed range [{side / 2:g}, {g.W - side / 2:g}]")
        if not (side / 2 < zc <= g.H - side / 2 + tol):
            raise ValueError(f"rod_z = {zc:g} with rod_side = {side:g}: the rod must lie on the "
                             f"face above the bottom, allowed range ({side / 2:g}, "
                             f"{g.H - side / 2:g}]")
        return side, xc, zc


def rod_resolved(description: dict) -> dict:
    """A parameter description with the rod's defaults written as the values they stand for.

    ``rod_side``, ``rod_x`` and ``rod_z`` None mean ``0.1 H``, ``W/2`` and ``H/2``
    (:meth:`Loading.rod`), so two runs of which one gives ``rod_side = 0.1`` at ``H = 1``
    and the other leaves it out are the same run. Comparisons of runs (a sweep's key, a
    resume) go through this.

    Parameters
    ----------
    description : dict
        ``SimulationParams.to_dict()``, or a part of it with ``geometry`` and ``loading``.

    Returns
    -------
    dict
        A copy whose ``loading`` has all three, rounded to 12 significant digits (``0.1 H``
        need not be the float a user writes for it: ``0.1 * 0.3 != 0.03``).
    """
    geometry, loading = description.get("geometry"), description.get("loading")
    if not (geometry and loading):
        return description
    defaults = {"rod_side": 0.1 * geometry["H"], "rod_x": 0.5 * geometry["W"],
                "rod_z": 0.5 * geometry["H"]}
    loading = dict(loading)
    for name, default in defaults.items():
        value = default if loading.get(name) is None else loading[name]
        loading[name] = float(f"{value:.12g}")
    return {**description, "loading": loading}


#: Records per cube side ``dx`` of rod displacement when ``Numerics.record_du`` is None.
RECORDS_PER_DX = 5000


def record_du_of(described: dict) -> float:
    """Rod displacement between two records of a run, from its parameter description
    (``summary["params"]``, as :meth:`SimulationParams.describe` writes it)."""
    du = described["numerics"].get("record_du")
    return float(du) if du else described["geometry"]["dx"] / RECORDS_PER_DX


@dataclasses.dataclass(frozen=True)
class Numerics:
    """Time stepping, relaxation and recording.

    Parameters
    ----------
    dt : float or None
        Time step of the explicit integrator; None means ``safety * dt_stable``. A value
        above the stability limit of the mesh is refused when the simulation is set up.
    safety : float
        Fraction of the stable step used when ``dt`` is None, in ``(0, 1]``.
    record_du : float or None
        Rod displacement between two records of the time series; None means ``dx / 5000``.
    relax : {"speed", "static", "ramp"}
        How the block comes to rest under the load before the rod starts (the rod free
        throughout). ``"speed"`` (the default): friction on, the full load at once, until
        every nodal speed is below ``relax_v_tol * v_rod``; with ``v_e > 0`` the interface
        still creeps then, so the state (and the first stick-slip cycle) depends on when
        the test passes, and so on the integrator and its step. ``"static"``: the
        frictionless static equilibrium, solved directly
        (:func:`skfric.stepping.static.static_equilibrium`), then friction on: the one
        protocol whose start does not depend on the integrator (the same bits for all).
        ``"ramp"``: friction on, the pressure raised linearly (in 20 equal steps) over
        ``relax_ramp_t``, then held for ``relax_hold_t``, with no rest test.
    relax_v_tol : float
        ``relax="speed"`` ends when the largest nodal speed is below ``relax_v_tol * v_rod``.
    relax_t_max : float
        Longest ``relax="speed"`` relaxation (time units); reaching it without rest is an
        error.
    relax_ramp_t : float
        Duration of the pressure ramp of ``relax="ramp"`` (time units), ``>= 0``.
    relax_hold_t : float
        Time the full pressure is held after the ramp of ``relax="ramp"`` (time units),
        ``> 0``.
    operator : {None, "stencil", "csr"}
        How the step computes ``K u + C v``: the structured-grid stencil (no stored matrix,
        SIMD loops, the faster one as measured by ``skfric bench``) or the 3x3-block CSR
        product of the assembled matrices (any mesh; same forces to round-off). None (the
        default) takes the integrator's own: ``"stencil"`` for the explicit one, ``"csr"``
        (its only one, :data:`OPERATORS_OF`) for the implicit one; a run records the
        operator that ran.
    integrator : {"explicit", "implicit", "adaptive"}
        ``"explicit"`` (the default): central differences at ``dt <= dt_stable``, which the
        viscosity sets (``~0.056 dx^2``). ``"implicit"``: the damping taken implicitly
        (backward Euler) and the rod, contact and friction impulses solved on the exactly
        condensed interface (:class:`skfric.stepping.ImplicitViscosityLoop`), at
        ``dt = dt_factor * dt_stable``. Its error depends on the case and the step (0.1 %
        at 300x on the default case, but 13 % at 300x on a 0.5 x 0.5 block, docs:
        "Performance"): check a result by halving ``dt_factor``.
        ``"adaptive"``: the theta-method (0.52) in the elasticity, backward Euler in the
        damping and the friction, the interface solved to a tolerance every step, the step
        chosen by error estimates (:class:`skfric.stepping.adaptive.AdaptiveLoop`); it runs
        with ``relax="static"`` or ``"speed"``. Measured at ``H/10``: within 0.45 % of
        the explicit loop in every bulk mu_M of the default case, the 1 x 1 block at
        ``P_ext/E = 0.004`` and 0.012, the 4 x 1, the 0.5 x 0.5 and the small block, but 1.5 %
        low in the second slip on the mirror-symmetric mesh (docs: "Performance").
    dt_factor : float or None
        Step of the implicit integrator as a multiple of the explicit stable step, in
        ``(1, MAX_DT_FACTOR]``; required with ``integrator="implicit"``, and only there.
    tol : float
        Error tolerance of the adaptive integrator per step, in ``(0, 1)``: the local error
        of the displacement as a fraction of the displacement scale ``P_ext H / E``, and
        ``10 tol`` for the change of a node's friction coefficient and for the second
        difference of a bottom node's slip velocity (as a fraction of ``0.1 V_rod`` plus
        its speed), ``0.3 tol`` for the error that the damping's backward Euler makes in a
        node's friction coefficient.
    dt_max : float or None
        Largest step of the adaptive integrator (time units); None: the step that moves
        the rod ``dx / 100``.
    half : bool
        Solve the half block ``x <= W/2`` and mirror it: the load, the rod and the block are
        symmetric about the plane ``x = W/2``, which holds ``u_x = 0``. Every result is the
        whole block's (``F_T``, ``F_N``, areas, energies and works, interface fields on all
        the bottom nodes). The whole block it reports is the mirror image of its half, so
        its mesh is symmetric about the plane, which the six-tetrahedra split of the
        whole mesh is not: the two differ by a discretisation error (docs: "The model").
        Runs with ``integrator="adaptive"`` only; ``W / (2 dx)`` must be whole and the rod
        centred (``rod_x`` None or ``W/2``). About half the DOFs, and a narrower band.
    """

    dt: float | None = None
    safety: float = 0.9
    record_du: float | None = None
    relax: str = "speed"
    relax_v_tol: float = 0.1
    relax_t_max: float = 500.0
    relax_ramp_t: float = RAMP_T
    relax_hold_t: float = HOLD_T
    operator: str | None = None
    integrator: str = "explicit"
    dt_factor: float | None = None
    tol: float = ADAPTIVE_TOL
    dt_max: float | None = None
    half: bool = False

    def __post_init__(self):
        if self.dt is not None:
            _store(self, dt=_positive("dt", self.dt))
        _store(self, safety=real("safety", self.safety, low=0.0, high=1.0, low_open=True))
        if self.record_du is not None:
            _store(self, record_du=_positive("record_du", self.record_du))
        _store(self, relax_v_tol=_positive("relax_v_tol", self.relax_v_tol),
               relax_t_max=_positive("relax_t_max", self.relax_t_max),
               relax_ramp_t=_nonnegative("relax_ramp_t", self.relax_ramp_t),
               relax_hold_t=_positive("relax_hold_t", self.relax_hold_t))
        if self.relax not in RELAXATIONS:
            raise ValueError(f"relax = {self.relax!r} is not one of {', '.join(RELAXATIONS)}")
        if self.operator is not None and self.operator not in OPERATORS:
            raise ValueError(f"operator = {self.operator!r} is not one of {', '.join(OPERATORS)}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator = {self.integrator!r} is not one of "
                             f"{', '.join(INTEGRATORS)}")
        if self.operator is not None and self.operator not in OPERATORS_OF[self.integrator]:
            raise ValueError(f"integrator = {self.integrator!r} cannot run with operator = "
                             f"{self.operator!r} (its operators: "
                             f"{', '.join(OPERATORS_OF[self.integrator])})")
        if self.integrator == "implicit":
            f = self.dt_factor
            if not (_is_real(f) and 1.0 < f <= MAX_DT_FACTOR):
                raise ValueError(f"dt_factor = {f!r} is outside the allowed range "
                                 f"(1, {MAX_DT_FACTOR:g}] (integrator='implicit' needs it: "
                                 "the step as a multiple of the explicit stable step)")
            if self.dt is not None:
                raise ValueError(f"dt = {self.dt!r} is for the explicit integrator; give "
                                 "dt_factor with integrator='implicit'")
            _store(self, dt_factor=float(f))
        elif self.dt_factor is not None:
            raise ValueError(f"dt_factor = {self.dt_factor!r} is only for "
                             "integrator='implicit'")
        _store(self, tol=real("tol", self.tol, low=0.0, high=1.0, low_open=True,
                              high_open=True))
        if self.dt_max is not None:
            _store(self, dt_max=_positive("dt_max", self.dt_max))
        if self.integrator == "adaptive":
            if self.dt is not None:
                raise ValueError(f"dt = {self.dt!r} is for the explicit integrator; the "
                                 "adaptive one chooses its steps (give tol, dt_max)")
            if self.relax == "ramp":
                raise ValueError("relax = 'ramp' runs with the explicit and implicit "
                                 "integrators; with integrator='adaptive' use 'static' or "
                                 "'speed'")
        if not isinstance(self.half, (bool, np.bool_)):
            raise ValueError(f"half = {self.half!r} must be True or False")
        _store(self, half=bool(self.half))
        if self.half and self.integrator != "adaptive":
            raise ValueError(f"half = True runs with integrator='adaptive' only (it holds the "
                             f"symmetry plane's u_x = 0 exactly); integrator = "
                             f"{self.integrator!r}")


def check_half(geometry: Geometry, loading: Loading) -> None:
    """``ValueError`` unless the block and its load are symmetric about ``x = W/2`` on the
    mesh: ``W / (2 dx)`` whole (the plane is a layer of nodes) and the rod centred."""
    g = geometry
    n = g.W / (2 * g.dx)
    if abs(n - round(n)) > _WHOLE_TOL * max(1.0, n):
        raise ValueError(f"half = True needs W / (2 dx) to be a whole number (the symmetry "
                         f"plane x = W/2 a layer of nodes): W = {g.W:g}, dx = {g.dx:g} give "
                         f"{n:g}")
    _, xc, _ = loading.rod(g)
    if abs(xc - 0.5 * g.W) > 1e-9 * g.dx:
        raise ValueError(f"half = True needs the rod centred at x = W/2 = {0.5 * g.W:g}; "
                         f"rod_x = {xc:g}")


#: Largest top pressure ``P_ext / E`` (the uniaxial strain it causes): beyond some per cent
#: the small-strain model of the block has no meaning.
MAX_PRESSURE_STRAIN = 0.1


@dataclasses.dataclass(frozen=True)
class SimulationParams:
    """Everything a run needs.

    Parameters
    ----------
    geometry : Geometry
        Block and mesh.
    material : Material
        Elastic and viscous constants.
    loading : Loading
        Top pressure and rod.
    numerics : Numerics
        Time stepping and recording.
    law : laws.FrictionLaw
        Local friction law at the bottom.
    u_end : float
        Rod displacement at which the run stops, ``> 0``.
    snapshot_u : tuple of float
        Rod displacements at which interface snapshots are taken.
    stop_after_events : int or None
        Stop earlier than ``u_end`` once this many stick-slip events are over (their drop
        of ``F_T/F_N`` finished: the ratio has climbed again by the run's ``drop``); None
        runs to ``u_end``.
    until_stationary : int or None
        Stop earlier than ``u_end`` once the bulk cycles are stationary
        (:func:`skfric.events.stationary`: the last three bulk ``mu_M`` after the first
        cycle within 0.5 % and no trend, or the last four alternating between two values),
        or once this many bulk events are over (the cap, at least 4: the first cycle and
        three more); None does not test.
    """

    geometry: Geometry = dataclasses.field(default_factory=Geometry)
    material: Material = dataclasses.field(default_factory=Material)
    loading: Loading = dataclasses.field(default_factory=Loading)
    law: FrictionLaw = dataclasses.field(default_factory=VelocityWeakening)
    numerics: Numerics = dataclasses.field(default_factory=Numerics)
    u_end: float = 0.01
    snapshot_u: tuple[float, ...] = ()
    stop_after_events: int | None = None
    until_stationary: int | None = None

    def __post_init__(self):
        _store(self, stop_after_events=count("stop_after_events", self.stop_after_events, 1,
                                             none=True),
               until_stationary=count("until_stationary", self.until_stationary,
                                      STATIONARY_CYCLES + 1, none=True))
        if not isinstance(self.law, FrictionLaw):
            raise ValueError(f"law = {self.law!r} must be a laws.FrictionLaw instance")
        _store(self, u_end=_positive("u_end", self.u_end),
               snapshot_u=tuple(_nonnegative("snapshot_u", u) for u in self.snapshot_u))
        strain = self.loading.p_ext / self.material.E
        if strain >= MAX_PRESSURE_STRAIN:
            raise ValueError(f"p_ext / E = {self.loading.p_ext:g} / {self.material.E:g} = "
                             f"{strain:g} is outside the allowed range (0, "
                             f"{MAX_PRESSURE_STRAIN:g}): the block is linear elastic (small "
                             f"strains; the paper's pressures are 0.002-0.012)")
        self.loading.rod(self.geometry)  # validates the rod against the block
        if self.numerics.half:
            check_half(self.geometry, self.loading)

    @property
    def record_du(self) -> float:
        """Rod displacement between records."""
        n = self.numerics
        return self.geometry.dx / RECORDS_PER_DX if n.record_du is None else n.record_du

    def replace(self, **changes) -> "SimulationParams":
        """A copy with fields replaced, validated again.

        Parameters
        ----------
        **changes
            Top-level fields (``u_end=0.02``) or fields of a part, written
            ``PART__FIELD`` (``geometry__L=2``, ``loading__p_ext=0.004``, ``law__mu_s=0.4``).

        Raises
        ------
        ValueError
            For an unknown field or part (naming it and listing the allowed ones), or an
            invalid value.
        """
        top_names = _field_names(self)
        nested: dict[str, dict] = {}
        top = {}
        for key, val in changes.items():
            if "__" not in key:
                if key not in top_names:
                    raise ValueError(f"unknown parameter {key!r}; allowed: "
                                     f"{', '.join(top_names)} (or PART__FIELD)")
                top[key] = val
                continue
            part, field = key.split("__", 1)
            if part not in _PARTS:
                raise ValueError(f"unknown part {part!r} in {key!r}; allowed parts: "
                                 f"{', '.join(_PARTS)}")
            allowed = _field_names(top.get(part, getattr(self, part)))
            if field not in allowed:
                raise ValueError(f"unknown parameter {field!r} of {part} in {key!r}; "
                                 f"allowed: {', '.join(allowed)}")
            nested.setdefault(part, {})[field] = val
        for part, fields in nested.items():
            top[part] = dataclasses.replace(top.get(part, getattr(self, part)), **fields)
        return dataclasses.replace(self, **top)

    def to_dict(self) -> dict:
        """JSON-ready dictionary of all parameters, as ``summary.json`` and checkpoints hold.

        Returns
        -------
        dict
            ``{"geometry": {...}, "material": {...}, "loading": {...}, "law": {...},
            "numerics": {...}, "u_end": float, "snapshot_u": [float, ...],
            "stop_after_events": int or None, "until_stationary": int or None}``: each
            part's fields by name, the law as :meth:`laws.FrictionLaw.describe` gives it
            (name and parameters). Only numbers, strings, None and lists, so ``json.dumps``
            takes it; :meth:`from_dict` rebuilds the parameters from it.
        """
        out = {}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if f.name == "law":
                out["law"] = val.describe()
            elif dataclasses.is_dataclass(val):
                out[f.name] = dataclasses.asdict(val)
            else:
                out[f.name] = list(val) if isinstance(val, tuple) else val
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "SimulationParams":
        """The parameters a :meth:`to_dict` dictionary describes (inverse of ``to_dict``).

        Parameters
        ----------
        d : dict
            As :meth:`to_dict` writes it, possibly through JSON (``summary.json``, a
            checkpoint). Fields left out keep their defaults, so a file written before a
            field existed still reads. The law is rebuilt by its registered name
            (:func:`laws.from_dict`), per-node array parameters included.

        Returns
        -------
        SimulationParams
            ``SimulationParams.from_dict(p.to_dict()) == p``.

        Raises
        ------
        ValueError
            For an unknown entry (naming it and listing the allowed ones), an unknown law, or
            an invalid value.
        """
        if not isinstance(d, dict):
            raise ValueError(f"parameters = {d!r} must be a dict as to_dict() writes it")
        allowed = _field_names(cls)
        unknown = sorted(set(d) - set(allowed))
        if unknown:
            raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))}; "
                             f"allowed: {', '.join(allowed)}")
        kwargs = {}
        for name, value in d.items():
            if name == "law":
                kwargs[name] = laws.from_dict(value)
            elif name in _PART_CLASSES:
                kwargs[name] = _part_from_dict(name, value)
            elif name == "snapshot_u":
                kwargs[name] = tuple(value)
            else:
                kwargs[name] = value
        return cls(**kwargs)


#: Parts of :class:`SimulationParams` that :meth:`SimulationParams.replace` reaches into as
#: ``PART__FIELD``.
_PARTS = ("geometry", "material", "loading", "law", "numerics")

_PART_CLASSES = {"geometry": Geometry, "material": Material, "loading": Loading,
                 "numerics": Numerics}


def _field_names(obj) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(obj))


def _part_from_dict(part: str, d) -> object:
    cls = _PART_CLASSES[part]
    allowed = _field_names(cls)
    if not isinstance(d, dict):
        raise ValueError(f"{part} = {d!r} must be a dict of its fields: {', '.join(allowed)}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))} of {part}; "
                         f"allowed: {', '.join(allowed)}")
    return cls(**d)

"""Named parameter sets.

* ``iwashita2023-corrected`` -- the values the paper's FEM data were computed with, as its
  Author Correction (Sci. Rep. 14, 5461, 2024) gives them, and the default:
  ``V_rod = 2.83e-5``, ``eta1 = 1.41`` (``eta2 = eta1``), ``v_c = 4.81e-4``; the rest as
  below. The correction also redrew the theory lines with these values.
* ``iwashita2023`` -- the values as printed in the 2023 text (Methods): ``nu = 0.34``,
  ``eta1 = 2``, ``eta2 / eta1 = 1``, ``mu_S = 0.38``, ``mu_K = 0.1``, ``v_c = 3.4e-4``,
  ``V_rod = 2e-5``, ``v_e / V_rod = 0.025`` (units ``H = rho = E = 1``). It was the
  default before; the docs' 3D results of "Reproducing the paper" and "Performance" are of
  this set (their ``summary.json`` files say so by their values).

Both have ``V_rod / v_c = 0.0588`` and ``eta1 V_rod = 4e-5``, so the quasi-static loading
is the same; the inertia is not (the corrected rod is 1.41x faster in the same time unit).

The default case is the paper's Fig. 2(a): ``L/H = 1``, ``W/H = 2``, ``P_ext/E = 0.006``,
here at ``dx = H/10`` (the paper uses ``H/40``), pushed to ``U = DEFAULT_U_END``: what
``preset()``, :func:`default_params` and ``skfric run`` without flags run.
"""

from __future__ import annotations

import laws
from laws import VelocityWeakening
from laws.spec import VE_OVER_VROD  # v_e / V_rod of the paper's regularised static friction

from .params import Geometry, Loading, Material, Numerics, SimulationParams

_VALUES = {
    "iwashita2023-corrected": dict(eta1=1.41, v_rod=2.83e-5, v_c=4.81e-4),
    "iwashita2023": dict(eta1=2.0, v_rod=2e-5, v_c=3.4e-4),
}

PRESETS = tuple(_VALUES)

#: The preset of ``skfric run``, ``sweep``, ``theory`` and :func:`preset` when none is named.
DEFAULT_PRESET = "iwashita2023-corrected"

#: Default final rod displacement of the default case: just past the first bulk slip
#: (measured at dx = H/10, preset iwashita2023-corrected: first peak mu_M = 0.2607 at
#: U = 0.0299, the drop is over by U = 0.0302; the second peak, 0.2976, comes at
#: U = 0.0612. With iwashita2023: 0.2606 at U = 0.0299, then 0.2837 at U = 0.0572).
DEFAULT_U_END = 0.032


def preset(name: str = DEFAULT_PRESET, *, L: float = 1.0, W: float = 2.0, H: float = 1.0,
           dx: float = 0.1, p_ext: float = 0.006, v_rod: float | None = None,
           rod_side: float | None = None, law=None, u_end: float = DEFAULT_U_END,
           numerics: Numerics | None = None, snapshot_u=(), stop_after_events: int | None = None,
           until_stationary: int | None = None) -> SimulationParams:
    """Parameters of a named preset, with the block and the load chosen by the caller.

    Parameters
    ----------
    name : str
        One of :data:`PRESETS` (see the module's docstring); the default is
        :data:`DEFAULT_PRESET`, ``"iwashita2023-corrected"``.
    L : float
        Block length along the push (units of the preset: ``H = 1`` by default).
    W : float
        Block width.
    H : float
        Block height.
    dx : float
        Mesh spacing (side of the cubes).
    p_ext : float
        Top pressure in units of ``E``.
    v_rod : float or None
        Rod speed; None takes the preset's. The law's ``v_e`` follows ``0.025 v_rod``.
    rod_side : float or None
        Side of the square rod, a whole number of ``dx``; None means ``0.1 H`` (the
        paper's). See :class:`skfric.params.Loading`.
    u_end : float
        See :class:`skfric.params.SimulationParams`; defaults to :data:`DEFAULT_U_END`,
        just past the first bulk slip of the default case.
    snapshot_u : tuple of float
        See :class:`skfric.params.SimulationParams`.
    stop_after_events : int or None
        See :class:`skfric.params.SimulationParams`.
    until_stationary : int or None
        See :class:`skfric.params.SimulationParams`.
    law : laws.FrictionLaw, str or None
        A law, a law spec such as ``"coulomb:mu_s=0.38,mu_k=0.1"`` (:func:`preset_law`: a
        velocity-weakening spec keeps the preset's values for the keys it leaves out), or
        None for the preset's velocity-weakening law.
    numerics : Numerics or None
        None takes the defaults of :class:`skfric.params.Numerics`.

    Returns
    -------
    SimulationParams

    Raises
    ------
    ValueError
        For an unknown preset or law spec, or an invalid value (naming it).
    """
    values = _values(name)
    v_rod = values["v_rod"] if v_rod is None else v_rod
    if law is None or isinstance(law, str):
        law = preset_law(name, v_rod, law)
    return SimulationParams(
        geometry=Geometry(L=L, W=W, H=H, dx=dx),
        material=Material(E=1.0, nu=0.34, rho=1.0, eta1=values["eta1"], eta2=values["eta1"]),
        loading=Loading(p_ext=p_ext, v_rod=v_rod, rod_side=rod_side),
        law=law,
        numerics=numerics or Numerics(),
        u_end=u_end,
        snapshot_u=tuple(snapshot_u),
        stop_after_events=stop_after_events,
        until_stationary=until_stationary,
    )


def preset_law(name: str = DEFAULT_PRESET, v_rod: float | None = None,
               spec: str | None = None) -> laws.FrictionLaw:
    """The friction law of a run of preset ``name``.

    Parameters
    ----------
    name : str
        One of :data:`PRESETS`.
    v_rod : float or None
        The run's rod speed; None takes the preset's. ``v_e = 0.025 v_rod``.
    spec : str or None
        None for the preset's velocity-weakening law (``mu_S = 0.38``, ``mu_K = 0.1``, the
        preset's ``v_c``); else a law spec (:func:`laws.from_spec`). A velocity-weakening
        spec takes the preset's values for the keys it leaves out, so that
        ``"velocity-weakening:mu_k=0.12"`` changes ``mu_K`` alone.

    Raises
    ------
    ValueError
        For an unknown preset or law spec, or an invalid value (naming it).
    """
    values = _values(name)
    v_rod = values["v_rod"] if v_rod is None else v_rod
    own = VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=values["v_c"], v_e=VE_OVER_VROD * v_rod)
    return own if spec is None else laws.from_spec(spec, v_rod=v_rod, defaults=own)


def _values(name: str) -> dict:
    """The values of preset ``name``; a ValueError naming the presets for an unknown one."""
    if name not in _VALUES:
        raise ValueError(f"preset = {name!r} is not one of {', '.join(PRESETS)}")
    return _VALUES[name]


def default_params() -> SimulationParams:
    """The default case of ``skfric run``: the paper's Fig. 2(a) block at ``dx = H/10``.

    Preset :data:`DEFAULT_PRESET`, ``L = 1``, ``W = 2``, ``H = 1``, ``dx = 0.1``,
    ``p_ext = 0.006``, ``u_end =`` :data:`DEFAULT_U_END` (dimensionless units).
    """
    return preset(DEFAULT_PRESET, L=1.0, W=2.0, H=1.0, dx=0.1, p_ext=0.006,
                  u_end=DEFAULT_U_END)


#: Flat settings of a run, as the command line and the sweeps name them: the keywords of
#: :func:`preset` (with ``preset`` for its name and ``law`` as a spec string), the fields of
#: :class:`skfric.params.Numerics` below, and ``snapshot_du`` (a snapshot every
#: ``snapshot_du`` of ``U`` up to ``u_end``).
SETTINGS = ("preset", "L", "W", "H", "dx", "p_ext", "v_rod", "rod_side", "law", "u_end",
            "stop_after_events", "until_stationary", "snapshot_u", "snapshot_du", "dt",
            "record_du", "integrator", "dt_factor", "tol", "dt_max", "relax", "relax_ramp_t",
            "relax_hold_t", "half")
NUMERICS_SETTINGS = ("dt", "record_du", "integrator", "dt_factor", "tol", "dt_max", "relax",
                     "relax_ramp_t", "relax_hold_t", "half")


def snapshots_every(du: float, u_end: float) -> tuple[float, ...]:
    """``du, 2 du, ...`` up to ``u_end`` (included when it is a multiple of ``du``)."""
    if not (isinstance(du, (int, float)) and du > 0):
        raise ValueError(f"snapshot_du = {du!r} is outside the allowed range (0, inf)")
    return tuple(du * k for k in range(1, int(u_end / du + 1e-9) + 1))


def from_settings(settings: dict) -> SimulationParams:
    """The parameters of a run from its flat settings (see :data:`SETTINGS`); a setting
    not given takes the preset's value.

    Raises
    ------
    ValueError
        For an unknown setting (listing the allowed ones) or an invalid value (naming it).
    """
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise ValueError(f"unknown setting(s) {', '.join(unknown)}; allowed: "
                         + ", ".join(SETTINGS))
    s = dict(settings)
    name = s.pop("preset", DEFAULT_PRESET)
    numerics = Numerics(**{k: s.pop(k) for k in NUMERICS_SETTINGS if k in s})
    for name_ in ("tol", "dt_max"):  # given, not defaulted: the explicit loops have none
        if name_ in settings and numerics.integrator != "adaptive":
            raise ValueError(f"{name_} = {settings[name_]!r} is only for "
                             "integrator='adaptive'")
    du = s.pop("snapshot_du", None)
    if du is not None:
        s["snapshot_u"] = (tuple(s.get("snapshot_u", ()))
                           + snapshots_every(du, s.get("u_end", DEFAULT_U_END)))
    return preset(name, numerics=numerics, **s)


__all__ = ["preset", "default_params", "from_settings", "snapshots_every", "PRESETS",
           "DEFAULT_PRESET", "SETTINGS", "VE_OVER_VROD", "DEFAULT_U_END"]

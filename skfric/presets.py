"""Named parameter sets.

* ``iwashita2023`` -- the paper's Methods values (the default): ``nu = 0.34``,
  ``eta1 = 2``, ``eta2 / eta1 = 1``, ``mu_S = 0.38``, ``mu_K = 0.1``, ``v_c = 3.4e-4``,
  ``V_rod = 2e-5``, ``v_e / V_rod = 0.025`` (units ``H = rho = E = 1``).
* ``iwashita2023-corrected`` -- the Author Correction (Sci. Rep. 14, 5461, 2024):
  ``V_rod = 2.83e-5``, ``eta1 = 1.41`` (``eta2 = eta1``), ``v_c = 4.81e-4``; the rest as above.

The default case is the paper's Fig. 2(a): ``L/H = 1``, ``W/H = 2``, ``P_ext/E = 0.006``,
here at ``dx = H/10`` (the paper uses ``H/40``).
"""

from __future__ import annotations


from laws import VelocityWeakening
from laws.spec import VE_OVER_VROD  # v_e / V_rod of the paper's regularised static friction

from .params import Geometry, Loading, Material, Numerics, SimulationParams

_VALUES = {
    "iwashita2023": dict(eta1=2.0, v_rod=2e-5, v_c=3.4e-4),
    "iwashita2023-corrected": dict(eta1=1.41, v_rod=2.83e-5, v_c=4.81e-4),
}

PRESETS = tuple(_VALUES)


def preset(name: str = "iwashita2023", *, L: float = 1.0, W: float = 2.0, H: float = 1.0,
           dx: float = 0.1, p_ext: float = 0.006, v_rod: float | None = None,
           law=None, u_end: float = 0.01, numerics: Numerics | None = None,
           snapshot_u=(), stop_after_events: int | None = None) -> SimulationParams:
    """Parameters of a named preset, with the block and the load chosen by the caller.

    Parameters
    ----------
    name : {"iwashita2023", "iwashita2023-corrected"}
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
    u_end : float
        See :class:`skfric.params.SimulationParams`.
    snapshot_u : tuple of float
        See :class:`skfric.params.SimulationParams`.
    stop_after_events : int or None
        See :class:`skfric.params.SimulationParams`.
    law : laws.FrictionLaw or None
        None takes the preset's velocity-weakening law.
    """
    if name not in _VALUES:
        raise ValueError(f"preset = {name!r} is not one of {', '.join(PRESETS)}")
    values = _VALUES[name]
    v_rod = values["v_rod"] if v_rod is None else v_rod
    if law is None:
        law = VelocityWeakening(mu_s=0.38, mu_k=0.1, v_c=values["v_c"], v_e=VE_OVER_VROD * v_rod)
    return SimulationParams(
        geometry=Geometry(L=L, W=W, H=H, dx=dx),
        material=Material(E=1.0, nu=0.34, rho=1.0, eta1=values["eta1"], eta2=values["eta1"]),
        loading=Loading(p_ext=p_ext, v_rod=v_rod),
        law=law,
        numerics=numerics or Numerics(),
        u_end=u_end,
        snapshot_u=tuple(snapshot_u),
        stop_after_events=stop_after_events,
    )


def default_params() -> SimulationParams:
    """The default case of ``skfric run``."""
    return preset()


__all__ = ["preset", "default_params", "PRESETS", "VE_OVER_VROD"]

"""Figures made from stored results (matplotlib, Agg backend; PNG and PDF).

One function per figure of the paper, each taking stored results
(:class:`~skfric.results.Result`):

* :func:`fig2a` -- ``F_T/F_N`` against ``U`` with the stationary ``mu_M`` (red line);
* :func:`fig2b` -- ``mu_M`` against ``P_ext`` for several ``L/H`` (``W/H = 1``), large-L theory;
* :func:`fig2c` -- ``mu_M`` against ``P_ext`` for several ``W/H`` (``L/H = 1``), large-W theory;
* :func:`fig3a` -- slip-region maps at ``U_1 .. U_4`` (yellow = slip);
* :func:`fig3b` -- ``A/A_0`` against ``U`` with ``A_c/A_0`` (dotted);
* :func:`fig3c` -- ``A_c/A_0`` against ``P_ext`` for several ``L/H``, large-L theory;
* :func:`fig3d` -- ``A_c/A_0`` against ``P_ext`` for several ``W/H``, large-W theory;
* :func:`fig4` -- ``mu_M`` against ``A_c/A_0``, all runs, with eq. (6);
* :func:`fig5` -- ``sigma_fric/p`` maps at ``U_1 .. U_4`` (white where ``p = 0``);
* :func:`fig_s12` -- Supplementary Figs. S1/S2: slip region, ``sigma_fric/p`` and ``p`` maps;
* :func:`fig_s3` -- Supplementary Fig. S3: ``mu_M`` against ``P_ext`` with both theories.

Theory lines use the thickness parameters of the paper (``alpha_A = alpha_B = 0.2``,
``alpha = 0.05`` for the 2013 model) and the run's own material and friction parameters, via
:mod:`skfric.analysis` (drawn only for the velocity-weakening law, which the theory assumes).
Interface maps use the paper's coordinates: ``x/H`` across the block, ``y/H`` along the
push, the rod at ``y = 0``.

Every ``fig*`` function takes ``path`` without or with a suffix and writes ``path.png`` and
``path.pdf`` (``formats``); it returns the files written (empty when the results hold
nothing to draw, e.g. no snapshots for a map).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import events as ev  # noqa: E402
from .analysis.models import ALPHA as _ALPHA  # noqa: E402
from .results import Result  # noqa: E402

#: Formats written by every ``fig*`` function.
FORMATS = ("png", "pdf")

#: The paper's thickness parameters (Figs. 2(b,c), 3(c,d); Supplementary Fig. S3), as
#: :data:`skfric.analysis.models.ALPHA` defines them.
ALPHA_A = _ALPHA["large-l"]
ALPHA_B = _ALPHA["large-w"]
ALPHA_2013 = _ALPHA["otsuki2013"]

#: The runs the paper fits the 2013 ``alpha`` to (Fig. S3): ``L/H = 2`` (``W/H = 1``) at
#: ``P_ext/E`` above this.
FIT_2013_L, FIT_2013_P_MIN = 2.0, 0.01

_MARKERS = "osD^v<>ph"


# ---------------------------------------------------------------------------- helpers
def _outputs(path, formats) -> list[Path]:
    path = Path(path)
    if path.suffix.lstrip(".").lower() in ("png", "pdf", "svg"):
        path = path.with_suffix("")
    path.parent.mkdir(parents=True, exist_ok=True)
    if not formats:
        raise ValueError("formats = () is empty: give at least one of png, pdf, svg")
    return [path.with_name(path.name + "." + f) for f in formats]


def _save(fig, path, formats) -> list[Path]:
    files = _outputs(path, formats)
    for f in files:
        fig.savefig(f, dpi=150)
    plt.close(fig)
    return files


def _law(result) -> dict:
    return result.summary["params"]["law"]


def _guides(ax, law: dict, horizontal: bool = True) -> None:
    """The paper's mu_S (dotted) and mu_K (dashed) lines."""
    for key, style, label in (("mu_s", ":", r"$\mu_\mathrm{S}$"),
                              ("mu_k", "--", r"$\mu_\mathrm{K}$")):
        if key in law:
            ax.axhline(law[key], ls=style, lw=0.8, color="gray", label=label)


def model_params(p: dict):
    """:class:`skfric.analysis.ModelParams` of a run's parameters (its ``summary["params"]``;
    None unless its law is the paper's velocity-weakening law, the one the simplified models
    assume)."""
    law = p["law"]
    if law.get("name") != "velocity-weakening":
        return None
    from .analysis import ModelParams
    m, g, lo = p["material"], p["geometry"], p["loading"]
    return ModelParams(E=m["E"], nu=m["nu"], rho=m["rho"], eta1=m["eta1"], eta2=m["eta2"],
                       H=g["H"], mu_s=law["mu_s"], mu_k=law["mu_k"], v_c=law["v_c"],
                       v_rod=lo["v_rod"], ve_over_vrod=law["v_e"] / lo["v_rod"])


@dataclasses.dataclass(frozen=True)
class RunPoint:
    """One run reduced to the numbers of the collective figures.

    Attributes
    ----------
    name : str
    result : Result or KeptRun
        The run (its ``summary`` gives the parameters).
    L, W, H, p_ext, dx : float
        Block (length), pressure (stress units) and mesh.
    mu_m, area_c : float or None
        Stationary ``mu_M`` and ``A_c/A_0`` (else the last bulk event's; see ``stationary``).
    mu_m_std, area_c_std : float
        Spread over the stationary cycles (0 when not stationary).
    stationary : bool
    family : tuple
        Everything but ``L``, ``W``, ``p_ext`` that sets the physics (material, law, ``v_rod``,
        ``dx``, ``H``): only runs of one family share a collective figure.
    """

    name: str
    result: Result
    L: float
    W: float
    H: float
    p_ext: float
    dx: float
    mu_m: float | None
    area_c: float | None
    mu_m_std: float
    area_c_std: float
    stationary: bool
    family: tuple


@dataclasses.dataclass(frozen=True)
class KeptRun:
    """A run kept as its ``summary.json`` alone (a campaign's kept case, without its series):
    enough for the collective figures, which need the parameters and the recorded events.

    Attributes
    ----------
    summary : dict
        The run's ``summary.json``.
    """

    summary: dict


def _point(result, name: str, kept: dict | None) -> RunPoint:
    """A :class:`RunPoint` of ``result`` with the values of :func:`skfric.events.kept_values`."""
    p = result.summary["params"]
    g, lo = p["geometry"], p["loading"]
    law = tuple(sorted((k, v) for k, v in p["law"].items()))
    mat = tuple(sorted(p["material"].items()))
    family = (law, mat, lo["v_rod"], g["dx"], g["H"])
    kept = kept or {"mu_m": None, "area_c": None, "mu_m_std": 0.0, "area_c_std": 0.0,
                    "stationary": False}
    return RunPoint(name=name, result=result, L=g["L"], W=g["W"], H=g["H"], p_ext=lo["p_ext"],
                    dx=g["dx"], mu_m=kept["mu_m"], area_c=kept["area_c"],
                    mu_m_std=kept["mu_m_std"], area_c_std=kept["area_c_std"],
                    stationary=kept["stationary"], family=family)


def run_point(result: Result, name: str = "", **settings) -> RunPoint:
    """Reduce a run to a :class:`RunPoint` (event analysis with ``settings``, see
    :func:`skfric.events.analyse`; values chosen by :func:`skfric.events.kept_values`)."""
    return _point(result, name, ev.kept_values(ev.analyse(result, **settings).summary()))


def kept_point(summary: dict, name: str = "") -> RunPoint:
    """A :class:`RunPoint` from a ``summary.json`` alone: the event analysis the run
    recorded (its ``event_settings``), with the same choice as :func:`run_point`."""
    return _point(KeptRun(summary), name, ev.kept_values(summary))


def _points(results) -> list[RunPoint]:
    pts = []
    for k, r in enumerate(results):
        pts.append(r if isinstance(r, RunPoint) else run_point(r, name=f"run{k}"))
    return [p for p in pts if p.mu_m is not None]


def _close(a, b) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1.0)


def _series_by(points, fixed: str, fixed_value: float, vary: str):
    """Group points with ``fixed/H == fixed_value`` by ``vary/H``."""
    groups: dict[float, list[RunPoint]] = {}
    for p in points:
        if _close(getattr(p, fixed) / p.H, fixed_value):
            groups.setdefault(round(getattr(p, vary) / p.H, 9), []).append(p)
    return {k: sorted(v, key=lambda q: q.p_ext) for k, v in sorted(groups.items())}


def _log_pressure_axis(ax) -> None:
    """A log P_ext/E axis labelled in plain numbers (0.002, 0.005, 0.01), without the minor
    labels that crowd a decade."""
    from matplotlib.ticker import LogLocator, NullFormatter, StrMethodFormatter
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _p_grid(points) -> np.ndarray:
    ps = np.array([p.p_ext for p in points])
    return np.geomspace(ps.min() / 1.5, ps.max() * 1.5, 200)


def _scatter(ax, pts, key, marker, color, label):
    """Stationary values as filled markers with their spread; others open (not stationary)."""
    for stationary in (True, False):
        sel = [p for p in pts if p.stationary == stationary]
        if not sel:
            continue
        x = [p.p_ext / _E(p) for p in sel]
        y = [getattr(p, key) for p in sel]
        err = [getattr(p, key + "_std") for p in sel]
        ax.errorbar(x, y, yerr=err, fmt=marker, color=color, ms=5, capsize=2, lw=0.8,
                    mfc=color if stationary else "none",
                    label=label if stationary else f"{label} (not stationary)")


def _E(point) -> float:
    return point.result.summary["params"]["material"]["E"]


# ---------------------------------------------------------------------------- Fig. 2
def _legend_outside(ax, fontsize: float = 7) -> None:
    """The axes' legend to their right, where it covers no point or line."""
    ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def fig2a(result: Result, path, formats=FORMATS, analysis=None, title: str | None = None):
    """Fig. 2(a): ``F_T/F_N`` against ``U/H`` with the stationary ``mu_M`` (red line), the peak
    of each event (red dots: bulk filled, arrested open), ``mu_S`` (dotted) and ``mu_K``
    (dashed).

    Parameters
    ----------
    result : Result
    path : path
        Output stem (``.png``/``.pdf`` added).
    formats : tuple of str
    analysis : skfric.events.EventAnalysis or None
        None analyses ``result`` with the defaults.
    """
    a = analysis or ev.analyse(result)
    s = result.series
    H = result.summary["params"]["geometry"]["H"]
    fig, ax = plt.subplots(figsize=(7.5, 3.6), constrained_layout=True)
    ax.plot(s["U"] / H, s["ratio"], lw=1.0, color="k", label=r"$F_\mathrm{T}/F_\mathrm{N}$")
    for bulk in (True, False):
        sel = [e for e in a.events if e.bulk == bulk]
        if sel:
            ax.plot([e.U_peak / H for e in sel], [e.mu_m for e in sel], "o", ms=4,
                    color="tab:red", mfc="tab:red" if bulk else "none",
                    label="peak of a bulk event" if bulk else "arrested precursor burst")
    if a.stationary is not None:
        ax.axhline(a.stationary.mu_m, color="tab:red", lw=1.2,
                   label=rf"$\mu_\mathrm{{M}}$ = {a.stationary.mu_m:.3f} (stationary)")
    _guides(ax, _law(result))
    # the instants of the interface maps (Figs. 3(a), 5), as the paper marks them
    for j, u in enumerate(ev.snapshot_targets(a).values()):
        i = int(np.argmin(np.abs(s["U"] - u)))
        ax.annotate(rf"$U_{j + 1}$", (u / H, s["ratio"][i]), xytext=(0, 10 + 8 * (j % 2)),
                    textcoords="offset points", ha="center", fontsize=7,
                    arrowprops={"arrowstyle": "-", "lw": 0.5})
    ax.set_xlabel(r"$U/H$")
    ax.set_ylabel(r"$F_\mathrm{T}/F_\mathrm{N}$")
    ax.set_xlim(0, s["U"][-1] / H if len(s["U"]) else 1)
    ax.set_ylim(bottom=0)
    if title:
        ax.set_title(title, fontsize=9)
    # outside the axes: inside, it covers the last cycle and its U_1..U_4 marks
    _legend_outside(ax)
    return _save(fig, path, formats)


def fig2a_dx(results, path, formats=FORMATS, analyses=None, title: str | None = None):
    """Fig. 2(a) of one case at several mesh sizes on one axes: ``F_T/F_N`` against ``U/H``
    of each run (a colour per ``dx``), its bulk peaks (dots) and, where its cycles are
    stationary, its stationary ``mu_M`` (a dashed line of its colour).

    Parameters
    ----------
    results : sequence of Result
        Runs of one case that differ in ``dx`` only (drawn from the coarsest).
    path : path
        Output stem (``.png``/``.pdf`` added).
    formats : tuple of str
    analyses : sequence of skfric.events.EventAnalysis or None
        One per run; None analyses each with the defaults.
    """
    analyses = analyses or [ev.analyse(r) for r in results]
    runs = sorted(zip(results, analyses), reverse=True,
                  key=lambda run: run[0].summary["params"]["geometry"]["dx"])
    fig, ax = plt.subplots(figsize=(7.5, 3.6), constrained_layout=True)
    u_max = 0.0
    for k, (result, a) in enumerate(runs):
        g = result.summary["params"]["geometry"]
        s, color = result.series, f"C{k}"
        ax.plot(s["U"] / g["H"], s["ratio"], lw=0.9, color=color,
                label=f"dx = H/{g['H'] / g['dx']:.3g}")
        bulk = a.bulk
        ax.plot([e.U_peak / g["H"] for e in bulk], [e.mu_m for e in bulk], "o", ms=3.5,
                color=color)
        if a.stationary is not None:
            ax.axhline(a.stationary.mu_m, color=color, lw=0.8, ls="--",
                       label=rf"$\mu_\mathrm{{M}}$ = {a.stationary.mu_m:.4f} (stationary)")
        u_max = max(u_max, s["U"][-1] / g["H"] if len(s["U"]) else 0.0)
    _guides(ax, _law(runs[0][0]))
    ax.set_xlabel(r"$U/H$")
    ax.set_ylabel(r"$F_\mathrm{T}/F_\mathrm{N}$")
    ax.set_xlim(0, u_max or 1)
    ax.set_ylim(bottom=0)
    if title:
        ax.set_title(title, fontsize=9)
    _legend_outside(ax)
    return _save(fig, path, formats)


def plot_ratio(result: Result, path, title: str | None = None) -> Path:
    """F_T/F_N against U, the paper's Fig. 2(a) style; mu_M of each cycle as dots.

    Parameters
    ----------
    result : Result
    path : path
        Output file; its suffix picks the format (``.png``, ``.pdf``).
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    return fig2a(result, path.with_suffix(""), formats=(fmt,), title=title)[0]


def plot_steps(result: Result, path, title: str | None = None) -> Path:
    """The step against ``U`` (log scale), with the explicit stable step for scale and the
    peaks' ``U`` marked: how the adaptive integrator's step follows the stick-slip cycle.

    Parameters
    ----------
    result : Result
    path : path
        Output file; its suffix picks the format (``.png``, ``.pdf``).
    """
    path = Path(path)
    s = result.series
    H = result.summary["params"]["geometry"]["H"]
    fig, ax = plt.subplots(figsize=(6, 3.0), constrained_layout=True)
    ax.step(s["U"][1:] / H, s["dt"][1:], where="post", lw=0.8, color="k", label="step")
    ax.axhline(result.summary["dt_stable"], color="tab:blue", ls="--", lw=0.8,
               label="explicit stable step")
    for k, u in enumerate(result.summary["U_at_mu_m"]):
        ax.axvline(u / H, color="tab:red", lw=0.6, ls=":",
                   label=r"peaks of $F_\mathrm{T}/F_\mathrm{N}$" if k == 0 else None)
    ax.set_yscale("log")
    ax.set_xlabel(r"$U/H$")
    ax.set_ylabel(r"time step $\Delta t$")
    ax.set_xlim(0, s["U"][-1] / H if len(s["U"]) else 1)
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def _mu_vs_p(points, fixed, vary, theory, alpha, path, formats, quantity, ylabel, title):
    groups = _series_by(points, fixed, 1.0, vary)
    if not groups:
        return []
    fig, ax = plt.subplots(figsize=(6.6, 3.8), constrained_layout=True)
    grid = _p_grid([p for g in groups.values() for p in g])
    for k, (size, pts) in enumerate(groups.items()):
        color = f"C{k}"
        _scatter(ax, pts, quantity, _MARKERS[k % len(_MARKERS)], color,
                 rf"${vary}/H = {size:g}$")
        mp = model_params(pts[0].result.summary["params"])
        if mp is not None and theory is not None:
            E = mp.E
            fn = theory.mu_m if quantity == "mu_m" else theory.critical_area
            ax.plot(grid / E, fn(grid, size * mp.H, alpha, mp), "-", lw=0.7, color=color)
    if quantity == "mu_m":
        _guides(ax, _law(next(iter(groups.values()))[0].result))
    _log_pressure_axis(ax)
    ax.set_xlabel(r"$P_\mathrm{ext}/E$")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    _legend_outside(ax)
    return _save(fig, path, formats)


def fig2b(results, path, formats=FORMATS, alpha: float = ALPHA_A):
    """Fig. 2(b): ``mu_M`` against ``P_ext/E`` for each ``L/H`` with ``W/H = 1``; thin lines:
    the large-L model (eqs. 4 and 6) with ``alpha_A``.

    Parameters
    ----------
    results : sequence of Result or RunPoint
    path : path
    formats : tuple of str
    alpha : float
        Thickness parameter ``alpha_A``.
    """
    from .analysis import large_l
    return _mu_vs_p(_points(results), "W", "L", large_l, alpha, path, formats, "mu_m",
                    r"$\mu_\mathrm{M}$", rf"$W/H = 1$; lines: large-$L$ model, "
                    rf"$\alpha_\mathrm{{A}} = {alpha:g}$")


def fig2c(results, path, formats=FORMATS, alpha: float = ALPHA_B):
    """Fig. 2(c): ``mu_M`` against ``P_ext/E`` for each ``W/H`` with ``L/H = 1``; thin lines:
    the large-W model (eqs. 11 and 6) with ``alpha_B``."""
    from .analysis import large_w
    return _mu_vs_p(_points(results), "L", "W", large_w, alpha, path, formats, "mu_m",
                    r"$\mu_\mathrm{M}$", rf"$L/H = 1$; lines: large-$W$ model, "
                    rf"$\alpha_\mathrm{{B}} = {alpha:g}$")


# ---------------------------------------------------------------------------- Fig. 3
def fig3b(result: Result, path, formats=FORMATS, analysis=None):
    """Fig. 3(b): precursor slip area ``A/A_0`` against ``U/H``; dotted: ``A_c/A_0``
    (stationary, else of the last bulk event); crosses: ``A_c`` of each event."""
    a = analysis or ev.analyse(result)
    H = result.summary["params"]["geometry"]["H"]
    fig, ax = plt.subplots(figsize=(6, 3.4), constrained_layout=True)
    ax.plot(a.U / H, a.area, lw=0.9, color="k", label=r"$A/A_0$")
    if a.events:
        ax.plot([e.U_c / H for e in a.events], [e.area_c for e in a.events], "x",
                color="tab:red", ms=5, label=r"$A_\mathrm{c}$ of each event")
    _, ac, stationary = a.best_mu_m()
    if ac is not None:
        ax.axhline(ac, ls=":", color="tab:red", lw=1.0,
                   label=rf"$A_\mathrm{{c}}/A_0 = {ac:.3f}$"
                   + ("" if stationary else " (not stationary)"))
    ax.set_xlabel(r"$U/H$")
    ax.set_ylabel(r"$A/A_0$")
    ax.set_ylim(0, 1.05)
    ax.set_xlim(0, a.U[-1] / H if a.U.size else 1)
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path, formats)


def fig3c(results, path, formats=FORMATS, alpha: float = ALPHA_A):
    """Fig. 3(c): ``A_c/A_0`` against ``P_ext/E`` for each ``L/H`` (``W/H = 1``); lines: eq. (4)."""
    from .analysis import large_l
    return _mu_vs_p(_points(results), "W", "L", large_l, alpha, path, formats, "area_c",
                    r"$A_\mathrm{c}/A_0$", rf"$W/H = 1$; lines: eq. (4), "
                    rf"$\alpha_\mathrm{{A}} = {alpha:g}$")


def fig3d(results, path, formats=FORMATS, alpha: float = ALPHA_B):
    """Fig. 3(d): ``A_c/A_0`` against ``P_ext/E`` for each ``W/H`` (``L/H = 1``); lines: eq. (11)."""
    from .analysis import large_w
    return _mu_vs_p(_points(results), "L", "W", large_w, alpha, path, formats, "area_c",
                    r"$A_\mathrm{c}/A_0$", rf"$L/H = 1$; lines: eq. (11), "
                    rf"$\alpha_\mathrm{{B}} = {alpha:g}$")


# ---------------------------------------------------------------------------- Fig. 4
def fig4(results, path, formats=FORMATS):
    """Fig. 4: ``mu_M`` against ``A_c/A_0`` for every run; solid: eq. (6),
    ``mu_K + (mu_S - mu_K) A_c/A_0``; dotted/dashed: ``mu_S``/``mu_K``."""
    points = [p for p in _points(results) if p.area_c is not None]
    if not points:
        return []
    fig, ax = plt.subplots(figsize=(6.4, 3.8), constrained_layout=True)
    shapes = sorted({(round(p.L / p.H, 9), round(p.W / p.H, 9)) for p in points})
    for k, (L, W) in enumerate(shapes):
        sel = [p for p in points if _close(p.L / p.H, L) and _close(p.W / p.H, W)]
        for stationary in (True, False):
            s = [p for p in sel if p.stationary == stationary]
            if s:
                ax.errorbar([p.area_c for p in s], [p.mu_m for p in s],
                            xerr=[p.area_c_std for p in s], yerr=[p.mu_m_std for p in s],
                            fmt=_MARKERS[k % len(_MARKERS)], color=f"C{k}", ms=5, lw=0.8,
                            capsize=2, mfc=f"C{k}" if stationary else "none",
                            label=rf"$L/H={L:g}$, $W/H={W:g}$" + ("" if stationary else " (n.s.)"))
    law = _law(points[0].result)
    if "mu_s" in law and "mu_k" in law:
        x = np.linspace(0, 1, 2)
        ax.plot(x, law["mu_k"] + (law["mu_s"] - law["mu_k"]) * x, "-", color="k", lw=0.8,
                label="eq. (6)")
    _guides(ax, law)
    ax.set_xlim(0, 1)
    ax.set_xlabel(r"$A_\mathrm{c}/A_0$")
    ax.set_ylabel(r"$\mu_\mathrm{M}$")
    _legend_outside(ax, fontsize=6)
    return _save(fig, path, formats)


# ------------------------------------------------------------------- the bulk cycles
def bulk_cycles(summary: dict) -> tuple[np.ndarray, np.ndarray]:
    """``(mu_M, stationary)`` of every bulk slip of a run, in order, from its summary's
    events: ``stationary`` marks the slips its stationary means are over."""
    averaged = set(summary.get("stationary_cycles") or ())
    bulk = [e for e in summary.get("events", []) if e["bulk"]]
    return (np.array([e["mu_m"] for e in bulk], dtype=float),
            np.array([e["cycle"] in averaged for e in bulk], dtype=bool))


def fig_cycles(results, path, formats=FORMATS):
    """``mu_M`` of every bulk slip against its number, one panel per ``P_ext/E`` and one
    line per shape: whether (and where) each run's cycles became stationary. Filled: the
    slips the stationary means are over."""
    points = _points(results)
    pressures = sorted({round(p.p_ext / _E(p), 12) for p in points})
    if not pressures:
        return []
    shapes = sorted({(round(p.L / p.H, 9), round(p.W / p.H, 9)) for p in points})
    fig, axes = plt.subplots(1, len(pressures), figsize=(2.6 * len(pressures) + 1.6, 3.2),
                             sharey=True, squeeze=False, constrained_layout=True)
    legend = {}  # one entry per shape, in the colours of every panel
    for ax, pe in zip(axes[0], pressures):
        for p in (q for q in points if _close(q.p_ext / _E(q), pe)):
            k = shapes.index((round(p.L / p.H, 9), round(p.W / p.H, 9)))
            mu, averaged = bulk_cycles(p.result.summary)
            n = np.arange(1, mu.size + 1)
            color, marker = f"C{k % 10}", _MARKERS[k % len(_MARKERS)]
            line, = ax.plot(n, mu, "-" + marker, color=color, lw=0.7, ms=4, mfc="none")
            ax.plot(n[averaged], mu[averaged], marker, color=color, ms=4)
            legend.setdefault(k, (line, rf"$L/H={shapes[k][0]:g}$, $W/H={shapes[k][1]:g}$"))
        ax.set_title(rf"$P_\mathrm{{ext}}/E = {pe:g}$", fontsize=9)
        ax.set_xlabel("bulk slip")
    axes[0][0].set_ylabel(r"$\mu_\mathrm{M}$ (filled: stationary)")
    handles, labels = zip(*(legend[k] for k in sorted(legend)))
    fig.legend(handles, labels, loc="outside right center", fontsize=7)
    return _save(fig, path, formats)


# ---------------------------------------------------------------------------- maps
def snapshots(result: Result) -> dict:
    """The interface snapshots of a run: ``U`` (n_snap,), fields (n_snap, n_bottom), ``x``,
    ``y`` (n_bottom,); empty dict without snapshots."""
    snap = result.interface
    if "U" not in snap or np.size(snap["U"]) == 0:
        return {}
    return snap


def pick_snapshots(result: Result, targets) -> list[int]:
    """Indices of the snapshots nearest to each target ``U`` (length units)."""
    snap = snapshots(result)
    if not snap:
        return []
    U = np.asarray(snap["U"])
    return [int(np.argmin(np.abs(U - u))) for u in targets]


def _grid(x, y):
    """Node values on the regular bottom grid: (ix, iy) of each node and the grid axes."""
    xs, ys = np.unique(np.round(x, 12)), np.unique(np.round(y, 12))
    ix = np.searchsorted(xs, np.round(x, 12))
    iy = np.searchsorted(ys, np.round(y, 12))
    return xs, ys, ix, iy


def _map(ax, result, field, k, cmap, vmin, vmax, H):
    snap = result.interface
    xs, ys, ix, iy = _grid(snap["x"], snap["y"])
    Z = np.full((ys.size, xs.size), np.nan)
    values = np.asarray(snap[field][k], dtype=float)
    if field == "slip":  # a lifted node neither slips nor sticks: white, as in sigma/p
        values = np.where(np.asarray(snap["p"][k]) > 0, values, np.nan)
    Z[iy, ix] = values
    # p = 0 (lifted) and undefined sigma/p stay white, as in the paper
    cm = plt.get_cmap(cmap).with_extremes(bad="white")
    im = ax.pcolormesh(xs / H, ys / H, np.ma.masked_invalid(Z), shading="nearest", cmap=cm,
                       vmin=vmin, vmax=vmax, rasterized=True)
    g = result.summary["params"]["geometry"]
    ax.set_xlim(0, g["W"] / H)
    ax.set_ylim(0, g["L"] / H)
    ax.set_aspect("equal")
    return im


def _slip_legend(fig, cmap="viridis"):
    """The key of a slip-region map: slipping, stuck, lifted (no contact)."""
    from matplotlib.patches import Patch
    cm = plt.get_cmap(cmap)
    handles = [Patch(facecolor=cm(1.0), label=r"slipping ($v > v_\mathrm{e}$)"),
               Patch(facecolor=cm(0.0), label="stuck"),
               Patch(facecolor="white", edgecolor="gray", label="lifted ($p = 0$)")]
    fig.legend(handles=handles, loc="outside right upper", fontsize=7, frameon=False)


def _map_targets(result, analysis, targets):
    if targets is None:
        targets = list(ev.snapshot_targets(analysis or ev.analyse(result)).values())
    return targets, pick_snapshots(result, targets)


def _maps_row(result, path, formats, field, label, cmap, vmin, vmax, targets, analysis,
              colorbar: bool):
    targets, idx = _map_targets(result, analysis, targets)
    if not idx:
        return []
    g = result.summary["params"]["geometry"]
    H, L = g["H"], g["L"]
    n = len(idx)
    width = min(2.2 * n * max(g["W"] / L, 0.5) + 1.0, 12)
    fig, axes = plt.subplots(1, n, figsize=(width, 3.0), constrained_layout=True, squeeze=False)
    U = result.interface["U"]
    for j, (ax, k) in enumerate(zip(axes[0], idx)):
        im = _map(ax, result, field, k, cmap, vmin, vmax, H)
        ax.set_title(rf"$U_{j + 1}/L = {U[k] / L * 1e3:.2f}\times10^{{-3}}$", fontsize=8)
        ax.set_xlabel(r"$x/H$")
        if j == 0:
            ax.set_ylabel(r"$y/H$")
    if colorbar:
        fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label=label)
    else:
        _slip_legend(fig, cmap)
    return _save(fig, path, formats)


def fig3a(result: Result, path, formats=FORMATS, targets=None, analysis=None):
    """Fig. 3(a): slip region (yellow; white where ``p = 0``) at ``U_1 .. U_4``, with its key.

    Parameters
    ----------
    result : Result
        Needs interface snapshots (``skfric run --snapshot-u ...``).
    targets : sequence of float or None
        Rod displacements to show (the nearest snapshot each); None takes
        :func:`skfric.events.snapshot_targets` of the last bulk cycle.
    """
    return _maps_row(result, path, formats, "slip", "slip", "viridis", 0, 1, targets, analysis,
                     colorbar=False)


def fig5(result: Result, path, formats=FORMATS, targets=None, analysis=None):
    """Fig. 5: ``sigma_fric/p`` at ``U_1 .. U_4`` (colour range ``[0, mu_S]``; white where
    ``p = 0``). Parameters as :func:`fig3a`."""
    mu_s = _law(result).get("mu_s")
    return _maps_row(result, path, formats, "fric_over_p", r"$\sigma^\mathrm{(fric)}/p$",
                     "viridis", 0, mu_s, targets, analysis, colorbar=True)


def fig_s12(result: Result, path, formats=FORMATS, U: float | None = None, analysis=None):
    """Supplementary Figs. S1/S2: (a) slip region, (b) ``sigma_fric/p``, (c) ``p/E`` at one
    ``U`` (the nearest snapshot; None: ``U_3``, the critical area of the last bulk cycle)."""
    targets = None if U is None else [U]
    if targets is None:
        t = ev.snapshot_targets(analysis or ev.analyse(result))
        targets = [t["U3"]] if t else []
    idx = pick_snapshots(result, targets)
    if not idx:
        return []
    k = idx[0]
    p = result.summary["params"]
    g, E = p["geometry"], p["material"]["E"]
    H, L, W = g["H"], g["L"], g["W"]
    tall = L >= W
    if tall:  # three maps side by side, each 3.2 in high (+ its colour bar)
        shape, size = (1, 3), (3 * (3.2 * W / L + 2.0), 4.2)
    else:  # three maps stacked, each 6 in wide
        shape, size = (3, 1), (7.5, 3 * (6.0 * L / W + 0.9))
    fig, axes = plt.subplots(*shape, figsize=size, constrained_layout=True)
    snap = result.interface
    p_over_e = dict(snap)
    p_over_e["p_over_E"] = np.asarray(snap["p"]) / E
    holder = Result(summary=result.summary, series=result.series, interface=p_over_e)
    mu_s = _law(result).get("mu_s")
    panels = (("slip", "(a) slip region", "viridis", 0, 1, None),
              ("fric_over_p", r"(b) $\sigma^\mathrm{(fric)}/p$", "viridis", 0, mu_s,
               r"$\sigma^\mathrm{(fric)}/p$"),
              ("p_over_E", r"(c) $p/E$", "magma", 0, None, r"$p/E$"))
    for ax, (field, title, cmap, vmin, vmax, label) in zip(np.ravel(axes), panels):
        im = _map(ax, holder, field, k, cmap, vmin, vmax, H)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(r"$x/H$")
        ax.set_ylabel(r"$y/H$")
        if label:
            fig.colorbar(im, ax=ax, shrink=0.9, fraction=0.08, label=label)
    _slip_legend(fig)
    fig.suptitle(rf"$L/H={L / H:g}$, $W/H={W / H:g}$, $P_\mathrm{{ext}}/E={p['loading']['p_ext'] / E:g}$,"
                 rf" $U/L = {snap['U'][k] / L:.3g}$", fontsize=9)
    return _save(fig, path, formats)


# ---------------------------------------------------------------------------- Fig. S3
def fit_alpha_2013(results):
    """The 2013 model's ``alpha`` fitted as the paper chose it (Supplementary Note, Fig. S3:
    "such that the analytical result matches the FEM results for L/H = 2 and
    P_ext/E > 0.01"): by least squares (:func:`skfric.analysis.fit.fit_alpha`) to ``mu_M``
    of the ``L/H = 2``, ``W/H = 1`` runs above :data:`FIT_2013_P_MIN`; None without such a
    run or with another law than the paper's.

    Returns
    -------
    skfric.analysis.fit.FitResult or None
    """
    from .analysis.fit import fit_alpha
    pts = _series_by(_points(results), "W", 1.0, "L").get(FIT_2013_L, [])
    mp = model_params(pts[0].result.summary["params"]) if pts else None
    if mp is None:  # no L/H = 2 run, or another law than the paper's
        return None
    pts = [p for p in pts if p.p_ext / mp.E > FIT_2013_P_MIN]
    if not pts:
        return None
    return fit_alpha("otsuki2013", [p.p_ext for p in pts], [p.mu_m for p in pts],
                     [p.L for p in pts], mp, alpha0=ALPHA_2013)


def fig_s3(results, path, formats=FORMATS, alpha_a: float = ALPHA_A,
           alpha_2013: float = ALPHA_2013, alpha_at_bound: str | None = None):
    """Supplementary Fig. S3: ``mu_M`` against ``P_ext/E`` for each ``L/H`` (``W/H = 1``);
    thin solid: the 2013 model (S-eq. Ac_equal_2013 and eq. 6, ``alpha``); dash-dotted: the
    large-L model (eq. 4 and 6, ``alpha_A``). ``alpha_at_bound`` (``"lower"``,
    ``"upper"``: :attr:`skfric.analysis.fit.FitResult.at_bound`) says so in the title."""
    from .analysis import large_l, otsuki2013
    points = _points(results)
    groups = _series_by(points, "W", 1.0, "L")
    if not groups:
        return []
    fig, ax = plt.subplots(figsize=(6.6, 3.8), constrained_layout=True)
    grid = _p_grid([p for g in groups.values() for p in g])
    for k, (size, pts) in enumerate(groups.items()):
        color = f"C{k}"
        _scatter(ax, pts, "mu_m", _MARKERS[k % len(_MARKERS)], color, rf"$L/H = {size:g}$")
        mp = model_params(pts[0].result.summary["params"])
        if mp is not None:
            ax.plot(grid / mp.E, otsuki2013.mu_m(grid, size * mp.H, alpha_2013, mp), "-",
                    lw=0.7, color=color)
            ax.plot(grid / mp.E, large_l.mu_m(grid, size * mp.H, alpha_a, mp), "-.", lw=0.7,
                    color=color)
    _guides(ax, _law(points[0].result))
    _log_pressure_axis(ax)
    ax.set_xlabel(r"$P_\mathrm{ext}/E$")
    ax.set_ylabel(r"$\mu_\mathrm{M}$")
    bound = f" (the {alpha_at_bound} end of the fit's interval)" if alpha_at_bound else ""
    ax.set_title(rf"solid: 2013 model, $\alpha = {alpha_2013:.3g}${bound}; dash-dot: "
                 rf"large-$L$ model, $\alpha_\mathrm{{A}} = {alpha_a:g}$", fontsize=8)
    _legend_outside(ax)
    return _save(fig, path, formats)


__all__ = ["plot_ratio", "fig2a", "fig2b", "fig2c", "fig3a", "fig3b", "fig3c", "fig3d", "fig4",
           "fig5", "fig_s12", "fig_s3", "fig_cycles", "bulk_cycles", "run_point", "kept_point",
           "KeptRun", "RunPoint", "model_params", "snapshots", "pick_snapshots",
           "fit_alpha_2013", "FORMATS", "ALPHA_A", "ALPHA_B", "ALPHA_2013"]

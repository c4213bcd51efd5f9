"""Figures of the simplified-model theory and of 1D runs (matplotlib, no pyplot state).

* :func:`theory_figure` -- the thin theory lines of the paper's Figs. 2(b,c) and 3(c,d):
  ``mu_M`` and ``A_c/A_0`` against ``P_ext`` for several ``L/H`` (large-L model, eq. 4 + 6)
  and ``W/H`` (large-W model, eq. 11 + 6), ``alpha = 0.2``;
* :func:`otsuki_figure` -- Supplementary Fig. S3's lines: the 2013 model (``alpha = 0.05``)
  against the present large-L model (``alpha_A = 0.2``);
* :func:`model_figure` -- one model's ``mu_M`` and ``A_c/A_0`` (``skfric theory --plot``);
* :func:`run_figure` -- a 1D run's ``F_T/F_N``, ``A/A_0`` and largest speed against ``U``.

Figures are built on :class:`matplotlib.figure.Figure`, which renders with the Agg canvas
without selecting a global backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from . import large_l, large_w, models, otsuki2013
from .common import PAPER, ModelParams

#: Pressure range of the paper's figures (``P_ext / E``).
P_RANGE = (0.002, 0.022)
SIZES = (1.0, 2.0, 4.0, 8.0)


def _friction_guides(ax, params):
    ax.axhline(params.mu_s, color="k", ls=":", lw=0.8, label=r"$\mu_S$")
    ax.axhline(params.mu_k, color="k", ls="--", lw=0.8, label=r"$\mu_K$")


def _lines(ax, module, quantity, sizes, alpha, params, p, style, label_fmt):
    colors = [f"C{i}" for i in range(len(sizes))]
    for size, color in zip(sizes, colors):
        fn = module.mu_m if quantity == "mu_m" else module.critical_area
        ax.plot(p, fn(p, size, alpha, params), style, color=color, lw=0.9,
                label=label_fmt.format(size / params.H))


def _save(fig, path):
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=150)
    return fig


def theory_figure(path=None, *, alpha_a: float = large_l.ALPHA_A,
                  alpha_b: float = large_w.ALPHA_B, sizes=SIZES, p_range=P_RANGE,
                  params: ModelParams = PAPER, sim_points=None) -> Figure:
    """Figs. 2(b,c) and 3(c,d) theory lines: 2 x 2 panels.

    Parameters
    ----------
    path : str or Path or None
        Where to save (PNG/PDF/SVG by suffix); None only returns the figure.
    alpha_a : float
        ``alpha_A`` of the large-L lines (the paper's 0.2).
    alpha_b : float
        ``alpha_B`` of the large-W lines (the paper's 0.2).
    sizes : sequence of float
        ``L/H`` values for the left panels and ``W/H`` for the right ones (times ``H``).
    p_range : (float, float)
        Pressure axis.
    sim_points : dict or None
        Optional markers: ``{("large-l" | "large-w", size): [(p_ext, mu_m, area_c), ...]}``.
    """
    p = np.linspace(*p_range, 200)
    fig = Figure(figsize=(9, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    specs = (("large-l", "L/H = {:g}", "large-L model, W/H = 1", "2(b)", "3(c)"),
             ("large-w", "W/H = {:g}", "large-W model, L/H = 1", "2(c)", "3(d)"))
    for col, (model, fmt, title, fig_mu, fig_area) in enumerate(specs):
        mod = models.model(model)
        alpha = alpha_a if model == "large-l" else alpha_b
        ax = axes[0, col]
        _lines(ax, mod, "mu_m", sizes, alpha, params, p, "-", fmt)
        _friction_guides(ax, params)
        ax.set_ylabel(r"$\mu_M$")
        ax.set_title(f"Fig. {fig_mu}: {title}", fontsize=9)
        ax = axes[1, col]
        _lines(ax, mod, "area", sizes, alpha, params, p, "-", fmt)
        ax.set_ylabel(r"$A_c/A_0$")
        ax.set_ylim(0, 1.05)
        ax.set_title(f"Fig. {fig_area}: {title}", fontsize=9)
        for ax in axes[:, col]:
            ax.set_xlabel(r"$P_\mathrm{ext}/E$")
        axes[0, col].legend(fontsize=7, ncol=2)
        if sim_points:
            for (m, size), pts in sim_points.items():
                if m != model or not pts:
                    continue
                k = list(sizes).index(size) if size in sizes else 0
                pts = np.asarray(pts, dtype=float)
                axes[0, col].plot(pts[:, 0], pts[:, 1], "o", color=f"C{k}", ms=4, mfc="none")
                axes[1, col].plot(pts[:, 0], pts[:, 2], "o", color=f"C{k}", ms=4, mfc="none")
    fig.suptitle(rf"Simplified-model theory, $\alpha_A = {alpha_a:g}$, $\alpha_B = {alpha_b:g}$"
                 " (eqs. 4, 6, 11)"
                 + (" -- circles: 1D simulations" if sim_points else ""), fontsize=10)
    return _save(fig, path)


def otsuki_figure(path=None, *, alpha: float = otsuki2013.ALPHA,
                  alpha_a: float = large_l.ALPHA_A, sizes=SIZES, p_range=P_RANGE,
                  params: ModelParams = PAPER) -> Figure:
    """Supplementary Fig. S3 lines: ``mu_M`` of the 2013 model (thin solid, eq. 6 with
    S-eq. Ac_equal_2013), of its derived force balance (dotted), and of the present
    large-L model (dash-dotted, S-eq. lc_p_1dl_ver2 + eq. 6)."""
    p = np.linspace(*p_range, 120)
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    for i, size in enumerate(sizes):
        c = f"C{i}"
        ax.plot(p, otsuki2013.mu_m(p, size, alpha, params), "-", color=c, lw=0.9,
                label=f"L/H = {size / params.H:g}")
        ax.plot(p, otsuki2013.mu_m_force_balance(p, size, alpha, params), ":", color=c,
                lw=0.9)
        ax.plot(p, large_l.mu_m(p, size, alpha_a, params), "-.", color=c, lw=0.9)
    _friction_guides(ax, params)
    ax.set_xlabel(r"$P_\mathrm{ext}/E$")
    ax.set_ylabel(r"$\mu_M$")
    ax.set_title(rf"2013 model $\alpha={alpha:g}$ (solid: eq. 6 as printed, dotted: force "
                 rf"balance); large-L $\alpha_A={alpha_a:g}$ (dash-dot)", fontsize=8)
    ax.legend(fontsize=7)
    return _save(fig, path)


def model_figure(model: str, path=None, *, alpha: float | None = None, sizes=SIZES,
                 p_range=P_RANGE, params: ModelParams = PAPER, marks=()) -> Figure:
    """``mu_M`` (exact and asymptotic) and ``A_c/A_0`` of one model against ``P_ext``.

    ``marks``: ``(p_ext, size, mu_m, area_c)`` tuples drawn as circles (e.g. 1D runs).
    """
    mod = models.model(model)
    if alpha is None:
        alpha = models.default_alpha(model)
    p = np.linspace(*p_range, 200)
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    ax_mu, ax_a = fig.subplots(1, 2)
    for i, size in enumerate(sizes):
        c = f"C{i}"
        lab = f"{models.SIZE_NAME[model]}/H = {size / params.H:g}"
        ax_mu.plot(p, mod.mu_m(p, size, alpha, params), "-", color=c, lw=0.9, label=lab)
        ax_mu.plot(p, np.minimum(mod.mu_m_asymptotic(p, size, alpha, params), params.mu_s),
                   "--", color=c, lw=0.6)
        ax_a.plot(p, mod.critical_area(p, size, alpha, params), "-", color=c, lw=0.9,
                  label=lab)
        ax_a.plot(p, np.minimum(mod.critical_area_asymptotic(p, size, alpha, params), 1.0),
                  "--", color=c, lw=0.6)
    for (pm, size, mu, area) in marks:
        k = list(sizes).index(size) if size in sizes else 0
        ax_mu.plot(pm, mu, "o", color=f"C{k}", mfc="none", ms=5)
        ax_a.plot(pm, area, "o", color=f"C{k}", mfc="none", ms=5)
    _friction_guides(ax_mu, params)
    ax_mu.set_ylabel(r"$\mu_M$")
    ax_a.set_ylabel(r"$A_c/A_0$")
    ax_a.set_ylim(0, 1.05)
    for ax in (ax_mu, ax_a):
        ax.set_xlabel(r"$P_\mathrm{ext}/E$")
    ax_mu.legend(fontsize=7)
    fig.suptitle(f"{model}, alpha = {alpha:g}: exact (solid), printed asymptotic (dashed)"
                 + (", 1D runs (circles)" if len(marks) else ""), fontsize=9)
    return _save(fig, path)


def run_figure(run, path=None, *, title: str | None = None) -> Figure:
    """A 1D run against ``U``: ``F_T/F_N`` with the quasi-static theory branch and ``mu_M``
    of eq. (6), ``A/A_0`` with ``A_c/A_0``, and the largest slip speed with ``v_c``."""
    chain, params = run.chain, run.params
    mod = models.model(chain.model)
    size = 2 * chain.length if chain.model == "large-w" else chain.length
    U = run.column("U")
    fig = Figure(figsize=(7, 8), layout="constrained")
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].plot(U, run.column("ratio"), lw=0.8, label="1D run")
    first_end = run.events[0].end_t * params.v_rod if run.events else U[-1]
    uq = U[U <= first_end]
    ax[0].plot(uq, mod.friction_ratio(uq, chain.p_ext, size, chain.alpha, params), "--",
               lw=0.8, label="quasi-static theory (first cycle)")
    ax[0].axhline(mod.mu_m(chain.p_ext, size, chain.alpha, params), color="k", ls=":",
                  lw=0.8, label=r"$\mu_M$ theory")
    ax[0].set_ylabel(r"$F_T/F_N$")
    ax[0].legend(fontsize=7)
    ax[1].plot(U, run.column("area"), lw=0.8)
    ax[1].plot(uq, mod.area_ratio(uq, chain.p_ext, size, chain.alpha, params), "--", lw=0.8)
    ax[1].axhline(mod.critical_area(chain.p_ext, size, chain.alpha, params), color="k",
                  ls=":", lw=0.8)
    ax[1].set_ylabel(r"$A/A_0$")
    ax[2].semilogy(U, run.column("vmax_max"), lw=0.8)
    ax[2].axhline(params.v_c, color="k", ls=":", lw=0.8)
    ax[2].set_ylabel("largest slip speed")
    ax[2].set_xlabel("U")
    for e in run.events:
        for a in ax:
            a.axvline(e.onset_u, color="r", lw=0.4)
    fig.suptitle(title or f"{chain.model}: P_ext = {chain.p_ext:g}, size = {size:g}, "
                 f"alpha = {chain.alpha:g}, dx = {chain.ds:g}", fontsize=9)
    return _save(fig, path)

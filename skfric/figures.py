"""Figures made from stored results (matplotlib, Agg backend; PNG and PDF)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .results import Result  # noqa: E402


def plot_ratio(result: Result, path, title: str | None = None) -> Path:
    """F_T/F_N against U, the paper's Fig. 2(a) style; mu_M of each cycle as dots.

    Parameters
    ----------
    result : Result
    path : path
        Output file; its suffix picks the format (``.png``, ``.pdf``).
    """
    s = result.series
    law = result.summary["params"]["law"]
    fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
    ax.plot(s["U"], s["ratio"], lw=1.0, color="k", label=r"$F_\mathrm{T}/F_\mathrm{N}$")
    if result.mu_m:
        ax.plot(result.summary["U_at_mu_m"], result.mu_m, "o", ms=4, color="tab:red",
                label=r"$\mu_\mathrm{M}$ (peak before each drop)")
    for key, style, label in (("mu_s", ":", r"$\mu_\mathrm{S}$"), ("mu_k", "--", r"$\mu_\mathrm{K}$")):
        if key in law:
            ax.axhline(law[key], ls=style, lw=0.8, color="gray", label=label)
    ax.set_xlabel(r"$U/H$")
    ax.set_ylabel(r"$F_\mathrm{T}/F_\mathrm{N}$")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    path = Path(path)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path

"""A friction law written outside the package, run in skfric's core contact loop.

The law is exponential velocity weakening with exact static friction,

    mu(v) = mu_k + (mu_s - mu_k) exp(-v / v_c)   for v > 0,   |mu| <= mu_s at v = 0,

defined below in a few dozen lines: a frozen dataclass deriving from ``laws.FrictionLaw`` and
a slip kernel compiled with ``laws.slip_kernel``. Nothing in ``skfric`` or ``laws`` changes;
the run takes the law like any built-in one. (To name it in a spec, on the command line or in a
sweep, register it: ``laws.register(ExponentialWeakening)``, or an entry point of the group
``skfric.laws``; see docs/laws.md, "Using your law by name".)

Run ``python examples/custom_law.py`` (about 10 s) to write ``custom_law.png``: F_T/F_N
against the rod displacement U, beside the law's mu(v).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

import laws
import skfric
from skfric import Geometry, Loading, Material, Numerics, SimulationParams


@laws.slip_kernel
def exponential_weakening_kernel(w, a, dt, params, i, state):
    """Solve ``s + a mu(s) = w`` (slip) or return ``s = 0`` (stick); see :mod:`laws.base`."""
    mu_s, mu_k, v_c = params[0, i], params[1, i], params[2, i]
    if w <= a * mu_s:  # the force that stops the node is within static strength
        return 0.0, (w / a if a > 0.0 else 0.0)
    # g(s) = s + a mu(s) - w is negative at s = 0+ and positive at s = w - a mu_k
    # (mu > mu_k there): keep that bracket and take Newton steps inside it, bisecting when
    # a step leaves it (g need not be monotone when a (mu_s - mu_k) / v_c > 1).
    lo, hi = 0.0, w - a * mu_k
    s = hi
    for _ in range(200):
        e = math.exp(-s / v_c)
        g = s + a * (mu_k + (mu_s - mu_k) * e) - w
        if g == 0.0:
            break
        if g > 0.0:
            hi = s
        else:
            lo = s
        if hi - lo <= 1e-15 * hi:
            break
        dg = 1.0 - a * (mu_s - mu_k) * e / v_c
        trial = s - g / dg if dg > 0.0 else -1.0
        s = trial if lo < trial < hi else 0.5 * (lo + hi)
    return s, mu_k + (mu_s - mu_k) * math.exp(-s / v_c)


@dataclasses.dataclass(frozen=True, eq=False)
class ExponentialWeakening(laws.FrictionLaw):
    """``mu_k + (mu_s - mu_k) exp(-v / v_c)``, exact static friction up to ``mu_s``.

    Parameters
    ----------
    mu_s, mu_k : float
        Static and kinetic coefficients, ``0 <= mu_k <= mu_s``.
    v_c : float
        Weakening speed, ``> 0`` (speed units).
    """

    mu_s: float = 0.38
    mu_k: float = 0.1
    v_c: float = 3.4e-4

    name = "exponential-weakening"
    param_names = ("mu_s", "mu_k", "v_c")
    kernel = exponential_weakening_kernel

    def validate(self):
        mu_s = laws.check_array("mu_s", self.mu_s, low=0.0)
        mu_k = laws.check_array("mu_k", self.mu_k, low=0.0)
        if np.any(mu_k > mu_s):
            raise ValueError(f"mu_k = {np.max(mu_k):g} must not exceed mu_s = {np.min(mu_s):g}")
        laws.check_array("v_c", self.v_c, low=0.0, low_open=True)

    def mu(self, v, state=None):
        v = np.abs(np.asarray(v, dtype=float))
        return self.mu_k + (self.mu_s - self.mu_k) * np.exp(-v / self.v_c)

    @property
    def mu_static(self):
        return self.mu_s


def block_params(law: laws.FrictionLaw, u_end: float) -> SimulationParams:
    """The coarse test block: 1 x 1 x 1 (H = rho = E = 1), cubes of H/4, P_ext/E = 0.006."""
    dx = 0.25
    return SimulationParams(
        geometry=Geometry(L=1.0, W=1.0, H=1.0, dx=dx),
        material=Material(),
        loading=Loading(p_ext=0.006, v_rod=2e-5, rod_side=dx),
        law=law,
        numerics=Numerics(),
        u_end=u_end,
    )


def main(out_dir: str | Path = ".", quick: bool = False) -> dict:
    """Run the block with :class:`ExponentialWeakening` and plot F_T/F_N against U.

    Parameters
    ----------
    out_dir : path
        Folder for ``custom_law.png`` (created if missing).
    quick : bool
        Stop at U = 0.01 H (the first slip event) instead of 0.02 H.

    Returns
    -------
    dict
        ``png`` (the figure's path), ``law``, ``result`` (the :class:`skfric.Result`).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    law = ExponentialWeakening()
    result = skfric.run(block_params(law, u_end=0.01 if quick else 0.02))
    s = result.series

    fig, (ax_law, ax_run) = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    v = np.linspace(0.0, 5 * law.v_c, 400)
    ax_law.plot(v / law.v_c, law.mu(v), color="C3")
    ax_law.set(xlabel="$v / v_c$", ylabel=r"$\mu(v)$", title="exponential weakening")
    ax_run.plot(1e3 * s["U"], s["ratio"], color="C3")
    for level, label in ((law.mu_s, r"$\mu_S$"), (law.mu_k, r"$\mu_K$")):
        ax_run.axhline(level, color="0.6", lw=0.8, ls="--")
        ax_run.annotate(label, (0.0, level), ha="left", va="bottom", color="0.4")
    ax_run.set(xlabel="$10^3\\, U / H$", ylabel="$F_T / F_N$", title="block, $dx = H/4$",
               ylim=(0, 1.1 * law.mu_s))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = out / "custom_law.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return {"png": png, "law": law, "result": result}


if __name__ == "__main__":
    info = main()
    print(f"wrote {info['png']}; mu_M = {np.round(info['result'].mu_m, 4).tolist()}")

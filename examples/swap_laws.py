"""The same block under different friction laws: only the law argument of the run changes.

Each law comes from a command-line style spec (``laws.from_spec``), the block, the mesh,
the loading and the contact loop stay the same, and the loop is compiled once for all of
them. The figure puts F_T/F_N against the rod displacement U side by side, one panel per law:

* ``velocity-weakening`` -- the paper's law (``v_e = 0.025 V_rod``): stick-slip, with the
  first peak mu_M between mu_K and mu_S (precursor slip before bulk sliding);
* ``coulomb`` -- the ``v_c -> 0`` limit of the same law;
* ``rate-state`` -- Dieterich-Ruina friction with ageing, beyond the paper;
* ``constant:coefficient=0.3`` -- velocity-independent friction, where Amontons' law holds
  for the block as a whole and F_T/F_N saturates at mu.

Run ``python examples/swap_laws.py [out_dir]`` (about 25 s on one core at ``dx = H/4``) to
write ``swap_laws.png``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import laws
import skfric
from skfric import Geometry, Loading, Material, Numerics, SimulationParams

#: The laws compared, as command-line specs.
SPECS = ("velocity-weakening", "coulomb", "rate-state", "constant:coefficient=0.3")

V_ROD = 2e-5  # rod speed, units of sqrt(E / rho): the paper's


def block_params(law: laws.FrictionLaw, u_end: float) -> SimulationParams:
    """The coarse test block: 1 x 1 x 1 (H = rho = E = 1), cubes of H/4, P_ext/E = 0.006."""
    dx = 0.25
    return SimulationParams(
        geometry=Geometry(L=1.0, W=1.0, H=1.0, dx=dx),
        material=Material(),
        loading=Loading(p_ext=0.006, v_rod=V_ROD, rod_side=dx),
        law=law,
        numerics=Numerics(),
        u_end=u_end,
    )


def main(out_dir: str | Path = ".", quick: bool = False, specs=SPECS) -> dict:
    """Run the block once per law and plot F_T/F_N against U side by side.

    Parameters
    ----------
    out_dir : path
        Folder for ``swap_laws.png`` (created if missing).
    quick : bool
        Stop at U = 0.01 H (past the first slip event of each law) instead of 0.02 H.
    specs : sequence of str
        Law specs (see :func:`laws.from_spec`).

    Returns
    -------
    dict
        ``png`` (the figure's path) and ``runs``: spec -> ``(law, result, wall seconds)``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u_end = 0.01 if quick else 0.02
    runs = {}
    for spec in specs:
        law = laws.from_spec(spec, v_rod=V_ROD)
        t0 = time.perf_counter()
        result = skfric.run(block_params(law, u_end))
        runs[spec] = (law, result, time.perf_counter() - t0)

    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.4), sharey=True,
                             constrained_layout=True, squeeze=False)
    for ax, (spec, (law, result, _)) in zip(axes[0], runs.items()):
        s = result.series
        ax.plot(1e3 * s["U"], s["ratio"], lw=1.2)
        # The law's static and kinetic levels, where it has them.
        for attr, label in (("mu_s", r"$\mu_S$"), ("mu_k", r"$\mu_K$"), ("coefficient", r"$\mu$"),
                            ("mu0", r"$\mu_0$")):
            if hasattr(law, attr):
                level = float(np.max(getattr(law, attr)))
                ax.axhline(level, color="0.6", lw=0.8, ls="--")
                ax.annotate(label, (0.0, level), ha="left", va="bottom", color="0.4")
        if result.mu_m:
            ax.plot(1e3 * np.asarray(result.summary["U_at_mu_m"]), result.mu_m, "v", ms=4,
                    color="C3", label=rf"$\mu_M$ = {result.mu_m[0]:.3f}")
            ax.legend(loc="lower right", fontsize=8, frameon=False)
        ax.set(title=law.name, xlabel=r"$10^3\, U / H$")
    axes[0, 0].set(ylabel="$F_T / F_N$", ylim=(0.0, 0.42))
    fig.suptitle(f"same block (dx = H/4, $P_{{ext}}/E$ = 0.006), same loop, {len(runs)} laws",
                 fontsize=10)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = out / "swap_laws.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return {"png": png, "runs": runs}


if __name__ == "__main__":
    info = main(sys.argv[1] if len(sys.argv) > 1 else ".")
    for spec, (law, result, wall) in info["runs"].items():
        print(f"{spec:28s} mu_M = {np.round(result.mu_m[:3], 4).tolist()}  ({wall:.1f} s)")
    print(f"wrote {info['png']}")

"""The default case on the mirror-symmetric whole mesh, or on the half block it stands for.

Usage (dimensionless units H = rho = E = 1)::

    python benchmarks/mirrored_mesh.py --integrator explicit --mesh mirrored --out FILE.json
    python benchmarks/mirrored_mesh.py --integrator adaptive --mesh half --out FILE.json

The whole mesh of :func:`skfric.mesh.build_mesh` is not mirror-symmetric about ``x = W/2``
(the six tetrahedra of its cubes share one diagonal), so a half block (``--half``) stands
for :func:`skfric.symmetry.mirrored_mesh`, not for it: this runs that whole mesh
(``--mesh mirrored``, assembled directly; the explicit loop there with its CSR operator), the
half block (``--mesh half``, adaptive only) or the usual mesh (``--mesh usual``), from the
static start to ``--u-end``, and writes mu_M, the U of the peaks, A_c/A_0, the steps and
the wall time as JSON.
"""

from __future__ import annotations

import argparse
import json
import time

from skfric import Simulation
from skfric.presets import preset
from skfric.symmetry import mirrored_mesh


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--integrator", choices=("explicit", "adaptive"), default="adaptive")
    ap.add_argument("--mesh", choices=("mirrored", "half", "usual"), default="mirrored")
    ap.add_argument("--u-end", type=float, default=0.07)
    ap.add_argument("--out", help="JSON file for the figures")
    a = ap.parse_args(argv)
    numerics = dict(numerics__integrator=a.integrator, numerics__relax="static",
                    numerics__half=a.mesh == "half")
    block = None
    # the 2023 text's values, as every record of docs/performance.md
    params = preset("iwashita2023", u_end=a.u_end).replace(**numerics)
    if a.mesh == "mirrored":
        if a.integrator == "explicit":  # the stencil assumes the usual cubes
            params = params.replace(numerics__operator="csr")
        block = mirrored_mesh(params.geometry, params.loading)
    wall = time.perf_counter()
    summary = Simulation(params, block=block).run(threads=1).summary
    figures = {k: summary[k] for k in ("mu_m", "U_at_mu_m", "A_c_over_A0", "steps",
                                       "n_dofs", "integrator_stats")}
    figures.update(mesh=a.mesh, integrator=a.integrator, u_end=a.u_end,
                   wall_s=time.perf_counter() - wall)
    text = json.dumps(figures, indent=1)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()

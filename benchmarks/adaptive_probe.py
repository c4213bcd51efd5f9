"""Cost of the adaptive integrator's pieces at one resolution, without a whole run.

Usage (dimensionless units H = rho = E = 1)::

    nice -n 5 python benchmarks/adaptive_probe.py --dx 0.05

Sets up the default case (``relax="static"``) at ``--dx``, solves its static state, then
for two rungs of the step ladder (the top one and ``--down`` rungs below it) builds the
step system (banded factor with the bottom last and the bottom's Schur complement) and
times three trial steps from the static state. Prints one JSON object: set-up and static
solve times, and per rung the step, the set-up time, the bandwidth, the memory and the
median trial step; and the peak resident memory.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

from skfric import presets
from skfric.simulation import Simulation
from skfric.stepping.static import static_equilibrium


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dx", type=float, default=0.05)
    ap.add_argument("--down", type=int, default=5, help="rungs below the top for the second")
    a = ap.parse_args(argv)
    # the 2023 text's values, as every record of docs/performance.md
    params = presets.preset("iwashita2023", dx=a.dx).replace(numerics__integrator="adaptive",
                                             numerics__relax="static")
    t0 = time.perf_counter()
    sim = Simulation(params)
    t1 = time.perf_counter()
    state = static_equilibrium(sim.matrices, sim.f_ext, sim.block)
    t2 = time.perf_counter()
    loop = sim.loop
    loop.start_from(state.u, state.normal)
    out = {"dx": a.dx, "n_dofs": int(loop.u.size), "setup_s": t1 - t0, "static_s": t2 - t1,
           "rungs": loop.n_rungs}
    for rung in (loop.n_rungs - 1, loop.n_rungs - 1 - a.down):
        t3 = time.perf_counter()
        system = loop.system(rung, True)
        t4 = time.perf_counter()
        tries = []
        for _ in range(3):
            t5 = time.perf_counter()
            loop._try(system, loop.t, True)
            tries.append(time.perf_counter() - t5)
        out[f"rung {rung}"] = {"h": system.h, "system_s": t4 - t3,
                               "bandwidth": system.solver.bandwidth, "MB": system.nbytes / 1e6,
                               "try_s_median": float(np.median(tries)),
                               "sweeps": loop.sweeps_last}
    out["peak_rss_GB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

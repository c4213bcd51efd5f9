"""Measure the implicit-viscosity loop (skfric.stepping.implicit) against the explicit loop.

Usage (dimensionless units H = rho = E = 1)::

    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py run  --scheme explicit --L 0.5 --W 0.5
    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py run  --scheme implicit --factor 96 --theta 1
    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py step --factor 96 --theta 1

``--theta`` other than 1 uses the Crank-Nicolson-weighted variant of
``benchmarks/implicit_variants.py``.

``run``: relaxation and loading until the first slip event (``stop_after_events=1``), prints
one JSON line (dt, steps, wall time, us/step, first mu_M and its U). ``step``: cost per step
of both schemes back to back in one process (median of interleaved repeats, as process CPU
time and as wall time; run single-threaded so that CPU time is the cost on a loaded machine).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import skfric
from skfric.presets import preset

from implicit_variants import variant_simulation


def _params(a):
    # the 2023 text's values, as every record of docs/performance.md
    return preset("iwashita2023", L=a.L, W=a.W, dx=a.dx, u_end=a.u_end, stop_after_events=1)


def run(a):
    p = _params(a)
    t0 = time.perf_counter()
    if a.scheme == "explicit":
        sim = skfric.Simulation(p)
    else:
        sim = variant_simulation(p, dt_factor=a.factor, theta=a.theta,
                                  max_sweeps=a.max_sweeps, tol=a.tol)
    setup = time.perf_counter() - t0
    res = sim.run(threads=1)
    s = res.summary
    out = dict(scheme=a.scheme, L=a.L, W=a.W, dx=a.dx, factor=a.factor, theta=a.theta,
               max_sweeps=a.max_sweeps, tol=a.tol,
               ndof=s["n_dofs"], dt=sim.dt, setup_s=setup, steps=s["steps"], wall_s=s["wall_s"],
               relax_wall_s=s["relax_wall_s"], step_us=s["step_us"], mu_m_first=s["mu_m_first"],
               U_at_mu_m=s["U_at_mu_m"][:1], status=s["status"])
    sw = getattr(sim.loop, "sweeps", None)
    if sw:
        out["pgs_sweeps_median"] = float(np.median(sw))
        out["pgs_sweeps_max"] = int(max(sw))
    print(json.dumps(out), flush=True)


def step(a):
    p = _params(a)
    ex = skfric.Simulation(p).loop
    im = variant_simulation(p, dt_factor=a.factor, theta=a.theta, max_sweeps=a.max_sweeps,
                             tol=a.tol).loop
    for lp in (ex, im):  # warm up (compilation) and leave the initial transient
        lp._advance(20, 0.0, False)
    n_ex, n_im = 400, 10
    wall = {"ex": [], "im": []}
    cpu = {"ex": [], "im": []}  # process CPU time: robust to a loaded machine (1 thread)
    for _ in range(a.repeats):
        for key, lp, n in (("ex", ex, n_ex), ("im", im, n_im)):
            c0, t0 = time.process_time(), time.perf_counter()
            lp._advance(n, 0.0, False)
            wall[key].append(1e6 * (time.perf_counter() - t0) / n)
            cpu[key].append(1e6 * (time.process_time() - c0) / n)
    w_ex, w_im = np.median(wall["ex"]), np.median(wall["im"])
    c_ex, c_im = np.median(cpu["ex"]), np.median(cpu["im"])
    ratio_dt = im.dt / ex.dt
    print(json.dumps(dict(L=a.L, W=a.W, dx=a.dx, ndof=ex.u.size, factor=a.factor,
                          theta=a.theta, dt_explicit=ex.dt, dt_implicit=im.dt,
                          dt_ratio=ratio_dt,
                          cpu_us_step_explicit=c_ex, cpu_us_step_implicit=c_im,
                          cpu_cost_ratio=c_im / c_ex, cpu_speedup_per_time=ratio_dt * c_ex / c_im,
                          wall_us_step_explicit=w_ex, wall_us_step_implicit=w_im,
                          wall_speedup_per_time=ratio_dt * w_ex / w_im,
                          pgs_sweeps_median=float(np.median(im.sweeps)))), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["run", "step"])
    ap.add_argument("--scheme", choices=["explicit", "implicit"], default="implicit")
    ap.add_argument("--factor", type=float, default=96.0, help="dt / explicit stable dt")
    ap.add_argument("--theta", type=float, default=1.0)
    ap.add_argument("--L", type=float, default=1.0)
    ap.add_argument("--W", type=float, default=2.0)
    ap.add_argument("--dx", type=float, default=0.1)
    ap.add_argument("--u_end", type=float, default=0.05)
    ap.add_argument("--max_sweeps", type=int, default=50, help="Gauss-Seidel sweep cap")
    ap.add_argument("--tol", type=float, default=1e-6, help="Gauss-Seidel relative tolerance")
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    run(a) if a.what == "run" else step(a)

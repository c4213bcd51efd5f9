"""Measure the implicit-viscosity prototype (skfric.implicit) against the explicit loop.

Usage (dimensionless units H = rho = E = 1)::

    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py run  --scheme explicit --L 0.5 --W 0.5
    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py run  --scheme implicit --factor 96 --theta 1
    NUMBA_NUM_THREADS=1 python benchmarks/implicit_viscosity.py step --factor 96 --theta 1

``run``: relaxation and loading until the first slip event (``stop_after_events=1``), prints
one JSON line (dt, steps, wall time, us/step, first mu_M and its U). ``step``: cost per step
of both schemes back to back in one process (median of repeats).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import skfric
from skfric.implicit import implicit_simulation
from skfric.presets import preset


def _params(a):
    return preset(L=a.L, W=a.W, dx=a.dx, u_end=a.u_end, stop_after_events=1)


def run(a):
    p = _params(a)
    t0 = time.perf_counter()
    if a.scheme == "explicit":
        sim = skfric.Simulation(p)
    else:
        sim = implicit_simulation(p, dt_factor=a.factor, theta=a.theta)
    setup = time.perf_counter() - t0
    res = sim.run(threads=1)
    s = res.summary
    out = dict(scheme=a.scheme, L=a.L, W=a.W, dx=a.dx, factor=a.factor, theta=a.theta,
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
    im = implicit_simulation(p, dt_factor=a.factor, theta=a.theta).loop
    for lp in (ex, im):  # warm up (compilation) and leave the initial transient
        lp._advance(20, 0.0, False)
    n_ex, n_im = 400, 10
    t_ex, t_im = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        ex._advance(n_ex, 0.0, False)
        t_ex.append((time.perf_counter() - t0) / n_ex)
        t0 = time.perf_counter()
        im._advance(n_im, 0.0, False)
        t_im.append((time.perf_counter() - t0) / n_im)
    us_ex, us_im = 1e6 * np.median(t_ex), 1e6 * np.median(t_im)
    ratio_dt = im.dt / ex.dt
    print(json.dumps(dict(L=a.L, W=a.W, dx=a.dx, ndof=ex.u.size, dt_explicit=ex.dt,
                          dt_implicit=im.dt, us_step_explicit=us_ex, us_step_implicit=us_im,
                          cost_ratio=us_im / us_ex, dt_ratio=ratio_dt,
                          speedup_per_time=ratio_dt * us_ex / us_im,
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
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    run(a) if a.what == "run" else step(a)

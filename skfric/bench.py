"""``skfric bench``: time the explicit step against a scipy baseline (prints, never asserts).

For the reference block (a cube, L = W = H = 1, the paper's material and law) at dx = H/10
and H/20 (and H/40 with ``large``), with 1 and 2 numba threads, it times

* ``scipy``: two CSR matvecs ``K u``, ``C v`` and the same vector updates in numpy;
* ``csr``: skfric's full step with the 3x3-block CSR operator;
* ``stencil``: skfric's full step with the structured-grid stencil;
* ``stencil forces``: the stencil's ``K u, C v`` alone, so that the share of the friction,
  rod and update work in a step can be read off;
* ``stencil, no contact``: the stencil step without the bottom nodes' contact and friction
  (the block floats), so that their share can be read off;

and reports medians over repeats: microseconds per step, nanoseconds per DOF-step, the
speed-up over the baseline, and the fraction of the memory-bandwidth bound (bytes a step
must move / bandwidth measured here by a large array copy).
"""

from __future__ import annotations

import time

import numba
import numpy as np

from .assembly import assemble
from .mesh import build_mesh, pressure_load
from .presets import preset
from .stepping import ContactLoop, CsrOperator, StencilOperator, build_stencil, stable_dt


def _median_time(fn, repeats: int, min_time: float = 0.2) -> float:
    """Median seconds per call over ``repeats`` batches of at least ``min_time`` each."""
    fn()
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        if time.perf_counter() - t0 >= min_time / 4 or n > 1 << 20:
            break
        n *= 2
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n)
    return float(np.median(times))


def memory_bandwidth(n_bytes: int = 1 << 28, repeats: int = 5) -> float:
    """Copy bandwidth in bytes/s (read + write), median over repeats."""
    src = np.ones(n_bytes // 8)
    dst = np.empty_like(src)
    t = _median_time(lambda: np.copyto(dst, src), repeats, min_time=0.0)
    return 2 * src.nbytes / t


def _loops(params, block, mats, f_ext, dt) -> dict:
    """The timed loops (CSR, stencil, stencil without contact) in a loaded state."""
    stencil = build_stencil(block, params.material)
    rod = block.dofs(block.rod_nodes, 1)
    loops = {name: ContactLoop(mats, f_ext, bottom, rod, params.law, dt,
                               params.loading.v_rod, operator=op)
             for name, op, bottom in (
                 ("csr", CsrOperator(mats), block.bottom_nodes),
                 ("stencil", StencilOperator(stencil), block.bottom_nodes),
                 ("stencil, no contact", StencilOperator(stencil), block.bottom_nodes[:0]))}
    for name in ("csr", "stencil"):  # a loaded, sticking interface, as in a run
        loops[name].relax(v_tol=1.0, t_max=1.0)
    floating = loops["stencil, no contact"]  # same state; it cannot relax without contact
    floating.u[:], floating.v[:] = loops["stencil"].u, loops["stencil"].v
    return loops


def _case(dx: float, threads: tuple[int, ...], repeats: int, bandwidth: float) -> dict:
    params = preset(L=1.0, W=1.0, H=1.0, dx=dx)
    block = build_mesh(params.geometry, params.loading)
    t0 = time.perf_counter()
    mats = assemble(block, params.material)
    assembly_s = time.perf_counter() - t0
    dt = 0.9 * stable_dt(mats)
    f_ext = pressure_load(block, params.loading.p_ext)
    ndof = block.n_dofs
    loops = _loops(params, block, mats, f_ext, dt)

    K, C, minv = mats.K, mats.C, 1.0 / mats.mass
    u = loops["csr"].u.copy()
    v = loops["csr"].v.copy()

    def scipy_step():
        f = f_ext - K @ u - C @ v
        v[:] += dt * minv * f
        u[:] += dt * v

    stepper = loops["stencil"]
    minv_c, f_ext_c = (a.reshape(3, -1) for a in stepper.kernel_arrays[:2])

    def forces_only():  # on the loop's component-major state, as its step computes them
        stepper.operator.step_forces(minv_c, f_ext_c, dt)

    steps_per_call = 10
    nnzb = K.nnz // 9
    vector_bytes = 8 * ndof * 10  # u, v read; ku, cv, v_new written; minv, f_ext; update
    bytes_per_step = {"scipy": 2 * K.nnz * 12 + 8 * ndof * 12,
                      "csr": 2 * nnzb * 9 * 8 + nnzb * 4 + vector_bytes,
                      "stencil": vector_bytes, "stencil forces": 8 * ndof * 7,
                      "stencil, no contact": vector_bytes}
    rows = []
    base = None
    for n_threads in threads:
        numba.set_num_threads(n_threads)
        timings = {
            "scipy": _median_time(scipy_step, repeats),
            "csr": _median_time(lambda: loops["csr"].advance(steps_per_call), repeats)
            / steps_per_call,
            "stencil": _median_time(lambda: loops["stencil"].advance(steps_per_call), repeats)
            / steps_per_call,
            "stencil forces": _median_time(forces_only, repeats),
            "stencil, no contact": _median_time(
                lambda: loops["stencil, no contact"].advance(steps_per_call), repeats)
            / steps_per_call,
        }
        if n_threads == 1:
            base = timings["scipy"]
        for kernel, sec in timings.items():
            rows.append({
                "dx": dx, "n_dofs": ndof, "threads": n_threads, "kernel": kernel,
                "us_per_step": 1e6 * sec, "ns_per_dof_step": 1e9 * sec / ndof,
                "speedup_vs_scipy_1thread": base / sec,
                "bandwidth_fraction": bytes_per_step[kernel] / bandwidth / sec,
            })
    return {"dx": dx, "n_dofs": ndof, "assembly_s": assembly_s, "dt": dt, "rows": rows}


def run_bench(large: bool = False, threads=(1, 2), repeats: int = 5) -> dict:
    """Run the benchmark; return a JSON-ready dictionary (see the module docstring)."""
    threads = tuple(t for t in threads if t <= numba.config.NUMBA_NUM_THREADS)
    bandwidth = memory_bandwidth()
    cases = [_case(dx, threads, repeats, bandwidth)
             for dx in ((0.1, 0.05, 0.025) if large else (0.1, 0.05))]
    return {"bandwidth_GBps": bandwidth / 1e9, "cases": cases}


def format_table(report: dict) -> str:
    """The benchmark as a plain-text table."""
    lines = [f"memory bandwidth (copy): {report['bandwidth_GBps']:.1f} GB/s",
             f"{'dx':>6} {'DOFs':>7} {'thr':>3} {'kernel':>19} {'us/step':>9} {'ns/DOF':>7} "
             f"{'x scipy':>7} {'BW frac':>7}"]
    for case in report["cases"]:
        for r in case["rows"]:
            lines.append(f"{r['dx']:>6g} {r['n_dofs']:>7d} {r['threads']:>3d} {r['kernel']:>19} "
                         f"{r['us_per_step']:>9.1f} {r['ns_per_dof_step']:>7.2f} "
                         f"{r['speedup_vs_scipy_1thread']:>7.2f} {r['bandwidth_fraction']:>7.2f}")
        lines.append(f"{'':>6} assembly at dx = {case['dx']:g}: {case['assembly_s']:.2f} s")
    return "\n".join(lines)

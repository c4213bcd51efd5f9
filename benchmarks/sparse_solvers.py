"""Measure sparse linear solvers for a fully implicit step of the default block.

The system of a backward-Euler step of size ``h`` (time units) is

    A(h) = diag(mass) + h C + h^2 K            (symmetric positive definite)

for the default block (``skfric.presets.preset("iwashita2023")``: L = 1, W = 2, H = 1,
the paper's material as printed) at mesh spacing ``dx``. The interface ``B`` is the 3 DOFs
of every bottom node followed by the rod DOFs (the layout of
``skfric.stepping.implicit.interface_pgs``); the rest is the interior ``I``. For every
``dx`` and candidate it measures

* the factorisation of ``A(h)`` for each ``h``: wall and CPU time, the rise of the peak
  resident memory over the resident memory before it (``VmHWM - VmRSS`` from
  ``/proc/self/status``, the peak reset by ``/proc/self/clear_refs`` first), and the
  factor's own size where the library exposes it;
* one solve with one right-hand side (median of ``--repeats``) and one solve with 64
  right-hand sides at once (per column, median of 3) where the library takes blocks;
* the interface Schur complement ``S = A_BB - A_BI A_II^-1 A_IB`` (dense) at
  ``--schur-h``: (a) from blocked solves with ``A_II`` on the columns of ``A_IB``
  (every direct candidate); (b) ``schur-banded-z``: a banded Cholesky of ``A`` with the
  lattice ordered z slowest and the bottom layer ``z = 0`` last, so that the trailing block
  ``L_BB`` of the factor gives ``S_BB = L_BB L_BB^T`` (the few rod DOFs, which lie mid-height,
  are a border: ``S`` on their columns comes from solves with the leading block ``L_II``);
  (c) ``schur-pardiso``: MKL PARDISO's own Schur complement (``iparm[35] = 1``).
  When the solves of (a) would take longer than ``--schur-budget`` seconds the rest is
  extrapolated from the columns done (the record says how many);
* ``pyamg-sa`` / ``pyamg-rbm``: conjugate gradients preconditioned by smoothed aggregation
  (3 x 3 blocks; default near-nullspace / the six rigid-body modes) to a relative residual
  of ``--rtol``: set-up time, iterations and time per solve.

Every solution is checked twice: its own relative residual ``|A x - b| / |b|``, and its
relative difference from the reference candidate's solution of the same system (the first
of ``REFERENCE_ORDER`` that ran); the Schur complements are compared on a fixed set of
their columns in the same way.

Each measurement (dx, candidate, h, and which of the two tasks: factorise and solve, or the
Schur complement) runs in a child process of its own, so that its memory figures are its
own, with ``--threads`` BLAS / MKL / OpenMP threads. The parent stops a child whose resident
memory passes ``--mem-limit`` GB or that runs longer than ``--timeout`` seconds and records
that as its figure; what the child finished before is kept. Banded factors whose band
alone would pass the memory limit are not attempted (the record gives the band's size).

Needs ``pip install cholespy pypardiso pyamg`` beside skfric (a candidate whose package is
missing fails on its own and is listed as failed). Usage (dimensionless units
H = rho = E = 1; the figures in ``benchmarks/results/sparse_solvers.json`` came from)::

    OUT=benchmarks/results/sparse_solvers.json
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.1 --out $OUT
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.05 --tasks step --out $OUT \
        --solvers banded-lattice banded-rcm splu splu-mmd cholespy pardiso pardiso-spd \
                  pyamg-sa pyamg-rbm
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.05 --tasks schur --schur-budget 30 \
        --solvers banded-lattice splu cholespy pardiso-spd schur-banded-z schur-pardiso --out $OUT
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.025 --h 0.1 --repeats 5 --out $OUT \
        --solvers banded-lattice pardiso-spd pyamg-rbm schur-banded-z schur-pardiso
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.025 --tasks schur --schur-block 32 \
        --solvers pardiso-spd schur-pardiso --out $OUT
    nice -n 5 python benchmarks/sparse_solvers.py --dx 0.025 --h 0.001 10 --repeats 5 \
        --tasks step --solvers pyamg-rbm --out $OUT
    python benchmarks/sparse_solvers.py --show $OUT

``--out`` merges the new records into an existing file (a record of the same dx, candidate,
measurement and h is replaced), so that the cases can be measured in several runs; the
cross-checks compare only the candidates of one run.
``--show`` prints the tables of a file without measuring.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import gc
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

DIRECT = ("banded-lattice", "banded-rcm", "splu", "splu-mmd", "cholespy", "pardiso",
          "pardiso-spd")
AMG = ("pyamg-sa", "pyamg-rbm")
SCHUR_ONLY = ("schur-banded-z", "schur-pardiso")
CANDIDATES = DIRECT + AMG + SCHUR_ONLY
# whose solution the others are compared with, first present wins
REFERENCE_ORDER = ("pardiso-spd", "cholespy", "banded-lattice", "splu-mmd", "splu", "pardiso",
                   "banded-rcm", "schur-pardiso", "schur-banded-z")
N_BLOCK_RHS = 64
N_CHECK_COLUMNS = 16
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "NUMBA_NUM_THREADS")
VERSIONED = ("skfric", "numpy", "scipy", "scikit-fem", "numba", "cholespy", "pypardiso", "mkl",
             "pyamg")


# --------------------------------------------------------------------------- the system

@dataclasses.dataclass
class System:
    """The matrices of the default block at one ``dx`` and its interface split.

    Attributes
    ----------
    block : skfric.mesh.BlockMesh
    K, C : scipy.sparse.csr_matrix, shape (ndof, ndof)
    mass : ndarray, shape (ndof,)
    interface : ndarray, shape (n_B,)
        Interface DOFs: x, y, z of each bottom node (in ``block.bottom_nodes`` order), then
        the rod DOFs (y of the rod nodes).
    inner : ndarray, shape (n_I,)
        The other DOFs, ascending.
    """

    block: object
    K: sp.csr_matrix
    C: sp.csr_matrix
    mass: np.ndarray
    interface: np.ndarray
    inner: np.ndarray

    @property
    def ndof(self) -> int:
        return self.mass.size

    def matrix(self, h: float) -> sp.csr_matrix:
        """``A(h) = diag(mass) + h C + h^2 K`` (CSR, sorted indices)."""
        A = (sp.diags(self.mass) + h * self.C + h * h * self.K).tocsr()
        A.sort_indices()
        return A


def build_system(dx: float) -> System:
    """Mesh and assemble the default block as :class:`skfric.Simulation` does."""
    from skfric.assembly import assemble
    from skfric.mesh import build_mesh
    from skfric.presets import preset

    # the 2023 text's values, as every record of docs/performance.md
    params = preset("iwashita2023", dx=dx)
    block = build_mesh(params.geometry, params.loading)
    matrices = assemble(block, params.material)
    bottom = (3 * np.asarray(block.bottom_nodes)[:, None] + np.arange(3)).ravel()
    interface = np.concatenate([bottom, block.dofs(block.rod_nodes, 1)])
    is_interface = np.zeros(block.n_dofs, bool)
    is_interface[interface] = True
    return System(block=block, K=matrices.K, C=matrices.C, mass=matrices.mass,
                  interface=interface, inner=np.flatnonzero(~is_interface))


def rigid_body_modes(block) -> np.ndarray:
    """The six rigid-body displacement fields ``(ndof, 6)`` of the block (node-major)."""
    p = block.mesh.p - block.mesh.p.mean(axis=1, keepdims=True)
    x, y, z = p
    zero, one = np.zeros_like(x), np.ones_like(x)
    modes = [(one, zero, zero), (zero, one, zero), (zero, zero, one),
             (-y, x, zero), (zero, -z, y), (z, zero, -x)]
    return np.stack([np.stack(m, axis=1).ravel() for m in modes], axis=1)


def interface_last_order(block, dofs: np.ndarray) -> np.ndarray:
    """An order of ``dofs`` that is lexicographic on the lattice with z slowest and
    descending (the bottom layer ``z = 0`` last), the shorter in-plane side fastest and the
    DOF's component fastest of all.

    The band is then about one layer, ``3 (n_x + 1)(n_y + 1)``, and the bottom DOFs are the
    trailing rows of the factor.
    """
    dofs = np.asarray(dofs)
    grid = block.grid[dofs // 3]
    in_plane = sorted((0, 1), key=lambda a: grid[:, a].max())  # shorter side first
    return np.lexsort((dofs % 3, grid[:, in_plane[0]], grid[:, in_plane[1]], -grid[:, 2]))


def bandwidth(A: sp.spmatrix, perm: np.ndarray) -> int:
    """Half bandwidth of ``A[perm][:, perm]``."""
    position = np.empty_like(perm)
    position[perm] = np.arange(perm.size)
    coo = A.tocoo()
    return int(np.max(np.abs(position[coo.row] - position[coo.col])))


# --------------------------------------------------------------------------- candidates

@dataclasses.dataclass
class Factor:
    """A factorised system: ``solve(b)`` for ``b`` of shape ``(n,)`` or ``(n, k)``.

    ``factor_bytes`` and ``factor_nnz`` are the stored factor's size where the library
    tells it (None otherwise); ``info`` holds anything else worth recording.
    """

    solve: Callable[[np.ndarray], np.ndarray]
    factor_bytes: int | None = None
    factor_nnz: int | None = None
    info: dict = dataclasses.field(default_factory=dict)
    release: Callable[[], None] = lambda: None


class TooLarge(Exception):
    """A factorisation not attempted because its known size passes the memory limit."""


def _banded(A, dofs, system, mem_limit, order):
    from skfric.stepping.implicit import _BandedCholesky
    from skfric.stepping.static import lattice_order
    from scipy.sparse import csgraph

    perm = (lattice_order(system.block, dofs) if order == "lattice"
            else csgraph.reverse_cuthill_mckee(sp.csr_matrix(A), symmetric_mode=True))
    bw = bandwidth(A, perm)
    band_bytes = 8 * (bw + 1) * A.shape[0]
    if band_bytes > mem_limit:
        raise TooLarge(dict(bandwidth=bw, band_bytes=band_bytes))
    f = _BandedCholesky(A, perm=perm)
    return Factor(f.solve, f.factor.nbytes, f.factor.size, dict(bandwidth=f.bandwidth))


def _splu(A, dofs, system, mem_limit, symmetric):
    import scipy.sparse.linalg as spla

    options = (dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                    options=dict(SymmetricMode=True)) if symmetric else {})
    lu = spla.splu(sp.csc_matrix(A), **options)
    nnz = lu.L.nnz + lu.U.nnz
    return Factor(lu.solve, 8 * nnz, nnz)


def _cholespy(A, dofs, system, mem_limit):
    import cholespy

    lower = sp.tril(A).tocoo()  # CHOLMOD reads the lower triangle (checked: not the upper)
    solver = cholespy.CholeskySolverD(A.shape[0], lower.row.astype(np.int32),
                                      lower.col.astype(np.int32), lower.data,
                                      cholespy.MatrixType.COO)

    def solve(b):
        b = np.ascontiguousarray(b, dtype=float)
        x = np.empty_like(b)
        solver.solve(b, x)
        return x

    return Factor(solve)


def _pardiso_memory(solver) -> dict:
    """PARDISO's own report: factor nonzeros and memory (iparm(15)-(18), 1-based)."""
    iparm = solver.iparm
    return dict(pardiso_factor_nnz=int(iparm[17]),
                peak_symbolic_kb=int(iparm[14]), permanent_kb=int(iparm[15]),
                numeric_kb=int(iparm[16]))


def _pardiso(A, dofs, system, mem_limit, spd):
    from pypardiso import PyPardisoSolver

    # mtype 11 (real unsymmetric, LU of the full matrix) is what pypardiso.spsolve and
    # factorized use; mtype 2 (real SPD) reads the upper triangle only
    solver = PyPardisoSolver(mtype=2 if spd else 11)
    M = sp.triu(A).tocsr() if spd else sp.csr_matrix(A)
    solver.factorize(M)
    report = _pardiso_memory(solver)
    nnz = report["pardiso_factor_nnz"]
    return Factor(lambda b: solver.solve(M, b), 8 * nnz, nnz, report,
                  release=lambda: solver.free_memory(everything=True))


FACTORISE = {
    "banded-lattice": lambda *a: _banded(*a, order="lattice"),
    "banded-rcm": lambda *a: _banded(*a, order="rcm"),
    "splu": lambda *a: _splu(*a, symmetric=False),
    "splu-mmd": lambda *a: _splu(*a, symmetric=True),
    "cholespy": _cholespy,
    "pardiso": lambda *a: _pardiso(*a, spd=False),
    "pardiso-spd": lambda *a: _pardiso(*a, spd=True),
}


# --------------------------------------------------------------------------- measuring

def _status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


class Measured:
    """Times a block of code (wall and process CPU) and the rise of the peak resident
    memory during it above the resident memory before it.

    Memory freed before the block is handed back to the system first (``malloc_trim``),
    so that the block cannot reuse it unseen.
    """

    def __enter__(self):
        gc.collect()
        ctypes.CDLL("libc.so.6").malloc_trim(0)
        with open("/proc/self/clear_refs", "w") as f:  # resets VmHWM to the current RSS
            f.write("5")
        self.rss0 = _status_kb("VmRSS")
        self.cpu0, self.t0 = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        self.cpu = time.process_time() - self.cpu0
        self.peak_mb = (_status_kb("VmHWM") - self.rss0) / 1024
        return False

    def figures(self, prefix: str) -> dict:
        return {f"{prefix}_s": self.wall, f"{prefix}_cpu_s": self.cpu,
                f"{prefix}_peak_mb": self.peak_mb}


def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median wall and process-CPU seconds of ``repeats`` calls of ``fn``.

    Call ``fn`` once before: the first call may pay one-off costs.
    """
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def relative_residual(A, x, b) -> float:
    """Largest ``|A x - b| / |b|`` over the columns of ``b``."""
    r = A @ x - b
    return float(np.max(np.linalg.norm(r, axis=0) / np.linalg.norm(b, axis=0)))


def right_hand_sides(n: int, k: int | None = None) -> np.ndarray:
    """Fixed random right-hand sides (the same in every process)."""
    rng = np.random.default_rng(20240 + n)
    return rng.standard_normal(n if k is None else (n, k))


def check_columns(n_interface: int) -> np.ndarray:
    """The Schur complement's columns that are compared between methods."""
    return np.unique(np.linspace(0, n_interface - 1, N_CHECK_COLUMNS).astype(int))


class Worker:
    """Runs the measurements of one (dx, candidate) and prints one JSON record per line.

    Solutions and Schur-complement columns go to ``scratch`` as ``.npy`` files for the
    parent's cross-checks.
    """

    def __init__(self, args, system: System, name: str):
        self.args, self.system, self.name = args, system, name
        self.scratch = Path(args.scratch)
        self.mem_limit = int(args.mem_limit * 1e9)

    def emit(self, what: str, **record):
        record = dict(dx=self.args.worker_dx, solver=self.name, what=what, **record)
        print(json.dumps(record), flush=True)

    def save(self, kind: str, h: float, array: np.ndarray):
        np.save(self.scratch / f"{kind}_{self.args.worker_dx:g}_{h:g}_{self.name}.npy", array)

    def run(self, task: str, h: float):
        """Do ``task`` ("step": factorise and solve / AMG; "schur") at step size ``h``."""
        # nnz of A: K's stored pattern also holds the zeros between the nodes of a cube that
        # share no tetrahedron; the sum that forms A drops them
        self.emit("system", ndof=self.system.ndof, nnz=int(self.system.matrix(0.1).nnz),
                  n_interface=int(self.system.interface.size),
                  n_rod=int(self.system.block.rod_nodes.size))
        self.warm_up()
        if task == "step":
            self.amg(h) if self.name in AMG else self.direct(h)
        elif self.name == "schur-banded-z":
            self.schur_banded_z(h)
        elif self.name == "schur-pardiso":
            self.schur_pardiso(h)
        else:
            self.schur_by_solves(h)

    def warm_up(self):
        """Import and call the candidate once on a small block of the system, so that
        one-off costs (imports, numba's cache, library start-up) stay out of the timings."""
        import skfric.stepping.implicit  # noqa: F401  (numba functions: loaded from the cache)
        small = self.system.matrix(0.1)[:300, :300]
        if self.name in FACTORISE or self.name == "schur-banded-z":
            FACTORISE.get(self.name, FACTORISE["banded-lattice"])(
                small, np.arange(300), self.system, self.mem_limit).solve(np.ones(300))
        elif self.name in AMG:
            import pyamg
            pyamg.smoothed_aggregation_solver(small.tobsr(blocksize=(3, 3))).solve(np.ones(300))
        else:
            import pypardiso
            pypardiso.PyPardisoSolver(mtype=2).factorize(sp.triu(small).tocsr())

    def _factorise(self, A, dofs):
        return FACTORISE[self.name](A, dofs, self.system, self.mem_limit)

    def direct(self, h: float):
        """Factorise ``A(h)``, then time one solve and a 64-column block solve."""
        A = self.system.matrix(h)
        n = A.shape[0]
        try:
            with Measured() as m:
                factor = self._factorise(A, np.arange(n))
        except TooLarge as e:
            self.emit("factor", h=h, skipped=f"band over {self.args.mem_limit:g} GB",
                      **e.args[0])
            return
        self.emit("factor", h=h, **m.figures("factor"), factor_bytes=factor.factor_bytes,
                  factor_nnz=factor.factor_nnz, **factor.info)
        b = right_hand_sides(n)
        x = factor.solve(b)
        self.save("x", h, x)
        wall, cpu = median_time(lambda: factor.solve(b), self.args.repeats)
        record = dict(h=h, solve_s=wall, solve_cpu_s=cpu, residual=relative_residual(A, x, b))
        bb = right_hand_sides(n, N_BLOCK_RHS)
        X = factor.solve(bb)
        wall, cpu = median_time(lambda: factor.solve(bb), 3)
        record.update(block_solve_s_per_rhs=wall / N_BLOCK_RHS,
                      block_solve_cpu_s_per_rhs=cpu / N_BLOCK_RHS,
                      block_residual=relative_residual(A, X, bb))
        self.emit("solve", **record)
        factor.release()

    def schur_by_solves(self, h: float):
        """(a): factorise ``A_II``, solve it on blocks of columns of ``A_IB``."""
        s = self.system
        A = s.matrix(h)
        I, B = s.inner, s.interface
        A_II = A[I][:, I]
        A_IB = A[I][:, B].tocsc()
        A_BI = A[B][:, I].tocsr()
        A_BB = A[B][:, B].toarray()
        try:
            with Measured() as mf:
                factor = self._factorise(A_II, I)
        except TooLarge as e:
            self.emit("schur", h=h, method="a: solves", skipped="band over "
                      f"{self.args.mem_limit:g} GB", **e.args[0])
            return
        n_b = B.size
        check = check_columns(n_b)
        order = np.concatenate([check, np.setdiff1d(np.arange(n_b), check)])
        S = np.zeros((n_b, n_b))
        done = 0
        with Measured() as ms:
            while done < n_b:
                cols = order[done:done + self.args.schur_block]
                X = factor.solve(A_IB[:, cols].toarray())
                S[:, cols] = A_BB[:, cols] - A_BI @ X
                done += cols.size
                if time.perf_counter() - ms.t0 > self.args.schur_budget:
                    break
        self.save("schur", h, S[:, check])
        solves_s = ms.wall * n_b / done
        solves_cpu_s = ms.cpu * n_b / done
        self.emit("schur", h=h, method="a: solves", factor_s=mf.wall, factor_cpu_s=mf.cpu,
                  factor_peak_mb=mf.peak_mb, solves_s=solves_s, solves_cpu_s=solves_cpu_s,
                  solves_peak_mb=ms.peak_mb, total_s=mf.wall + solves_s,
                  total_cpu_s=mf.cpu + solves_cpu_s, columns_done=int(done), n_interface=int(n_b),
                  extrapolated=bool(done < n_b))
        factor.release()

    def schur_banded_z(self, h: float):
        """(b): banded Cholesky with the bottom layer last; the rod DOFs as a border."""
        from skfric.stepping.implicit import _BandedCholesky

        s = self.system
        A = s.matrix(h)
        n_bottom3 = 3 * s.block.bottom_nodes.size
        rod = s.interface[n_bottom3:]
        not_rod = np.setdiff1d(np.arange(s.ndof), rod)
        order = interface_last_order(s.block, not_rod)
        A_sub = A[not_rod][:, not_rod]
        bw = bandwidth(A_sub, order)
        band_bytes = 8 * (bw + 1) * not_rod.size
        if band_bytes > self.mem_limit:
            self.emit("schur", h=h, method="b: banded, interface last",
                      skipped=f"band over {self.args.mem_limit:g} GB", bandwidth=bw,
                      band_bytes=band_bytes)
            return
        with Measured() as m:
            factor = _BandedCholesky(A_sub, perm=order)
            band = factor.factor  # band[i - j, j] = L[i, j], rows and columns in `order`
            n_inner = not_rod.size - n_bottom3
            # trailing block L_BB of the factor: the bottom DOFs' Schur complement
            rows, cols = np.tril_indices(n_bottom3)
            inside = rows - cols <= factor.bandwidth  # the band holds all the rest
            rows, cols = rows[inside], cols[inside]
            L_bb = np.zeros((n_bottom3, n_bottom3))
            L_bb[rows, cols] = band[rows - cols, n_inner + cols]
            S_bottom = L_bb @ L_bb.T
            # the rod columns: S_:R = A_BR - A_BI A_II^-1 A_IR with L_II = the leading block
            inner = not_rod[order[:n_inner]]
            A_IR = A[inner][:, rod].toarray()
            X = sla.cho_solve_banded((band[:, :n_inner], True), A_IR, check_finite=False)
            S_rod = A[s.interface][:, rod].toarray() - A[s.interface][:, inner] @ X
            # back to the interface order: bottom DOFs as `s.interface[:n_bottom3]`, then rod
            trailing = not_rod[order[n_inner:]]
            position = np.empty(s.ndof, dtype=np.int64)
            position[trailing] = np.arange(n_bottom3)
            p = position[s.interface[:n_bottom3]]
            n_b = s.interface.size
            S = np.empty((n_b, n_b))
            S[:n_bottom3, :n_bottom3] = S_bottom[np.ix_(p, p)]
            S[:, n_bottom3:] = S_rod
            S[n_bottom3:, :n_bottom3] = S_rod[:n_bottom3].T
        self.save("schur", h, S[:, check_columns(n_b)])
        self.emit("schur", h=h, method="b: banded, interface last", total_s=m.wall,
                  total_cpu_s=m.cpu, total_peak_mb=m.peak_mb, bandwidth=factor.bandwidth,
                  factor_bytes=band.nbytes, n_interface=int(n_b),
                  symmetry=float(np.linalg.norm(S - S.T) / np.linalg.norm(S)))

    def schur_pardiso(self, h: float):
        """(c): MKL PARDISO's Schur complement (mtype 2, ``iparm[35] = 1``, phase 12)."""
        from pypardiso import PyPardisoSolver

        s = self.system
        A_upper = sp.triu(s.matrix(h)).tocsr()
        is_interface = np.zeros(s.ndof, np.int32)
        is_interface[s.interface] = 1
        n_b = s.interface.size
        solver = PyPardisoSolver(mtype=2)
        # our own iparm: 1-based iparm(1) = 1 (use these), (2) = 2 METIS ordering,
        # (10) = 8 pivot perturbation 1e-8, (18) = -1 report the factor's nonzeros,
        # (36) = 1 return the Schur complement of the `perm`-marked DOFs, dense, in x
        solver.iparm[[0, 1, 9, 17, 35]] = [1, 2, 8, -1, 1]
        solver.perm = is_interface
        solver.set_phase(12)
        with Measured() as m:
            # pypardiso's private call: the public ones size x as b, n, not n_B^2
            dense = solver._call_pardiso(A_upper, np.zeros(n_b * n_b))
        # PARDISO returns it on the marked DOFs in ascending DOF order
        ascending = np.sort(s.interface)
        p = np.searchsorted(ascending, s.interface)
        S = dense.reshape(n_b, n_b)[np.ix_(p, p)]
        self.save("schur", h, S[:, check_columns(n_b)])
        self.emit("schur", h=h, method="c: PARDISO Schur", total_s=m.wall, total_cpu_s=m.cpu,
                  total_peak_mb=m.peak_mb, n_interface=int(n_b), **_pardiso_memory(solver))
        solver.free_memory(everything=True)

    def amg(self, h: float):
        """Smoothed-aggregation set-up and preconditioned CG solves."""
        import pyamg

        near_null = rigid_body_modes(self.system.block) if self.name == "pyamg-rbm" else None
        A = self.system.matrix(h)
        with Measured() as m:
            ml = pyamg.smoothed_aggregation_solver(A.tobsr(blocksize=(3, 3)), B=near_null)
        b = right_hand_sides(A.shape[0])
        residuals: list[float] = []
        x = ml.solve(b, tol=self.args.rtol, accel="cg", maxiter=1000, residuals=residuals)
        self.save("x", h, x)
        wall, cpu = median_time(lambda: ml.solve(b, tol=self.args.rtol, accel="cg",
                                                 maxiter=1000), self.args.repeats)
        self.emit("amg", h=h, **m.figures("setup"), levels=len(ml.levels),
                  operator_complexity=float(ml.operator_complexity()),
                  iterations=len(residuals) - 1, solve_s=wall, solve_cpu_s=cpu,
                  residual=relative_residual(A, x, b))


# --------------------------------------------------------------------------- the parent

def _rss_gb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1e6 * 1.024
    except FileNotFoundError:
        pass
    return 0.0


def run_case(args, dx: float, name: str, task: str, h: float, scratch: str) -> list[dict]:
    """Run one (dx, candidate, task, h) in a child process, watched for memory and time."""
    env = dict(os.environ, **{v: str(args.threads) for v in THREAD_VARIABLES})
    command = [sys.executable, __file__, "--worker-dx", repr(dx), "--solvers", name,
               "--h", repr(h), "--worker-task", task, "--scratch", scratch,
               "--repeats", str(args.repeats), "--rtol", repr(args.rtol),
               "--schur-block", str(args.schur_block), "--schur-budget", repr(args.schur_budget),
               "--mem-limit", repr(args.mem_limit)]
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        child = subprocess.Popen(command, stdout=out, stderr=err, text=True, env=env)
        t0, peak_gb, stopped = time.perf_counter(), 0.0, None
        while child.poll() is None:
            peak_gb = max(peak_gb, _rss_gb(child.pid))
            if peak_gb > args.mem_limit:
                stopped = f"stopped: resident memory over {args.mem_limit:g} GB"
            elif time.perf_counter() - t0 > args.timeout:
                stopped = f"stopped: over {args.timeout:g} s"
            if stopped:
                child.kill()
                child.wait()
                break
            time.sleep(0.2)
        wall = time.perf_counter() - t0
        out.seek(0)
        records = [json.loads(line) for line in out if line.startswith("{")]
        err.seek(0)
        stderr = err.read().strip()
    note = ""
    if stopped or child.returncode:
        reason = stopped or f"failed (exit {child.returncode}): {stderr[-400:]}"
        records.append(dict(dx=dx, solver=name, what="stopped", task=task, h=h, reason=reason,
                            after_s=wall, peak_rss_gb=peak_gb,
                            last=records[-1]["what"] if records else None))
        note = f" ({reason})"
    print(f"  {name} {task} at dx = {dx:g}, h = {h:g}: {wall:.0f} s{note}", file=sys.stderr,
          flush=True)
    return records


def cross_check(records: list[dict], scratch: Path):
    """Add each solution's and Schur complement's relative difference from the reference."""
    for kind, whats in (("x", ("solve", "amg")), ("schur", ("schur",))):
        mine = [r for r in records if r["what"] in whats and "skipped" not in r]
        for r in mine:
            candidates = {o["solver"] for o in mine if o["dx"] == r["dx"] and o["h"] == r["h"]}
            reference = next((c for c in REFERENCE_ORDER if c in candidates and c != r["solver"]),
                             None)
            if reference is None:
                continue
            files = [scratch / f"{kind}_{r['dx']:g}_{r['h']:g}_{c}.npy"
                     for c in (r["solver"], reference)]
            if all(f.exists() for f in files):
                a, ref = (np.load(f) for f in files)
                r["reference"] = reference
                r["difference"] = float(np.linalg.norm(a - ref) / np.linalg.norm(ref))


def environment(args) -> dict:
    """Versions, threads and the machine's state (the load average says if it was shared)."""
    versions = {}
    for package in VERSIONED:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return dict(argv=sys.argv[1:], versions=versions, python=platform.python_version(),
                cpus=os.cpu_count(),
                threads=args.threads, load_average=os.getloadavg(),
                started=time.strftime("%Y-%m-%d %H:%M:%S"))


def merge(path: Path, records: list[dict], env: dict) -> dict:
    """The file at ``path`` (if any) with ``records`` replacing those of the same key."""
    def key(r):
        return (r["dx"], r["solver"], r["what"], r.get("h"), r.get("task"))

    data = json.loads(path.read_text()) if path.exists() else dict(runs=[], records=[])
    new_keys = {key(r) for r in records}
    # a re-run of a case also drops the old case's "stopped" record
    rerun = {(r["dx"], r["solver"], r.get("h")) for r in records}
    kept = [r for r in data["records"] if key(r) not in new_keys
            and not (r["what"] == "stopped" and (r["dx"], r["solver"], r.get("h")) in rerun)]
    data["records"] = kept + records
    data["runs"].append(env)
    return data


# --------------------------------------------------------------------------- tables

def _fmt(value, scale=1.0, digits=3) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return f"{value * scale:.{digits}g}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _wall_cpu(record: dict, key: str, scale: float = 1.0) -> str:
    """``wall (CPU)`` of ``record[key]`` and ``record[key_cpu]`` (``key`` ends in ``_s``)."""
    wall = record.get(key)
    cpu = record.get(key[:-2] + "_cpu_s" if key.endswith("_s") else key.replace("_s_", "_cpu_s_"))
    if wall is None:
        return ""
    return _fmt(wall, scale) + ("" if cpu is None else f" ({_fmt(cpu, scale)})")


def _not_tried(record: dict) -> str:
    return _fmt(record["band_bytes"], 1e-9) + " GB band: not tried"


def tables(records: list[dict]) -> str:
    """Markdown tables of the records: sizes, direct solvers, AMG, Schur complements, stops.

    Times are ``wall (process CPU)``; with one thread CPU time is the cost of the work
    itself, and wall time above it is time the machine gave to other processes.
    """
    by: dict[str, list[dict]] = {}
    for r in records:
        by.setdefault(r["what"], []).append(r)
    systems = {r["dx"]: r for r in by.get("system", [])}
    out = [_table(["dx", "DOFs", "nnz(A)", "n_B", "rod DOFs"],
                  [[_fmt(dx), str(r["ndof"]), str(r["nnz"]), str(r["n_interface"]),
                    str(r["n_rod"])] for dx, r in sorted(systems.items(), reverse=True)])]

    solves = {(r["dx"], r["solver"], r["h"]): r for r in by.get("solve", [])}
    rows = []
    for f in sorted(by.get("factor", []),
                    key=lambda r: (-r["dx"], CANDIDATES.index(r["solver"]), r["h"])):
        head = [_fmt(f["dx"]), f["solver"], _fmt(f["h"])]
        if "skipped" in f:
            rows.append(head + ["", "", _not_tried(f), "", "", "", ""])
            continue
        s = solves.get((f["dx"], f["solver"], f["h"]), {})
        rows.append(head + [_wall_cpu(f, "factor_s"), _fmt(f["factor_peak_mb"], digits=4),
                            _fmt(f["factor_bytes"], 1e-6, 4), _wall_cpu(s, "solve_s", 1e3),
                            _wall_cpu(s, "block_solve_s_per_rhs", 1e3),
                            _fmt(s.get("residual"), digits=2),
                            _fmt(s.get("difference"), digits=2)])
    if rows:
        out.append("\nDirect solvers: factorisation of A(h), solves with 1 and 64 right-hand "
                   "sides; times wall (CPU)\n")
        out.append(_table(["dx", "solver", "h", "factor [s]", "factor peak RSS rise [MB]",
                           "factor size [MB]", "1 rhs [ms]", "64 rhs [ms/rhs]", "residual",
                           "vs reference"], rows))

    rows = [[_fmt(r["dx"]), r["solver"], _fmt(r["h"]), _wall_cpu(r, "setup_s"),
             _fmt(r["setup_peak_mb"], digits=4), str(r["iterations"]),
             _wall_cpu(r, "solve_s", 1e3), _fmt(r["residual"], digits=2),
             _fmt(r.get("difference"), digits=2)]
            for r in sorted(by.get("amg", []), key=lambda r: (-r["dx"], r["solver"], r["h"]))]
    if rows:
        out.append("\nAMG-preconditioned CG; times wall (CPU)\n")
        out.append(_table(["dx", "solver", "h", "setup [s]", "setup peak RSS rise [MB]",
                           "iterations", "solve [ms]", "residual", "vs reference"], rows))

    rows = []
    for r in sorted(by.get("schur", []), key=lambda r: (-r["dx"], r["method"], r["solver"])):
        head = [_fmt(r["dx"]), str(systems.get(r["dx"], {}).get("n_interface", "")),
                r["method"], r["solver"], _fmt(r["h"])]
        if "skipped" in r:
            rows.append(head + ["", "", _not_tried(r), "", ""])
        elif r["method"].startswith("a"):
            solves = _wall_cpu(r, "solves_s") + (
                f", extrapolated from {r['columns_done']} columns" if r["extrapolated"] else "")
            rows.append(head + [_wall_cpu(r, "factor_s"), solves, _wall_cpu(r, "total_s"),
                                _fmt(max(r["factor_peak_mb"], r["solves_peak_mb"]), digits=4),
                                _fmt(r.get("difference"), digits=2)])
        else:
            rows.append(head + ["", "", _wall_cpu(r, "total_s"),
                                _fmt(r["total_peak_mb"], digits=4),
                                _fmt(r.get("difference"), digits=2)])
    if rows:
        out.append("\nInterface Schur complement S (dense n_B x n_B); times wall (CPU)\n")
        out.append(_table(["dx", "n_B", "method", "solver", "h", "factor A_II [s]",
                           "solves [s]", "total [s]", "peak RSS rise [MB]", "vs reference"],
                          rows))

    rows = [[_fmt(r["dx"]), r["solver"], r["task"], _fmt(r["h"]), r["reason"],
             _fmt(r["after_s"]), _fmt(r["peak_rss_gb"]), str(r["last"])]
            for r in by.get("stopped", [])]
    if rows:
        out.append("\nStopped or failed\n")
        out.append(_table(["dx", "solver", "task", "h", "why", "after [s]", "peak RSS [GB]",
                           "last record"], rows))
    return "\n".join(out)


# --------------------------------------------------------------------------- command line

def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, nargs="+", default=[0.1, 0.05], help="mesh spacings")
    ap.add_argument("--h", type=float, nargs="+", default=[1e-3, 1e-1, 10.0],
                    help="backward-Euler step sizes (time units)")
    ap.add_argument("--solvers", nargs="+", default=list(CANDIDATES), choices=CANDIDATES,
                    metavar="NAME", help=f"candidates, of: {', '.join(CANDIDATES)}")
    ap.add_argument("--out", type=Path, help="JSON file to write (merged into if it exists)")
    ap.add_argument("--show", type=Path, help="print the tables of this JSON file and stop")
    ap.add_argument("--schur-h", type=float, nargs="+", default=[0.1],
                    help="step sizes at which the Schur complement is formed")
    ap.add_argument("--tasks", nargs="+", choices=["step", "schur"], default=["step", "schur"],
                    help="step: factorise and solve (AMG: set up and solve) for each --h; "
                         "schur: form the Schur complement for each --schur-h")
    ap.add_argument("--schur-block", type=int, default=128,
                    help="columns of A_IB per blocked solve in (a)")
    ap.add_argument("--schur-budget", type=float, default=60.0,
                    help="seconds of (a)'s solves after which the rest is extrapolated")
    ap.add_argument("--repeats", type=int, default=7, help="repeats of the one-rhs solve")
    ap.add_argument("--rtol", type=float, default=1e-10, help="relative residual of AMG-CG")
    ap.add_argument("--threads", type=int, default=1, help="BLAS / MKL / OpenMP threads")
    ap.add_argument("--mem-limit", type=float, default=10.0, help="GB of resident memory")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per measurement")
    # internal: run one case in this process
    ap.add_argument("--worker-dx", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--worker-task", choices=["step", "schur"], help=argparse.SUPPRESS)
    ap.add_argument("--scratch", help=argparse.SUPPRESS)
    return ap.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    if args.show:
        print(tables(json.loads(args.show.read_text())["records"]))
        return
    if args.worker_dx is not None:
        (name,), (h,) = args.solvers, args.h
        Worker(args, build_system(args.worker_dx), name).run(args.worker_task, h)
        return
    env = environment(args)
    records = []
    with tempfile.TemporaryDirectory() as scratch:
        for dx in args.dx:
            for name in args.solvers:
                tasks = []
                if "step" in args.tasks and name in DIRECT + AMG:
                    tasks += [("step", h) for h in args.h]
                if "schur" in args.tasks and name in DIRECT + SCHUR_ONLY:
                    tasks += [("schur", h) for h in args.schur_h]
                for task, h in tasks:
                    records += run_case(args, dx, name, task, h, scratch)
        cross_check(records, Path(scratch))
    # one "system" record per dx is enough
    seen, unique = set(), []
    for r in records:
        if r["what"] == "system":
            if r["dx"] in seen:
                continue
            seen.add(r["dx"])
            r = {k: v for k, v in r.items() if k != "solver"} | dict(solver="")
        unique.append(r)
    env["finished_load_average"] = os.getloadavg()
    print(tables(unique))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        data = merge(args.out, unique, env)
        args.out.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()

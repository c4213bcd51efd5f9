"""Continue one state with several integrators: where do their trajectories part?

Usage (dimensionless units H = rho = E = 1)::

    python benchmarks/adaptive_continuation.py --u0 0.0255 --u1 0.0325 \\
        --runs adaptive tol5e-4 dtmax0.008 explicit --out OUT

Runs the default case (or ``--L``, ``--W``, ``--p-ext``; ``relax="static"``) with the
adaptive integrator at the default tolerance (``--source explicit``: the explicit loop) up
to ``U = --u0``, keeps that state (displacements, velocities, interface
forces, law state, time), and continues it to ``--u1`` with each of ``--runs``:
``adaptive`` (the same loop), ``tolX`` (a new adaptive loop at tolerance X), ``dtmaxX``
(at the default tolerance with the step capped at X) and ``explicit`` (the explicit loop;
its velocity is taken as the state's; ``explicitX``: at ``X`` times the stable step, the
default 0.9). Options follow a name after ``/``: ``floorF`` (adaptive runs) puts the
ladder's smallest step at ``F`` times the usual one (the explicit stable step), e.g.
``tol2.5e-4/floor0.25``; ``kickE[@S]`` adds normal random velocities of ``E v_rod``
(seed ``S``, default 0) to every DOF of the common state, e.g. ``explicit/kick1e-6@1``
(a perturbation of the interface solve's own size), and ``nudgeE[@S]`` normal random
displacements of ``E P_ext H / E_Young`` to every x and y DOF, e.g.
``explicit/nudge2.5e-4`` (of the size of the adaptive loop's tolerance per step).
``--mesh mirrored`` runs them all on the mirror-symmetric whole mesh
(:func:`skfric.symmetry.mirrored_mesh`, the explicit loop with its CSR operator).
``--state FILE.npz`` keeps the common state: made and written when the file does not
exist, read (and the source run skipped) when it does; ``--base-state FILE.npz`` (a
``--state`` file of an earlier U) starts the source run from that state instead of the
static equilibrium. Every ``--record-du`` of U (default ``2e-5``) each
continuation records U, the slip area (fraction of bottom nodes in contact and faster than
the recorder's slip threshold), the largest slip speed and F_T/F_N. Prints, per
continuation, its wall time, its steps (an adaptive one's: how many of them at the smallest
step, and of those how many over a tolerance; the nodes held at the law's jump) and the
peak of F_T/F_N after the first record with its U, and, every ``--every`` of U, one line
with the three recorded values of each; ``--out`` writes them to ``OUT/<name>.npy`` (a
``/`` of the name written ``_``; columns U, slip fraction, largest slip speed, F_T/F_N).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from skfric import presets
from skfric.simulation import Simulation, slip_threshold
from skfric.stepping.static import static_equilibrium
from skfric.symmetry import mirrored_mesh

STATE = ("u", "v", "rod_u0", "normal", "traction", "speed", "law_state")


def split_name(name: str) -> tuple[str, dict]:
    """A run's name, ``base/option/...``: its base and its options (``floor``: float,
    ``kick``, ``nudge``: (float, int) for ``kickE@S``, ``nudgeE@S``)."""
    base, *parts = name.split("/")
    options = {}
    for part in parts:
        if part.startswith("floor") and not base.startswith("explicit"):
            options["floor"] = float(part[5:])
        elif part.startswith(("kick", "nudge")):
            key = "kick" if part.startswith("kick") else "nudge"
            size, _, seed = part[len(key):].partition("@")
            options[key] = (float(size), int(seed or 0))
        else:
            raise SystemExit(f"--runs: {name!r}: {part!r} is not floorF (adaptive runs) or "
                             "kickE[@S] or nudgeE[@S]")
    return base, options


def continuation(params, name: str, mesh: str):
    """The simulation that continues the state as ``name`` says, on the ``mesh``."""
    name, options = split_name(name)
    block = None
    if mesh == "mirrored":
        block = mirrored_mesh(params.geometry, params.loading)
    if name.startswith("explicit"):
        numerics = {"numerics__safety": float(name[8:])} if name != "explicit" else {}
        if block is not None:  # the stencil operator assumes the usual cubes
            numerics["numerics__operator"] = "csr"
        return Simulation(params.replace(**numerics), block=block)
    numerics = {"numerics__integrator": "adaptive"}
    if "floor" in options:  # the ladder starts at the loop's step, safety x the stable one
        numerics["numerics__safety"] = 0.9 * options["floor"]
    if name.startswith("tol"):
        numerics["numerics__tol"] = float(name[3:])
    elif name.startswith("dtmax"):
        numerics["numerics__dt_max"] = float(name[5:])
    elif name != "adaptive":
        raise SystemExit(f"--runs: {name!r} is not adaptive, tolX, dtmaxX, explicit or "
                         "explicitX")
    return Simulation(params.replace(**numerics), block=block)


def read_state(path: Path) -> tuple[float, dict]:
    """The time and the arrays of a state file written by ``--state``."""
    with np.load(path) as data:
        return float(data["t"]), {k: data[k] for k in STATE}


def set_state(loop, name: str, t: float, saved: dict, length: float) -> None:
    """Put the state ``saved`` at time ``t`` into the loop of the run ``name`` (with its
    kick: normal random velocities of E v_rod, seeded by S, added to every DOF; its nudge:
    displacements of E ``length`` to every x and y DOF)."""
    for k, value in saved.items():
        getattr(loop, k)[...] = value
    loop.t = t
    options = split_name(name)[1]
    if "kick" in options:
        size, seed = options["kick"]
        loop.v += size * loop.v_rod * np.random.default_rng(seed).standard_normal(loop.v.size)
    if "nudge" in options:
        size, seed = options["nudge"]
        xy = np.arange(loop.u.size) % 3 != 2
        loop.u[xy] += size * length * np.random.default_rng(seed).standard_normal(xy.sum())
    if name.startswith("explicit"):  # its work arrays as a step would leave them
        loop.work[0][:] = loop.matrices.K @ loop.u
        loop.work[1][:] = loop.matrices.C @ loop.v


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--u0", type=float, default=0.0255, help="U of the common state")
    ap.add_argument("--u1", type=float, default=0.0325, help="U the continuations end at")
    ap.add_argument("--runs", nargs="+", default=["adaptive", "explicit"])
    ap.add_argument("--every", type=float, default=4e-4, help="U between printed lines")
    ap.add_argument("--progress", action="store_true",
                    help="while a run goes, print its U, steps and step every --every of U")
    ap.add_argument("--record-du", type=float, default=2e-5, help="U between records")
    ap.add_argument("--out", type=Path, help="folder for the recorded series")
    ap.add_argument("--source", choices=("adaptive", "explicit"), default="adaptive",
                    help="the integrator that makes the common state")
    ap.add_argument("--L", type=float, default=1.0)
    ap.add_argument("--W", type=float, default=2.0)
    ap.add_argument("--p-ext", type=float, default=0.006)
    ap.add_argument("--mesh", choices=("usual", "mirrored"), default="usual",
                    help="the whole mesh: the usual one or the mirror-symmetric one")
    ap.add_argument("--state", type=Path, help="npz file of the common state (read or made)")
    ap.add_argument("--base-state", type=Path,
                    help="npz file of an earlier state the source run starts from")
    a = ap.parse_args(argv)
    # the 2023 text's values, as every record of docs/performance.md
    params = presets.preset("iwashita2023", L=a.L, W=a.W, p_ext=a.p_ext).replace(
        numerics__relax="static")
    # the displacement scale P_ext H / E of the tolerances and of a nudge
    length = params.loading.p_ext * params.geometry.H / params.material.E
    first = None
    if a.state is not None and a.state.exists():
        t0, saved = read_state(a.state)
        print(f"state at U = {t0 * params.loading.v_rod:.6f} read from {a.state}")
    else:
        first = continuation(params, a.source, a.mesh)
        loop = first.loop
        if a.base_state is None:
            state = static_equilibrium(first.matrices, first.f_ext, first.block)
            loop.start_from(state.u, state.normal)
        else:
            t_base, base = read_state(a.base_state)
            set_state(loop, a.source, t_base, base, length)
        while loop.t * loop.v_rod < a.u0:
            loop.advance(200 if a.source.startswith("explicit") else 1)
        saved = {k: getattr(loop, k).copy() for k in STATE}
        t0 = loop.t
        print(f"state at U = {t0 * loop.v_rod:.6f} after {loop.steps} {a.source} steps",
              flush=True)
        if a.state is not None:
            np.savez(a.state, t=t0, **saved)
    f_n = params.loading.p_ext * params.geometry.L * params.geometry.W
    threshold = slip_threshold(params.law, params.loading.v_rod)
    series = {}
    for name in a.runs:
        fresh = first is None or name != a.source
        sim = continuation(params, name, a.mesh) if fresh else first
        lp = sim.loop
        if fresh:
            set_state(lp, name, t0, saved, length)
        rows, next_u, steps0, smallest = [], a.u0, lp.steps, 0
        next_progress = a.u0 + a.every
        adaptive = not name.startswith("explicit")
        # the explicit loop's steps between two looks at its U: at most half a record
        chunk = max(1, min(200, int(0.5 * a.record_du / (lp.v_rod * lp.dt))))
        wall = time.perf_counter()
        while lp.t * lp.v_rod < a.u1:
            lp.advance(1 if adaptive else chunk)
            smallest += adaptive and lp.step_size == lp.dt
            u = lp.t * lp.v_rod
            if u >= next_u:
                slipping = (lp.speed > threshold) & (lp.normal > 0)
                rows.append((u, slipping.mean(), lp.speed.max(), lp.rod_force.sum() / f_n))
                next_u += a.record_du
            if a.progress and u >= next_progress:
                print(f"{name:>12}  U {u:.5f}  {lp.steps - steps0} steps  step "
                      f"{getattr(lp, 'step_size', lp.dt):.3g}  F_T/F_N {rows[-1][3]:.4f}  "
                      f"{time.perf_counter() - wall:.0f} s", flush=True)
                next_progress += a.every
        rows = np.array(rows)
        series[name] = rows
        # the first record can hold a nudge's elastic transient at the rod (an adaptive
        # loop records after one step): the peak is that of the later records
        peak = 1 + int(np.argmax(rows[1:, 3])) if len(rows) > 1 else 0
        at_smallest = (f" ({smallest} at the smallest step, "
                       f"{lp.over_tolerance_at_smallest} of them over a tolerance; "
                       f"{lp.held_at_jumps} nodes held at the law's jump)"
                       if adaptive else "")
        print(f"{name:>12}: {time.perf_counter() - wall:7.1f} s, {lp.steps - steps0} steps"
              f"{at_smallest}, peak F_T/F_N {rows[peak, 3]:.4f} at U = {rows[peak, 0]:.5f}",
              flush=True)
        if a.out is not None:
            a.out.mkdir(parents=True, exist_ok=True)
            np.save(a.out / f"{name.replace('/', '_')}.npy", rows)
    print("U       " + " | ".join(f"{n:>26}" for n in series))
    for u in np.arange(a.u0, a.u1, a.every):
        cells = []
        for rows in series.values():
            k = min(int(np.searchsorted(rows[:, 0], u)), len(rows) - 1)
            cells.append(f"{rows[k, 1]:.3f} {rows[k, 2]:.2e} {rows[k, 3]:.4f}")
        print(f"{u:.4f}  " + " | ".join(f"{c:>26}" for c in cells))


if __name__ == "__main__":
    main()

"""``skfric run``: relax the block, push it with the rod, write the result folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import presets
from ..params import record_du_of
from . import settings
from .errors import UsageError
from .resume import resume_params
from .run_folder import claim_out, default_out


def _threads(text: str):
    return text if text == "auto" else int(text)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``skfric run`` to the subcommands of ``skfric``; return its parser."""
    p = subparsers.add_parser(
        "run", help="run the 3D block simulation",
        description="Relax the block under P_ext, then push it with the rod up to U = "
        "--u-end; write summary.json, the time series and a plot of F_T/F_N against U. "
        "Values are dimensionless (H = rho = E = 1). Without flags: the paper's Fig. 2(a) "
        "case at dx = H/10. A parameter flag not given takes the preset's value. SIGTERM or "
        "Ctrl-C stops the push at its next record, with a checkpoint there (a second one "
        "stops it at once); --resume continues it.")
    groups = settings.add_run_flags(p)
    groups["how far, and what to record"].add_argument(
        "--vtk-every", type=int, default=None, metavar="N",
        help="write VTK frames (block and interface, .pvd + .vtu) to OUT/vtk every N "
             "records; a resumed run continues the series")
    groups["time stepping"].add_argument(
        "--threads", type=_threads, default="auto",
        help="numba threads, or 'auto' (default): measure and use the fastest; the results "
             "do not depend on it")
    files = p.add_argument_group("result folder, checkpoints, restarts")
    files.add_argument("--out", type=Path, default=None,
                       help="result folder (default runs/<preset>_L.._W.._P.._dx.. with the "
                            "other parameters that differ from the default case appended)")
    files.add_argument("--force", action="store_true",
                       help="overwrite the results of an earlier run in the result folder "
                            "(without it such a folder is refused)")
    files.add_argument("--checkpoint-every", type=int, default=None, metavar="STEPS",
                       help="write a checkpoint to OUT/checkpoints every STEPS steps")
    files.add_argument("--checkpoint-every-s", type=float, default=60.0, metavar="SECONDS",
                       help="write a checkpoint every SECONDS of wall time (default 60; 0: "
                            "only with --checkpoint-every, or none)")
    files.add_argument("--resume", type=Path, default=None, metavar="DIR",
                       help="continue the run of result folder DIR from its newest good "
                            "checkpoint, into DIR. --u-end, --stop-after-events, "
                            "--snapshot-u and --snapshot-du may extend it; any other "
                            "parameter flag must repeat the checkpoint's value. A run that "
                            "stopped at stationary cycles goes on to its next event (within "
                            "its --until-stationary cap)")
    files.add_argument("--quiet", action="store_true", help="no progress display")
    return p


def _checkpointer(args, out: Path):
    from ..checkpoint import Checkpointer
    every_s = args.checkpoint_every_s if args.checkpoint_every_s > 0 else None
    if args.checkpoint_every is None and every_s is None:
        return None
    return Checkpointer(out / "checkpoints", every_steps=args.checkpoint_every, every_s=every_s)


def _title(params) -> str:
    g = params.geometry
    return (f"L/H={g.L / g.H:g}, W/H={g.W / g.H:g}, P_ext/E={params.loading.p_ext:g}, "
            f"dx={g.dx:g}")


def _resumed(args, given: dict):
    """The simulation resumed from ``--resume``'s newest good checkpoint."""
    from ..checkpoint import CheckpointError, latest
    from ..simulation import Simulation
    out = args.resume
    try:
        data = latest(out, required=True)  # read once: its parameters, then its state
        sim = Simulation.from_checkpoint(data, resume_params(args, given, data["params"]))
    except CheckpointError as err:
        raise UsageError(str(err)) from None
    print(f"skfric run: resuming {out} from {sim.resumed_from.name} at step "
          f"{sim.loop.steps}, U = {sim.loop.rod_displacement:.6g}", flush=True)
    return sim


def _set_up(args):
    """The simulation and its result folder, new or resumed from ``--resume``."""
    from ..simulation import Simulation
    given = settings.given(args)
    if args.resume is not None:
        return _resumed(args, given), args.resume
    params = presets.from_settings(given)
    out = args.out or default_out(params, given)
    claim_out(out, args.force)
    return Simulation(params), out


def _announce(sim, out: Path) -> None:
    params = sim.params
    num = params.numerics
    scheme = ""
    if num.integrator == "implicit":
        scheme = f", implicit at {num.dt_factor:g}x"
    elif num.integrator == "adaptive":
        scheme = f", the adaptive integrator's smallest step; tol {num.tol:g}"
    print(f"skfric run: {sim.block.n_dofs} DOFs, {sim.block.bottom_nodes.size} contact nodes, "
          f"dt = {sim.dt:.4g} (stable {sim.dt_stable:.4g}{scheme}), law {params.law.name}, "
          f"U up to {params.u_end:g} -> {out}", flush=True)


#: Records at least this many per dx resolve A_c/A_0 to about a node (docs, "A_c/A_0 and
#: the record interval": at the default 5000 per dx it is off by up to 0.07).
RECORDS_PER_DX_FOR_AREA = 50000


def critical_areas(summary: dict) -> str | None:
    """The line that reports ``A_c/A_0`` of every bulk slip at the crossing of ``v_quasi``
    (and how well the records resolve it); None without a bulk slip."""
    bulk = [e for e in summary.get("events", []) if e["bulk"]]
    if not bulk:
        return None
    values = ", ".join("none" if e.get("area_c_crossing") is None else
                       f"{e['area_c_crossing']:.3f}" for e in bulk)
    dx = summary["params"]["geometry"]["dx"]
    record_du = record_du_of(summary["params"])
    line = f"A_c/A_0 per bulk slip (at the crossing of v_quasi): {values}"
    if record_du > dx / RECORDS_PER_DX_FOR_AREA:
        line += (f" (records {record_du:.3g} apart resolve it to a few nodes; "
                 f"--record-du {dx / 100000:.3g} to about one)")
    return line


def _report(result, out: Path, wall: float, adaptive: bool) -> None:
    s = result.summary
    mu_m = ", ".join(f"{m:.4f}" for m in s["mu_m"]) or "none (no slip event yet)"
    print(f"mu_M per cycle: {mu_m}")
    areas = critical_areas(s)
    if areas:
        print(areas)
    if s["stationary"]:
        cycles = ", ".join(str(c) for c in s["stationary_cycles"])
        alternating = ", alternating between two values" if s["stationary_period"] == 2 else ""
        print(f"stationary: mu_M = {s['mu_m_stationary']:.4f} +- "
              f"{s['mu_m_stationary_std']:.4f} over cycles {cycles}{alternating}")
    if s["stopped_by"] == "bulk_cap":
        print(f"not stationary after {s['n_bulk']} bulk events (the --until-stationary cap)")
    print(f"max F_T/F_N = {s['max_ratio']:.4f}; {s['steps']} steps, "
          f"{s['step_us']:.1f} us/step ({s['ns_per_dof_step']:.1f} ns per DOF-step), "
          f"wall {wall:.1f} s")
    figures = "ratio_vs_U.png"
    if adaptive:
        st = s["integrator_stats"]
        # steps whose error the loop could not control: taken at the smallest step anyway
        over = st["over_tolerance_at_smallest"]
        unchecked = f", {over} at the smallest step over a tolerance" if over else ""
        print(f"adaptive steps: {st['rejected']} rejected ({st['rejected_interface']} by the "
              f"interface solve){unchecked}, {st['setups']} factorisations in "
              f"{st['setup_s']:.1f} s")
        figures += ", step_vs_U.png"
    print(f"wrote {out}/summary.json, timeseries.npz, interface.npz, {figures}")


def main(args) -> int:
    """Run ``skfric run`` with parsed ``args``: 0 when done, 1 when the simulation failed,
    130 when interrupted (the partial results stay in the result folder).

    Raises
    ------
    ValueError
        For invalid parameters, a result folder that holds an earlier run, or a resume
        that changes its checkpoint's parameters.
    """
    from ..figures import plot_ratio, plot_steps
    from ..simulation import SimulationError
    t0 = time.perf_counter()
    sim, out = _set_up(args)
    _announce(sim, out)
    try:
        observers = []
        if args.vtk_every is not None:
            from ..vtk import VTKWriter
            observers.append(VTKWriter(out / "vtk", every=args.vtk_every))
        result = sim.run(out=out, progress=not args.quiet, threads=args.threads,
                         observers=observers, checkpointer=_checkpointer(args, out))
    except KeyboardInterrupt:
        print(f"interrupted: partial results in {out}; continue with "
              f"skfric run --resume {out}", file=sys.stderr)
        return 130
    except SimulationError as err:
        print(f"error: {err}; partial results in {out}", file=sys.stderr)
        plot_ratio(err.result, out / "ratio_vs_U.png")
        return 1
    plot_ratio(result, out / "ratio_vs_U.png", title=_title(sim.params))
    adaptive = sim.params.numerics.integrator == "adaptive"
    if adaptive:
        plot_steps(result, out / "step_vs_U.png", title=_title(sim.params))
    _report(result, out, time.perf_counter() - t0, adaptive)
    return 0

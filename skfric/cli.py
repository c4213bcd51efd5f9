"""The ``skfric`` command line: ``skfric run`` (and the subcommands later issues add)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import laws

from . import figures_cli, presets, sweep_cli
from .params import INTEGRATORS
from .analysis import theory_cli

#: Default final rod displacement of ``skfric run``: just past the first bulk slip of the
#: default case (measured at dx = H/10: first peak mu_M = 0.2606 at U = 0.0299, the drop is
#: over by U = 0.0302; the second peak, 0.2837, comes at U = 0.0572).
DEFAULT_U_END = 0.032


def _add_run_parser(sub) -> None:
    run = sub.add_parser("run", help="run the 3D block simulation",
                         description="Relax the block under P_ext, then push it with the rod up "
                         "to U = --u-end; write summary.json, the time series and a plot of "
                         "F_T/F_N against U. Values are dimensionless (H = rho = E = 1). "
                         "Defaults: the paper's Fig. 2(a) case at dx = H/10.")
    run.add_argument("--preset", default="iwashita2023", choices=presets.PRESETS)
    run.add_argument("--L", type=float, default=1.0, help="length along the push (default 1)")
    run.add_argument("--W", type=float, default=2.0, help="width (default 2)")
    run.add_argument("--H", type=float, default=1.0, help="height (default 1)")
    run.add_argument("--dx", type=float, default=0.1, help="cube side (default 0.1 = H/10)")
    run.add_argument("--p-ext", type=float, default=0.006, help="top pressure / E (default 0.006)")
    run.add_argument("--v-rod", type=float, default=None, help="rod speed (default: preset's)")
    run.add_argument("--law", default=None,
                     help="friction law, NAME[:key=value,...] (default: the preset's "
                          "velocity-weakening law, v_e = 0.025 v_rod). Laws and defaults: "
                          + "; ".join(laws.spec_help().splitlines()))
    run.add_argument("--u-end", type=float, default=DEFAULT_U_END,
                     help=f"final rod displacement (default {DEFAULT_U_END:g})")
    run.add_argument("--snapshot-u", type=float, nargs="*", default=(),
                     help="rod displacements at which interface snapshots are stored")
    run.add_argument("--dt", type=float, default=None, help="time step (default 0.9 x stable)")
    run.add_argument("--integrator", default="explicit", choices=INTEGRATORS,
                     help="'explicit' (default) or 'implicit': damping implicit, interface "
                          "condensed, at --dt-factor x the stable step; check its result by "
                          "halving --dt-factor (docs: Performance)")
    run.add_argument("--dt-factor", type=float, default=None,
                     help="implicit step / explicit stable step (required with "
                          "--integrator implicit)")
    run.add_argument("--record-du", type=float, default=None,
                     help="U between records (default dx/5000)")
    run.add_argument("--threads", type=_threads, default="auto",
                     help="numba threads, or 'auto' (default): measure and use the fastest")
    run.add_argument("--out", type=Path, default=None,
                     help="result folder (default runs/<preset>_L.._W.._P.._dx..)")
    run.add_argument("--vtk-every", type=int, default=None, metavar="N",
                     help="write VTK frames (block and interface, .pvd + .vtu) to OUT/vtk "
                          "every N records")
    run.add_argument("--stop-after-events", type=int, default=None, metavar="N",
                     help="stop before --u-end once N stick-slip events are over")
    run.add_argument("--checkpoint-every", type=int, default=None, metavar="STEPS",
                     help="write a checkpoint to OUT/checkpoints every STEPS steps")
    run.add_argument("--checkpoint-every-s", type=float, default=60.0, metavar="SECONDS",
                     help="write a checkpoint every SECONDS of wall time (default 60; 0: "
                          "only with --checkpoint-every, or none)")
    run.add_argument("--resume", type=Path, default=None, metavar="DIR",
                     help="continue the run of result folder DIR from its newest good "
                          "checkpoint; its parameters come from the checkpoint (the other "
                          "parameter flags are ignored) and the results go to DIR")
    run.add_argument("--quiet", action="store_true", help="no progress bar")



def _add_bench_parser(sub) -> None:
    bench = sub.add_parser("bench", help="time the explicit step against the scipy baseline",
                           description="Time one explicit step (scipy baseline, CSR and "
                           "stencil kernels) on the reference cube at dx = H/10 and H/20 "
                           "with 1 and 2 threads; medians over repeats.")
    bench.add_argument("--large", action="store_true", help="also dx = H/40 (206k DOFs)")
    bench.add_argument("--repeats", type=int, default=5, help="repeats per timing (median)")
    bench.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _bench(args) -> int:
    from .bench import format_table, run_bench
    report = run_bench(large=args.large, repeats=args.repeats)
    print(json.dumps(report, indent=2) if args.json else format_table(report))
    return 0


def _threads(text: str):
    return text if text == "auto" else int(text)


def _params_from_args(args):
    from .params import Numerics
    law = None
    if args.law is not None:
        from laws import from_spec
        v_rod = args.v_rod if args.v_rod is not None else presets.preset(args.preset).loading.v_rod
        law = from_spec(args.law, v_rod=v_rod)
    return presets.preset(args.preset, L=args.L, W=args.W, H=args.H, dx=args.dx,
                          p_ext=args.p_ext, v_rod=args.v_rod, law=law, u_end=args.u_end,
                          numerics=Numerics(dt=args.dt, record_du=args.record_du,
                                            integrator=args.integrator,
                                            dt_factor=args.dt_factor),
                          snapshot_u=args.snapshot_u, stop_after_events=args.stop_after_events)


def _checkpointer(args, out: Path):
    from .checkpoint import Checkpointer
    every_s = args.checkpoint_every_s if args.checkpoint_every_s > 0 else None
    if args.checkpoint_every is None and every_s is None:
        return None
    return Checkpointer(out / "checkpoints", every_steps=args.checkpoint_every, every_s=every_s)


def _run(args) -> int:
    from .checkpoint import CheckpointError
    from .figures import plot_ratio
    from .simulation import Simulation, SimulationError
    t0 = time.perf_counter()
    if args.resume is not None:
        out = args.resume
        try:
            sim = Simulation.resume(out)
        except CheckpointError as err:
            print(f"skfric run: error: {err}", file=sys.stderr)
            return 2
        params = sim.params
        g = params.geometry
        title = f"L/H={g.L / g.H:g}, W/H={g.W / g.H:g}, P_ext/E={params.loading.p_ext:g}"
        print(f"skfric run: resuming {out} from {sim.resumed_from.name} at step "
              f"{sim.loop.steps}, U = {sim.loop.rod_displacement:.6g}", flush=True)
    else:
        params = _params_from_args(args)
        out = args.out or Path("runs") / (f"{args.preset}_L{args.L:g}_W{args.W:g}"
                                          f"_P{args.p_ext:g}_dx{args.dx:g}")
        title = f"L/H={args.L:g}, W/H={args.W:g}, P_ext/E={args.p_ext:g}, dx={args.dx:g}"
        sim = Simulation(params)
    scheme = ("" if params.numerics.integrator == "explicit"
              else f", implicit at {params.numerics.dt_factor:g}x")
    print(f"skfric run: {sim.block.n_dofs} DOFs, {sim.block.bottom_nodes.size} contact nodes, "
          f"dt = {sim.dt:.4g} (stable {sim.dt_stable:.4g}{scheme}), law {params.law.name}, "
          f"U up to {params.u_end:g} -> {out}", flush=True)
    try:
        observers = []
        if args.vtk_every is not None:
            from .vtk import VTKWriter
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
    plot_ratio(result, out / "ratio_vs_U.png", title=title)
    s = result.summary
    mu_m = ", ".join(f"{m:.4f}" for m in s["mu_m"]) or "none (no slip event yet)"
    print(f"mu_M per cycle: {mu_m}")
    print(f"max F_T/F_N = {s['max_ratio']:.4f}; {s['steps']} steps, "
          f"{s['step_us']:.1f} us/step ({s['ns_per_dof_step']:.1f} ns per DOF-step), "
          f"wall {time.perf_counter() - t0:.1f} s")
    print(f"wrote {out}/summary.json, timeseries.npz, interface.npz, ratio_vs_U.png")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="skfric", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run_parser(sub)
    _add_bench_parser(sub)
    theory_cli.add_parser(sub)
    figures_cli.add_parser(sub)
    sweep_cli.add_parser(sub)
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "bench":
            return _bench(args)
        if args.command == "theory":
            return theory_cli.main(args)
        if args.command == "figures":
            return figures_cli.main(args)
        if args.command == "sweep":
            return sweep_cli.main(args)
    except ValueError as err:  # invalid parameters: a clear message, no traceback
        parser.exit(2, f"skfric {args.command}: error: {err}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

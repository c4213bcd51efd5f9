"""The ``skfric`` command line: ``run``, ``bench``, ``theory``, ``figures`` and ``sweep``."""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import time
from pathlib import Path

import laws

from . import __version__, figures_cli, presets, sweep_cli
from .arglist import ListArg
from .optional import MissingExtraError
from .params import INTEGRATORS
from .analysis import theory_cli

#: Flags a resumed run may change (it goes further, or records more on the way).
_EXTENDABLE_FLAGS = ("u_end", "stop_after_events", "snapshot_u", "snapshot_du")

#: Files of a result folder that ``skfric run`` writes (``--force`` removes them first).
_RESULT_FILES = ("summary.json", "timeseries.npz", "interface.npz", "ratio_vs_U.png")
_RESULT_FOLDERS = ("checkpoints", "vtk")


def _add_run_parser(sub) -> None:
    run = sub.add_parser(
        "run", help="run the 3D block simulation",
        description="Relax the block under P_ext, then push it with the rod up to U = "
        "--u-end; write summary.json, the time series and a plot of F_T/F_N against U. "
        "Values are dimensionless (H = rho = E = 1). Without flags: the paper's Fig. 2(a) "
        "case at dx = H/10. A parameter flag not given takes the preset's value.")
    block = run.add_argument_group("block and load")
    block.add_argument("--preset", default=None, choices=presets.PRESETS,
                       help="named parameter set: material, law and rod speed (default "
                            "iwashita2023, the paper's Methods values)")
    block.add_argument("--L", type=float, default=None,
                       help="block length L along the push (default 1)")
    block.add_argument("--W", type=float, default=None, help="block width W (default 2)")
    block.add_argument("--H", type=float, default=None, help="block height H (default 1)")
    block.add_argument("--dx", type=float, default=None,
                       help="cube side of the mesh (default 0.1 = H/10)")
    block.add_argument("--p-ext", type=float, default=None,
                       help="top pressure P_ext/E (default 0.006)")
    block.add_argument("--v-rod", type=float, default=None,
                       help="rod speed V_rod (default: the preset's)")
    block.add_argument("--law", default=None, metavar="SPEC",
                       help="friction law, NAME or NAME:key=value,... (default: the "
                            "preset's velocity-weakening law, v_e = 0.025 V_rod). Laws and "
                            "their defaults: " + "; ".join(laws.spec_help().splitlines()))
    stages = run.add_argument_group("how far, and what to record")
    stages.add_argument("--u-end", type=float, default=None,
                        help=f"final rod displacement U (default {presets.DEFAULT_U_END:g})")
    stages.add_argument("--stop-after-events", type=int, default=None, metavar="N",
                        help="stop before --u-end once N stick-slip events are over")
    stages.add_argument("--snapshot-u", action=ListArg, kind=float, default=None, metavar="U",
                        help="rod displacements at which interface snapshots are stored "
                             "(a list: spaces or commas)")
    stages.add_argument("--snapshot-du", type=float, default=None, metavar="DU",
                        help="store an interface snapshot every DU of U up to --u-end")
    stages.add_argument("--record-du", type=float, default=None,
                        help="U between two records of the time series (default dx/5000)")
    stages.add_argument("--vtk-every", type=int, default=None, metavar="N",
                        help="write VTK frames (block and interface, .pvd + .vtu) to OUT/vtk "
                             "every N records; a resumed run continues the series")
    numerics = run.add_argument_group("time stepping")
    numerics.add_argument("--dt", type=float, default=None,
                          help="time step of the explicit integrator (default 0.9 x stable)")
    numerics.add_argument("--integrator", default=None, choices=INTEGRATORS,
                          help="'explicit' (default) or 'implicit': damping implicit, "
                               "interface condensed, at --dt-factor x the stable step; check "
                               "its result by halving --dt-factor (docs: Performance)")
    numerics.add_argument("--dt-factor", type=float, default=None,
                          help="implicit step / explicit stable step (required with "
                               "--integrator implicit)")
    numerics.add_argument("--threads", type=_threads, default="auto",
                          help="numba threads, or 'auto' (default): measure and use the "
                               "fastest; the results do not depend on it")
    files = run.add_argument_group("result folder, checkpoints, restarts")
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
                            "parameter flag must repeat the checkpoint's value")
    files.add_argument("--quiet", action="store_true", help="no progress display")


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


class UsageError(ValueError):
    """A command line that cannot be carried out as given (exit status 2)."""


def _given(args) -> dict:
    """The parameter flags given on the command line (dest -> value)."""
    return {k: getattr(args, k) for k in presets.SETTINGS if getattr(args, k) is not None}


def _law_text(law) -> str:
    from laws import to_spec
    try:
        return to_spec(law)
    except ValueError:  # per-node parameters have no spec
        return str(law.describe())


def _params_from_args(given: dict):
    """:class:`skfric.params.SimulationParams` of a new run from the given flags; the
    others take the preset's values."""
    return presets.from_settings(given)


def _default_out(params, given: dict) -> Path:
    """``runs/<preset>_L.._W.._P.._dx..`` and, appended, every other parameter flag that
    sets something other than the default case's value."""
    g, load, num = params.geometry, params.loading, params.numerics
    name = (f"{given.get('preset', 'iwashita2023')}_L{g.L:g}_W{g.W:g}_P{load.p_ext:g}"
            f"_dx{g.dx:g}")
    default = presets.preset(given.get("preset", "iwashita2023"))
    if g.H != default.geometry.H:
        name += f"_H{g.H:g}"
    if load.v_rod != default.loading.v_rod:
        name += f"_V{load.v_rod:g}"
    if "law" in given:
        spec = given["law"].strip()
        tag = "".join(c if c.isalnum() or c in "._" else "-" for c in spec.replace("=", ""))
        if len(tag) > 40:  # a long spec: its name and a short hash of the whole text
            tag = (tag.split("-", 1)[0] + "-"
                   + hashlib.sha256(spec.encode()).hexdigest()[:8])
        name += f"_law-{tag}"
    if num.integrator != "explicit":
        name += f"_{num.integrator}{num.dt_factor:g}"
    if num.dt is not None:
        name += f"_dt{num.dt:g}"
    if num.record_du is not None:
        name += f"_rec{num.record_du:g}"
    return Path("runs") / name


def _claim_out(out: Path, force: bool) -> None:
    """Refuse a result folder that holds an earlier run, unless ``force``; with ``force``
    remove that run's files (only those skfric writes)."""
    earlier = [out / f for f in _RESULT_FILES + _RESULT_FOLDERS if (out / f).exists()]
    if not earlier:
        return
    if not force:
        try:
            status = json.loads((out / "summary.json").read_text())["status"]
        except (OSError, ValueError, KeyError):
            status = "unfinished"
        raise UsageError(
            f"--out {out} holds the results of an earlier run (status: {status}); continue "
            f"or extend it with 'skfric run --resume {out} [--u-end U]', choose another "
            "--out, or overwrite it with --force")
    for path in earlier:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()


def _resume_params(args, given: dict, stored):
    """The parameters of a resumed run: the checkpoint's, extended by the extendable flags.

    Raises
    ------
    UsageError
        Naming every other flag whose value differs from the checkpoint's.
    """
    g, load, num = stored.geometry, stored.loading, stored.numerics
    stored_value = {"L": g.L, "W": g.W, "H": g.H, "dx": g.dx, "p_ext": load.p_ext,
                    "v_rod": load.v_rod, "dt": num.dt, "record_du": num.record_du,
                    "integrator": num.integrator, "dt_factor": num.dt_factor}
    differ = []
    for key, value in given.items():
        if key in _EXTENDABLE_FLAGS:
            continue
        flag = "--" + key.replace("_", "-")
        if key == "law":
            same = laws.from_spec(value, v_rod=load.v_rod) == stored.law
            have = _law_text(stored.law)
        elif key == "preset":
            same = presets.preset(value).material == stored.material
            have = f"material {stored.material}"
        else:
            same = value == stored_value[key]
            have = stored_value[key]
        if not same:
            differ.append(f"{flag} {value} (the checkpoint's: {have})")
    if args.out is not None and args.out.resolve() != args.resume.resolve():
        differ.append(f"--out {args.out} (a resumed run writes into --resume {args.resume})")
    if differ:
        raise UsageError("a resumed run keeps its checkpoint's parameters; these flags differ "
                         "from them: " + "; ".join(differ) + ". Only --u-end, "
                         "--stop-after-events, --snapshot-u and --snapshot-du may change")
    changes = {k: given[k] for k in ("u_end", "stop_after_events") if k in given}
    u_end = changes.get("u_end", stored.u_end)
    snapshots = tuple(given.get("snapshot_u", ()))
    if "snapshot_du" in given:
        snapshots += presets.snapshots_every(given["snapshot_du"], u_end)
    if snapshots:
        changes["snapshot_u"] = tuple(sorted(set(stored.snapshot_u) | set(snapshots)))
    return stored.replace(**changes) if changes else stored


def _checkpointer(args, out: Path):
    from .checkpoint import Checkpointer
    every_s = args.checkpoint_every_s if args.checkpoint_every_s > 0 else None
    if args.checkpoint_every is None and every_s is None:
        return None
    return Checkpointer(out / "checkpoints", every_steps=args.checkpoint_every, every_s=every_s)


def _title(params) -> str:
    g = params.geometry
    return (f"L/H={g.L / g.H:g}, W/H={g.W / g.H:g}, P_ext/E={params.loading.p_ext:g}, "
            f"dx={g.dx:g}")


def _set_up(args):
    """The simulation and its result folder, new or resumed from ``--resume``."""
    from .checkpoint import CheckpointError, latest
    from .simulation import Simulation
    given = _given(args)
    if args.resume is None:
        params = _params_from_args(given)
        out = args.out or _default_out(params, given)
        _claim_out(out, args.force)
        return Simulation(params), out
    out = args.resume
    folder = out / "checkpoints" if (out / "checkpoints").is_dir() else out
    try:
        data = latest(folder)
        if data is None:
            raise CheckpointError(f"no checkpoint in {folder} to resume from")
        params = _resume_params(args, given, data["params"])
        sim = Simulation.resume(out, params)
    except CheckpointError as err:
        raise UsageError(str(err)) from None
    print(f"skfric run: resuming {out} from {sim.resumed_from.name} at step "
          f"{sim.loop.steps}, U = {sim.loop.rod_displacement:.6g}", flush=True)
    return sim, out


def _run(args) -> int:
    from .figures import plot_ratio
    from .simulation import SimulationError
    t0 = time.perf_counter()
    sim, out = _set_up(args)
    params = sim.params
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
    plot_ratio(result, out / "ratio_vs_U.png", title=_title(params))
    s = result.summary
    mu_m = ", ".join(f"{m:.4f}" for m in s["mu_m"]) or "none (no slip event yet)"
    print(f"mu_M per cycle: {mu_m}")
    print(f"max F_T/F_N = {s['max_ratio']:.4f}; {s['steps']} steps, "
          f"{s['step_us']:.1f} us/step ({s['ns_per_dof_step']:.1f} ns per DOF-step), "
          f"wall {time.perf_counter() - t0:.1f} s")
    print(f"wrote {out}/summary.json, timeseries.npz, interface.npz, ratio_vs_U.png")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="skfric", description="Frictional sliding of a 3D viscoelastic block on a rigid "
        "substrate (FEM): run the block, sweep cases, the 1D theory, the paper's figures.")
    parser.add_argument("--version", action="version", version=f"skfric {__version__}")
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
    except (ValueError, MissingExtraError) as err:  # a clear message, no traceback
        parser.exit(2, f"skfric {args.command}: error: {err}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

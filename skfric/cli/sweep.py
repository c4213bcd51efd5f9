"""``skfric sweep``: a grid of runs on dask (see :mod:`skfric.sweep`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import settings

#: The order of the swept settings in a case's folder name (``P0.004_dx0.05``). It is the
#: order earlier versions used: a different one would rename the cases, and a rerun of the
#: same command would no longer find the case folders of the earlier sweep.
NAME_ORDER = ("preset", "L", "W", "H", "p_ext", "v_rod", "u_end", "stop_after_events",
              "until_stationary", "law",
              "dx", "dt", "integrator", "dt_factor", "record_du", "snapshot_du", "relax",
              "relax_ramp_t", "relax_hold_t", "tol", "dt_max", "half", "rod_side")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``skfric sweep`` to the subcommands of ``skfric``."""
    p = subparsers.add_parser(
        "sweep", help="run a grid of cases on dask (local cluster by default)",
        description="Run every combination of the listed values, one case per dask worker "
        "process. A flag takes one value or a list, separated by spaces or commas "
        "(--p-ext 0.002 0.004 or --p-ext 0.002,0.004; laws by spaces only, a law spec has "
        "commas of its own). Each case writes OUT/cases/NAME as soon as it ends and "
        "OUT/sweep.csv is kept current. Running the "
        "same command again skips finished cases and resumes unfinished ones from their last "
        "checkpoint; a killed worker's case is retried from its checkpoint. A case folder "
        "that holds a run of other settings is refused (see --recompute). Values are "
        "dimensionless (H = rho = E = 1); a setting not given keeps the preset's default.")
    settings.add_sweep_flags(p)
    run = p.add_argument_group("sweep execution")
    run.add_argument("--out", type=Path, required=True, help="sweep folder (on a cluster: "
                     "on a file system shared by the workers, at the same path on every node)")
    run.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="address of a running dask scheduler, e.g. tcp://10.0.0.5:8786 "
                          "(default: a local cluster)")
    run.add_argument("--workers", type=int, default=None,
                     help="local worker processes (default: cases to run, at most the CPUs)")
    run.add_argument("--threads-per-case", type=int, default=None,
                     help="numba threads per case (default: CPUs // workers)")
    run.add_argument("--retries", type=int, default=2,
                     help="restarts of a case whose worker died (default 2)")
    run.add_argument("--checkpoint-every", type=int, default=None, metavar="STEPS",
                     help="write a checkpoint of each case every STEPS steps")
    run.add_argument("--checkpoint-every-s", type=float, default=60.0, metavar="SECONDS",
                     help="write a checkpoint of each case every SECONDS of wall time "
                          "(default 60; 0: only every --checkpoint-every steps)")
    run.add_argument("--retry-failed", action="store_true",
                     help="run the failed cases again (from their last checkpoint, if they "
                          "have one); a failed case whose settings changed always runs again")
    run.add_argument("--recompute", action="store_true",
                     help="delete the case folders that hold runs of other settings than "
                          "the ones asked and run those cases again")
    run.add_argument("--order", nargs="+", default=(), metavar="SETTING",
                     help="run the cases sorted by these swept settings, e.g. --order p_ext: "
                          "every shape at the lowest pressure first (default: the order of "
                          "the grid); the case folders keep their names")
    run.add_argument("--only", nargs="+", default=None, metavar="CASE",
                     help="run only these cases of the grid (by folder name, e.g. "
                          "W4_P0.012); the others stay as they are and are tabulated")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--status", action="store_true",
                     help="print where each case of OUT stands (status, U, the bulk slips' "
                          "mu_M, the stationary mu_M, the time left; with --only, those "
                          "cases) and exit: runs, writes and deletes nothing, so it can "
                          "follow a sweep that is running")
    return p


def _swept(args) -> dict[str, list]:
    """The given settings and their values in :data:`NAME_ORDER` (a setting not given is
    left to the preset)."""
    values = settings.given(args, swept=True)
    return {k: values[k] for k in NAME_ORDER if k in values}


def _as_flags(values: dict) -> str:
    """The settings of a case as the flags that would give it."""
    return " ".join(f"--{k.replace('_', '-')} {v:g}" if isinstance(v, float)
                    else f"--{k.replace('_', '-')} {v}" for k, v in values.items())


def cases_from_args(args):
    """The sweep's cases from the parsed flags, every one checked now.

    Raises
    ------
    ValueError
        For an ``--order`` setting that the sweep does not set, or the first case whose
        parameters are invalid, naming its flags and values.
    """
    from ..sweep import grid
    swept = _swept(args)
    order = [k.replace("-", "_") for k in args.order]
    unknown = [k for k in order if k not in swept]
    if unknown:
        raise ValueError(f"--order {' '.join(unknown)}: not a setting of this sweep (it "
                         f"sets {', '.join(swept) or 'none'})")
    # sorted() is stable: within equal values of the --order settings, the grid's order
    cases = sorted(grid(swept), key=lambda c: tuple(c.settings[k] for k in order))
    for case in cases:
        try:
            case.params()
        except ValueError as err:
            raise ValueError(f"invalid case {case.name} ({_as_flags(case.settings)}): "
                             f"{err}") from None
    return cases


def _hours(seconds) -> str:
    return "-" if seconds is None else f"{seconds / 3600:.2f} h"


def print_status(cases, out, stream=None) -> None:
    """The table of ``skfric sweep --status``: one line per case, from its folder."""
    from ..sweep import status_rows
    rows = status_rows(cases, out)
    width = max(len("case"), *(len(r["case"]) for r in rows))
    print(f"{'case':<{width}}  {'status':<10}  {'U / u_end':<15}  {'bulk':>5}  "
          f"{'stationary mu_M':<17}  {'wall':>7}  {'left':>7}  last bulk mu_M", file=stream)
    for r in rows:
        u = "-" if r["U"] is None else f"{r['U']:.4f} / {r['u_end']:g}"
        cap = r["until_stationary"]
        bulk = "-" if r["n_bulk"] is None else f"{r['n_bulk']}" + (f"/{cap}" if cap else "")
        stationary = ("-" if r["mu_m_stationary"] is None else f"{r['mu_m_stationary']:.4f}")
        if r["status"] == "completed" and r["mu_m_stationary"] is None:
            stationary = f"no ({r['stopped_by']})"
        slips = ", ".join(f"{m:.4f}" for m in (r["mu_m_bulk"] or [])[-3:]) or "-"
        wall = r["wall_s"] if r["status"] in ("completed", "failed") else None
        line = (f"{r['case']:<{width}}  {r['status']:<10}  {u:<15}  {bulk:>5}  "
                f"{stationary:<17}  {_hours(wall):>7}  {_hours(r['left_s']):>7}  {slips}")
        if r["error"]:
            line += f"  ({r['error']})"
        print(line, file=stream)
    counts = [r["status"] for r in rows]
    print(f"sweep {out}: " + ", ".join(f"{counts.count(s)} {s}" for s in dict.fromkeys(counts))
          + f" of {len(rows)}", file=stream)


def main(args) -> int:
    """Run ``skfric sweep``; 0 when no case failed, 1 otherwise."""
    from ..sweep import run_sweep
    cases = cases_from_args(args)
    if args.status:
        if not args.out.is_dir():
            raise ValueError(f"--out {args.out}: no sweep folder there (--status reads one)")
        from ..sweep import select
        print_status(select(cases, args.only), args.out)
        return 0
    if args.checkpoint_every_s < 0:
        raise ValueError(f"--checkpoint-every-s {args.checkpoint_every_s:g} is outside the "
                         "allowed range: seconds >= 0")
    every_s = args.checkpoint_every_s if args.checkpoint_every_s > 0 else None
    if every_s is None and args.checkpoint_every is None:
        raise ValueError("--checkpoint-every-s 0 needs --checkpoint-every STEPS (every case "
                         "of a sweep writes checkpoints)")
    try:
        rows = run_sweep(cases, args.out, scheduler=args.scheduler, workers=args.workers,
                         threads_per_case=args.threads_per_case, retries=args.retries,
                         checkpoint_every_s=every_s,
                         checkpoint_every_steps=args.checkpoint_every,
                         progress=not args.quiet, recompute=args.recompute,
                         retry_failed=args.retry_failed, only=args.only)
    except KeyboardInterrupt:
        print(f"sweep {args.out}: stopped; the running cases stopped at a checkpoint "
              f"(table {args.out / 'sweep.csv'}); the same command resumes them",
              file=sys.stderr)
        return 130
    status = [r["status"] for r in rows]
    print(f"sweep {args.out}: {status.count('completed')} completed, "
          f"{status.count('failed')} failed of {len(rows)}; table {args.out / 'sweep.csv'}")
    for r in rows:
        mu = r["mu_m_first"]
        if mu is not None:
            text = f"mu_M(first) = {mu:.4f}, A_c/A_0 = {r['A_c_first']:.3f}"
        else:
            text = r["error"] or ("no slip event by U_end" if r["status"] == "completed"
                                  else "not finished")
        print(f"  {r['case']}: {r['status']}, {text}")
    return 0 if status.count("failed") == 0 else 1

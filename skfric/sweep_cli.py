"""``skfric sweep``: a grid of runs on dask (see :mod:`skfric.sweep`)."""

from __future__ import annotations

import argparse
from pathlib import Path


#: Flags of the swept settings: flag -> (setting, type, default). A value is a list
#: ``a,b,c``; laws are separated by ``;`` (their specs contain commas).
_FLAGS = {
    "--L": ("L", float, "1"), "--W": ("W", float, "2"), "--H": ("H", float, "1"),
    "--dx": ("dx", float, "0.1"), "--p-ext": ("p_ext", float, "0.006"),
    "--v-rod": ("v_rod", float, None), "--u-end": ("u_end", float, "0.032"),
    "--stop-after-events": ("stop_after_events", int, None), "--law": ("law", str, None),
    "--dt": ("dt", float, None), "--record-du": ("record_du", float, None),
    "--snapshot-du": ("snapshot_du", float, None), "--preset": ("preset", str, "iwashita2023"),
    "--integrator": ("integrator", str, None), "--dt-factor": ("dt_factor", float, None),
}


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep", help="run a grid of cases on dask (local cluster by default)",
        description="Run every combination of the listed values (e.g. --p-ext "
        "0.002,0.004 --W 1,2,4), one case per dask worker process. Each case writes "
        "OUT/cases/NAME as soon as it ends and OUT/sweep.csv is kept current. Running the same "
        "command again skips finished cases and resumes unfinished ones from their last "
        "checkpoint; a killed worker's case is retried from its checkpoint. Values are "
        "dimensionless (H = rho = E = 1); the defaults are those of skfric run.")
    p.add_argument("--out", type=Path, required=True, help="sweep folder")
    for flag, (name, _, default) in _FLAGS.items():
        sep = "';'" if name == "law" else "','"
        p.add_argument(flag, dest=name, default=default,
                       help=f"value or {sep}-separated list (default {default or 'preset'})")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: cases to run, at most the CPUs)")
    p.add_argument("--threads-per-case", type=int, default=None,
                   help="numba threads per case (default: CPUs // workers)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running dask scheduler (default: a local cluster)")
    p.add_argument("--retries", type=int, default=2,
                   help="restarts of a case whose worker died (default 2)")
    p.add_argument("--checkpoint-every-s", type=float, default=60.0,
                   help="checkpoint period of each case in seconds (default 60)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run the cases recorded as failed again (from their last "
                        "checkpoint, if they have one)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _values(text: str, kind, name: str) -> list:
    parts = [v.strip() for v in text.split(";" if name == "law" else ",") if v.strip()]
    if not parts:
        raise ValueError(f"--{name.replace('_', '-')} has no value")
    try:
        return [kind(v) for v in parts]
    except ValueError:
        raise ValueError(f"--{name.replace('_', '-')} = {text!r}: each value must be a "
                         f"{kind.__name__}") from None


def cases_from_args(args):
    """The sweep's cases from the parsed flags (a case with invalid parameters is recorded as
    failed when it runs; a flag that does not parse raises ValueError now)."""
    from .sweep import grid
    return grid({name: _values(getattr(args, name), kind, name)
                 for name, kind, _ in _FLAGS.values() if getattr(args, name) is not None})


def main(args) -> int:
    from .sweep import run_sweep, table_row
    cases = cases_from_args(args)
    if args.retry_failed:  # the case resumes from its checkpoint if it has one
        for case in cases:
            if table_row(case, args.out)["status"] == "failed":
                (args.out / "cases" / case.name / "failed.json").unlink()
    rows = run_sweep(cases, args.out, scheduler=args.scheduler, workers=args.workers,
                     threads_per_case=args.threads_per_case, retries=args.retries,
                     checkpoint_every_s=args.checkpoint_every_s, progress=not args.quiet)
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

"""``skfric bench``: time the explicit step against the scipy baseline."""

from __future__ import annotations

import argparse
import json


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``skfric bench`` to the subcommands of ``skfric``; return its parser."""
    p = subparsers.add_parser("bench", help="time the explicit step against the scipy baseline",
                              description="Time one explicit step (scipy baseline, CSR and "
                              "stencil kernels) on the reference cube at dx = H/10 and H/20 "
                              "with 1 and 2 threads; medians over repeats.")
    p.add_argument("--large", action="store_true", help="also dx = H/40 (206k DOFs)")
    p.add_argument("--repeats", type=int, default=5, help="repeats per timing (median)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return p


def main(args) -> int:
    """Run ``skfric bench`` with parsed ``args``; print the table (or JSON)."""
    # imported here: the benchmark compiles the kernels, which no other subcommand needs
    from ..bench import format_table, run_bench
    report = run_bench(large=args.large, repeats=args.repeats)
    print(json.dumps(report, indent=2) if args.json else format_table(report))
    return 0

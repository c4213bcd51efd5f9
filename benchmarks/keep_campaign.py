"""Keep the campaign's finished cases in the repository, and tabulate them.

    python benchmarks/keep_campaign.py keep RUNS/FAMILY benchmarks/results/campaign/FAMILY
    python benchmarks/keep_campaign.py table benchmarks/results/campaign/h10-W ...

``keep`` copies ``case.json`` and ``summary.json`` of every completed case of a sweep folder
(and its ``sweep.csv``) into the repository: a few kB per case, no checkpoints or series.
The kept folder is itself a sweep folder whose cases count as finished, so on a new machine
a copy of it lets ``benchmarks/campaign.sh`` compute only the cases that are missing.

``table`` prints one Markdown row per kept case: the first and the stationary bulk mu_M,
A_c/A_0 by both definitions (the fraction of the bottom nodes that stick at the peak, and
the crossing of the precursor's front; see :mod:`skfric.events`), the events, why the run
stopped and what it cost.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

#: The files of a case folder that are kept.
KEPT = ("case.json", "summary.json")

COLUMNS = ("case", "L/H", "W/H", "P/E", "dx/H", "rod/H", "first mu_M (U)", "stationary mu_M",
           "A_c/A_0 first, stat.", "A_c,cross/A_0 first, stat.", "bulk / events",
           "stopped by", "steps", "wall [h]")


def completed_cases(sweep: Path) -> list[tuple[Path, dict]]:
    """``(folder, summary)`` of every case of a sweep whose run completed, by name."""
    found = []
    for folder in sorted((Path(sweep) / "cases").glob("*")):
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            continue
        if summary.get("status") == "completed" and (folder / "case.json").is_file():
            found.append((folder, summary))
    return found


def keep(sweep: Path, dest: Path) -> list[str]:
    """Copy the completed cases of ``sweep`` into ``dest``; return their names."""
    names = []
    for folder, _ in completed_cases(sweep):
        target = Path(dest) / "cases" / folder.name
        target.mkdir(parents=True, exist_ok=True)
        for name in KEPT:
            shutil.copy2(folder / name, target / name)
        names.append(folder.name)
    if (Path(sweep) / "sweep.csv").is_file():
        shutil.copy2(Path(sweep) / "sweep.csv", Path(dest) / "sweep.csv")
    return names


def _pair(first, stationary) -> str:
    def f(x):
        return "-" if x is None else f"{x:.3f}"
    return f"{f(first)}, {f(stationary)}"


def row(name: str, summary: dict) -> list[str]:
    """The table's cells of one case."""
    p = summary["params"]
    g, load = p["geometry"], p["loading"]
    H = g["H"]
    rod = load.get("rod_side") or 0.1 * H
    bulk = [e for e in summary.get("events", []) if e["bulk"]]
    first = (f"{bulk[0]['mu_m']:.4f} ({bulk[0]['U_peak']:.4f})" if bulk else "-")
    if summary.get("stationary"):
        period = summary.get("stationary_period", 1)
        stationary = (f"{summary['mu_m_stationary']:.4f} ± {summary['mu_m_stationary_std']:.4f}"
                      + (" (period 2)" if period == 2 else ""))
    else:  # the last three bulk slips, to show the drift or the scatter
        stationary = ("not stationary (last: " + ", ".join(f"{e['mu_m']:.4f}" for e in bulk[-3:])
                      + ")") if bulk else "not stationary"
    area = summary.get("A_c_over_A0") or [None]
    cross = summary.get("A_c_crossing_over_A0") or [None]
    hours = summary["wall_s"] / 3600
    return [name, f"{g['L'] / H:g}", f"{g['W'] / H:g}", f"{load['p_ext']:g}",
            f"1/{round(H / g['dx'])}", f"{rod / H:g}", first, stationary,
            _pair(area[0], summary.get("A_c_stationary")),
            _pair(cross[0], summary.get("A_c_crossing_stationary")),
            f"{summary.get('n_bulk', 0)} / {summary.get('n_events', 0)}",
            summary.get("stopped_by", "-"), f"{summary['steps'] / 1e6:.1f} M", f"{hours:.2f}"]


def table(folders) -> str:
    """The Markdown table of the kept cases of ``folders``, family by family."""
    lines = ["| family | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for sweep in folders:
        for folder, summary in completed_cases(sweep):
            lines.append(f"| {Path(sweep).name} | " + " | ".join(row(folder.name, summary))
                         + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    k = sub.add_parser("keep", help="copy the completed cases of a sweep folder")
    k.add_argument("sweep", type=Path)
    k.add_argument("dest", type=Path)
    t = sub.add_parser("table", help="print the Markdown table of kept sweep folders")
    t.add_argument("folders", type=Path, nargs="+")
    args = parser.parse_args(argv)
    if args.command == "keep":
        names = keep(args.sweep, args.dest)
        print(f"kept {len(names)} case(s) in {args.dest}: {', '.join(names) or 'none'}")
    else:
        print(table(args.folders))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

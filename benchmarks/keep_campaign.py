"""Keep the campaign's finished cases in the repository, and tabulate them.

    python benchmarks/keep_campaign.py keep RUNS/FAMILY benchmarks/results/campaign/FAMILY
    python benchmarks/keep_campaign.py table benchmarks/results/campaign/h10-W ...
    python benchmarks/keep_campaign.py compare benchmarks/results/campaign/h10-W ...
    python benchmarks/keep_campaign.py docs docs/reproducing.md benchmarks/results/campaign/h10-W ...

``keep`` copies ``case.json`` and ``summary.json`` of every completed case of a sweep folder
(and its ``sweep.csv``) into the repository: a few kB per case, no checkpoints or series.
The kept folder is itself a sweep folder whose cases count as finished, so on a new machine
a copy of it lets ``benchmarks/campaign.sh`` compute only the cases that are missing.
A case stopped before its end (SIGTERM: its summary holds the events so far) is kept apart,
in ``interrupted/``, which no sweep reads: the machines need not keep a run folder from one
session to the next, and without its checkpoints the case is recomputed, but what it
measured stays on record. Its completion replaces it.

``table`` prints one Markdown row per kept case: the first and the stationary bulk mu_M,
A_c/A_0 by both definitions (the largest quasi-static precursor area of the cycle, and the
precursor area where the slip speed crosses v_quasi, just before bulk sliding; see
:mod:`skfric.events`), the events, why the run stopped and what it cost.

``compare`` prints, per kept case, its mu_M (stationary, else the last bulk slip's) against
the paper's eq. (6) at the case's own A_c/A_0 (at the crossing) and against the large-L and
large-W models (alpha_A = alpha_B = 0.2, the case's own parameters), then the largest
deviations.

``interrupted`` prints the table of the interrupted cases kept, their events so far.

``docs`` writes the three into the page between their markers (``<!-- campaign table: ... -->``
... ``<!-- end of the campaign table -->``, and the same for the comparison and the
interrupted tables).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
from pathlib import Path

#: The files of a case folder that are kept.
KEPT = ("case.json", "summary.json")

#: The folder, beside ``cases/``, of the kept interrupted cases.
INTERRUPTED = "interrupted"

COLUMNS = ("case", "L/H", "W/H", "P/E", "dx/H", "rod/H", "first mu_M (U)", "stationary mu_M",
           "A_c/A_0 first, stat.", "A_c,cross/A_0 first, stat.", "bulk / events",
           "stopped by", "steps", "wall [h]")

#: The Markdown header of the case tables (the kept and the interrupted cases).
HEADER = ("| family | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|")


def _cases(folder: Path, status: str) -> list[tuple[Path, dict]]:
    """``(folder, summary)`` of every case folder in ``folder`` whose run's status is
    ``status`` (``"completed"``, ``"interrupted"``), by name."""
    found = []
    for case in sorted(Path(folder).glob("*")):
        try:
            summary = json.loads((case / "summary.json").read_text())
        except (OSError, ValueError):
            continue
        if summary.get("status") == status and (case / "case.json").is_file():
            found.append((case, summary))
    return found


def completed_cases(sweep: Path) -> list[tuple[Path, dict]]:
    """``(folder, summary)`` of every case of a sweep whose run completed, by name."""
    return _cases(Path(sweep) / "cases", "completed")


def interrupted_cases(kept: Path) -> list[tuple[Path, dict]]:
    """``(folder, summary)`` of every interrupted case kept in ``kept``, by name."""
    return _cases(Path(kept) / INTERRUPTED, "interrupted")


def _copy(folder: Path, target: Path) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for name in KEPT:
        shutil.copy2(folder / name, target / name)


def keep(sweep: Path, dest: Path) -> list[str]:
    """Copy the completed cases of ``sweep`` into ``dest/cases`` and its interrupted ones
    into ``dest/interrupted`` (a completed case's interrupted record is removed); return
    their names, an interrupted one's with ``" (interrupted)"``."""
    names = []
    for folder, _ in completed_cases(sweep):
        _copy(folder, Path(dest) / "cases" / folder.name)
        shutil.rmtree(Path(dest) / INTERRUPTED / folder.name, ignore_errors=True)
        names.append(folder.name)
    for folder, _ in _cases(Path(sweep) / "cases", "interrupted"):
        if not (Path(dest) / "cases" / folder.name).exists():  # a completed run stays
            _copy(folder, Path(dest) / INTERRUPTED / folder.name)
            names.append(f"{folder.name} (interrupted)")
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
    """The Markdown table of the kept cases of ``folders``, family by family, then each
    family's count of cases and their summed wall time."""
    lines = list(HEADER)
    totals = []
    for sweep in folders:
        cases = completed_cases(sweep)
        for folder, summary in cases:
            lines.append(f"| {Path(sweep).name} | " + " | ".join(row(folder.name, summary))
                         + " |")
        hours = sum(summary["wall_s"] for _, summary in cases) / 3600
        totals.append(f"{Path(sweep).name}: {len(cases)} case{'' if len(cases) == 1 else 's'}, "
                      f"{hours:.1f} h")
    return "\n".join(lines) + "\n\nWall time of the kept cases: " + "; ".join(totals) + "."


def interrupted_table(folders) -> str:
    """The Markdown table of the interrupted cases kept in ``folders`` (the columns of
    :func:`table`; "stopped by" gives the U the run had reached)."""
    lines = list(HEADER)
    for sweep in folders:
        for folder, summary in interrupted_cases(sweep):
            cells = row(folder.name, summary)
            cells[COLUMNS.index("stopped by")] = f"interrupted at U = {summary['U_end']:.4f}"
            lines.append(f"| {Path(sweep).name} | " + " | ".join(cells) + " |")
    if len(lines) == len(HEADER):
        return "No interrupted case is kept."
    return "\n".join(lines)


def _measured(summary: dict) -> tuple[float, float, str] | None:
    """``(mu_M, A_c/A_0 at the crossing, which)`` of a case, as the figures take them
    (:func:`skfric.events.kept_values`; ``which`` also gives the mean and spread of the bulk
    slips after the first when not stationary); None without a bulk slip."""
    from skfric.events import kept_values
    kept = kept_values(summary)
    if kept is None or not kept["bulk"]:
        return None
    if kept["stationary"]:
        return kept["mu_m"], kept["area_c_crossing"], "stationary"
    later = summary["mu_m_bulk"][1:] or summary["mu_m_bulk"]  # the scatter after the first
    which = (f"last; later {statistics.fmean(later):.4f} ± {statistics.pstdev(later):.4f}"
             if len(later) > 1 else "last")
    return kept["mu_m"], kept["area_c_crossing"], which


def comparison(summary: dict) -> dict | None:
    """mu_M of a case against eq. (6) at its own A_c/A_0 and against the two 1D models
    (None without a bulk slip or for a law other than the paper's)."""
    from skfric.analysis import large_l, large_w
    from skfric.figures import ALPHA_A, ALPHA_B, model_params
    measured = _measured(summary)
    mp = model_params(summary["params"])
    if measured is None or mp is None:
        return None
    mu, area, which = measured
    g, p_ext = summary["params"]["geometry"], summary["params"]["loading"]["p_ext"]
    return {"mu_m": mu, "which": which, "area": area,  # area None: no crossing recorded
            "eq6": None if area is None else mp.mu_k + mp.dmu * area,
            "large_l": float(large_l.mu_m(p_ext, g["L"], ALPHA_A, mp)),
            "large_w": float(large_w.mu_m(p_ext, g["W"], ALPHA_B, mp))}


def _against(measured: float, theory: float) -> str:
    return f"{theory:.4f} ({100 * (measured / theory - 1):+.1f} %)"


def compare(folders) -> str:
    """The Markdown table of :func:`comparison` for the kept cases of ``folders``, and the
    largest deviations."""
    lines = ["| family | case | L/H | W/H | P/E | mu_M | A_c,cross/A_0 | eq. (6) | "
             "mu_M - eq. (6) | large-L | large-W |", "|---" * 11 + "|"]
    dev6 = []
    for sweep in folders:
        for folder, summary in completed_cases(sweep):
            c = comparison(summary)
            if c is None:
                continue
            g = summary["params"]["geometry"]
            mu = f"{c['mu_m']:.4f}" + ("" if c["which"] == "stationary" else f" ({c['which']})")
            eq6 = "- | - | -"
            if c["eq6"] is not None:
                dev6.append((c["mu_m"] - c["eq6"], f"{Path(sweep).name}/{folder.name}"))
                eq6 = f"{c['area']:.3f} | {c['eq6']:.4f} | {c['mu_m'] - c['eq6']:+.4f}"
            lines.append(
                f"| {Path(sweep).name} | {folder.name} | {g['L'] / g['H']:g} | "
                f"{g['W'] / g['H']:g} | {summary['params']['loading']['p_ext']:g} | {mu} | "
                f"{eq6} | {_against(c['mu_m'], c['large_l'])} | "
                f"{_against(c['mu_m'], c['large_w'])} |")
    if dev6:
        worst = max(dev6, key=lambda d: abs(d[0]))
        lo, hi = min(d for d, _ in dev6), max(d for d, _ in dev6)
        lines += ["", f"mu_M - eq. (6): from {lo:+.4f} to {hi:+.4f}; largest "
                      f"{worst[0]:+.4f} ({worst[1]})"]
    return "\n".join(lines)


#: The page's markers around each generated table, and what fills them.
MARKED = {"campaign table": table, "comparison table": compare,
          "interrupted table": interrupted_table}


def write_docs(page: Path, folders) -> None:
    """Replace the tables between the markers of ``page`` by the tables of ``folders``
    (every marker of :data:`MARKED` must be there)."""
    text = Path(page).read_text()
    for name, make in MARKED.items():
        head = f"<!-- {name}: "
        start = text.index("-->", text.index(head)) + len("-->")
        end = text.index(f"<!-- end of the {name} -->")
        text = text[:start] + "\n" + make(folders) + "\n" + text[end:]
    Path(page).write_text(text)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    k = sub.add_parser("keep", help="copy the completed cases of a sweep folder")
    k.add_argument("sweep", type=Path)
    k.add_argument("dest", type=Path)
    t = sub.add_parser("table", help="print the Markdown table of kept sweep folders")
    t.add_argument("folders", type=Path, nargs="+")
    c = sub.add_parser("compare", help="print the kept cases against eq. (6) and the models")
    c.add_argument("folders", type=Path, nargs="+")
    i = sub.add_parser("interrupted", help="print the table of the kept interrupted cases")
    i.add_argument("folders", type=Path, nargs="+")
    d = sub.add_parser("docs", help="write the three tables into a page between their markers")
    d.add_argument("page", type=Path)
    d.add_argument("folders", type=Path, nargs="+")
    args = parser.parse_args(argv)
    if args.command == "keep":
        names = keep(args.sweep, args.dest)
        print(f"kept {len(names)} case(s) in {args.dest}: {', '.join(names) or 'none'}")
    elif args.command == "table":
        print(table(args.folders))
    elif args.command == "compare":
        print(compare(args.folders))
    elif args.command == "interrupted":
        print(interrupted_table(args.folders))
    else:
        write_docs(args.page, args.folders)
        print(f"wrote the campaign, comparison and interrupted tables into {args.page}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

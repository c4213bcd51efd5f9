"""Run the adaptive and the explicit integrator side by side on the same cases.

Usage (dimensionless units H = rho = E = 1)::

    python benchmarks/adaptive_vs_explicit.py --case default --u-end 0.07 --out RESULTS.json
    python benchmarks/adaptive_vs_explicit.py --case L1_W1_P0.004 L1_W1_P0.012 --u-end 0.06
    python benchmarks/adaptive_vs_explicit.py --case default --tol 1e-3 5e-4 --skip-explicit \\
        --reference benchmarks/results/adaptive/default_side_by_side.jsonl
    python benchmarks/adaptive_vs_explicit.py --show NEW.jsonl \\
        --reference benchmarks/results/adaptive/*_side_by_side.jsonl
    python benchmarks/adaptive_vs_explicit.py --case small --u-end 0.03 --tol 2e-3 1e-3 5e-4
    python benchmarks/adaptive_vs_explicit.py --case small --u-end 0.03 --tol \\
        --explicit-safety 0.45 --skip-explicit --reference RESULTS.jsonl
    python benchmarks/adaptive_vs_explicit.py --halving benchmarks/results/adaptive/*.jsonl

Each case runs from the frictionless static state (``relax="static"``, the same start for
both integrators) with one numba thread, explicit first, then the adaptive integrator at
each ``--tol``, in the same process, so the wall times compare on the same (possibly shared)
machine. For every bulk slip event the table gives ``mu_M``, the ``U`` of its peak,
``A_c/A_0`` and the smallest ``F_T/F_N`` after the drop, with the adaptive run's deviation
from the explicit one; the last columns are wall time and steps. ``--out`` appends one JSON
record per run (with each run's summary entries) to a file, so an interrupted campaign keeps
what it finished; ``--runs DIR`` keeps the run folders (to resume or plot them).
``--explicit-safety S`` adds explicit runs at ``S`` times the stable step (the reference
runs at the default 0.9), compared with the reference like the adaptive runs: how much the
reference itself moves with its step. ``--halving FILES`` runs nothing and prints, for every
adaptive record whose case also ran at half its tolerance, how much that moved each bulk
slip.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import skfric
from skfric.presets import preset

#: Named cases of the accuracy study: block and pressure (the preset's other values);
#: "small" is the block of ``tests/conftest.py small_params`` (H/4, the rod one cell wide).
CASES = {
    "small": dict(W=1.0, dx=0.25, rod_side=0.25),
    "default": dict(),
    "L1_W1_P0.004": dict(W=1.0, p_ext=0.004),
    "L1_W1_P0.012": dict(W=1.0, p_ext=0.012),
    "L4_W1_P0.006": dict(L=4.0, W=1.0),
    "L0.5_W0.5_P0.006": dict(L=0.5, W=0.5),
}


def bulk_events(summary: dict) -> list[dict]:
    """``mu_m``, ``U_peak``, ``area_c``, ``area_c_crossing`` and ``ratio_min`` of each bulk
    event of a run."""
    return [{k: e[k] for k in ("mu_m", "U_peak", "area_c", "area_c_crossing", "ratio_min")}
            for e in summary["events"] if e["bulk"]]


def run_case(name: str, integrator: str, tol: float | None, u_end: float,
             dx: float | None, runs: Path | None, safety: float | None = None,
             record_du: float | None = None) -> dict:
    """One run; its figures as a JSON-ready record (``safety``: the explicit step as a
    fraction of the stable one, ``record_du``: U between records; None for the defaults)."""
    case = dict(CASES[name])
    dx = case.pop("dx", 0.1) if dx is None else dx
    rod_side = case.pop("rod_side", None)
    # the mesh and the rod change together (the preset's rod, 0.1 H, needs dx <= 0.1 H)
    # the 2023 text's values, as every record of docs/performance.md
    params = preset("iwashita2023", **case, u_end=u_end).replace(
        geometry__dx=dx, loading__rod_side=rod_side, numerics__relax="static",
        numerics__record_du=record_du)
    if integrator == "adaptive":
        params = params.replace(numerics__integrator="adaptive", numerics__tol=tol)
    if safety is not None:
        params = params.replace(numerics__safety=safety)
    dx = params.geometry.dx
    label = (f"{integrator}{tol or ''}" + ("" if safety is None else f"_safety{safety:g}")
             + ("" if record_du is None else f"_records{record_du:g}"))
    out = None if runs is None else runs / f"{name}_dx{dx:g}_{label}"
    t0 = time.perf_counter()
    result = skfric.Simulation(params).run(out=out, threads=1)
    s = result.summary
    return {"case": name, "dx": dx, "u_end": u_end, "integrator": integrator, "tol": tol,
            "wall_s": time.perf_counter() - t0, "steps": s["steps"],
            "bulk": bulk_events(s), "integrator_stats": s["integrator_stats"],
            "status": s["status"], "safety": params.numerics.safety, "record_du": record_du}


def compare(record: dict, reference: dict | None) -> str:
    """One line of the table per bulk event, deviations against ``reference``."""
    lines = []
    setting = record["tol"] or _safety_label(record)
    for k, ev in enumerate(record["bulk"]):
        text = (f"{record['case']:>18} {record['integrator']:>9} {setting:>7} "
                f"#{k + 1}  mu_M {ev['mu_m']:.4f}  U {ev['U_peak']:.5f}  "
                f"A_c/A0 {ev['area_c']:.3f}  min {ev['ratio_min']:.4f}")
        if ev.get("area_c_crossing") is not None:
            text += f"  A_c/A0 at v_quasi {ev['area_c_crossing']:.3f}"
        if reference is not None and k < len(reference["bulk"]):
            ref = reference["bulk"][k]
            text += (f"   d mu_M {100 * (ev['mu_m'] / ref['mu_m'] - 1):+.2f} %"
                     f"  d U {100 * (ev['U_peak'] / ref['U_peak'] - 1):+.2f} %"
                     f"  d A_c {ev['area_c'] - ref['area_c']:+.3f}"
                     f"  d min {ev['ratio_min'] - ref['ratio_min']:+.4f}")
            crossing = (ev.get("area_c_crossing"), ref.get("area_c_crossing"))
            if None not in crossing:  # records before it, or no crossing of v_quasi
                text += f"  d A_c at v_quasi {crossing[0] - crossing[1]:+.3f}"
        lines.append(text)
    speed = "" if reference is None else f"  ({reference['wall_s'] / record['wall_s']:.1f}x)"
    lines.append(f"{record['case']:>18} {record['integrator']:>9} {setting:>7} "
                 f"wall {record['wall_s']:.1f} s{speed}, {record['steps']} steps, "
                 f"{len(record['bulk'])} bulk events")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", nargs="+", default=["default"], choices=sorted(CASES))
    ap.add_argument("--tol", nargs="*", type=float,
                    default=[skfric.Numerics().tol], help="adaptive tolerances")
    ap.add_argument("--explicit-safety", nargs="*", type=float, default=[],
                    help="explicit runs at these fractions of the stable step, compared "
                         "with the reference")
    ap.add_argument("--u-end", type=float, default=0.07)
    ap.add_argument("--record-du", type=float, default=None,
                    help="U between records (default dx/5000; A_c/A_0 wants ~dx/100000)")
    ap.add_argument("--dx", type=float, default=None,
                    help="cube side (default: the case's, else 0.1)")
    ap.add_argument("--skip-explicit", action="store_true",
                    help="only the adaptive runs (deviations from --reference, if given)")
    ap.add_argument("--reference", nargs="+", type=Path, default=[],
                    help="JSON lines files of earlier runs (--out): with --skip-explicit, "
                         "their explicit record of the same case, dx and u_end is the "
                         "reference")
    ap.add_argument("--out", type=Path, help="JSON lines file to append the records to")
    ap.add_argument("--runs", type=Path, help="folder for the run folders")
    ap.add_argument("--show", nargs="+", type=Path, default=[],
                    help="run nothing: print the adaptive records of these JSON lines files "
                         "against --reference")
    ap.add_argument("--halving", nargs="+", type=Path, default=[],
                    help="run nothing: print how halving the tolerance moved the bulk slips "
                         "of the adaptive records of these JSON lines files")
    ap.add_argument("--reference-safety", type=float,
                    help="with --show: the reference is the explicit record at this "
                         "fraction of the stable step (default: the default step)")
    a = ap.parse_args(argv)
    earlier = _records(a.reference)
    if a.halving:
        for line in halvings(_records(a.halving)):
            print(line)
        return
    if a.show:
        for record in _records(a.show):
            if record["integrator"] == "adaptive" or _safety_label(record):
                print(compare(record, _reference(earlier, record["case"], record["dx"],
                                                 record["u_end"], a.reference_safety,
                                                 record.get("record_du"))))
        return
    for name in a.case:
        reference = None
        if a.skip_explicit:
            dx = a.dx if a.dx is not None else CASES[name].get("dx", 0.1)
            reference = _reference(earlier, name, dx, a.u_end, record_du=a.record_du)
        else:
            reference = run_case(name, "explicit", None, a.u_end, a.dx, a.runs,
                                 record_du=a.record_du)
            _emit(reference, None, a.out)
        for safety in a.explicit_safety:
            _emit(run_case(name, "explicit", None, a.u_end, a.dx, a.runs, safety,
                           a.record_du), reference,
                  a.out)
        for tol in a.tol:
            _emit(run_case(name, "adaptive", tol, a.u_end, a.dx, a.runs,
                           record_du=a.record_du), reference, a.out)


def halvings(records: list[dict]) -> list[str]:
    """For each adaptive record (the last of its case, dx, U and tolerance) whose case also
    ran at half the tolerance: the change of each bulk slip's ``mu_M`` (%) and ``A_c/A_0``
    from the tolerance to its half."""
    runs = {}
    for r in records:
        if r["integrator"] == "adaptive":
            runs[(r["case"], r["dx"], r["u_end"], r["tol"])] = r
    lines = []
    for case, dx, u_end, tol in sorted(runs, key=lambda key: (key[0], -key[3])):
        coarse = runs[(case, dx, u_end, tol)]
        fine = next((r for key, r in runs.items() if key[:3] == (case, dx, u_end)
                     and math.isclose(key[3], tol / 2, rel_tol=1e-9)), None)
        if fine is None:
            continue
        pairs = list(zip(coarse["bulk"], fine["bulk"]))
        d_mu = ", ".join(f"{100 * (f['mu_m'] / c['mu_m'] - 1):+.2f}" for c, f in pairs)
        d_area = ", ".join(f"{f['area_c'] - c['area_c']:+.3f}" for c, f in pairs)
        lines.append(f"{case:>18} tol {tol:g} -> {tol / 2:g}: d mu_M {d_mu} %   "
                     f"d A_c/A0 {d_area}   steps {coarse['steps']} -> {fine['steps']}"
                     + ("" if len(coarse["bulk"]) == len(fine["bulk"]) else
                        f"   ({len(coarse['bulk'])} and {len(fine['bulk'])} bulk slips)"))
    return lines


def _records(paths: list[Path]) -> list[dict]:
    return [json.loads(line) for path in paths for line in open(path) if line.strip()]


def _reference(records: list[dict], name: str, dx: float, u_end: float,
               safety: float | None = None, record_du: float | None = None) -> dict | None:
    """The last explicit record of the case at ``dx`` to ``u_end`` at ``safety`` times the
    stable step, with records ``record_du`` apart (None: the defaults), None if there is
    none."""
    wanted = skfric.Numerics().safety if safety is None else safety
    found = [r for r in records if r["integrator"] == "explicit" and r["case"] == name
             and r["dx"] == dx and r["u_end"] == u_end and _step_of(r) == wanted
             and r.get("record_du") == record_du]
    return found[-1] if found else None


def _step_of(record: dict) -> float:
    """The record's step as a fraction of the stable one (records made before
    ``--explicit-safety`` carry none: the default)."""
    return record.get("safety") or skfric.Numerics().safety


def _safety_label(record: dict) -> str:
    """``s0.45`` for an explicit record at a step other than the default, else ``""``."""
    if record["integrator"] != "explicit" or _step_of(record) == skfric.Numerics().safety:
        return ""
    return f"s{_step_of(record):g}"


def _emit(record: dict, reference: dict | None, out: Path | None) -> None:
    print(compare(record, reference), flush=True)
    if out is not None:
        with open(out, "a") as fh:
            fh.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main()

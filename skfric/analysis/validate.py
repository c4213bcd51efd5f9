"""The validation runs of docs/analysis.md: 1D simulators against eqs. (4)+(6) and (11)+(6).

``python -m skfric.analysis.validate [--table] [--convergence] [--cycles] [--json PATH]``
prints Markdown tables (values, relative errors, wall time per run). The slow tests
(``tests/test_analysis_slow.py``) run the same cases through :func:`validation_row`.
"""

from __future__ import annotations

import argparse
import json
import time

from . import models, otsuki2013, sim1d
from .common import PAPER

#: The acceptance cases: (model, size, P_ext).
ACCEPTANCE = ([("large-l", L, p) for L in (2.0, 4.0, 8.0) for p in (0.004, 0.012, 0.02)]
              + [("large-w", 4.0, p) for p in (0.004, 0.012, 0.02)])

#: Convergence cases: the large-L first cycle depends on L only through A_0 = L W (the
#: precursor never reaches the far end), so L = 2 stands for all lengths.
CONVERGENCE = ([("large-l", 2.0, p) for p in (0.004, 0.012, 0.02)]
               + [("large-w", 4.0, p) for p in (0.004, 0.012, 0.02)])


def validation_row(model: str, size: float, p_ext: float, dx: float = 1 / 40, *,
             safety: float = 0.5, alpha: float | None = None, n_events: int = 1,
             params=PAPER) -> dict:
    """One 1D run and its theory, as a JSON-ready row."""
    mod = models.model(model)
    if alpha is None:
        alpha = models.default_alpha(model)
    t0 = time.perf_counter()
    run = sim1d.run_model(model, p_ext, size, alpha, dx=dx, params=params, safety=safety,
                          n_events=n_events)
    wall = time.perf_counter() - t0
    a_th = float(mod.critical_area(p_ext, size, alpha, params))
    mu_th = float(mod.mu_m(p_ext, size, alpha, params))
    e = run.first
    bulk = run.first_bulk
    row = {
        "model": model, "size": size, "p_ext": p_ext, "alpha": alpha, "dx": run.chain.ds,
        "dt": run.dt, "safety": safety, "steps": run.steps, "wall_s": wall,
        "kernel_s": run.wall_s,
        "area_c_theory": a_th, "mu_m_theory": mu_th,
        "area_c": e.area_c, "area_c_slow": e.area_c_slow, "mu_m": e.mu_m,
        "err_area_c": e.area_c / a_th - 1, "err_area_c_slow": e.area_c_slow / a_th - 1,
        "err_mu_m": e.mu_m / mu_th - 1, "onset_u": e.onset_u,
        "bulk": e.bulk, "max_area": e.max_area,
        "mu_m_first_bulk": None if bulk is None else bulk.mu_m,
        "onset_u_theory": float(mod.critical_displacement(p_ext, size, alpha, params))
        if hasattr(mod, "critical_displacement") else None,
        "cycles_mu_m": [ev.mu_m for ev in run.events],
        "cycles_area_c_slow": [ev.area_c_slow for ev in run.events],
        "cycles_ratio_after": [ev.ratio_after for ev in run.events],
        "cycles_bulk": [ev.bulk for ev in run.events],
    }
    if model == "otsuki2013":
        row["mu_m_force_balance"] = float(otsuki2013.mu_m_force_balance(p_ext, size, alpha,
                                                                        params))
    return row


def table(rows: list[dict]) -> str:
    """Markdown table of :func:`validation_row` rows."""
    head = ("| model | size | P_ext | dx | dt | A_c/A_0 theory | sim (v<=v_c) | err | "
            "sim (v<=3V_rod) | err | mu_M theory | sim, first event | err | first event | "
            "sim, first bulk | steps | wall s |")
    lines = [head, "|" + "---|" * 17]
    for r in rows:
        kind = "bulk" if r["bulk"] else f"arrested at A/A_0 = {r['max_area']:.2f}"
        bulk = r["mu_m_first_bulk"]
        lines.append(
            f"| {r['model']} | {r['size']:g} | {r['p_ext']:g} | 1/{1 / r['dx']:.0f} | "
            f"{r['dt']:.3g} | {r['area_c_theory']:.4f} | {r['area_c']:.4f} | "
            f"{100 * r['err_area_c']:+.1f} % | {r['area_c_slow']:.4f} | "
            f"{100 * r['err_area_c_slow']:+.1f} % | {r['mu_m_theory']:.4f} | {r['mu_m']:.4f} | "
            f"{100 * r['err_mu_m']:+.2f} % | {kind} | "
            f"{'none yet' if bulk is None else f'{bulk:.4f}'} | {r['steps']:.3g} | "
            f"{r['wall_s']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skfric.analysis.validate")
    ap.add_argument("--table", action="store_true", help="acceptance cases at dx = 1/40")
    ap.add_argument("--convergence", action="store_true",
                    help="convergence cases at dx = 1/20, 1/40, 1/80 and dt/2 at 1/40")
    ap.add_argument("--cycles", action="store_true",
                    help="stationary stick-slip cycles (8 events) of two cases")
    ap.add_argument("--otsuki", action="store_true", help="2013 model cases at dx = 1/40")
    ap.add_argument("--json", default=None, help="also write all rows to this JSON file")
    args = ap.parse_args(argv)
    rows = {}
    if args.table:
        rows["table"] = [validation_row(*c) for c in ACCEPTANCE]
        print("## dx = H/40\n\n" + table(rows["table"]) + "\n", flush=True)
    if args.convergence:
        rows["convergence"] = []
        for c in CONVERGENCE:
            for dx, safety in ((1 / 20, 0.5), (1 / 40, 0.5), (1 / 40, 0.25), (1 / 80, 0.5)):
                rows["convergence"].append(validation_row(*c, dx=dx, safety=safety))
                print(table(rows["convergence"][-1:]).splitlines()[-1], flush=True)
    if args.cycles:
        rows["cycles"] = [validation_row("large-l", 4.0, 0.012, n_events=8),
                          validation_row("large-w", 4.0, 0.012, n_events=8)]
        for r in rows["cycles"]:
            print(r["model"], "mu_M per cycle", [round(x, 4) for x in r["cycles_mu_m"]],
                  "A_c(3V)", [round(x, 4) for x in r["cycles_area_c_slow"]],
                  "F_T/F_N after", [round(x, 4) for x in r["cycles_ratio_after"]], flush=True)
    if args.otsuki:
        rows["otsuki"] = [validation_row("otsuki2013", L, p) for L in (1.0, 2.0, 4.0)
                          for p in (0.004, 0.012, 0.02)]
        for r in rows["otsuki"]:
            print(f"| {r['size']:g} | {r['p_ext']:g} | {r['area_c_theory']:.4f} | "
                  f"{r['area_c_slow']:.4f} | {r['area_c']:.4f} | {r['mu_m_theory']:.4f} | "
                  f"{r['mu_m_force_balance']:.4f} | {r['mu_m']:.4f} | {r['wall_s']:.1f} |",
                  flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

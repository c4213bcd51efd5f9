"""``skfric theory``: the simplified-model predictions, and optionally 1D runs beside them.

The models live in :mod:`skfric.analysis`; this module only reads the flags and prints or
plots what the models give.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from ..analysis import otsuki2013
from ..analysis.common import CORRECTED, PAPER
from ..analysis.models import ALPHA, MODELS
from ..presets import DEFAULT_PRESET
from .arglist import ListArg

#: The flag (``args`` attribute) holding each model's thickness parameter.
_ALPHA_FLAG = {"large-l": "alpha_a", "large-w": "alpha_b", "otsuki2013": "alpha_2013"}
_PARAMS = {"iwashita2023-corrected": CORRECTED, "iwashita2023": PAPER}

#: Rod displacement at which a 1D run beside the theory stops without its events. The first
#: event of the paper's cases comes at U/H ~ 0.01-0.05; the large-W chain at W/H = 2,
#: P_ext/E = 0.001 with the corrected set slides steadily below v_c and never makes one (a
#: 1D run to U = 0.5 takes 2.6 s there).
SIMULATE_U_END = 0.5


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``theory`` subcommand to an argparse ``subparsers`` object; return it."""
    p = subparsers.add_parser(
        "theory", help="simplified-model theory: A_c/A_0 and mu_M (and 1D runs)",
        description="Critical precursor area A_c/A_0 and macroscopic static friction "
        "coefficient mu_M of the paper's simplified models: exact (implicit equation / closed "
        "form) and the printed small-area asymptotics. large-l: eqs. (4)-(7); large-w: eqs. "
        "(11)-(13); otsuki2013: Supplementary Note 3. Dimensionless (H = rho = E = 1). "
        "With --simulate, also the 1D simulator of the model.")
    model = p.add_argument_group("model")
    model.add_argument("--model", choices=tuple(MODELS), default="large-l",
                       help="which simplified model (default large-l)")
    model.add_argument("--L", type=float, default=4.0,
                       help="block length L/H (large-l, otsuki2013; default 4)")
    model.add_argument("--W", type=float, default=4.0,
                       help="block width W/H (large-w; default 4)")
    model.add_argument("--p-ext", action=ListArg, kind=float, default=[0.012],
                       help="external pressure(s) P_ext/E, a list: spaces or commas "
                            "(default 0.012)")
    model.add_argument("--alpha-a", type=float, default=ALPHA["large-l"],
                       help=f"alpha_A of the large-L model (default {ALPHA['large-l']:g}, the "
                            "paper's)")
    model.add_argument("--alpha-b", type=float, default=ALPHA["large-w"],
                       help=f"alpha_B of the large-W model (default {ALPHA['large-w']:g}, the "
                            "paper's)")
    model.add_argument("--alpha-2013", type=float, default=ALPHA["otsuki2013"],
                       help="alpha of the otsuki2013 model (default "
                            f"{ALPHA['otsuki2013']:g}, the paper's)")
    model.add_argument("--preset", choices=tuple(_PARAMS), default=DEFAULT_PRESET,
                       help=f"material and friction parameters (default {DEFAULT_PRESET}, "
                            "the values of the paper's data; iwashita2023: as printed in "
                            "its Methods)")
    sim = p.add_argument_group("1D simulation beside the theory")
    sim.add_argument("--simulate", action="store_true",
                     help="also run the 1D simulator of the model and print it side by side")
    sim.add_argument("--dx", type=float, default=1.0 / 40.0,
                     help="1D element length for --simulate (default 1/40)")
    sim.add_argument("--stop-after-events", type=int, default=1, metavar="N",
                     help="with --simulate, stop once N slip events (bulk or arrested) are "
                          "over (default 1)")
    sim.add_argument("--u-end", type=float, default=SIMULATE_U_END, metavar="U",
                     help="with --simulate, stop at this rod displacement U/H if the events "
                          f"are not over by then (default {SIMULATE_U_END:g}: a chain that "
                          "slides steadily never makes one)")
    out = p.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print JSON instead of a table")
    out.add_argument("--plot", default=None, metavar="FILE",
                     help="write a figure of the model's curves (PNG/PDF/SVG) to FILE")
    out.add_argument("--paper-figure", default=None, metavar="FILE",
                     help="write the theory lines of the paper's Figs. 2(b,c) and 3(c,d) "
                          "(large-L and large-W models, L/H and W/H in 1, 2, 4, 8; with "
                          "--alpha-a and --alpha-b) to FILE")
    return p


def predict(model: str, p_ext, size: float, alpha: float, params=PAPER) -> list[dict]:
    """The theory numbers printed by the command, one dict per pressure."""
    mod = MODELS[model]
    rows = []
    for p in np.atleast_1d(p_ext):
        p = float(p)
        raw = float(mod.critical_area(p, size, alpha, params, clip=False))
        row = {
            "model": model, "size": size, "p_ext": p, "alpha": alpha,
            "area_c": float(mod.critical_area(p, size, alpha, params)),
            "area_c_unclipped": raw,
            "whole_interface_slips": raw > 1.0,
            "area_c_asymptotic": float(mod.critical_area_asymptotic(p, size, alpha, params)),
            "mu_m": float(mod.mu_m(p, size, alpha, params)),
            "mu_m_asymptotic": float(mod.mu_m_asymptotic(p, size, alpha, params)),
        }
        if model == "otsuki2013":
            row["area_c_limit"] = float(otsuki2013.critical_area_limit(p, size, alpha, params))
            row["mu_m_force_balance"] = float(otsuki2013.mu_m_force_balance(p, size, alpha,
                                                                            params))
        rows.append(row)
    return rows


def _simulate(model, p, size, alpha, params, dx, n_events, u_end):
    from ..analysis import sim1d

    t0 = time.perf_counter()
    run = sim1d.run_model(model, p, size, alpha, dx=dx, params=params, n_events=n_events,
                          u_end=u_end)
    wall = time.perf_counter() - t0
    out = {"sim_wall_s": wall, "sim_steps": run.steps, "sim_dt": run.dt,
           "sim_stopped": run.stopped}
    if run.events:
        e = run.events[0]
        out.update(sim_area_c=e.area_c, sim_area_c_slow=e.area_c_slow, sim_mu_m=e.mu_m,
                   sim_onset_u=e.onset_u, sim_bulk=e.bulk, sim_max_area=e.max_area,
                   sim_mu_m_cycles=[ev.mu_m for ev in run.events],
                   sim_bulk_cycles=[ev.bulk for ev in run.events])
        bulk = run.first_bulk
        out["sim_mu_m_first_bulk"] = None if bulk is None else bulk.mu_m
    return out


def _table(rows, simulate) -> str:
    head = ["P_ext", "A_c/A_0", "asympt.", "mu_M", "asympt."]
    extra = "otsuki2013" == rows[0]["model"]
    if extra:
        head += ["A_c limit", "mu_M force bal."]
    if simulate:
        head += ["sim A_c (v<=v_c)", "sim A_c (v<=3V)", "sim mu_M", "1st event",
                 "sim mu_M 1st bulk", "wall s"]
    lines = ["  ".join(f"{h:>16}" for h in head)]
    for r in rows:
        vals = [f"{r['p_ext']:.4g}", f"{r['area_c']:.5f}" + ("*" if r["whole_interface_slips"]
                                                            else ""),
                f"{r['area_c_asymptotic']:.5f}", f"{r['mu_m']:.5f}",
                f"{r['mu_m_asymptotic']:.5f}"]
        if extra:
            vals += [f"{r['area_c_limit']:.5f}", f"{r['mu_m_force_balance']:.5f}"]
        if simulate:
            if "sim_mu_m" in r:
                bulk = r["sim_mu_m_first_bulk"]
                kind = "bulk" if r["sim_bulk"] else f"arrested {r['sim_max_area']:.2f}"
                vals += [f"{r['sim_area_c']:.5f}", f"{r['sim_area_c_slow']:.5f}",
                         f"{r['sim_mu_m']:.5f}", kind,
                         "none yet" if bulk is None else f"{bulk:.5f}",
                         f"{r['sim_wall_s']:.1f}"]
            else:
                vals += ["no slip", "", "", "", "", f"{r['sim_wall_s']:.1f}"]
        lines.append("  ".join(f"{v:>16}" for v in vals))
    if simulate and any(not r.get("sim_bulk", True) for r in rows):
        lines.append("arrested A: the first event stopped at slip area A/A_0 = A; 'sim mu_M "
                     "1st bulk' is that of the first event that slid the whole interface "
                     "(more events: --stop-after-events).")
    if any(r["whole_interface_slips"] for r in rows):
        lines.append("* A_c/A_0 > 1 from the equation: the whole interface slips "
                     "quasi-statically; clipped to 1, mu_M = mu_S.")
    return "\n".join(lines)


def _check(args) -> None:
    """Refuse thickness parameters and event counts outside their ranges."""
    for name in _ALPHA_FLAG.values():
        value = getattr(args, name)
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"--{name.replace('_', '-')} = {value:g} is outside the allowed "
                             "range (0, inf)")
    if args.stop_after_events < 1:
        raise ValueError(f"--stop-after-events = {args.stop_after_events} is outside the "
                         "allowed range: integers >= 1")
    if not (np.isfinite(args.u_end) and args.u_end > 0):
        raise ValueError(f"--u-end = {args.u_end:g} is outside the allowed range (0, inf)")


def _plots(args, rows, size: float, alpha: float, params) -> list[str]:
    """Write the figures that ``--plot`` and ``--paper-figure`` ask for; return their paths."""
    from ..analysis.plots import model_figure, theory_figure
    written = []
    if args.plot:
        sizes = sorted({1.0, 2.0, 4.0, 8.0, float(size)})
        marks = [(r["p_ext"], size, r["sim_mu_m"], r["sim_area_c_slow"])
                 for r in rows if "sim_mu_m" in r]
        model_figure(args.model, args.plot, alpha=alpha, sizes=sizes, params=params,
                     marks=marks)
        written.append(args.plot)
    if args.paper_figure:
        theory_figure(args.paper_figure, alpha_a=args.alpha_a, alpha_b=args.alpha_b,
                      params=params)
        written.append(args.paper_figure)
    return written


def main(args) -> int:
    """Run ``skfric theory`` with parsed ``args``; return the exit status.

    Raises
    ------
    ValueError
        For a thickness parameter or event count outside its range.
    """
    _check(args)
    model, params = args.model, _PARAMS[args.preset]
    size = args.W if model == "large-w" else args.L
    alpha = getattr(args, _ALPHA_FLAG[model])
    rows = predict(model, args.p_ext, size, alpha, params)
    if args.simulate:
        for r in rows:
            r.update(_simulate(model, r["p_ext"], size, alpha, params, args.dx,
                               args.stop_after_events, args.u_end))
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        name = "W/H" if model == "large-w" else "L/H"
        print(f"skfric theory: model {model}, {name} = {size / params.H:g}, alpha = {alpha:g}, "
              f"preset {args.preset}")
        print(_table(rows, args.simulate))
    written = _plots(args, rows, size, alpha, params) if args.plot or args.paper_figure else []
    if not args.json:
        for path in written:
            print(f"wrote {path}")
    return 0

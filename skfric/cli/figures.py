"""``skfric figures --from DIR --out DIR``: every figure of the paper that stored runs allow.

``DIR`` is one result folder (``skfric run --out``) or a folder holding many (searched
recursively for ``summary.json``). Written to ``--out``:

* per run (``<run>`` = its folder relative to ``--from``, ``/`` -> ``__``):
  ``fig2a_<run>`` (``F_T/F_N`` against ``U``) and ``fig3b_<run>`` (``A/A_0`` against ``U``);
  with interface snapshots also ``fig3a_<run>`` (slip maps at ``U_1..U_4``), ``fig5_<run>``
  (``sigma_fric/p`` maps) and ``figS1_<run>`` (``L > W``), ``figS2_<run>`` (``W > L``) or
  ``figS12_<run>`` (``L = W``): the slip, ``sigma_fric/p`` and ``p`` maps at ``U_3``;
* per case run at several mesh sizes (runs that differ in ``dx`` alone): ``fig2a_dx_<run>``
  (``F_T/F_N`` against ``U`` of each, ``<run>`` its coarsest);
* over all runs of one physics family (same material, law, ``V_rod``, ``dx``): ``fig2b``,
  ``fig3c``, ``figS3`` (runs with ``W/H = 1``), ``fig2c``, ``fig3d`` (``L/H = 1``), ``fig4``
  and ``cycles`` (``mu_M`` of every bulk slip, one panel per pressure; all); with several
  families, ``_f<k>`` is appended;
* with ``--pyvista``: ``map_<run>_<field>.png`` (off-screen pyvista) and, with ``--animate``,
  ``anim_<run>.gif`` (runs with at least two snapshots);
* a folder with ``summary.json`` but no ``timeseries.npz`` (a campaign's kept case,
  ``benchmarks/keep_campaign.py``) counts in the collective figures and ``runs.csv`` with
  the events its run recorded; it has no figures of its own;
* ``runs.csv`` (the measured ``mu_M`` and ``A_c/A_0`` of every run) and ``figures.json``
  (every file written, and for runs without snapshots the ``--snapshot-u`` values that would
  give their maps: ``U_1..U_4`` of the last bulk cycle).

Every figure comes as PNG and PDF (``--formats``).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from .. import events as ev
from .. import figures as F
from ..analysis.large_l import ALPHA_A
from ..analysis.large_w import ALPHA_B
from ..checkpoint import comparable
from ..params import record_du_of
from ..results import Result
from .arglist import ListArg


#: Default most frames of an animation (``--animate-every`` chosen to stay below).
MAX_FRAMES = 200


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``figures`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "figures", help="make the paper's figures from stored runs",
        description="Build every figure of the paper that the stored runs allow (Figs. 2-5, "
                    "Supplementary Figs. S1-S3), with the theory lines; see docs "
                    "'Reproducing the paper'.")
    io = p.add_argument_group("input and output")
    io.add_argument("--from", dest="source", type=Path, nargs="+", required=True,
                    metavar="SOURCE",
                    help="a result folder, a sweep folder, or a folder of result folders "
                         "(searched recursively); several: their runs together, each tagged "
                         "with its source's name")
    io.add_argument("--out", type=Path, required=True, help="folder for the figures")
    io.add_argument("--formats", action=ListArg, kind=str, default=list(F.FORMATS),
                    help="file formats among png, pdf, svg, a list: spaces or commas "
                         "(default: png pdf)")
    theory = p.add_argument_group("theory lines and event analysis")
    theory.add_argument("--alpha-a", type=float, default=ALPHA_A,
                        help=f"alpha_A of the large-L theory lines (default {ALPHA_A:g})")
    theory.add_argument("--alpha-b", type=float, default=ALPHA_B,
                        help=f"alpha_B of the large-W theory lines (default {ALPHA_B:g})")
    theory.add_argument("--alpha-2013", type=_alpha_or_fit, default=F.ALPHA_2013,
                        metavar="ALPHA|fit",
                        help=f"alpha of the 2013 model in Fig. S3 (default {F.ALPHA_2013:g}, "
                             "the paper's), or 'fit': least squares to mu_M of the L/H = 2, "
                             "W/H = 1 runs at P_ext/E > 0.01, as the paper chose it, "
                             "reported in figures.json")
    theory.add_argument("--drop", type=float, default=None,
                        help="smallest F_T/F_N fall that makes an event (default: the run's)")
    render = p.add_argument_group("pyvista renderings")
    render.add_argument("--pyvista", action="store_true",
                        help="also render the interface maps with pyvista (off-screen)")
    render.add_argument("--animate", action="store_true",
                        help="with --pyvista: an animated GIF of the interface per run")
    render.add_argument("--animate-every", type=int, default=None, metavar="N",
                        help="use every N-th snapshot in the animation (default: at most "
                             f"{MAX_FRAMES} frames)")
    return p


def find_runs(source: Path) -> list[Path]:
    """Result folders under ``source``: itself, the completed cases of a sweep (``source`` is
    a sweep folder or its ``sweep.csv``), or every folder below with a summary.json (with
    or without its series: see :func:`build`)."""
    source = Path(source)
    table = source if source.suffix == ".csv" else source / "sweep.csv"
    if table.is_file():
        from ..sweep import read_table
        runs = [table.parent / row["folder"] for row in read_table(table)
                if row["status"] == "completed"]
        if not runs:
            raise ValueError(f"--from {str(source)!r}: the sweep has no completed case yet")
        return runs
    if not source.is_dir():
        raise ValueError(f"--from {str(source)!r} is not a folder")
    if (source / "summary.json").exists():
        return [source]
    # os.walk follows linked folders (a folder of links to runs is a handy collection)
    runs = sorted(Path(root) for root, _, names in os.walk(source, followlinks=True)
                  if "summary.json" in names)
    if not runs:
        raise ValueError(f"--from {str(source)!r} holds no result folder (summary.json)")
    return runs


def _tag(run: Path, source: Path) -> str:
    base = source.parent if source.is_file() else source
    rel = run.relative_to(base) if run != base else Path(run.name)
    parts = rel.parts[1:] if (base / "sweep.csv").is_file() and rel.parts[:1] == ("cases",) \
        else rel.parts
    return "__".join(parts) or run.name


def _source_names(sources: list[Path]) -> list[str]:
    """A name per source: its folder's name, with as many of the folders above it as make
    the names differ (``h10-rod__cases__a`` and ``h20-rod__cases__a`` for two ``a``)."""
    parts = [Path(s).resolve().parts for s in sources]
    for depth in range(1, max(len(p) for p in parts) + 1):
        names = ["__".join(p[-depth:]) for p in parts]
        if len(set(names)) == len(names):
            return names
    return [f"{name}_{k}" for k, name in enumerate(names)]  # the same folder given twice


def _tagged_runs(sources: list[Path]) -> list[tuple[Path, str]]:
    """``(run folder, tag)`` of every run under the sources, each run once."""
    runs, seen = [], set()
    for source, name in zip(sources, _source_names(sources)):
        for run in find_runs(source):
            if run.resolve() in seen:
                continue
            seen.add(run.resolve())
            tag = _tag(run, source)
            runs.append((run, f"{name}__{tag}" if len(sources) > 1 else tag))
    return runs


def _suffix_s12(point: F.RunPoint) -> str:
    if point.L > point.W * (1 + 1e-9):
        return "figS1"
    if point.W > point.L * (1 + 1e-9):
        return "figS2"
    return "figS12"


def _alpha_or_fit(text: str):
    if text == "fit":
        return text
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} is outside the allowed range: > 0, or 'fit'")
    return value


def build(source: Path, out: Path, formats=F.FORMATS, alpha_a: float = ALPHA_A,
          alpha_b: float = ALPHA_B, alpha_2013: float | str = F.ALPHA_2013,
          drop: float | None = None, pyvista: bool = False, animate: bool = False,
          animate_every: int | None = None, log=print) -> dict:
    """Make every figure the runs under ``source`` allow; return the manifest.

    Parameters
    ----------
    source : path or sequence of paths
        Where the runs are (:func:`find_runs`); with several, each run's tag starts with
        its source's folder name.
    out : path
    formats : sequence of str
    alpha_a, alpha_b : float
        Thickness parameters of the theory lines.
    alpha_2013 : float or "fit"
        ``alpha`` of the 2013 model in Fig. S3; "fit": fitted as the paper did, to the
        ``L/H = 2``, ``W/H = 1`` runs at ``P_ext/E > 0.01``
        (:func:`skfric.figures.fit_alpha_2013`).
    drop : float or None
        Event threshold (None: each run's own).
    pyvista, animate : bool
        Also the pyvista maps / the animations.
    animate_every : int or None
        Snapshot stride of the animations; None keeps at most :data:`MAX_FRAMES` frames.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        ``files`` (list of str), ``runs`` (per run: tag, sizes, ``mu_M``, ``A_c/A_0``, ...),
        ``snapshot_suggestions`` (tag -> ``U_1..U_4``), ``alpha_2013`` (the value of
        Fig. S3, with ``fitted``, and when fitted the rms residual, the number of runs, of
        those where the model is clipped at mu_S, and ``at_bound``: the end of the search
        interval the fit stopped at, or None).
    """
    sources = [Path(source)] if isinstance(source, (str, Path)) else [Path(s) for s in source]
    runs = _tagged_runs(sources)
    out, formats = Path(out), tuple(formats)
    out.mkdir(parents=True, exist_ok=True)
    settings = {} if drop is None else {"drop": drop}
    render = dict(animate=animate, animate_every=animate_every) if pyvista else None
    files: list[Path] = []
    rows, suggestions, points, analysed = [], {}, [], []
    for run, tag in runs:
        if not (run / "timeseries.npz").is_file():
            point = _kept(run, tag, drop)
            points.append(point)
            rows.append(_kept_row(point, tag))
            log(f"{tag}: summary only, mu_M = {_fmt(point.mu_m)}, A_c/A_0 = "
                f"{_fmt(point.area_c)}" + ("" if point.stationary else " (not stationary)"))
            continue
        result = Result.load(run)
        analysis = ev.analyse(result, **settings)
        point = F.run_point(result, name=tag, **settings)
        targets = ev.snapshot_targets(analysis)
        files += _run_figures(result, analysis, point, out, tag, formats)
        if render is not None and F.snapshots(result):
            files += _renderings(result, targets.get("U3"), out, tag, **render)
        if targets and not _covered(result, targets):
            suggestions[tag] = _suggested_snapshots(result, targets)
        points.append(point)
        analysed.append((result, analysis, tag))
        rows.append(_analysed_row(result, analysis, point, tag))
        log(f"{tag}: {len(analysis.events)} events ({len(analysis.bulk)} bulk), mu_M = "
            f"{_fmt(point.mu_m)}, A_c/A_0 = {_fmt(point.area_c)}"
            + ("" if point.stationary else " (not stationary)"))
    files += _dx_figures(analysed, out, formats)
    alpha_2013 = _alpha_2013(points, alpha_2013, log)
    files += _family_figures(points, out, formats, alpha_a, alpha_b, alpha_2013)
    _write_csv(out / "runs.csv", rows)
    manifest = {"files": [str(f) for f in files], "runs": rows,
                "snapshot_suggestions": suggestions, "alpha_2013": alpha_2013}
    (out / "figures.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _run_figures(result, analysis, point, out: Path, tag: str, formats) -> list[Path]:
    """The figures of one run: Figs. 2(a) and 3(b); with snapshots Figs. 3(a), 5, S1/S2."""
    files = F.fig2a(result, out / f"fig2a_{tag}", formats, analysis=analysis,
                    title=f"{tag}: L/H={point.L / point.H:g}, W/H={point.W / point.H:g}, "
                          f"P_ext={point.p_ext:g}")
    files += F.fig3b(result, out / f"fig3b_{tag}", formats, analysis=analysis)
    if F.snapshots(result):
        files += F.fig3a(result, out / f"fig3a_{tag}", formats, analysis=analysis)
        files += F.fig5(result, out / f"fig5_{tag}", formats, analysis=analysis)
        files += F.fig_s12(result, out / f"{_suffix_s12(point)}_{tag}", formats,
                           analysis=analysis)
    return files


def _case_but_dx(params: dict) -> str:
    """What a run computes, but its mesh size: two runs with the same text are one case at
    two resolutions (the rod's defaults resolved, the extendable parameters left out)."""
    case = comparable(params)
    case["geometry"] = {k: v for k, v in case["geometry"].items() if k != "dx"}
    return json.dumps(case, sort_keys=True)


def _dx_figures(analysed, out: Path, formats) -> list[Path]:
    """``fig2a_dx_<tag>`` for every case run at several ``dx`` (``<tag>``: its coarsest run)."""
    cases: dict[str, list] = {}
    for run in analysed:
        cases.setdefault(_case_but_dx(run[0].summary["params"]), []).append(run)
    files = []
    for runs in cases.values():
        if len({r.summary["params"]["geometry"]["dx"] for r, _, _ in runs}) < 2:
            continue
        coarsest = max(runs, key=lambda run: run[0].summary["params"]["geometry"]["dx"])
        g, lo = (coarsest[0].summary["params"][k] for k in ("geometry", "loading"))
        files += F.fig2a_dx([r for r, _, _ in runs], out / f"fig2a_dx_{coarsest[2]}", formats,
                            analyses=[a for _, a, _ in runs],
                            title=f"L/H={g['L'] / g['H']:g}, W/H={g['W'] / g['H']:g}, "
                                  f"P_ext={lo['p_ext']:g}")
    return files


def _renderings(result, U3, out: Path, tag: str, animate: bool,
                animate_every: int | None) -> list[Path]:
    """pyvista maps of one run at ``U_3`` (the nearest snapshot) and its animation."""
    from .. import viz
    files = [viz.render_interface(result, out / f"map_{tag}_{field}.png", field=field, U=U3)
             for field in ("slip", "fric_over_p", "p")]
    n_snap = len(result.interface["U"])
    if animate and n_snap >= 2:
        every = animate_every or max(1, -(-n_snap // MAX_FRAMES))
        files.append(viz.animate_interface(result, out / f"anim_{tag}.gif", every=every))
    return files


def _suggested_snapshots(result, targets: dict) -> dict:
    """``--snapshot-u`` values that would give the maps at the instants ``targets``."""
    # a snapshot is taken at the first record with U >= the target: aim half a record
    # before the record of each instant
    half = 0.5 * record_du_of(result.summary["params"])
    return {k: u - half for k, u in targets.items()}


def _row(point, tag: str, U_end, n_events: int, n_bulk: int, n_cycles: int,
         mu_first) -> dict:
    """One run's line of ``runs.csv``: the point's numbers and the run's event counts."""
    return {"run": tag, "L/H": point.L / point.H, "W/H": point.W / point.H,
            "P_ext/E": point.p_ext / F._E(point), "dx/H": point.dx / point.H,
            "U_end": U_end, "n_events": n_events, "n_bulk": n_bulk,
            "mu_M": point.mu_m, "mu_M_std": point.mu_m_std,
            "A_c/A_0": point.area_c, "A_c/A_0_std": point.area_c_std,
            "stationary": point.stationary, "stationary_cycles": n_cycles,
            "mu_M_first": mu_first}


def _analysed_row(result, analysis, point, tag: str) -> dict:
    """The ``runs.csv`` line of a run analysed from its series."""
    st = analysis.stationary
    U = result.series["U"]
    return _row(point, tag, float(U[-1]) if len(U) else 0.0, len(analysis.events),
                len(analysis.bulk), len(st.cycles) if st else 0,
                analysis.events[0].mu_m if analysis.events else None)


def _kept(run: Path, tag: str, drop: float | None) -> F.RunPoint:
    """The point of a folder without its series, from the events its run recorded."""
    summary = json.loads((run / "summary.json").read_text())
    recorded = summary.get("event_settings", {}).get("drop")
    if drop is not None and drop != recorded:
        raise ValueError(f"--drop {drop:g}: {run} holds its summary alone, whose events were "
                         f"found with drop = {recorded!r}; leave --drop out, or keep its "
                         "timeseries.npz")
    return F.kept_point(summary, name=tag)


def _kept_row(point: F.RunPoint, tag: str) -> dict:
    """The ``runs.csv`` line of a folder without its series, from its recorded events."""
    s = point.result.summary
    events = s.get("events", [])
    return _row(point, tag, s.get("U_end"), len(events), sum(e["bulk"] for e in events),
                len(s.get("stationary_cycles") or []), events[0]["mu_m"] if events else None)


def _alpha_2013(points, asked, log) -> dict:
    """The 2013 model's alpha for Fig. S3: as asked, or fitted as the paper did it
    (:func:`skfric.figures.fit_alpha_2013`; the paper's value where no run qualifies)."""
    if asked != "fit":
        return {"alpha": asked, "fitted": False}
    fit = F.fit_alpha_2013(points)
    which = (f"L/H = {F.FIT_2013_L:g}, W/H = 1 run(s) of the paper's law at P_ext/E > "
             f"{F.FIT_2013_P_MIN:g}")
    if fit is None:
        log(f"--alpha-2013 fit: no {which}; Fig. S3 takes alpha = {F.ALPHA_2013:g}")
        return {"alpha": F.ALPHA_2013, "fitted": False}
    runs = f"{fit.residuals.size} {which}"
    how = (f"is the {fit.at_bound} end of the fit's search interval, and the residual still "
           f"falls beyond it: these {runs} do not determine alpha" if fit.at_bound
           else f"fitted to the {runs}")
    log(f"Fig. S3: alpha = {fit.alpha:.4g} {how} (rms residual of mu_M {fit.rms:.4f}; at "
        f"{fit.n_clipped} of them the model has the whole interface slip, mu_M = mu_S, and "
        "they do not move alpha)")
    return {"alpha": fit.alpha, "fitted": True, "rms": fit.rms, "runs": fit.residuals.size,
            "clipped": fit.n_clipped, "at_bound": fit.at_bound}


def _family_figures(points, out: Path, formats, alpha_a: float,
                    alpha_b: float, alpha_2013: dict) -> list[Path]:
    """Figs. 2(b,c), 3(c,d), 4, S3 and the bulk cycles over the runs of each physics family
    (``_f<k>`` appended when there are several); ``alpha_2013`` as :func:`_alpha_2013`
    gives it."""
    families = []  # by equality: a family may hold lists, which cannot be hashed
    for p in points:
        if p.family not in families:
            families.append(p.family)
    files = []
    for k, fam in enumerate(families):
        sel = [p for p in points if p.family == fam]
        sfx = "" if len(families) == 1 else f"_f{k}"
        files += F.fig2b(sel, out / f"fig2b{sfx}", formats, alpha=alpha_a)
        files += F.fig2c(sel, out / f"fig2c{sfx}", formats, alpha=alpha_b)
        files += F.fig3c(sel, out / f"fig3c{sfx}", formats, alpha=alpha_a)
        files += F.fig3d(sel, out / f"fig3d{sfx}", formats, alpha=alpha_b)
        files += F.fig4(sel, out / f"fig4{sfx}", formats)
        files += F.fig_cycles(sel, out / f"cycles{sfx}", formats)
        files += F.fig_s3(sel, out / f"figS3{sfx}", formats, alpha_a=alpha_a,
                          alpha_2013=alpha_2013["alpha"],
                          alpha_at_bound=alpha_2013.get("at_bound"))
    return files


def _covered(result, targets) -> bool:
    """Whether every target (the U of a record) has its own snapshot: one within half a
    record. A neighbouring record is not enough, since a precursor burst can grow and
    arrest within a few records."""
    snap = F.snapshots(result)
    if not snap:
        return False
    import numpy as np
    U = np.asarray(snap["U"])
    du = record_du_of(result.summary["params"])
    return all(np.min(np.abs(U - u)) <= 0.5 * du for u in targets.values())


def _fmt(x) -> str:
    return "none" if x is None else f"{x:.4f}"


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        path.write_text("")
        return
    keys = list(rows[0])
    lines = [",".join(keys)]
    for r in rows:
        lines.append(",".join("" if r[k] is None else str(r[k]) for k in keys))
    path.write_text("\n".join(lines) + "\n")


def main(args) -> int:
    """Run ``skfric figures`` with parsed ``args`` (see :func:`add_parser`).

    Raises
    ------
    ValueError
        When ``--from`` holds no runs or a parameter is invalid.
    """
    for name in ("alpha_a", "alpha_b"):
        if not getattr(args, name) > 0:
            raise ValueError(f"--{name.replace('_', '-')} = {getattr(args, name)!r} is "
                             "outside the allowed range (0, inf)")
    if args.drop is not None and not args.drop > 0:
        raise ValueError(f"--drop = {args.drop!r} is outside the allowed range (0, inf)")
    if args.animate_every is not None and args.animate_every < 1:
        raise ValueError(f"--animate-every = {args.animate_every!r} is outside the allowed "
                         "range: integers >= 1")
    bad = [f for f in args.formats if f not in ("png", "pdf", "svg")]
    if bad:
        raise ValueError(f"--formats {bad} not among png, pdf, svg")
    manifest = build(args.source, args.out, formats=args.formats, alpha_a=args.alpha_a,
                     alpha_b=args.alpha_b, alpha_2013=args.alpha_2013, drop=args.drop,
                     pyvista=args.pyvista, animate=args.animate,
                     animate_every=args.animate_every)
    print(f"wrote {len(manifest['files'])} files to {args.out} (list: figures.json; "
          "measured mu_M and A_c/A_0: runs.csv)")
    for tag, t in manifest["snapshot_suggestions"].items():
        us = " ".join(f"{u:.6g}" for u in t.values())
        print(f"{tag}: no snapshot at the records of U_1..U_4 (the maps use the nearest); "
              f"for exact maps rerun with --snapshot-u {us}")
    return 0

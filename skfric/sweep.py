"""Parameter sweeps on ``dask.distributed``: one worker process per case, nothing lost.

A sweep is a list of :class:`Case` (usually the product of value lists, :func:`grid`) and a
sweep folder::

    SWEEP/sweep.json          the cases and the settings of the sweep
    SWEEP/sweep.csv           one row per case (parameters, status, mu_M, A_c/A_0, wall
                              time, error), rewritten atomically whenever a case ends
    SWEEP/cases/NAME/         the case's result folder (summary.json, timeseries.npz, ...),
                              its checkpoints/, progress.json while it runs, failed.json
                              when it failed

Every case runs in :func:`run_case` on a worker: a finished case (``summary.json`` with
status ``completed``, or ``failed.json``) is skipped, an unfinished one resumes from its
newest good checkpoint, a new one starts from scratch. So running the same sweep again does
no work twice, and a worker that dies costs only the steps since the last checkpoint: dask
reschedules its case on another worker (up to ``retries`` times) and the case resumes. A case
that raises (invalid parameters, a blow-up) is recorded as failed with its error and the
others go on.

The table is always rebuilt from the case folders (:func:`collect`), so it never disagrees
with them. Any process that can read the sweep folder can follow the sweep: the workers
write the current ``U`` of their case to ``progress.json``. On a cluster the sweep folder
must be on a file system the workers share.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

from .results import _write_atomic

#: Case settings a sweep may vary: keyword arguments of :func:`skfric.presets.preset`, plus
#: ``preset`` (its name), ``law`` (a :func:`laws.from_spec` string), ``dt``, ``record_du``,
#: ``integrator`` and ``dt_factor`` (:class:`skfric.params.Numerics`) and ``snapshot_du``
#: (snapshots every ``snapshot_du`` of ``U`` up to ``u_end``).
SETTINGS = ("preset", "L", "W", "H", "dx", "p_ext", "v_rod", "u_end", "stop_after_events",
            "law", "dt", "record_du", "snapshot_du", "integrator", "dt_factor")

#: Columns of ``sweep.csv`` after the case's settings.
RESULT_COLUMNS = ("status", "mu_m_first", "mu_m_stationary", "A_c_first", "A_c_stationary",
                  "n_events", "n_bulk", "U_end", "steps", "wall_s", "resumed", "error",
                  "folder")

#: Statuses of a case that a sweep does not run again.
FINISHED = ("completed", "failed")

_SHORT = {"p_ext": "P", "stop_after_events": "events", "snapshot_du": "snap"}


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of a sweep.

    Attributes
    ----------
    name : str
        Folder name of the case (unique in its sweep).
    settings : dict
        Keys of :data:`SETTINGS`; the others keep the preset's defaults.
    """

    name: str
    settings: dict

    def params(self):
        """The :class:`skfric.params.SimulationParams` of the case.

        Raises
        ------
        ValueError
            For an unknown setting or an invalid value (naming it).
        """
        from . import presets
        from .params import Numerics
        s = dict(self.settings)
        unknown = sorted(set(s) - set(SETTINGS))
        if unknown:
            raise ValueError(f"unknown sweep setting(s) {', '.join(unknown)}; allowed: "
                             + ", ".join(SETTINGS))
        name = s.pop("preset", "iwashita2023")
        numerics = Numerics(dt=s.pop("dt", None), record_du=s.pop("record_du", None),
                            integrator=s.pop("integrator", "explicit"),
                            dt_factor=s.pop("dt_factor", None))
        snapshot_du = s.pop("snapshot_du", None)
        law = s.pop("law", None)
        if law is not None:
            from laws import from_spec
            v_rod = s.get("v_rod") or presets.preset(name).loading.v_rod
            law = from_spec(law, v_rod=v_rod)
        u_end = s.get("u_end", presets.preset(name).u_end)
        snapshot_u = ()
        if snapshot_du is not None:
            if not snapshot_du > 0:
                raise ValueError(f"snapshot_du = {snapshot_du!r} is outside the allowed "
                                 "range (0, inf)")
            snapshot_u = tuple(snapshot_du * k for k in range(1, int(u_end / snapshot_du) + 1))
        return presets.preset(name, law=law, numerics=numerics, snapshot_u=snapshot_u, **s)


def case_name(settings: dict) -> str:
    """A readable folder name, e.g. ``L1_W2_P0.006``."""
    parts = [f"{_SHORT.get(k, k)}{v:g}" if isinstance(v, (int, float)) else
             f"{_SHORT.get(k, k)}-{v}" for k, v in settings.items()]
    name = "_".join(parts) or "default"
    return "".join(c if c.isalnum() or c in "._-=" else "-" for c in name)


def grid(values: dict[str, Sequence], fixed: dict | None = None) -> list[Case]:
    """Every combination of ``values`` (setting -> list), with the ``fixed`` settings.

    Case names show the settings that take more than one value.
    """
    fixed = dict(fixed or {})
    keys = list(values)
    cases = []
    for combo in itertools.product(*(values[k] for k in keys)):
        varying = {k: v for k, v in zip(keys, combo) if len(values[k]) > 1}
        cases.append(Case(case_name(varying), {**fixed, **dict(zip(keys, combo))}))
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ValueError("two cases of the sweep have the same settings")
    return cases


# --------------------------------------------------------------------------- one case
class ProgressFile:
    """Observer that writes the run's ``U`` to ``progress.json`` at most every ``every_s``."""

    def __init__(self, folder, every_s: float = 2.0):
        self.path = Path(folder) / "progress.json"
        self.every_s = every_s
        self._last = -math.inf
        self._start = time.monotonic()

    def __call__(self, sim) -> None:
        now = time.monotonic()
        if now - self._last < self.every_s:
            return
        self._last = now
        loop = sim.loop
        info = {"U": loop.rod_displacement, "u_end": sim.params.u_end, "steps": loop.steps,
                "ratio": loop.friction_force / sim.f_n, "wall_s": now - self._start,
                "pid": os.getpid(), "time": time.time()}
        _write_atomic(self.path, lambda p: p.write_text(json.dumps(info)))


def run_case(case: Case, root, threads: int = 1, checkpoint_every_s: float = 60.0,
             checkpoint_every_steps: int | None = None) -> dict:
    """Run (or skip, or resume) one case in this process; return its table row.

    Errors of the case itself (invalid parameters, a blow-up, a relaxation that does not
    end, an unusable checkpoint) are caught, written to ``failed.json`` and returned as a
    failed row; the process dying is left to dask (which starts the case again).
    """
    import numba

    from .checkpoint import Checkpointer, files
    from .simulation import Simulation

    folder = Path(root) / "cases" / case.name
    row = table_row(case, Path(root))
    if row["status"] in FINISHED:
        return row
    folder.mkdir(parents=True, exist_ok=True)
    _write_atomic(folder / "case.json", lambda p: p.write_text(json.dumps(
        dataclasses.asdict(case), indent=2) + "\n"))
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    try:
        params = case.params()
        if files(folder / "checkpoints"):
            sim = Simulation.resume(folder, params)  # a larger u_end extends the run
        else:
            sim = Simulation(params)
        writer = Checkpointer(folder / "checkpoints", every_steps=checkpoint_every_steps,
                              every_s=checkpoint_every_s)
        sim.run(out=folder, observers=[ProgressFile(folder)], checkpointer=writer)
    except Exception as err:  # noqa: BLE001 -- any error of the case fails the case only
        failure = {"error": f"{type(err).__name__}: {err}", "wall_s": time.perf_counter() - t0}
        _write_atomic(folder / "failed.json",
                      lambda p: p.write_text(json.dumps(failure, indent=2) + "\n"))
    (folder / "progress.json").unlink(missing_ok=True)
    return table_row(case, Path(root))


# --------------------------------------------------------------------------- the table
def table_row(case: Case, root: Path) -> dict:
    """The ``sweep.csv`` row of a case, read from its folder."""
    folder = root / "cases" / case.name
    row = {"case": case.name, **{k: case.settings.get(k) for k in SETTINGS}}
    row.update({k: None for k in RESULT_COLUMNS})
    row["folder"] = str(folder.relative_to(root))
    failed = folder / "failed.json"
    if failed.exists():
        info = json.loads(failed.read_text())
        row.update(status="failed", error=info["error"], wall_s=info.get("wall_s"))
        return row
    try:
        s = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        has_ckpt = (folder / "checkpoints").is_dir() and any(
            (folder / "checkpoints").glob("ckpt-*.npz"))
        row["status"] = "unfinished" if has_ckpt else "pending"
        return row
    first = s["events"][0] if s.get("events") else {}
    row.update(status=s["status"] if s["status"] == "completed" else "unfinished",
               mu_m_first=s.get("mu_m_first"), mu_m_stationary=s.get("mu_m_stationary"),
               A_c_first=first.get("area_c"), A_c_stationary=s.get("A_c_stationary"),
               n_events=s.get("n_events"), n_bulk=s.get("n_bulk"), steps=s.get("steps"),
               U_end=s["steps"] * s["dt"] * s["params"]["loading"]["v_rod"],
               wall_s=s.get("wall_s"), resumed=s.get("resumed_from") is not None)
    return row


def collect(root, cases: Sequence[Case]) -> list[dict]:
    """The table rows of all cases, from their folders."""
    return [table_row(c, Path(root)) for c in cases]


def write_table(root, rows: list[dict]) -> Path:
    """Write ``sweep.csv`` atomically."""
    path = Path(root) / "sweep.csv"
    columns = list(rows[0]) if rows else ["case"]

    def write(p):
        with open(p, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns)
            w.writeheader()
            for row in rows:
                w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    _write_atomic(path, write)
    return path


def read_table(path) -> list[dict]:
    """Rows of a ``sweep.csv`` (values as strings)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def load_cases(root) -> list[Case]:
    """The cases recorded in ``sweep.json``."""
    data = json.loads((Path(root) / "sweep.json").read_text())
    return [Case(c["name"], c["settings"]) for c in data["cases"]]


# --------------------------------------------------------------------------- the sweep
def run_sweep(cases: Sequence[Case], root, *, scheduler: str | None = None,
              workers: int | None = None, threads_per_case: int | None = None,
              retries: int = 2, checkpoint_every_s: float = 60.0,
              checkpoint_every_steps: int | None = None, progress: bool = True,
              on_started=None) -> list[dict]:
    """Run every unfinished case on dask and keep ``sweep.csv`` current; return its rows.

    Parameters
    ----------
    cases : sequence of Case
    root : path
        The sweep folder (created).
    scheduler : str or None
        Address of a running dask scheduler; None starts a local cluster of worker
        processes (no set-up).
    workers : int or None
        Local workers; None: as many as cases to run, at most the CPU count.
    threads_per_case : int or None
        numba threads of each case; None: ``CPU count // workers`` (at least 1), so that
        workers x threads fits the machine.
    retries : int
        How many times a case whose worker died is started again (from its checkpoint).
    checkpoint_every_s, checkpoint_every_steps
        Checkpoint period of each case (see :class:`skfric.checkpoint.Checkpointer`).
    progress : bool
        Show one progress bar for the sweep (cases done, running with their U, failed,
        estimated time left).
    on_started : callable or None
        Called as ``on_started(client)`` once the cases are submitted (tests use it to kill
        a worker).

    Raises
    ------
    ValueError
        For invalid sweep settings (``retries < 0``, ``workers < 1``, duplicate case names).
    """
    if not (isinstance(retries, int) and retries >= 0):
        raise ValueError(f"retries = {retries!r} is outside the allowed range: integers >= 0")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers = {workers!r} is outside the allowed range: integers >= 1")
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ValueError("two cases of the sweep have the same name")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    _write_atomic(root / "sweep.json", lambda p: p.write_text(json.dumps(
        {"cases": [dataclasses.asdict(c) for c in cases]}, indent=2) + "\n"))
    rows = collect(root, cases)
    write_table(root, rows)
    todo = [c for c, r in zip(cases, rows) if r["status"] not in FINISHED]
    if not todo:
        if progress:
            print(f"sweep {root}: all {len(cases)} cases are finished; nothing to run")
        return rows

    import dask
    from distributed import Client, LocalCluster

    from .simulation import interrupt_on_sigterm

    cpus = os.cpu_count() or 1
    n_workers = workers or min(len(todo), cpus)
    threads = threads_per_case or max(1, cpus // n_workers)
    # SIGTERM, like Ctrl-C, closes the local cluster on the way out: no orphaned workers
    with dask.config.set({"distributed.scheduler.allowed-failures": retries}), \
            interrupt_on_sigterm():
        if scheduler is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0")
            client = Client(cluster)
        else:
            cluster, client = None, Client(scheduler)
        try:
            rows = _drive(client, todo, cases, root, threads, checkpoint_every_s,
                          checkpoint_every_steps, progress, on_started)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return rows


def _drive(client, todo, cases, root, threads, every_s, every_steps, progress, on_started):
    from distributed import as_completed

    futures = {client.submit(run_case, case, str(root), threads, every_s, every_steps,
                             key=f"skfric-case-{case.name}", pure=False): case
               for case in todo}
    if on_started is not None:
        on_started(client)
    bar = _SweepBar(root, cases, todo, progress)
    pending = as_completed(futures, with_results=False)
    while True:
        batch = pending.next_batch(block=False)
        for future in batch:
            case = futures[future]
            try:
                future.result()
            except Exception as err:  # the worker died too often (KilledWorker), or worse
                folder = root / "cases" / case.name
                folder.mkdir(parents=True, exist_ok=True)
                info = {"error": f"{type(err).__name__}: {err}"}
                _write_atomic(folder / "failed.json",
                              lambda p, info=info: p.write_text(json.dumps(info) + "\n"))
            write_table(root, collect(root, cases))
        if not batch and pending.is_empty():
            break
        bar.update()
        if not batch:
            time.sleep(0.5)
    bar.close()
    rows = collect(root, cases)
    write_table(root, rows)
    return rows


class _SweepBar:
    """One tqdm line: cases done / running (with their U) / failed, and the time left."""

    def __init__(self, root, cases, todo, enabled):
        self.root, self.cases, self.todo = Path(root), cases, todo
        self.start = time.monotonic()
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=len(cases), unit="case", desc="sweep")
        self._last = -math.inf

    def update(self):
        if self.bar is None or time.monotonic() - self._last < 1.0:
            return
        self._last = time.monotonic()
        rows = collect(self.root, self.cases)
        status = [r["status"] for r in rows]
        done = status.count("completed")
        failed = status.count("failed")
        running = []
        left_s = []
        for case in self.todo:
            try:
                info = json.loads((self.root / "cases" / case.name / "progress.json")
                                  .read_text())
            except (OSError, ValueError):
                continue
            frac = min(1.0, info["U"] / info["u_end"])
            running.append(f"{case.name} U={info['U']:.4g}")
            if frac > 0:
                left_s.append(info["wall_s"] * (1 - frac) / frac)
        self.bar.n = done + failed
        walls = [r["wall_s"] for r in rows if r["status"] == "completed" and r["wall_s"]]
        queued = len(status) - done - failed - len(running)
        if left_s or (walls and queued):
            mean = sum(walls) / len(walls) if walls else max(left_s)
            slots = max(1, len(running))
            left = max(left_s, default=0.0) + queued * mean / slots
            eta = f", about {left / 60:.0f} min left"
        else:
            eta = ""
        self.bar.set_postfix_str(f"failed {failed}, running {len(running)}: "
                                 + "; ".join(running) + eta, refresh=True)

    def close(self):
        if self.bar is not None:
            self.update()
            self.bar.close()

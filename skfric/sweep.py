"""Parameter sweeps on ``dask.distributed``: one worker process per case, nothing lost.

A sweep is a list of :class:`Case` (usually the product of value lists, :func:`grid`) and a
sweep folder::

    SWEEP/sweep.json          the cases and the settings of the sweep
    SWEEP/sweep.csv           one row per case (parameters, status, mu_M, A_c/A_0, wall
                              time, error), rewritten atomically whenever a case ends
    SWEEP/cases/NAME/         the case's result folder (summary.json, timeseries.npz, ...),
                              case.json (its settings, their key and the full parameter
                              description), its checkpoints/, progress.json while it runs,
                              failed.json when it failed

A case folder is named by the settings that vary, so the folder alone does not say what was
computed in it: ``case.json`` does. Its key is the SHA-256 of the case's full parameter
description without the parameters a run may extend on resume
(:data:`skfric.checkpoint.EXTENDABLE`: ``u_end``, ``stop_after_events``,
``until_stationary``, ``snapshot_u``).
Before any work, :func:`run_sweep` builds every case's parameters (an invalid value raises
:class:`ValueError` at once) and compares each folder with what is asked
(:func:`case_state`):

* same key, completed, and its ``u_end`` / ``stop_after_events`` / ``until_stationary`` /
  snapshots cover what is asked: skipped;
* same key but asked to go further (a larger ``u_end``, more events, later snapshots), or an
  unfinished run: resumed from its newest checkpoint (a completed run ends with one), or
  run again from the start where the folder has no checkpoint (a kept record);
* same key and failed: skipped, unless ``retry_failed`` (then resumed from its checkpoint, if
  it has one);
* another key and failed: the cause was changed, so it is deleted and run again;
* another key (or no key: a folder of an earlier skfric) otherwise: the sweep refuses with
  :class:`StaleCasesError`, naming every differing setting, unless ``recompute=True``, which
  deletes those cases and runs them again.

Every case runs in :func:`run_case` on a worker. A worker that dies costs only the steps
since the last checkpoint: dask reschedules its case on another worker (up to ``retries``
times) and the case resumes. A case that raises while it runs (a time step above the
stability limit, a blow-up) is recorded as failed with its error and the others go on.

The table is always rebuilt from the case folders (:func:`collect`), so it never disagrees
with them. Any process that can read the sweep folder can follow the sweep: the workers
write the current ``U`` of their case to ``progress.json``. On a cluster the sweep folder
must be on a file system the workers share, at the same path on every node: the workers
get its absolute path.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import itertools
import json
import math
import os
import shutil
import time
from collections.abc import Sequence
from pathlib import Path

from .checkpoint import comparable
from .files import write_atomic
from .params import ADDED_NUMERICS, count

#: Case settings a sweep may vary: keyword arguments of :func:`skfric.presets.preset`, plus
#: ``preset`` (its name), ``law`` (a :func:`laws.from_spec` string), ``dt``, ``record_du``,
#: ``integrator``, ``dt_factor``, ``tol``, ``dt_max``, ``relax``, ``relax_ramp_t``,
#: ``relax_hold_t`` and ``half`` (a bool; :class:`skfric.params.Numerics`) and
#: ``snapshot_du`` (snapshots every ``snapshot_du`` of ``U`` up to ``u_end``). A setting a
#: case does not give keeps the preset's default.
SETTINGS = ("preset", "L", "W", "H", "dx", "p_ext", "v_rod", "rod_side", "u_end",
            "stop_after_events", "until_stationary", "law", "dt", "record_du", "snapshot_du",
            "integrator", "dt_factor", "tol", "dt_max", "relax", "relax_ramp_t", "relax_hold_t", "half")

#: Columns of ``sweep.csv`` after the case's settings.
RESULT_COLUMNS = ("status", "mu_m_first", "mu_m_stationary", "A_c_first", "A_c_stationary",
                  "A_c_crossing_first", "A_c_crossing_stationary", "n_events", "n_bulk",
                  "U_end", "stopped_by", "steps", "wall_s", "resumed", "error", "folder")

#: Statuses of a case that a sweep does not run again.
FINISHED = ("completed", "failed")

_SHORT = {"p_ext": "P", "stop_after_events": "events", "until_stationary": "stationary",
          "snapshot_du": "snap"}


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
        from .presets import from_settings
        unknown = sorted(set(self.settings) - set(SETTINGS))
        if unknown:
            raise ValueError(f"unknown sweep setting(s) {', '.join(unknown)}; allowed: "
                             + ", ".join(SETTINGS))
        return from_settings(self.settings)

    def key(self) -> str:
        """The key of the case's settings (see :func:`settings_key`)."""
        return settings_key(self.params().to_dict())


def settings_key(description: dict) -> str:
    """SHA-256 of a parameter description without the parameters a resume may extend.

    Two runs with the same key differ at most in ``u_end``, ``stop_after_events``,
    ``until_stationary`` and ``snapshot_u`` (:data:`skfric.checkpoint.EXTENDABLE`), so one
    can continue the other.
    Numerics fields added later (:data:`skfric.params.ADDED_NUMERICS`) count only where
    they differ from their defaults, so the key of an earlier sweep's case stays, and the
    rod's defaults count as the values they stand for (:func:`skfric.checkpoint.comparable`).

    Parameters
    ----------
    description : dict
        ``SimulationParams.to_dict()``.
    """
    fixed = comparable(description)
    numerics = dict(fixed.get("numerics", {}))
    for name, default in ADDED_NUMERICS.items():
        if name in numerics and numerics[name] == default:
            del numerics[name]
    if numerics:
        fixed["numerics"] = numerics
    return hashlib.sha256(json.dumps(fixed, sort_keys=True).encode()).hexdigest()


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


def check_cases(cases: Sequence[Case]) -> dict:
    """Build every case's parameters now; return them by case name.

    Raises
    ------
    ValueError
        For the first case whose settings are invalid, naming the case, its settings and the
        error; or for two cases of the same name.
    """
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ValueError("two cases of the sweep have the same name")
    params = {}
    for case in cases:
        try:
            params[case.name] = case.params()
        except ValueError as err:
            given = ", ".join(f"{k} = {v!r}" for k, v in case.settings.items())
            raise ValueError(f"invalid sweep case {case.name} ({given}): {err}") from None
    return params


# --------------------------------------------------------------------------- stored cases
class StaleCasesError(ValueError):
    """Case folders that hold runs of other settings than the ones asked.

    Attributes
    ----------
    stale : list of (Case, CaseState)
    """

    def __init__(self, root, stale):
        self.stale = stale
        lines = [f"sweep folder {root} holds {len(stale)} case(s) computed with other "
                 "settings than the ones asked:"]
        for case, state in stale:
            lines.append(f"  {case.name}: {state.reason}")
        lines.append("Run again with --recompute (run_sweep(..., recompute=True)) to delete "
                     "these cases and compute them again, or write the sweep to another --out "
                     "folder.")
        super().__init__("\n".join(lines))


@dataclasses.dataclass(frozen=True)
class CaseState:
    """What a case folder holds, compared with what is asked.

    Attributes
    ----------
    status : str
        ``"pending"`` (nothing yet), ``"unfinished"`` (to resume: killed, or completed but
        asked to go further), ``"completed"``, ``"failed"``, or ``"stale"`` (of other
        settings: see ``reason``).
    reason : str
        Why a case is stale: the differing settings with their stored and asked values.
    failed : bool
        The folder records a failure (also when stale).
    legacy : bool
        The folder has no settings key (written by an earlier skfric).
    """

    status: str
    reason: str = ""
    failed: bool = False
    legacy: bool = False


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _flatten(description: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in description.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _setting_name(path: str) -> str:
    """``loading.p_ext`` -> ``p_ext``; law and material parameters keep their section."""
    section, _, leaf = path.rpartition(".")
    return path if section in ("law", "material") else leaf


def differences(stored: dict, asked: dict) -> list[tuple[str, object, object]]:
    """The settings in which two parameter descriptions differ, besides the extendable ones.

    Returns
    -------
    list of (name, stored value, asked value)
        None for a value one side does not have.
    """
    a, b = _flatten(comparable(stored)), _flatten(comparable(asked))
    return [(_setting_name(k), a.get(k), b.get(k)) for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k)]


def _stale_reason(folder: Path, record: dict, asked: dict) -> str:
    if "key" not in record:
        stored = (_read_json(folder / "summary.json") or {}).get("params")
        text = "written by an earlier skfric, without the key of its settings"
        diffs = differences(stored, asked) if stored else []
        if diffs:
            text += "; " + _format_differences(diffs)
        elif stored is None:
            text += " (its settings are unknown)"
        return text
    return _format_differences(differences(record["params"], asked))


def _format_differences(diffs) -> str:
    return "; ".join(f"{name} stored {old!r}, asked {new!r}" for name, old, new in diffs)


def case_state(case: Case, root, params=None) -> CaseState:
    """Compare the folder of ``case`` with the case's settings.

    Parameters
    ----------
    case : Case
    root : path
        The sweep folder.
    params : SimulationParams or None
        The case's parameters (built from ``case`` when None).
    """
    folder = Path(root) / "cases" / case.name
    if not folder.is_dir() or not any(folder.iterdir()):
        return CaseState("pending")
    asked = (params or case.params()).to_dict()
    record = _read_json(folder / "case.json") or {}
    failed = (folder / "failed.json").exists()
    # the key of the stored description rather than the stored key: the rules of the key
    # have grown since early records were written (the rod's defaults resolved)
    stored_key = settings_key(record["params"]) if "params" in record else record.get("key")
    if stored_key != settings_key(asked):
        return CaseState("stale", _stale_reason(folder, record, asked), failed=failed,
                         legacy="key" not in record)
    if failed:
        return CaseState("failed", failed=True)
    summary = _read_json(folder / "summary.json")
    if summary is None or summary.get("status") != "completed":
        return CaseState("unfinished" if _has_checkpoint(folder) else "pending")
    missed = _missed_snapshots(folder, summary, asked)
    if missed:
        return CaseState("stale", "snapshot_u: the stored run passed U = "
                         + ", ".join(f"{u:g}" for u in missed) + " without a snapshot there "
                         "(a resumed run can add snapshots only after its end)")
    if _covers(summary, asked):
        return CaseState("completed")
    # asked to go further: from its final checkpoint, or, where only the summary is kept
    # (a campaign's record on a new machine), from the start
    return CaseState("unfinished" if _has_checkpoint(folder) else "pending")


def _has_checkpoint(folder: Path) -> bool:
    return any((folder / "checkpoints").glob("ckpt-*.npz"))


def _end_u(summary: dict) -> float:
    """The rod displacement a run ended at: ``U_end`` (recorded since the adaptive
    integrator, whose steps vary), else steps x dt x v_rod (a fixed step)."""
    if "U_end" in summary:
        return summary["U_end"]
    return summary["steps"] * summary["dt"] * summary["params"]["loading"]["v_rod"]


def _stopped_by(summary: dict) -> str | None:
    """Why a completed run ended: its ``stopped_by`` (see :mod:`skfric.simulation`), else,
    for a run recorded before that entry, ``"u_end"`` or ``"events"`` from how far it went."""
    if "stopped_by" in summary:
        return summary["stopped_by"]
    stored = summary["params"]
    if _end_u(summary) >= stored["u_end"] * (1 - 1e-12):
        return "u_end"
    return "events" if stored.get("stop_after_events") is not None else None


def _covers(summary: dict, asked: dict) -> bool:
    """Whether a completed run went at least as far as the asked one would go.

    A run ends at ``u_end`` or, earlier, once ``stop_after_events`` events are over, or,
    with ``until_stationary``, once its bulk cycles are stationary or that many bulk events
    are over. Where this cannot be told from the parameters the answer is no: resuming a run
    that is already far enough does no steps.
    """
    stored = summary["params"]
    if _end_u(summary) >= asked["u_end"]:
        return True
    stopped_by = _stopped_by(summary)
    if stopped_by == "u_end":
        return asked["u_end"] <= stored["u_end"]
    if stopped_by == "events":
        stop = asked["stop_after_events"]
        return stop is not None and stop <= stored["stop_after_events"]
    cap = asked.get("until_stationary")
    if stopped_by == "stationary":  # the same run asked to test stops there too, or sooner
        return cap is not None
    if stopped_by == "bulk_cap":
        return cap is not None and cap <= stored["until_stationary"]
    return False


def _missed_snapshots(folder: Path, summary: dict, asked: dict) -> list[float]:
    """Asked snapshots at U the stored run has passed but did not take (a resume cannot)."""
    end_u = _end_u(summary)
    due = [u for u in asked["snapshot_u"] if u <= end_u]
    if not due:
        return []
    import numpy as np
    try:
        with np.load(folder / "timeseries.npz") as f:
            series_u = f["U"]
        with np.load(folder / "interface.npz") as f:
            taken = set(f["U"].tolist()) if "U" in f.files else set()
    except (OSError, ValueError, KeyError):
        return due
    # a snapshot is taken at the first record at or past its U
    at = np.searchsorted(series_u, due, side="left")
    return [u for u, i in zip(due, at) if i >= len(series_u) or float(series_u[i]) not in taken]


def write_case_record(folder, case: Case, params) -> None:
    """Write ``case.json``: the case's settings, their key and the full description."""
    description = params.to_dict()
    record = {"name": case.name, "settings": case.settings, "key": settings_key(description),
              "params": description}
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "case.json",
                  lambda p: p.write_text(json.dumps(record, indent=2) + "\n"))


# --------------------------------------------------------------------------- one case
#: File in a sweep's folder that asks its running cases to stop at their next record (with
#: a checkpoint there); the sweep writes it when it is stopped, and removes it.
STOP_FILE = "stop-requested"

#: Seconds a stopped sweep waits for its running cases to reach their next record.
STOP_GRACE_S = 60.0


class _StopFile:
    """``should_stop`` of a case's run: whether the sweep's stop file exists (looked at
    most once a second)."""

    def __init__(self, path):
        self.path = Path(path)
        self._next = -math.inf

    def __call__(self) -> bool:
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + 1.0
        return self.path.exists()


class ProgressFile:
    """Observer that writes the run's ``U`` to ``progress.json`` at most every ``every_s``,
    with the time left at the rate since its first record in this process (``left_s``,
    None until U has grown), and the bulk slips so far (``mu_m_bulk``) and their cap
    (``until_stationary``) where the run has one.

    The time left is to ``U_left_to`` (``left_to``: ``"u_end"``, or ``"bulk_cap"``: where a
    run with a cap is expected to reach its last bulk slip, see
    :meth:`skfric.simulation.Simulation.expected_end`)."""

    def __init__(self, folder, every_s: float = 2.0):
        self.path = Path(folder) / "progress.json"
        self.every_s = every_s
        self._last = -math.inf
        self._start = time.monotonic()
        self._first = None  # (time, U) of the first record: a resumed run starts at its U

    def __call__(self, sim) -> None:
        now = time.monotonic()
        loop = sim.loop
        if self._first is None:
            self._first = (now, loop.rod_displacement)
        if now - self._last < self.every_s:
            return
        self._last = now
        t0, u0 = self._first
        u, cap = loop.rod_displacement, sim.params.until_stationary
        target, left_to = sim.expected_end()
        slips = {}
        if cap is not None:  # only then are the events analysed
            slips = {"events": len(sim.finished_events),
                     "mu_m_bulk": [e.mu_m for e in sim.finished_events if e.bulk],
                     "until_stationary": cap}
        done_u = u - u0
        left_s = (target - u) * (now - t0) / done_u if done_u > 0 else None
        info = {"U": u, "u_end": sim.params.u_end, "steps": loop.steps,
                "ratio": loop.friction_force / sim.f_n, "wall_s": now - self._start,
                "left_s": left_s, "left_to": left_to, "U_left_to": target,
                "pid": os.getpid(), "time": time.time(), **slips}
        write_atomic(self.path, lambda p: p.write_text(json.dumps(info)))


def run_case(case: Case, root, threads: int = 1, checkpoint_every_s: float = 60.0,
             checkpoint_every_steps: int | None = None) -> dict:
    """Run (or skip, or resume) one case in this process; return its table row.

    A completed case that covers what is asked, a failed one and a stale one (see
    :func:`case_state`) are left as they are; an unfinished one, or a completed one asked to
    go further, resumes from its newest checkpoint; a new one starts from scratch.
    Errors of the case itself (invalid parameters, a blow-up, a relaxation that does not
    end, an unusable checkpoint) are caught, written to ``failed.json`` and returned as a
    failed row; the process dying is left to dask (which starts the case again). While the
    sweep's :data:`STOP_FILE` exists a case does not start, and a running one stops at its
    next record with a checkpoint there (its row: ``unfinished``).
    """
    import numba

    from .checkpoint import Checkpointer, files
    from .simulation import Simulation

    root = Path(root)
    folder = root / "cases" / case.name
    t0 = time.perf_counter()
    try:
        params = case.params()
    except ValueError as err:
        _record_failure(folder, err, time.perf_counter() - t0)
        return table_row(case, root)
    state = case_state(case, root, params)
    stop = _StopFile(root / STOP_FILE)
    if state.status in FINISHED or state.status == "stale" or stop():
        return table_row(case, root, params)
    write_case_record(folder, case, params)
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        if files(folder / "checkpoints"):
            sim = Simulation.resume(folder, params)  # a larger u_end extends the run
        else:
            sim = Simulation(params)
        writer = Checkpointer(folder / "checkpoints", every_steps=checkpoint_every_steps,
                              every_s=checkpoint_every_s)
        sim.run(out=folder, observers=[ProgressFile(folder)], checkpointer=writer,
                should_stop=stop)
    except KeyboardInterrupt:  # stopped by the sweep: its summary and checkpoint are written
        pass
    except Exception as err:  # noqa: BLE001 -- any error of the case fails the case only
        _record_failure(folder, err, time.perf_counter() - t0)
    (folder / "progress.json").unlink(missing_ok=True)
    return table_row(case, root, params)


def _record_failure(folder: Path, err: BaseException, wall_s: float | None = None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    failure = {"error": f"{type(err).__name__}: {err}", "wall_s": wall_s}
    write_atomic(folder / "failed.json",
                  lambda p: p.write_text(json.dumps(failure, indent=2) + "\n"))


# --------------------------------------------------------------------------- the table
def table_row(case: Case, root, params=None) -> dict:
    """The ``sweep.csv`` row of a case, read from its folder.

    The status is that of :func:`case_state`: a folder of other settings is ``stale`` and
    shows none of its results.
    """
    root = Path(root)
    folder = root / "cases" / case.name
    row = {"case": case.name, **{k: case.settings.get(k) for k in SETTINGS}}
    row.update({k: None for k in RESULT_COLUMNS})
    row["folder"] = str(folder.relative_to(root))
    try:
        state = case_state(case, root, params)
    except ValueError as err:  # settings that do not make parameters
        state = CaseState("failed", reason=str(err), failed=True)
    row["status"] = state.status
    if state.status == "stale":
        row["error"] = state.reason
        return row
    if state.failed:
        info = _read_json(folder / "failed.json") or {"error": state.reason}
        row.update(error=info["error"], wall_s=info.get("wall_s"))
        return row
    s = _read_json(folder / "summary.json")
    if s is None:
        return row
    first = s["events"][0] if s.get("events") else {}
    row.update(mu_m_first=s.get("mu_m_first"), mu_m_stationary=s.get("mu_m_stationary"),
               A_c_first=first.get("area_c"), A_c_stationary=s.get("A_c_stationary"),
               A_c_crossing_first=first.get("area_c_crossing"),
               A_c_crossing_stationary=s.get("A_c_crossing_stationary"),
               n_events=s.get("n_events"), n_bulk=s.get("n_bulk"), steps=s.get("steps"),
               U_end=_end_u(s), wall_s=s.get("wall_s"),
               stopped_by=_stopped_by(s) if s.get("status") == "completed" else None,
               resumed=s.get("resumed_from") is not None)
    return row


def collect(root, cases: Sequence[Case], params: dict | None = None) -> list[dict]:
    """The table rows of all cases, from their folders (``params``: by case name)."""
    params = params or {}
    return [table_row(c, Path(root), params.get(c.name)) for c in cases]


def select(cases: Sequence[Case], only: Sequence[str] | None) -> list[Case]:
    """The cases named in ``only`` (all of them when None), in the sweep's order.

    Raises
    ------
    ValueError
        For a name in ``only`` that is not a case's, naming the cases.
    """
    names = [c.name for c in cases]
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise ValueError(f"only: {', '.join(unknown)} not among this sweep's cases "
                         f"({', '.join(names)})")
    return [c for c in cases if only is None or c.name in only]


#: A case whose ``progress.json`` was written less than this many seconds ago is running (a
#: running case rewrites it every few seconds); an older one was left by a killed worker.
RUNNING_WITHIN_S = 600.0


def status_rows(cases: Sequence[Case], root, now: float | None = None) -> list[dict]:
    """Where every case of a sweep folder stands, read from the folder alone.

    For ``skfric sweep --status``: it writes and deletes nothing, so it can follow a sweep
    that is running in another process (or on a cluster).

    Parameters
    ----------
    cases : sequence of Case
    root : path
        The sweep folder.
    now : float or None
        The present as ``time.time()`` (None: now); only for tests.

    Returns
    -------
    list of dict
        The :func:`table_row` of each case, its ``status`` ``"running"`` where the case's
        ``progress.json`` is fresh (see :data:`RUNNING_WITHIN_S`), and ``U``, ``u_end``,
        ``mu_m_bulk`` (the bulk slips so far), ``until_stationary`` (their cap) and
        ``left_s`` (the running case's estimate of its wall time left, s) where known.
        ``u_end`` and ``until_stationary`` are a completed run's own (an extended run's may
        exceed those asked), else those asked.
    """
    root = Path(root)
    now = time.time() if now is None else now
    rows = []
    for case in cases:
        asked = case.params()
        row = table_row(case, root, asked)
        folder = root / "cases" / case.name
        # a stale or failed folder's results are not this case's (table_row shows none)
        summary = {} if row["error"] else _read_json(folder / "summary.json") or {}
        # a completed run's own cap and end (it may have been extended beyond those asked)
        ran = summary.get("params", {}) if row["status"] == "completed" else {}
        row.update(U=row["U_end"], u_end=ran.get("u_end", asked.u_end),
                   mu_m_bulk=summary.get("mu_m_bulk"),
                   until_stationary=ran.get("until_stationary", asked.until_stationary),
                   left_s=None)
        info = _read_json(folder / "progress.json")
        if info is not None and row["status"] in ("pending", "unfinished"):
            running = now - info.get("time", -math.inf) < RUNNING_WITHIN_S
            row.update(status="running" if running else row["status"], U=info["U"],
                       left_s=info.get("left_s") if running else None)
            if "mu_m_bulk" in info:
                row.update(mu_m_bulk=info["mu_m_bulk"], n_events=info.get("events"),
                           n_bulk=len(info["mu_m_bulk"]))
        rows.append(row)
    return rows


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
    write_atomic(path, write)
    return path


def read_table(path) -> list[dict]:
    """Rows of a ``sweep.csv`` (values as strings)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- the sweep
def prepare(cases: Sequence[Case], root, *, recompute: bool = False,
            retry_failed: bool = False) -> dict:
    """Check a sweep against its folder before any work; return the parameters by case name.

    Builds every case's parameters, then deletes the folders of failed cases whose settings
    changed, and (with ``recompute``) of stale ones; with ``retry_failed`` the failure
    record of a failed case of unchanged settings is removed, so that it runs again (from
    its last checkpoint, if it has one). Nothing is changed when it raises.

    Raises
    ------
    ValueError
        For an invalid case (naming it, its settings and the error).
    StaleCasesError
        When folders hold runs of other settings and ``recompute`` is false.
    """
    root = Path(root)
    params = check_cases(cases)
    states = {c.name: case_state(c, root, params[c.name]) for c in cases}
    stale = [(c, states[c.name]) for c in cases if states[c.name].status == "stale"]
    # a failed case holds no results worth keeping: a change of its settings reruns it
    refused = [(c, st) for c, st in stale if not (st.failed and not st.legacy)]
    if refused and not recompute:
        raise StaleCasesError(root, refused)
    for case, _ in stale:
        shutil.rmtree(root / "cases" / case.name)
    if retry_failed:
        for case in cases:
            if states[case.name].status == "failed":
                (root / "cases" / case.name / "failed.json").unlink()
    return params


def run_sweep(cases: Sequence[Case], root, *, scheduler: str | None = None,
              workers: int | None = None, threads_per_case: int | None = None,
              retries: int = 2, checkpoint_every_s: float | None = 60.0,
              checkpoint_every_steps: int | None = None, progress: bool = True,
              recompute: bool = False, retry_failed: bool = False,
              only: Sequence[str] | None = None, on_started=None) -> list[dict]:
    """Run every case still to run on dask and keep ``sweep.csv`` current; return its rows.

    Parameters
    ----------
    cases : sequence of Case
    root : path
        The sweep folder (created). On a cluster: on a file system the workers share, at
        the same path on every node (the workers get its absolute path).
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
    checkpoint_every_s : float
        Checkpoint period of each case in seconds of wall time (see
        :class:`skfric.checkpoint.Checkpointer`).
    checkpoint_every_steps : int or None
        Checkpoint period of each case in steps (None: by wall time only).
    progress : bool
        Show one progress bar for the sweep (cases done, running with their U, failed,
        estimated time left).
    recompute : bool
        Delete the case folders that hold runs of other settings and run them again
        (otherwise :class:`StaleCasesError` is raised).
    retry_failed : bool
        Run the failed cases of unchanged settings again (from their last checkpoint, if
        they have one). Failed cases whose settings changed always run again.
    only : sequence of str or None
        Names of the cases to run; the others are checked and tabulated but not run
        (None: all).
    on_started : callable or None
        Called as ``on_started(client)`` once the cases are submitted (tests use it to kill
        a worker).

    Raises
    ------
    ValueError
        Before any work, for invalid sweep settings (``retries < 0``, ``workers < 1``,
        duplicate case names, a name in ``only`` that is not a case's) or an invalid case.
    StaleCasesError
        Before any work, when case folders hold runs of other settings (see
        :func:`case_state`) and ``recompute`` is false.
    """
    retries = count("retries", retries, 0)
    workers = count("workers", workers, 1, none=True)
    # before any work: a name that is not a case's is refused
    chosen = {c.name for c in select(cases, only)}
    from .checkpoint import Checkpointer
    from .optional import require
    # before any work: a sweep without the [sweep] extra stops with the install command
    dask = require("dask", "sweep", "skfric sweep")
    distributed = require("distributed", "sweep", "skfric sweep")
    # a checkpoint period out of range is an error of the sweep, not of each case
    Checkpointer(root, every_steps=checkpoint_every_steps, every_s=checkpoint_every_s)
    # workers elsewhere (on a cluster) know nothing of this process's working directory
    root = Path(root).absolute()
    params = prepare(cases, root, recompute=recompute, retry_failed=retry_failed)
    root.mkdir(parents=True, exist_ok=True)
    (root / STOP_FILE).unlink(missing_ok=True)  # left by a sweep that was killed
    write_atomic(root / "sweep.json", lambda p: p.write_text(json.dumps(
        {"cases": [dataclasses.asdict(c) for c in cases]}, indent=2) + "\n"))
    rows = collect(root, cases, params)
    write_table(root, rows)
    todo = [c for c, r in zip(cases, rows) if r["status"] not in FINISHED and c.name in chosen]
    if not todo:
        if progress:
            asked = "all" if only is None else f"the {len(set(only))} asked of the"
            print(f"sweep {root}: {asked} {len(cases)} cases are finished; nothing to run")
        return rows
    for case in todo:  # so that a case whose worker dies at once still has its settings
        write_case_record(root / "cases" / case.name, case, params[case.name])

    from .simulation import interrupt_on_sigterm

    cpus = os.cpu_count() or 1
    n_workers = workers or min(len(todo), cpus)
    threads = threads_per_case or max(1, cpus // n_workers)
    # SIGTERM, like Ctrl-C, closes the local cluster on the way out: no orphaned workers
    with dask.config.set({"distributed.scheduler.allowed-failures": retries}), \
            interrupt_on_sigterm():
        if scheduler is None:
            cluster = distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                               processes=True, dashboard_address=":0")
            client = distributed.Client(cluster)
        else:
            cluster, client = None, distributed.Client(scheduler)
        try:
            rows = _drive(client, todo, cases, params, root, threads, checkpoint_every_s,
                          checkpoint_every_steps, progress, on_started)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return rows


def _drive(client, todo, cases, params, root, threads, every_s, every_steps, progress,
           on_started):
    from distributed import as_completed

    # the cases start in the order given (dask runs the higher priority first)
    futures = {client.submit(run_case, case, str(root), threads, every_s, every_steps,
                             key=f"skfric-case-{case.name}", pure=False,
                             priority=len(todo) - i): case
               for i, case in enumerate(todo)}
    if on_started is not None:
        on_started(client)
    bar = _SweepBar(root, cases, params, todo, progress)
    pending = as_completed(futures, with_results=False)
    try:
        while True:
            batch = pending.next_batch(block=False)
            for future in batch:
                case = futures[future]
                try:
                    future.result()
                except Exception as err:  # the worker died too often (KilledWorker), or worse
                    _record_failure(root / "cases" / case.name, err)
                write_table(root, collect(root, cases, params))
            if not batch and pending.is_empty():
                break
            bar.update()
            if not batch:
                time.sleep(0.5)
    except KeyboardInterrupt:  # SIGTERM or Ctrl-C: the running cases stop at a checkpoint
        bar.close()
        _stop_cases(root, list(futures), cases, params)
        raise
    bar.close()
    rows = collect(root, cases, params)
    write_table(root, rows)
    return rows


def _stop_cases(root: Path, futures, cases, params) -> None:
    """Ask the running cases to stop at their next record (:data:`STOP_FILE`), wait for them
    at most :data:`STOP_GRACE_S`, and write the table. A second SIGTERM or Ctrl-C ends the
    wait; the sweep then loses the steps since each case's last periodic checkpoint."""
    from distributed import wait

    stop = root / STOP_FILE
    stop.touch()
    try:
        wait(futures, timeout=STOP_GRACE_S)
    except TimeoutError:
        pass
    finally:
        stop.unlink(missing_ok=True)
        write_table(root, collect(root, cases, params))


class _SweepBar:
    """The sweep's progress: cases done / running (with their U) / failed, and the time
    left (see :class:`skfric.progress.Progress`)."""

    def __init__(self, root, cases, params, todo, enabled):
        from .progress import Progress
        self.root, self.cases, self.params, self.todo = Path(root), cases, params, todo
        self.progress = Progress("sweep cases", total=len(cases), enabled=enabled,
                                 time_left=False)
        self._last = -math.inf

    def update(self):
        if not self.progress.enabled or time.monotonic() - self._last < 1.0:
            return
        self._last = time.monotonic()
        rows = collect(self.root, self.cases, self.params)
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
            cap = info.get("until_stationary")
            bulk = f" bulk {len(info.get('mu_m_bulk', []))}/{cap}" if cap else ""
            running.append(f"{case.name} U={info['U']:.4g}{bulk}")
            if info.get("left_s") is not None:
                left_s.append(info["left_s"])
        walls = [r["wall_s"] for r in rows if r["status"] == "completed" and r["wall_s"]]
        queued = len(status) - done - failed - len(running)
        if left_s or (walls and queued):
            mean = sum(walls) / len(walls) if walls else max(left_s)
            slots = max(1, len(running))
            left = max(left_s, default=0.0) + queued * mean / slots
            eta = f", about {left / 60:.0f} min left"
        else:
            eta = ""
        self.progress.update(done + failed, f"failed {failed}, running {len(running)}"
                             + (": " + "; ".join(running) if running else "") + eta)

    def close(self):
        self._last = -math.inf
        self.update()
        self.progress.close()

"""Checkpoints of a run: everything it needs to continue, bit for bit.

A checkpoint is one ``.npz`` file (uncompressed: it is written often and read rarely) in the
run's ``checkpoints/`` folder, named by the step count. It holds

* the state of the :class:`skfric.stepping.ContactLoop` (``u``, ``v``, the contact and friction
  arrays, the law's state variables, the energy accumulators, the work arrays, ``t`` and the
  step count),
* the recorder (every time-series row and every interface snapshot so far),
* the stage bookkeeping of :class:`skfric.simulation.Simulation` (relaxation time, the
  initial energy, wall times), as JSON,
* the parameters, as the JSON dictionary of :meth:`SimulationParams.to_dict` (the one
  ``summary.json`` holds), so that ``skfric run --resume DIR`` needs nothing else,
* a SHA-256 checksum over all of the above.

The scheme is deterministic and the threads never reduce, so a run resumed from a checkpoint
at the same record schedule repeats the uninterrupted run exactly. The file is written to a
temporary name and renamed, so a killed process leaves either the old set of checkpoints or
the new one; a truncated or corrupted file fails its checksum (or its zip CRC) and
:func:`latest` falls back to the previous one.

Nothing in a checkpoint is pickled: it is read with ``np.load(..., allow_pickle=False)`` and
the parameters are rebuilt from their JSON description (the friction law by its registered
name, :func:`laws.from_dict`), so loading a checkpoint from elsewhere cannot run code. A
run with a law of another package needs that law registered (imported, or installed with an
entry point, see :mod:`laws.registry`) to resume.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from .files import write_atomic
from .params import SimulationParams, count, real, rod_resolved
from .record import SERIES
from .results import added_columns

#: Version of the checkpoint layout (1 stored the parameters pickled; 2 as JSON).
FORMAT = 2

# The entry in which format 1 kept the pickled parameters.
_LEGACY_PICKLE = "params_pickle"

#: ContactLoop arrays saved and restored (attribute names).
LOOP_ARRAYS = ("u", "v", "rod_u0", "normal", "traction", "speed", "rod_force", "energy",
               "law_state")

#: Parameters a resumed run may change: how far it goes and what it records on the way.
EXTENDABLE = ("u_end", "stop_after_events", "until_stationary", "snapshot_u")


def comparable(description: dict) -> dict:
    """What decides whether two runs are the same run: a parameter description
    (``SimulationParams.to_dict()``) without the :data:`EXTENDABLE` parameters, the rod's
    defaults written as their values (:func:`skfric.params.rod_resolved`)."""
    return {k: v for k, v in rod_resolved(description).items() if k not in EXTENDABLE}

_PATTERN = "ckpt-*.npz"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used (missing, corrupted, or of another run)."""


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    digest = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        digest.update(name.encode())
        digest.update(str(a.dtype).encode() + str(a.shape).encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def _bytes(obj: bytes) -> np.ndarray:
    return np.frombuffer(obj, dtype=np.uint8)


def save(folder, sim, stage: dict) -> Path:
    """Write a checkpoint of ``sim`` (a :class:`skfric.simulation.Simulation`) atomically.

    Parameters
    ----------
    folder : path
        The checkpoint folder (created).
    sim : Simulation
    stage : dict
        JSON-ready bookkeeping of the run stage (see :meth:`Simulation.run`).

    Returns
    -------
    Path
        The file written, ``folder/ckpt-<steps>.npz``.
    """
    loop, rec = sim.loop, sim.recorder
    arrays = {f"loop_{name}": np.asarray(getattr(loop, name)) for name in LOOP_ARRAYS}
    for k, work in enumerate(loop.work):
        arrays[f"work_{k}"] = work
    for name, data in loop.checkpoint_arrays().items():
        arrays[f"extra_{name}"] = data
    arrays["rows"] = np.array(rec.rows, dtype=float).reshape(len(rec.rows), -1)
    for name, data in rec.snapshot_arrays().items():
        arrays[f"snap_{name}"] = data
    meta = {"format": FORMAT, "t": loop.t, "steps": loop.steps, "dt": sim.dt,
            "n_snapshots": len(rec.snapshots), "written": time.time(), "stage": stage,
            "params": sim.params.to_dict()}
    arrays["meta"] = _bytes(json.dumps(meta).encode())
    arrays["checksum"] = _bytes(_checksum(arrays).encode())

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"ckpt-{loop.steps:012d}.npz"

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())  # on disk before the rename makes it the newest
    return write_atomic(path, write)


def load(path) -> dict:
    """Read and verify one checkpoint file.

    Returns
    -------
    dict
        ``meta`` (dict), ``params`` (SimulationParams) and the arrays by name.

    Raises
    ------
    CheckpointError
        When the file is unreadable, truncated or fails its checksum, was written by an older
        skfric (format 1, which pickled its parameters: never unpickled here), or holds
        parameters that cannot be rebuilt (for example a friction law that is not
        registered in this process).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except Exception as err:  # zipfile, OSError, ValueError: all mean "not a good file"
        raise CheckpointError(f"checkpoint {path} is unreadable or truncated ({err})") from err
    if _LEGACY_PICKLE in arrays:
        raise _legacy_error(path)
    stored = arrays.pop("checksum", None)
    if stored is None or bytes(stored).decode() != _checksum(arrays):
        raise CheckpointError(f"checkpoint {path} fails its checksum (corrupted)")
    meta = json.loads(bytes(arrays.pop("meta")).decode())
    if meta.get("format") == 1:
        raise _legacy_error(path)
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} has format {meta.get('format')}, "
                              f"this skfric reads format {FORMAT}")
    try:
        params = SimulationParams.from_dict(meta["params"])
    except (KeyError, ValueError) as err:
        raise CheckpointError(f"checkpoint {path}: its parameters cannot be rebuilt ({err})") \
            from err
    return {"meta": meta, "params": params, **arrays}


def _legacy_error(path) -> CheckpointError:
    return CheckpointError(f"checkpoint {path} was written by an older skfric: format 1 stored "
                           "its parameters pickled, which this version refuses to load; rerun "
                           "the case")


def files(folder) -> list[Path]:
    """Checkpoint files of a folder, newest (most steps) first."""
    return sorted(Path(folder).glob(_PATTERN), reverse=True)


def latest(folder, required: bool = False) -> dict | None:
    """The newest checkpoint of ``folder`` that verifies; None when there is none at all.

    ``folder`` is a checkpoint folder or a result folder (its ``checkpoints/`` subfolder is
    then used). A newer file that fails verification is reported with a warning and skipped.

    Raises
    ------
    CheckpointError
        When checkpoint files exist but none verifies, or (``required``) when there is none.
    """
    folder = Path(folder)
    if (folder / "checkpoints").is_dir():
        folder = folder / "checkpoints"
    candidates = files(folder)
    if required and not candidates:
        raise CheckpointError(f"no checkpoint in {folder} to resume from")
    errors = []
    for path in candidates:
        try:
            data = load(path)
        except CheckpointError as err:
            errors.append(str(err))
            warnings.warn(f"{err}; trying the previous checkpoint", RuntimeWarning,
                          stacklevel=2)
            continue
        data["path"] = path
        return data
    if candidates:
        raise CheckpointError(f"no usable checkpoint in {folder}: " + "; ".join(errors))
    return None


#: Relative difference of a checkpoint's step from a new set-up's that is round-off: the
#: stable step comes from an iterative eigenvalue solve (to 1e-6) whose last bits depend on
#: the machine's BLAS; a resumed run within it goes on with the checkpoint's step.
DT_ROUNDOFF = 1e-12


def restore(sim, data: dict) -> dict:
    """Put a loaded checkpoint back into a freshly set-up ``sim``; return its stage dict.

    ``sim`` may differ from the checkpoint's run only in :data:`EXTENDABLE` parameters (to
    run further, or to add snapshots from here on).

    Raises
    ------
    CheckpointError
        When the checkpoint belongs to other parameters or another time step (one that
        ``Simulation(..., resume_dt=...)`` has not taken over as round-off, see
        :data:`DT_ROUNDOFF`).
    """
    meta = data["meta"]
    # the checkpoint's parameters read back, so that fields added since have their defaults
    mine = comparable(sim.params.to_dict())
    theirs = comparable(SimulationParams.from_dict(meta["params"]).to_dict())
    changed = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
    if changed:
        raise CheckpointError("the checkpoint was written by a run with other parameters ("
                              + ", ".join(changed) + "); only " + ", ".join(EXTENDABLE)
                              + " may change on resume")
    if meta["dt"] != sim.dt:
        raise CheckpointError(f"the checkpoint's dt = {meta['dt']!r} differs from this "
                              f"set-up's dt = {sim.dt!r}")
    loop, rec = sim.loop, sim.recorder
    for name in LOOP_ARRAYS:
        saved = data[f"loop_{name}"]
        if name == "energy":
            # an earlier layout has fewer accumulators; the one added since (a scheme's own
            # dissipation) is zero for the loops that wrote it
            loop.energy[:] = 0.0
            loop.energy[:saved.size] = saved
        else:
            getattr(loop, name)[...] = saved
    for k, work in enumerate(loop.work):
        work[:] = data[f"work_{k}"]
    for name, array in loop.checkpoint_arrays().items():
        # an entry added since an earlier version wrote the checkpoint keeps its start value
        if f"extra_{name}" in data:
            array[...] = data[f"extra_{name}"]
    loop.t = float(meta["t"])
    loop.steps = int(meta["steps"])
    rec.rows = [tuple(row) for row in _complete_rows(data["rows"], meta["dt"])]
    snaps = {k[len("snap_"):]: v for k, v in data.items() if k.startswith("snap_")}
    rec.snapshots = [{k: (v[i] if v.ndim > 1 else float(v[i])) for k, v in snaps.items()}
                     for i in range(meta["n_snapshots"])]
    return meta["stage"]


def _complete_rows(rows: np.ndarray, dt: float) -> np.ndarray:
    """Time-series rows of an earlier layout with the columns added since: the numerical
    dissipation (zero: the loops that wrote them have none) and the step ``dt``."""
    missing = len(SERIES) - rows.shape[1]
    if missing <= 0:
        return rows
    added = added_columns(dt)
    extra = np.array([added[name] for name in SERIES[rows.shape[1]:]])
    return np.hstack([rows, np.broadcast_to(extra, (rows.shape[0], missing))])


class Checkpointer:
    """Observer of :meth:`Simulation.run` that writes checkpoints periodically.

    Parameters
    ----------
    folder : path
        Where the checkpoints go (usually ``<result folder>/checkpoints``).
    every_steps : int or None
        Write one when at least this many steps have passed since the last.
    every_s : float or None
        Write one when at least this many seconds of wall time have passed since the last.
        With neither given, every 60 s.
    keep : int
        How many of the newest checkpoints to keep (``>= 2``, so that a corrupted newest one
        still leaves a good one).
    """

    def __init__(self, folder, every_steps: int | None = None, every_s: float | None = None,
                 keep: int = 2):
        every_steps = count("every_steps", every_steps, 1, none=True)
        if every_s is not None:
            every_s = real("every_s", every_s, low=0.0, low_open=True)
        keep = count("keep", keep, 2)
        if every_steps is None and every_s is None:
            every_s = 60.0
        self.folder = Path(folder)
        self.every_steps, self.every_s, self.keep = every_steps, every_s, keep
        self._last_steps = None
        self._last_time = time.monotonic()
        self.written: list[Path] = []

    def __call__(self, sim) -> None:
        steps = sim.loop.steps
        if self._last_steps is None:
            self._last_steps = steps  # the first call only starts the clocks
            return
        due = ((self.every_steps is not None and steps - self._last_steps >= self.every_steps)
               or (self.every_s is not None
                   and time.monotonic() - self._last_time >= self.every_s))
        if due:
            self.write(sim)

    def write(self, sim) -> Path:
        """Write a checkpoint now (unless the last one is of this very step) and prune."""
        if self.written and self._last_steps == sim.loop.steps and self.written[-1].exists():
            return self.written[-1]
        path = sim.checkpoint(self.folder)
        self.written.append(path)
        self._last_steps = sim.loop.steps
        self._last_time = time.monotonic()
        for old in files(self.folder)[self.keep:]:
            old.unlink(missing_ok=True)
        return path

"""One run of the block model: parameters -> mesh -> matrices -> loop -> recorder -> result."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
import types
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .assembly import assemble, assemble_direct
from .mesh import BlockMesh, build_mesh, pressure_load
from .params import OPERATORS_OF, SimulationParams
from .progress import Progress
from . import checkpoint, events
from .record import COLUMN, DropTracker, Recorder, peaks_before_drops
from .results import Result, versions
from .stepping import make_loop
from .stepping.static import static_equilibrium
from .symmetry import WholeBlock, whole_stable_dt
from .threads import ThreadTuner

#: Slip threshold of the recorder for a law without a regularisation speed ``v_e``, as a
#: fraction of ``v_rod``: the paper's ``v_e / V_rod``, so that "slipping" means the same
#: speed for every law of a comparison.
SLIP_OVER_VROD = 0.025


class SimulationError(RuntimeError):
    """A run that failed; ``result`` holds what was recorded up to the failure."""

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


class Simulation:
    """Set up a run: mesh, matrices, stable time step and the contact loop.

    Parameters
    ----------
    params : SimulationParams
    block : BlockMesh, optional
        A mesh of ``params.geometry`` made elsewhere (for example
        :func:`skfric.symmetry.mirrored_mesh`), assembled element by element because its
        cubes need not all be alike; by default :func:`skfric.mesh.build_mesh`'s. A
        checkpoint of such a run resumes only with the same mesh passed again.
    resume_dt : float, optional
        The step of a checkpoint this set-up is to resume (:meth:`from_checkpoint`): taken
        instead of the step computed here when the two differ by round-off
        (:data:`skfric.checkpoint.DT_ROUNDOFF`; the stable step's eigenvalue solve rounds
        differently on another machine), so that the run goes on with its own step.

    Raises
    ------
    ValueError
        When ``params.numerics.dt`` exceeds the stability limit of the mesh, or when a
        ``block`` is given to the explicit integrator's stencil operator (it assumes the
        usual cubes).
    """

    def __init__(self, params: SimulationParams, block: BlockMesh | None = None, *,
                 resume_dt: float | None = None):
        num = params.numerics
        if num.operator is None:  # record the operator that runs: the integrator's own
            params = params.replace(numerics__operator=OPERATORS_OF[num.integrator][0])
        if block is not None and params.numerics.operator == "stencil":
            raise ValueError("operator = 'stencil' assumes the usual mesh of build_mesh; "
                             "with a block given, use operator = 'csr'")
        self.params = params
        t0 = time.perf_counter()
        if block is None:
            self.block = build_mesh(params.geometry, params.loading, half=num.half)
            self.matrices = assemble(self.block, params.material)
        else:
            self.block = block
            self.matrices = assemble_direct(block, params.material)
        self.assembly_s = time.perf_counter() - t0
        self.dt_stable = whole_stable_dt(self.matrices, self.block)  # the whole block's
        self.dt = self._time_step(resume_dt)
        load = params.loading
        self.f_ext = pressure_load(self.block, load.p_ext)
        self.loop = make_loop(params, self.block, self.matrices, self.f_ext, self.dt)
        self.f_n = load.p_ext * params.geometry.area
        self.whole = WholeBlock.of(self.block)  # what a half block's results are mirrored to
        self.recorder = Recorder(self.block.bottom_area, self.f_n,
                                 slip_threshold=slip_threshold(params.law, load.v_rod),
                                 whole=self.whole)
        self._stage = None  # bookkeeping of the loading stage, once it has started
        self.resumed_from = None
        self.stopped_by = None  # why the loading stage ended (see _result's "stopped_by")
        self._events_checked = 0  # finished events the stationarity test has seen
        self._events_at_start = 0  # finished events of the checkpoint a resumed run started from
        #: The events over so far (:class:`skfric.events.Event`), kept up to date while a
        #: run with ``until_stationary`` loads (the analysis its stop test makes).
        self.finished_events: tuple[events.Event, ...] = ()

    def _time_step(self, resume_dt: float | None) -> float:
        """The step of ``params.numerics`` on this mesh, or ``resume_dt`` where it differs
        from it by round-off; refuses one above the limit."""
        num = self.params.numerics
        if num.integrator == "implicit":
            dt = num.dt_factor * self.dt_stable
        elif num.dt is None:  # the explicit step, and the adaptive integrator's smallest
            dt = num.safety * self.dt_stable
        elif num.dt > self.dt_stable:
            raise ValueError(f"dt = {num.dt:g} exceeds the stability limit of this mesh: "
                             f"allowed range (0, {self.dt_stable:.6g}]")
        else:
            dt = num.dt
        if resume_dt is not None and abs(resume_dt - dt) <= checkpoint.DT_ROUNDOFF * dt:
            return float(resume_dt)
        return dt

    @property
    def record_dt(self) -> float:
        """Time between two records of the loading stage."""
        return self.params.record_du / self.params.loading.v_rod

    @classmethod
    def resume(cls, folder, params: SimulationParams | None = None) -> "Simulation":
        """Set up a run again from the newest good checkpoint in ``folder``.

        ``folder`` is a result folder (its ``checkpoints/`` subfolder is used) or a checkpoint
        folder. :meth:`run` then continues where the checkpoint left off.

        Parameters
        ----------
        folder : path
        params : SimulationParams or None
            None takes the checkpoint's. Others may differ from them only in
            ``u_end``, ``stop_after_events`` and ``snapshot_u`` (to extend a run).

        Raises
        ------
        skfric.checkpoint.CheckpointError
            When there is no usable checkpoint.
        """
        return cls.from_checkpoint(checkpoint.latest(folder, required=True), params)

    @classmethod
    def from_checkpoint(cls, data: dict, params: SimulationParams | None = None
                        ) -> "Simulation":
        """Set up a run again from a checkpoint already read (:func:`checkpoint.latest`);
        ``params`` as in :meth:`resume`."""
        sim = cls(params if params is not None else data["params"],
                  resume_dt=data["meta"]["dt"])
        sim._stage = checkpoint.restore(sim, data)
        sim.resumed_from = data["path"]
        return sim

    def checkpoint(self, folder) -> Path:
        """Write a checkpoint of the loading stage now (see :mod:`skfric.checkpoint`)."""
        if self._stage is None:
            raise RuntimeError("a checkpoint needs a run in its loading stage")
        stage = dict(self._stage, wall_s=self._stage["wall_s"]
                     + time.perf_counter() - self._wall_start)
        return checkpoint.save(folder, self, stage)

    def run(self, out: str | Path | None = None, progress: bool = False,
            drop: float = 0.01, observers: Sequence[Callable[["Simulation"], None]] = (),
            threads="auto", checkpointer: checkpoint.Checkpointer | None = None,
            should_stop: Callable[[], bool] | None = None) -> Result:
        """Relax under the load (by ``numerics.relax``), then push with the rod up to
        ``u_end``.

        A simulation made by :meth:`resume` skips the relaxation and continues its loading
        stage from the checkpoint.

        Parameters
        ----------
        out : path or None
            Result folder to write (also on failure, with what was recorded).
        progress : bool
            Show the progress of the relaxation (its time and the largest nodal speed) and
            of the loading (U and F_T/F_N) on standard error: a bar on a terminal, a line
            every few seconds otherwise (see :mod:`skfric.progress`).
        drop : float
            Smallest fall of F_T/F_N that counts as a slip event for ``mu_m`` (and for
            ``params.stop_after_events``).
        observers : sequence of callables
            Each is called as ``observer(simulation)`` after every record of the loading
            stage (to write VTK frames, ...); it may read ``simulation.loop``,
            ``simulation.recorder`` and ``simulation.block`` but must not change them.
        threads : int or "auto"
            numba threads for the loading stage; "auto" keeps measuring and uses the fastest
            count (see :mod:`skfric.threads`). The results do not depend on it.
        checkpointer : skfric.checkpoint.Checkpointer or None
            Writes periodic checkpoints after the records, and a last one when the run
            completes (its final state) or stops on request.
        should_stop : callable or None
            Called after every record of the loading stage (after the observers and the
            checkpointer); once it returns True the run stops there as SIGTERM or a first
            Ctrl-C makes it (see :func:`stop_at_next_record`).

        Raises
        ------
        SimulationError
            On a blow-up (non-finite state or runaway energy); names the step, t and U and
            carries the partial result (also written to ``out``).
        KeyboardInterrupt
            When the loading stage stopped on request or was interrupted; the result up to
            there is written to ``out`` first.
        """
        self._wall_start = time.perf_counter()
        tuner = ThreadTuner(threads)
        fresh = self._stage is None
        if fresh:
            try:
                self._relax(tuner, progress)
            except BaseException:
                tuner.restore()
                raise
        try:
            status, message = self._load(tuner, progress, drop, observers, checkpointer, fresh,
                                         should_stop)
        finally:
            tuner.restore()
        wall_s = self._stage["wall_s"] + time.perf_counter() - self._wall_start
        result = self._result(status, wall_s, drop)
        if out is not None:
            result.save(out)
        if status == "blew-up":
            raise SimulationError(message, result)
        if status == "interrupted":
            raise KeyboardInterrupt(message)
        return result

    def _relax(self, tuner: ThreadTuner, progress: bool) -> None:
        """The relaxation stage by the protocol of ``numerics.relax`` (the load applied, the
        rod free); then the first record and the loading stage's bookkeeping."""
        num, loop = self.params.numerics, self.loop
        if num.relax == "static":
            state = static_equilibrium(self.matrices, self.f_ext, self.block)
            loop.start_from(state.u, state.normal)
            relax_t = 0.0
        else:
            relax_t = self._relax_dynamic(tuner, progress)
        self.recorder.record(loop)
        self._stage = {"relax_time": relax_t,
                       "relax_wall_s": time.perf_counter() - self._wall_start,
                       "energy0": self.whole.total(loop.kinetic_energy()
                                                   + loop.elastic_energy()),
                       "loop_wall_s": 0.0, "wall_s": 0.0}

    def _relax_dynamic(self, tuner: ThreadTuner, progress: bool) -> float:
        """Step the loop to rest, friction on: ``relax="speed"`` or ``"ramp"``; its time."""
        num, loop = self.params.numerics, self.loop
        v_tol = num.relax_v_tol * self.params.loading.v_rod
        relax_bar = Progress("relaxation t", enabled=progress)

        def show(t, max_speed):
            relax_bar.update(t, f"max speed {max_speed / v_tol:.3g} x the rest "
                                f"threshold {v_tol:.3g}")
        try:
            if num.relax == "ramp":
                return loop.relax_ramp(num.relax_ramp_t, num.relax_hold_t,
                                       on_chunk=tuner.measured, on_progress=show)
            return loop.relax(v_tol, num.relax_t_max, on_chunk=tuner.measured,
                              on_progress=show)
        finally:
            relax_bar.close()

    def _load(self, tuner, progress, drop, observers, checkpointer, fresh,
              should_stop) -> tuple[str, str]:
        """The loading stage up to ``u_end`` (or the events asked for): chunks of steps, a
        record after each, then the snapshots, observers and checkpoints due, and the stop
        requests. Returns the status (``"completed"``, ``"blew-up"``, ``"interrupted"``) and
        its message."""
        p, loop, rec, stage = self.params, self.loop, self.recorder, self._stage
        drops = DropTracker(drop)
        for row in rec.rows:
            drops.push(row[COLUMN["ratio"]])
        if not fresh:  # the checkpoint's events: tested once more, for the cap only
            self._events_at_start = drops.finished
            self._events_checked = max(drops.finished - 1, 0)
        # a checkpoint is written after the snapshots due at its record were taken
        pending = sorted(u for u in p.snapshot_u if fresh or u > loop.rod_displacement)
        bar = Progress("U", total=p.u_end, enabled=progress, start=loop.rod_displacement)
        bar.update(loop.rod_displacement)
        try:
            with stop_at_next_record() as request:
                while loop.rod_displacement < p.u_end:
                    self.stopped_by = self._stop(drops, drop)
                    if self.stopped_by is not None:
                        break
                    t1, steps = time.perf_counter(), loop.steps
                    finite = loop.advance_for(self.record_dt)
                    chunk_s = time.perf_counter() - t1
                    stage["loop_wall_s"] += chunk_s
                    tuner.measured(chunk_s, loop.steps - steps)
                    row = rec.record(loop)
                    drops.push(row[COLUMN["ratio"]])
                    if not finite or _runaway(row, stage["energy0"]):
                        return "blew-up", (
                            f"blow-up ({loop.failure or 'non-finite state or runaway energy'}"
                            f") at step "
                            f"{loop.steps}, t = {loop.t:.6g}, U = {loop.rod_displacement:.6g} "
                            f"(dt = {self.dt:.3g}); the record up to there is kept")
                    while pending and loop.rod_displacement >= pending[0]:
                        pending.pop(0)
                        rec.snapshot(loop)
                    for observer in observers:
                        observer(self)
                    if checkpointer is not None:
                        checkpointer(self)
                    bar.update(loop.rod_displacement, self._status(row), self.expected_end()[0])
                    if request.by is None and should_stop is not None and should_stop():
                        request.by = "request"
                    if request.by is not None:  # at a record: the checkpoint resumes exactly
                        if checkpointer is not None:
                            checkpointer.write(self)
                        return "interrupted", (f"stopped ({request.by}) at U = "
                                               f"{loop.rod_displacement:.6g}")
                if self.stopped_by is None:
                    self.stopped_by = "u_end"
                elif rec.rows:  # the last event, counted by the test that stopped the run
                    bar.update(loop.rod_displacement, self._status(rec.rows[-1]))
                if checkpointer is not None:
                    checkpointer.write(self)
        except KeyboardInterrupt:  # a second Ctrl-C or SIGTERM: keep the record
            return "interrupted", "interrupted (Ctrl-C or SIGTERM)"
        finally:
            bar.close()
        return "completed", ""

    def expected_end(self) -> tuple[float, str]:
        """Where the loading stage is expected to end, and why: ``(u_end, "u_end")``, or for
        a run with ``until_stationary`` ``(U, "bulk_cap")`` where its last bulk slip is
        expected (:func:`skfric.events.expected_u_of_cap`), when that lies between the rod's
        displacement and ``u_end``. Such a run stops earlier where its cycles become
        stationary.

        Returns
        -------
        tuple of (float, str)
            ``U`` (length) and ``"u_end"`` or ``"bulk_cap"``.
        """
        p, u = self.params, self.loop.rod_displacement
        if p.until_stationary is not None:  # only then are the events analysed
            u_cap = events.expected_u_of_cap(
                [e.U_peak for e in self.finished_events if e.bulk], p.until_stationary)
            if u_cap is not None and u < u_cap < p.u_end:
                return u_cap, "bulk_cap"
        return p.u_end, "u_end"

    def _status(self, row) -> str:
        """The progress bar's text at a record: ``F_T/F_N``, and with ``until_stationary`` the
        bulk slips so far against the cap."""
        text = f"F_T/F_N={row[COLUMN['ratio']]:.4f}"
        if self.params.until_stationary is not None:  # the events are analysed then only
            n_bulk = sum(e.bulk for e in self.finished_events)
            text += f", bulk {n_bulk}/{self.params.until_stationary}"
        return text

    def _stop(self, drops: DropTracker, drop: float) -> str | None:
        """Why the loading stage ends before ``u_end`` now, None while it goes on:
        ``"events"`` once ``stop_after_events`` events are over; with ``until_stationary``,
        ``"stationary"`` once the finished events' bulk cycles are stationary
        (:func:`skfric.events.stationary`), else ``"bulk_cap"`` once that many bulk events
        are over. The event analysis runs once per finished event. A resumed run tests for
        stationary cycles only once an event has finished after its checkpoint (so a run
        that stopped there goes on to its next event), and for the cap at once."""
        p = self.params
        if p.stop_after_events is not None and drops.finished >= p.stop_after_events:
            return "events"
        if p.until_stationary is None or drops.finished <= self._events_checked:
            return None
        self._events_checked = drops.finished
        analysis = events.analyse_series(
            self.recorder.series(), p.geometry.L * p.geometry.W,
            events.default_v_quasi(p.to_dict()), drop)
        finished = self.finished_events = analysis.events[:drops.finished]
        if drops.finished > self._events_at_start and events.stationary(finished) is not None:
            return "stationary"
        if sum(e.bulk for e in finished) >= p.until_stationary:
            return "bulk_cap"
        return None

    def _result(self, status, wall_s, drop) -> Result:
        series = self.recorder.series()
        peaks = peaks_before_drops(series["ratio"], drop)
        mu_m = [float(series["ratio"][i]) for i in peaks]
        steps = self.loop.steps
        loop_s = self._stage["loop_wall_s"]
        ndof = self.block.n_dofs
        summary = {
            "status": status,
            "stopped_by": self.stopped_by if status == "completed" else None,
            "mu_m": mu_m,
            "mu_m_first": mu_m[0] if mu_m else None,
            "U_at_mu_m": [float(series["U"][i]) for i in peaks],
            "max_ratio": float(series["ratio"].max()) if series["ratio"].size else None,
            "drop_threshold": drop,
            "steps": steps,
            "U_end": self.loop.rod_displacement,
            "dt": self.dt,
            "dt_stable": self.dt_stable,
            "n_dofs": ndof,
            "n_bottom": self.whole.n_bottom,
            "relax_time": self._stage["relax_time"],
            "relax_wall_s": self._stage["relax_wall_s"],
            "assembly_wall_s": self.assembly_s,
            "wall_s": wall_s,
            "step_us": 1e6 * loop_s / steps if steps else None,
            "ns_per_dof_step": 1e9 * loop_s / (steps * ndof) if steps else None,
            "integrator_stats": self.loop.stats(),
            "resumed_from": str(self.resumed_from) if self.resumed_from else None,
            "params": self.params.to_dict(),
            "versions": versions(),
        }
        interface = {"x": self.whole.xy[:, 0], "y": self.whole.xy[:, 1],
                     "area": self.whole.area, **self.recorder.snapshot_arrays()}
        result = Result(summary=summary, series=series, interface=interface)
        summary.update(events.summary_entries(result, drop=drop))
        return result


def slip_threshold(law, v_rod: float) -> float:
    """Speed above which the recorder counts a node as slipping: the law's ``v_e`` (the
    speed its regularised static friction reaches ``mu_S`` at) where it has a single
    positive one, otherwise (no ``v_e``, per-node values, or exact static friction with
    ``v_e = 0``) ``SLIP_OVER_VROD * v_rod``."""
    v_e = getattr(law, "v_e", None)
    if v_e is not None and np.ndim(v_e) == 0 and float(v_e) > 0.0:
        return float(v_e)
    return SLIP_OVER_VROD * v_rod


def _runaway(row, energy0: float) -> bool:
    """A non-finite state, or kinetic + elastic energy far above all the work put in."""
    energy = row[COLUMN["kinetic"]] + row[COLUMN["elastic"]]
    works = abs(row[COLUMN["rod_work"]]) + abs(row[COLUMN["pressure_work"]]) + energy0
    return not np.isfinite(energy) or energy > 100.0 * works + 1e-300


@contextlib.contextmanager
def interrupt_on_sigterm():
    """Make SIGTERM (a batch system's or ``kill``'s stop) interrupt a run like Ctrl-C, so that
    it keeps its record; only in the main thread, where Python handles signals."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def stop_at_next_record():
    """While the loading stage runs, SIGTERM or a first Ctrl-C asks it to stop at its next
    record, after a last checkpoint there (so a resumed run loses nothing and is bitwise the
    uninterrupted one); a second one interrupts at once, keeping the record but not the
    steps since the last checkpoint. Yields the request, whose ``by`` names what made it
    (None while none did). Only the main thread handles signals: elsewhere ``by`` is set by
    the caller alone."""
    request = types.SimpleNamespace(by=None)
    if threading.current_thread() is not threading.main_thread():
        yield request
        return

    def ask(signum, frame):
        if request.by is not None:
            raise KeyboardInterrupt(f"signal {signum}")
        request.by = signal.Signals(signum).name
        print(f"\n{request.by}: stopping at the next record (again to stop at once)",
              file=sys.stderr)
    previous = {s: signal.signal(s, ask) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield request
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def run(params: SimulationParams, out=None, progress: bool = False, **kwargs) -> Result:
    """Set up and run a simulation; see :meth:`Simulation.run`."""
    return Simulation(params).run(out=out, progress=progress, **kwargs)

"""Recording a run: time series, interface snapshots and the stick-slip peaks.

The recorder reads a :class:`skfric.stepping.ContactLoop` between kernel calls; it never steps.
Everything it records is the whole block's: for a half block (``Numerics(half=True)``) the
totals are doubled and the interface fields mirrored by :class:`skfric.symmetry.WholeBlock`.
"""

from __future__ import annotations

import numpy as np

from .interface import interface_fields, snapshot_fields
from .params import real
from .stepping import constraints as kernels

#: Time-series columns, in order.
SERIES = (
    "t", "U", "F_T", "F_N", "ratio", "F_bottom", "slip_area", "contact_area", "max_slip_speed",
    "kinetic", "elastic", "discrete_energy", "rod_work", "pressure_work", "viscous_dissipation",
    "friction_dissipation", "contact_dissipation", "numerical_dissipation", "dt",
)

#: Column index of each time-series name in a recorded row.
COLUMN = {name: k for k, name in enumerate(SERIES)}


class Recorder:
    """Collects the time series and the interface snapshots of a run.

    Parameters
    ----------
    bottom_area : ndarray, shape (n_bottom,)
        Tributary area of each bottom node.
    f_n : float
        The nominal normal load ``F_N = P_ext A_0``.
    slip_threshold : float
        A node slips when its speed exceeds this (the paper's ``v_e``).
    whole : skfric.symmetry.WholeBlock or None
        The whole block of a half block's model (totals doubled, interface fields
        mirrored); None: the model is the whole block.
    """

    def __init__(self, bottom_area: np.ndarray, f_n: float, slip_threshold: float,
                 whole=None):
        self.area = np.asarray(bottom_area, dtype=float)
        self.whole = whole
        self._factor = 1.0 if whole is None else float(whole.factor)
        self.f_n = float(f_n)
        self.slip_threshold = float(slip_threshold)
        self.rows: list[tuple] = []
        self.snapshots: list[dict] = []

    def interface(self, loop) -> dict:
        """Interface fields of the whole block at the current step (see
        :data:`skfric.interface.SNAPSHOT_FIELDS`)."""
        fields = interface_fields(loop, self.area, loop.bottom_nodes, self.slip_threshold)
        if self.whole is not None:
            fields = self.whole.fields(fields)
        return snapshot_fields(fields)

    def record(self, loop) -> tuple:
        """Append one row of the time series (the whole block's totals); return it."""
        in_contact = loop.normal > 0
        slipping = in_contact & (loop.speed > self.slip_threshold)
        e = loop.energy
        k = self._factor  # whole-block total per model total
        f_t = k * loop.friction_force
        with np.errstate(over="ignore", invalid="ignore"):  # a blown-up state is kept too
            row = (
                loop.t, loop.rod_displacement, f_t, self.f_n, f_t / self.f_n,
                k * float(loop.normal.sum()), k * float(self.area[slipping].sum()),
                k * float(self.area[in_contact].sum()),
                float(loop.speed[in_contact].max()) if in_contact.any() else 0.0,
                k * loop.kinetic_energy(), k * loop.elastic_energy(),
                k * loop.discrete_energy(), k * e[kernels.W_ROD], k * e[kernels.W_PRESSURE],
                k * e[kernels.D_VISCOUS], -k * e[kernels.W_FRICTION],
                -k * e[kernels.W_CONTACT], k * e[kernels.D_NUMERICAL], loop.step_size,
            )
        self.rows.append(row)
        return row

    def snapshot(self, loop) -> None:
        """Store the interface fields with the current U and t."""
        snap = self.interface(loop)
        snap["U"] = loop.rod_displacement
        snap["t"] = loop.t
        self.snapshots.append(snap)

    def series(self) -> dict[str, np.ndarray]:
        """The time series as arrays, one per column of :data:`SERIES`."""
        data = np.array(self.rows, dtype=float).reshape(-1, len(SERIES))
        return {name: data[:, k] for k, name in enumerate(SERIES)}

    def snapshot_arrays(self) -> dict[str, np.ndarray]:
        """Snapshots stacked: each field ``(n_snapshots, n_bottom)`` (the whole block's bottom
        nodes), plus ``U`` and ``t``."""
        if not self.snapshots:
            return {}
        return {k: np.array([s[k] for s in self.snapshots]) for k in self.snapshots[0]}


class DropTracker:
    """Streaming hysteresis scan for the maxima of a signal that are followed by a drop.

    Track the running maximum; once the signal falls more than ``drop`` below it, that
    maximum is a peak, and the scan tracks the minimum until the signal rises more than
    ``drop`` above it again: that event is then *finished*. A maximum still rising at the end
    of the record is not a peak.

    Parameters
    ----------
    drop : float
        The smallest fall that counts as a slip event (units of the signal), ``> 0``.

    Attributes
    ----------
    peaks : list of int
        Indices (in push order) of the confirmed peaks.
    finished : int
        Events whose drop is over (the signal has climbed ``drop`` above its minimum).
    """

    def __init__(self, drop: float):
        self.drop = real("drop", drop, low=0.0, low_open=True)
        self.peaks: list[int] = []
        self.finished = 0
        self._rising = True
        self._best = (0, -np.inf)  # index and value of the running extremum
        self._n = 0

    def push(self, x: float) -> None:
        """Scan the next value of the signal."""
        i, best = self._best
        if self._rising:
            if x > best:
                self._best = (self._n, x)
            elif x < best - self.drop:
                self.peaks.append(i)
                self._rising = False
                self._best = (self._n, x)
        else:
            if x < best:
                self._best = (self._n, x)
            elif x > best + self.drop:
                self.finished += 1
                self._rising = True
                self._best = (self._n, x)
        self._n += 1


def peaks_before_drops(ratio: np.ndarray, drop: float) -> np.ndarray:
    """Indices of the maxima of ``ratio`` that are followed by a fall of more than ``drop``.

    See :class:`DropTracker` for the scan.

    Parameters
    ----------
    ratio : ndarray, shape (n,)
        The signal, e.g. F_T / F_N.
    drop : float
        The smallest fall that counts as a slip event (same units as ``ratio``), ``> 0``.
    """
    tracker = DropTracker(drop)
    for x in ratio:
        tracker.push(float(x))
    return np.asarray(tracker.peaks, dtype=np.int64)

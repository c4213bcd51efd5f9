"""Stick-slip event analysis of a run's record: cycles, mu_M, drops, precursors, A_c.

The time series of :mod:`skfric.record` (one row per record, ``F_T/F_N``, the slip area
``A`` = area of the contact nodes slipping faster than ``v_e``, the contact area and the largest
slip speed) is split into stick-slip cycles at the drops of ``F_T/F_N``:

* an **event** is a maximum of ``F_T/F_N`` followed by a fall of more than ``drop``
  (:func:`skfric.record.peaks_before_drops`); its ``mu_M`` is that maximum (the paper's
  macroscopic static friction coefficient, Fig. 2(a)), its drop is ``mu_M`` minus the lowest
  ``F_T/F_N`` before the ratio climbs again;
* a **cycle** runs from the end of the previous event (its minimum; the start of the record
  for the first) to the end of this one, so ``mu_M`` is the largest ``F_T/F_N`` of its cycle;
* the event is **bulk** when, at some record of its fast phase, every node in contact slips
  (``A`` equals the contact area), else it is an **arrested precursor burst**;
* the **fast phase** is the run of records whose largest slip speed exceeds ``v_quasi``
  around the fastest record of the event; before it the interface is quasi-static. The
  **critical area** ``A_c`` is the largest precursor area of the cycle's quasi-static records
  (Fig. 3(b): ``A`` creeps up with ``U`` until its propagation suddenly speeds up);
* ``A_c`` **at the crossing** is the slip area interpolated to where the largest slip speed
  first exceeds ``v_quasi`` after the ``A_c`` record (linear in ``log`` speed between the
  two records around it): the area just before bulk sliding, the paper's definition. The
  two differ where the cycle's largest quasi-static area comes from its early creep (on
  L = W = 0.5 H at dx = H/10 the slip area is 0.49 early in the cycle and 0.40-0.44 when
  the runaway starts) and where the records are too far apart: at the end of a precursor
  phase ``A`` grows by several nodes per record of the default spacing ``dx/5000``, so
  both values depend on where the records fall; with records ``dx/100000`` apart they are
  resolved to about a node (``Numerics.record_du``; docs, "A_c/A_0 and the record
  interval");
* the bulk cycles are **stationary** once the last :data:`STATIONARY_CYCLES` bulk events
  after the first cycle (which starts from the relaxed state and is never part of it) have
  ``mu_M`` within ``stationary_rtol`` (relative) of their mean and show no trend (they do not
  rise or fall monotonically by more than :data:`TREND_RTOL` of their mean): a slowly
  ratcheting sequence is not stationary however close its neighbours are. A sequence that
  alternates between two values (period 2: each of the last four within ``stationary_rtol``
  of the one two before it, the four without a trend) is stationary too: the default case
  at ``dx = H/10`` repeats 0.2976, 0.2938, 0.2976, 0.2938. The **stationary** ``mu_M``
  (and ``A_c``) is then the mean over those last bulk events (not over earlier ones that
  happen to lie within the tolerance: they may belong to the approach).

All quantities are dimensionless ratios (``F_T/F_N``, ``A/A_0`` with ``A_0 = L W``) except
``U`` (length) and ``t`` (time), which keep the units of the run.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .params import STATIONARY_CYCLES, real
from .record import peaks_before_drops

#: Default smallest fall of F_T/F_N that counts as an event (as in ``Simulation.run``).
DEFAULT_DROP = 0.01

#: Default ``v_quasi / v_c``: a node slipping at a tenth of ``v_c`` has lost a tenth of its
#: strength drop ``mu_S - mu_K`` (Methods, eq. mu_v), so the weakening, not the rod, drives it.
QUASI_OVER_VC = 0.1

#: Default ``v_quasi / V_rod`` for a law without ``v_c`` (a precursor driven by the rod slips
#: at most at a few ``V_rod``).
QUASI_OVER_VROD = 5.0

#: Default largest distance of a stationary cycle's mu_M from their mean, relative to it:
#: 0.5 %, the accuracy asked of the adaptive integrator's mu_M at H/10.
DEFAULT_STATIONARY_RTOL = 0.005

#: A monotone rise or fall of the tested mu_M (the last three, or four) larger than this
#: fraction of their mean is a trend (a fifth of the default tolerance: a drift of 0.05 %
#: per cycle is too slow to move a mean by the tolerance within ten cycles).
TREND_RTOL = 0.001

#: A record is "every node in contact slips" when A >= this fraction of the contact area
#: (round-off only: both areas are sums of the same tributary areas).
BULK_FRACTION = 1.0 - 1e-9


@dataclasses.dataclass(frozen=True)
class Event:
    """One stick-slip event and its cycle (indices are records of the time series).

    Attributes
    ----------
    cycle : int
        0 for the first event of the record.
    i_start, i_peak, i_fast, i_min : int
        Start of the cycle, the peak of ``F_T/F_N``, the first record of the fast phase and the
        lowest ``F_T/F_N`` after the peak (end of the cycle).
    U_peak, t_peak : float
        Rod displacement (length) and time at the peak.
    mu_m : float
        ``F_T/F_N`` at the peak: the largest of the cycle.
    ratio_min, drop : float
        Lowest ``F_T/F_N`` after the peak and ``mu_m - ratio_min``.
    U_min : float
        Rod displacement at ``i_min``.
    bulk : bool
        Every contact node slipped at some record of the fast phase.
    max_slip_fraction : float
        Largest ``A / contact area`` over the event (peak to minimum).
    area_c : float
        ``A_c/A_0``: largest quasi-static precursor area of the cycle.
    i_c : int
        Record where ``A_c`` is reached.
    U_c : float
        Rod displacement at ``i_c``.
    area_c_crossing : float
        ``A/A_0`` where the largest slip speed first exceeds ``v_quasi`` after ``i_c``
        (interpolated; see the module's docstring); NaN when it does not before ``i_min``.
    """

    cycle: int
    i_start: int
    i_peak: int
    i_fast: int
    i_min: int
    U_peak: float
    t_peak: float
    mu_m: float
    ratio_min: float
    drop: float
    U_min: float
    bulk: bool
    max_slip_fraction: float
    area_c: float
    i_c: int
    U_c: float
    area_c_crossing: float

    def as_dict(self) -> dict:
        """JSON-ready dictionary (plain ints, floats and bools; None for NaN)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = bool(v) if isinstance(v, (bool, np.bool_)) else (
                int(v) if isinstance(v, (int, np.integer)) else _finite_or_none(v))
        return out


def _finite_or_none(value) -> float | None:
    value = float(value)
    return value if np.isfinite(value) else None


def area_at_crossing(area: np.ndarray, speed: np.ndarray, first: int, stop: int,
                     v_quasi: float) -> float:
    """The slip area interpolated to where ``speed`` first exceeds ``v_quasi`` in records
    ``first..stop - 1``: linear in ``log(speed)`` between the record before and the one
    after (linear in ``speed`` where the one before has no slip speed). NaN when the speed
    stays at or below ``v_quasi``; ``area[first]`` when it already exceeds it there."""
    above = np.flatnonzero(speed[first:stop] > v_quasi)
    if above.size == 0:
        return float("nan")
    j = first + int(above[0])
    if j == first:
        return float(area[j])
    i = j - 1
    if speed[i] > 0:
        w = np.log(v_quasi / speed[i]) / np.log(speed[j] / speed[i])
    else:
        w = v_quasi / speed[j]
    return float(area[i] + w * (area[j] - area[i]))


@dataclasses.dataclass(frozen=True)
class Stationary:
    """The repeating stick-slip cycle.

    Attributes
    ----------
    mu_m, mu_m_std : float
        Mean and standard deviation of ``mu_M`` over the stationary bulk events.
    area_c, area_c_std : float
        Same for ``A_c/A_0``.
    area_c_crossing : float
        Mean ``A_c/A_0`` at the crossing of ``v_quasi`` (NaN when an event lacks it).
    cycles : tuple of int
        The cycles (``Event.cycle``) averaged.
    period : int
        1 when every bulk slip repeats the last, 2 when they alternate between two (the
        means are then over two periods).
    """

    mu_m: float
    mu_m_std: float
    area_c: float
    area_c_std: float
    area_c_crossing: float
    cycles: tuple[int, ...]
    period: int = 1


@dataclasses.dataclass(frozen=True)
class EventAnalysis:
    """Events of a record, the precursor area and the stationary cycle.

    Attributes
    ----------
    events : tuple of Event
    U : ndarray, shape (n_records,)
        Rod displacement of every record (length).
    area : ndarray, shape (n_records,)
        Precursor (slip) area ``A/A_0`` of every record.
    stationary : Stationary or None
        None while the bulk cycles are not stationary (see the module docstring).
    settings : dict
        ``drop``, ``v_quasi``, ``stationary_rtol`` used.
    """

    events: tuple[Event, ...]
    U: np.ndarray
    area: np.ndarray
    stationary: Stationary | None
    settings: dict

    @property
    def bulk(self) -> tuple[Event, ...]:
        """The bulk events."""
        return tuple(e for e in self.events if e.bulk)

    def cycle_slice(self, event: Event) -> slice:
        """Records of ``event``'s cycle, start to minimum inclusive."""
        return slice(event.i_start, event.i_min + 1)

    def summary(self) -> dict:
        """JSON-ready entries for ``summary.json`` (see :func:`summary_entries`)."""
        st = self.stationary
        bulk = self.bulk
        return {
            "events": [e.as_dict() for e in self.events],
            "n_events": len(self.events),
            "n_bulk": len(bulk),
            "mu_m_bulk": [e.mu_m for e in bulk],
            "A_c_over_A0": [e.area_c for e in bulk],
            "A_c_crossing_over_A0": [_finite_or_none(e.area_c_crossing) for e in bulk],
            "stationary": st is not None,
            "mu_m_stationary": None if st is None else st.mu_m,
            "mu_m_stationary_std": None if st is None else st.mu_m_std,
            "A_c_stationary": None if st is None else st.area_c,
            "A_c_stationary_std": None if st is None else st.area_c_std,
            "A_c_crossing_stationary": None if st is None else _finite_or_none(
                st.area_c_crossing),
            "stationary_cycles": [] if st is None else list(st.cycles),
            "stationary_period": None if st is None else st.period,
            "event_settings": dict(self.settings),
        }

    def best_mu_m(self) -> tuple[float | None, float | None, bool]:
        """``(mu_M, A_c/A_0, stationary)`` of :func:`kept_values` (None, None, False without
        events)."""
        kept = kept_values(self.summary())
        if kept is None:
            return None, None, False
        return kept["mu_m"], kept["area_c"], kept["stationary"]


def kept_values(entries: dict) -> dict | None:
    """The values a run stands for: its stationary means, else its last bulk event's, else
    its last event's.

    Parameters
    ----------
    entries : dict
        The event entries of a ``summary.json`` (:meth:`EventAnalysis.summary`), or the
        whole summary.

    Returns
    -------
    dict or None
        ``mu_m``, ``area_c`` and ``area_c_crossing`` (``A_c/A_0`` by the two definitions),
        ``mu_m_std`` and ``area_c_std`` (the spread over the stationary cycles, 0 when not
        stationary), ``stationary`` and ``bulk`` (whether the values are those of bulk
        slips); None without events.
    """
    if entries.get("stationary"):
        return {"mu_m": entries["mu_m_stationary"], "area_c": entries["A_c_stationary"],
                "area_c_crossing": entries.get("A_c_crossing_stationary"),
                "mu_m_std": entries["mu_m_stationary_std"],
                "area_c_std": entries["A_c_stationary_std"], "stationary": True, "bulk": True}
    found = entries.get("events", [])
    bulk = [e for e in found if e["bulk"]]
    pool = bulk or found
    if not pool:
        return None
    last = pool[-1]
    return {"mu_m": last["mu_m"], "area_c": last["area_c"],
            "area_c_crossing": last.get("area_c_crossing"), "mu_m_std": 0.0, "area_c_std": 0.0,
            "stationary": False, "bulk": bool(bulk)}


def _check_series(series: dict) -> int:
    needed = ("U", "t", "ratio", "slip_area", "contact_area", "max_slip_speed")
    missing = [k for k in needed if k not in series]
    if missing:
        raise ValueError(f"series lacks the columns {missing} (need {list(needed)})")
    n = len(series["U"])
    for k in needed:
        if len(series[k]) != n:
            raise ValueError(f"series[{k!r}] has {len(series[k])} records, series['U'] has {n}")
    return n


def analyse_series(series: dict, area0: float, v_quasi: float, drop: float = DEFAULT_DROP,
                   stationary_rtol: float = DEFAULT_STATIONARY_RTOL) -> EventAnalysis:
    """Split a time series into stick-slip events (see the module docstring).

    Parameters
    ----------
    series : dict of ndarray
        Needs ``U``, ``t``, ``ratio`` (``F_T/F_N``), ``slip_area``, ``contact_area``
        (area units) and ``max_slip_speed`` (speed units), one value per record.
    area0 : float
        Nominal contact area ``A_0 = L W`` (area units), ``> 0``.
    v_quasi : float
        Slip speed above which the interface is no longer quasi-static (speed units), ``> 0``.
    drop : float
        Smallest fall of ``F_T/F_N`` that makes an event, ``> 0``.
    stationary_rtol : float
        Largest distance of a stationary cycle's ``mu_M`` from their mean, relative to the
        mean, ``> 0``.

    Returns
    -------
    EventAnalysis
    """
    n = _check_series(series)
    for name, value in (("area0", area0), ("v_quasi", v_quasi), ("drop", drop),
                        ("stationary_rtol", stationary_rtol)):
        real(name, value, low=0.0, low_open=True)
    U = np.asarray(series["U"], dtype=float)
    t = np.asarray(series["t"], dtype=float)
    # a blown-up run keeps its non-finite last records: they make no event (the hysteresis
    # scan ignores them, the minimum search skips them) and count as neither slow nor fast
    ratio = np.asarray(series["ratio"], dtype=float)
    low = np.where(np.isfinite(ratio), ratio, np.inf)
    slip = np.nan_to_num(np.asarray(series["slip_area"], dtype=float), nan=0.0, posinf=0.0)
    contact = np.nan_to_num(np.asarray(series["contact_area"], dtype=float), nan=0.0,
                            posinf=0.0)
    speed = np.nan_to_num(np.asarray(series["max_slip_speed"], dtype=float), nan=0.0,
                          posinf=0.0)
    area = slip / area0
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(contact > 0, slip / np.where(contact > 0, contact, 1.0), 0.0)
    fast = speed > v_quasi
    peaks = peaks_before_drops(np.where(np.isfinite(ratio), ratio, np.nan), drop) if n else \
        np.zeros(0, dtype=np.int64)
    events = []
    start = 0
    for k, ip in enumerate(peaks):
        stop = peaks[k + 1] if k + 1 < len(peaks) else n  # exclusive
        im = int(ip + np.argmin(low[ip:stop]))
        # the fast phase: the contiguous fast records around the fastest one of the event
        # (the rapid propagation may start a record before F_T/F_N peaks)
        # the cycle may begin while the previous bulk slip still decelerates: its loading
        # starts at the first quasi-static record
        lo = start
        while lo < ip and fast[lo]:
            lo += 1
        iv = int(lo + np.argmax(speed[lo:im + 1]))
        if fast[iv]:
            i_fast = iv
            while i_fast > lo and fast[i_fast - 1]:
                i_fast -= 1
        else:  # a drop without fast slip (too coarse a record): the peak ends the loading
            i_fast = int(ip) + 1
        quasi = np.arange(lo, min(i_fast, im + 1))
        quasi = quasi[~fast[quasi]]
        ic = int(quasi[np.argmax(area[quasi])]) if quasi.size else lo
        bulk_window = slice(min(i_fast, int(ip)), im + 1)
        events.append(Event(
            cycle=k, i_start=start, i_peak=int(ip), i_fast=int(i_fast), i_min=im,
            U_peak=float(U[ip]), t_peak=float(t[ip]), mu_m=float(ratio[ip]),
            ratio_min=float(ratio[im]), drop=float(ratio[ip] - ratio[im]), U_min=float(U[im]),
            bulk=bool(np.any(fraction[bulk_window] >= BULK_FRACTION)),
            max_slip_fraction=float(fraction[bulk_window].max()),
            area_c=float(area[ic]), i_c=ic, U_c=float(U[ic]),
            area_c_crossing=area_at_crossing(area, speed, ic, im + 1, v_quasi)))
        start = im
    settings = {"drop": float(drop), "v_quasi": float(v_quasi),
                "stationary_rtol": float(stationary_rtol)}
    return EventAnalysis(events=tuple(events), U=U, area=area,
                         stationary=stationary(events, stationary_rtol), settings=settings)


def stationary(events, rtol: float = DEFAULT_STATIONARY_RTOL) -> Stationary | None:
    """The stationary cycle of a sequence of events, None while there is none.

    Parameters
    ----------
    events : sequence of Event
        In order; only the bulk events after the first cycle count.
    rtol : float
        Largest distance of a stationary ``mu_M`` from the mean, relative to the mean.

    Returns
    -------
    Stationary or None
        Period 1 when the last :data:`STATIONARY_CYCLES` bulk events are within ``rtol`` of
        their mean and show no trend (:data:`TREND_RTOL`); else period 2 when the last four
        alternate (each differs from the one two before it by at most ``rtol`` times their
        mean, and the four show no trend); else None. The means and spreads are over those
        events.
    """
    later = [e for e in events if e.bulk and e.cycle > 0]
    for period, n in ((1, STATIONARY_CYCLES), (2, 4)):
        tail = later[-n:]
        if len(tail) < n:
            return None
        mu = np.array([e.mu_m for e in tail])
        spread = np.abs(mu - mu.mean()) if period == 1 else np.abs(mu[2:] - mu[:-2])
        if not _trend(mu) and np.all(spread <= rtol * mu.mean()):
            break
    else:
        return None
    ac = np.array([e.area_c for e in tail])
    crossing = np.array([e.area_c_crossing for e in tail])
    return Stationary(mu_m=float(mu.mean()), mu_m_std=float(mu.std()),
                      area_c=float(ac.mean()), area_c_std=float(ac.std()),
                      area_c_crossing=float(crossing.mean()),
                      cycles=tuple(e.cycle for e in tail), period=period)


def expected_u_of_cap(u_peaks, cap: int):
    """Where a run capped at ``cap`` bulk slips is expected to reach its last one: the last
    bulk peak so far plus one mean bulk cycle (length in ``U``) per slip still to come.

    Parameters
    ----------
    u_peaks : sequence of float
        ``U`` of the bulk peaks so far (length), in order.
    cap : int
        The run's ``until_stationary``.

    Returns
    -------
    float or None
        None before the first bulk slip. With one slip its ``U`` stands for the cycle's
        length (the first cycle, loaded from rest, is usually the longest, so the estimate
        errs late); the run stops earlier where its cycles become stationary.
    """
    n = len(u_peaks)
    if n == 0:
        return None
    cycle = u_peaks[0] if n == 1 else (u_peaks[-1] - u_peaks[0]) / (n - 1)
    return u_peaks[-1] + max(cap - n, 0) * cycle


def _trend(mu: np.ndarray) -> bool:
    """A monotone rise or fall by more than :data:`TREND_RTOL` of the mean."""
    steps = np.diff(mu)
    return bool((np.all(steps > 0) or np.all(steps < 0))
                and abs(mu[-1] - mu[0]) > TREND_RTOL * mu.mean())


def default_v_quasi(params: dict) -> float:
    """``v_quasi`` of a run from its parameters (``summary["params"]``).

    ``QUASI_OVER_VC * v_c`` when the law has a ``v_c``, else ``QUASI_OVER_VROD * v_rod``.
    """
    law = params.get("law", {})
    if law.get("v_c") is not None:
        return QUASI_OVER_VC * float(law["v_c"])
    return QUASI_OVER_VROD * float(params["loading"]["v_rod"])


def analyse(result, drop: float | None = None, v_quasi: float | None = None,
            stationary_rtol: float = DEFAULT_STATIONARY_RTOL) -> EventAnalysis:
    """Event analysis of a :class:`skfric.results.Result` (or anything with ``summary`` and
    ``series``).

    Parameters
    ----------
    result : Result
    drop : float or None
        Smallest fall of ``F_T/F_N`` that makes an event; None takes the run's
        ``drop_threshold`` (else :data:`DEFAULT_DROP`).
    v_quasi : float or None
        Quasi-static slip-speed bound (speed units); None takes :func:`default_v_quasi`.
    stationary_rtol : float
        See :func:`analyse_series`.
    """
    params = result.summary["params"]
    g = params["geometry"]
    if drop is None:
        drop = result.summary.get("drop_threshold") or DEFAULT_DROP
    if v_quasi is None:
        v_quasi = default_v_quasi(params)
    return analyse_series(result.series, g["L"] * g["W"], v_quasi, drop, stationary_rtol)


def summary_entries(result, **settings) -> dict:
    """The entries to merge into ``summary.json``: ``result.summary.update(summary_entries(r))``.

    Keys: ``events`` (one dict per event, see :class:`Event`), ``n_events``, ``n_bulk``,
    ``mu_m_bulk``, ``A_c_over_A0`` and ``A_c_crossing_over_A0`` (per bulk event; the
    latter None where the speed never crosses ``v_quasi``), ``stationary``, ``mu_m_stationary``,
    ``mu_m_stationary_std``, ``A_c_stationary``, ``A_c_stationary_std``,
    ``A_c_crossing_stationary``,
    ``stationary_cycles``, ``stationary_period``, ``event_settings``. Keyword arguments go
    to :func:`analyse`.
    """
    return analyse(result, **settings).summary()


def annotate(result, **settings):
    """``result`` with :func:`summary_entries` merged into its summary (a new Result; the
    given one is not changed). Keyword arguments go to :func:`analyse`."""
    from .results import Result
    summary = dict(result.summary)
    summary.update(summary_entries(result, **settings))
    return Result(summary=summary, series=result.series, interface=result.interface)


def precursor_area(result) -> tuple[np.ndarray, np.ndarray]:
    """``(U, A/A_0)`` of every record: the precursor slip area against the rod displacement
    (the paper's Fig. 3(b))."""
    g = result.summary["params"]["geometry"]
    return (np.asarray(result.series["U"], dtype=float),
            np.asarray(result.series["slip_area"], dtype=float) / (g["L"] * g["W"]))


def snapshot_targets(analysis: EventAnalysis, event: Event | None = None) -> dict[str, float]:
    """Rod displacements ``U_1..U_4`` for the interface maps of Figs. 3(a) and 5.

    The paper's four instants of one stationary cycle: ``U_1`` the precursor just started
    under the rod, ``U_2`` half way, ``U_3`` at ``A_c`` (just before bulk sliding) and ``U_4``
    during the bulk slip (the record of the event with the largest slip fraction).
    Here ``U_1`` is the first record with a precursor after the last record of the cycle
    without any slip, and ``U_2`` the quasi-static record whose area is closest to
    ``A_c / 2``.

    Parameters
    ----------
    analysis : EventAnalysis
    event : Event or None
        None takes the last bulk event of a stationary cycle (else the last bulk event,
        else the last event).

    Returns
    -------
    dict
        ``{"U1": .., "U2": .., "U3": .., "U4": ..}`` (length units); empty without events.
    """
    if event is None:
        pool = analysis.bulk or analysis.events
        if not pool:
            return {}
        event = pool[-1]
    U, area = analysis.U, analysis.area
    i0, ic = event.i_start, event.i_c
    # the precursor that becomes critical grows from the last record without any slip (the
    # end of the previous slip, or of the slow creep left over by the relaxation, precedes it)
    quiet = np.nonzero(area[i0:ic + 1] == 0)[0]
    i1 = min(i0 + int(quiet[-1]) + 1, ic) if quiet.size else i0
    loading = np.arange(i1, ic + 1)
    i2 = int(loading[np.argmin(np.abs(area[loading] - 0.5 * area[ic]))])
    window = np.arange(event.i_fast, event.i_min + 1)
    i4 = int(window[np.argmax(area[window])]) if window.size else event.i_peak
    return {"U1": float(U[i1]), "U2": float(U[i2]), "U3": float(U[ic]), "U4": float(U[i4])}


__all__ = ["Event", "EventAnalysis", "Stationary", "analyse", "analyse_series",
           "summary_entries", "annotate", "precursor_area", "area_at_crossing",
           "snapshot_targets", "default_v_quasi", "stationary",
           "DEFAULT_DROP", "QUASI_OVER_VC", "QUASI_OVER_VROD", "DEFAULT_STATIONARY_RTOL",
           "STATIONARY_CYCLES", "TREND_RTOL"]

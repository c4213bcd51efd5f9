"""The precursor's area where its fastest node leaves the quasi-static range, per bulk slip.

Usage::

    python benchmarks/precursor_area.py RUN_FOLDER [RUN_FOLDER ...]

``A_c/A_0`` of the event analysis (``skfric.events``) is the largest slip area over the
records whose fastest node is below ``v_quasi``. At the end of a precursor phase the slip
area grows by several nodes per record while the largest slip speed passes ``v_quasi``, so
that value depends on where the last record before the runaway falls. This script prints it
next to the slip area interpolated to where the largest slip speed crosses ``v_quasi``
(linear in ``log`` speed between the two records around the crossing), which does not
depend on the record phase to that order, and the two records' areas (the bracket).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from skfric.events import analyse, default_v_quasi
from skfric.results import Result


def area_at_crossing(series: dict, event, v_quasi: float, area0: float) -> tuple:
    """``(A, A_before, A_after)`` over ``area0``: the slip area interpolated to where the
    largest slip speed first exceeds ``v_quasi`` after the event's ``A_c`` record, and the
    areas of the records on either side; None where the speed never crosses."""
    speed, area = series["max_slip_speed"], series["slip_area"]
    after = np.flatnonzero(speed[event.i_c + 1:] > v_quasi)
    if after.size == 0:
        return None
    j = event.i_c + 1 + int(after[0])
    i = j - 1
    w = (np.log(v_quasi) - np.log(speed[i])) / (np.log(speed[j]) - np.log(speed[i]))
    return ((area[i] + w * (area[j] - area[i])) / area0, area[i] / area0, area[j] / area0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args(argv)
    for folder in a.runs:
        result = Result.load(folder)
        params = result.summary["params"]
        area0 = params["geometry"]["L"] * params["geometry"]["W"]
        v_quasi = default_v_quasi(params)
        bulk = [e for e in analyse(result).events if e.bulk]
        for k, event in enumerate(bulk):
            crossing = area_at_crossing(result.series, event, v_quasi, area0)
            text = (f"{str(folder):>40} #{k + 1}  mu_M {event.mu_m:.5f}  "
                    f"A_c/A0 {event.area_c:.4f}")
            if crossing is not None:
                text += (f"  at v_quasi {crossing[0]:.4f}"
                         f" (records {crossing[1]:.4f} -> {crossing[2]:.4f})")
            print(text)


if __name__ == "__main__":
    main()

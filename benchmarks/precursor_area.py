"""Both ``A_c/A_0`` of every bulk slip of run folders: the recorder's and at ``v_quasi``.

Usage::

    python benchmarks/precursor_area.py RUN_FOLDER [RUN_FOLDER ...]

``A_c/A_0`` of the event analysis (``skfric.events``) is the largest slip area over the
records whose fastest node is below ``v_quasi``. At the end of a precursor phase the slip
area grows by several nodes per record while the largest slip speed passes ``v_quasi``, so
that value depends on where the last record before the runaway falls. The analysis also
gives the slip area interpolated to where the largest slip speed crosses ``v_quasi``
(``Event.area_c_crossing``), which does not depend on the record phase to that order. This
script prints both, re-analysing each folder's time series with the current code (so it
also serves folders written before ``area_c_crossing`` existed).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from skfric.events import analyse
from skfric.results import Result


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args(argv)
    for folder in a.runs:
        for k, event in enumerate(analyse(Result.load(folder)).bulk):
            crossing = ("never crosses v_quasi" if math.isnan(event.area_c_crossing)
                        else f"at v_quasi {event.area_c_crossing:.4f}")
            print(f"{str(folder):>40} #{k + 1}  mu_M {event.mu_m:.5f}  "
                  f"A_c/A0 {event.area_c:.4f}  {crossing}")


if __name__ == "__main__":
    main()

"""Results of a run and their folder: ``summary.json``, ``timeseries.npz``, ``interface.npz``.

``summary.json`` records the parameters and the versions of skfric, numpy, scipy, numba and
scikit-fem, so that every figure can be traced back to its run.
"""

from __future__ import annotations

import dataclasses
import json
from importlib import metadata
from pathlib import Path

import numpy as np

from .files import write_atomic


def added_columns(dt: float) -> dict[str, float]:
    """The time-series columns added since the first layout, with the value each has in a
    record of the fixed-step loops that wrote the earlier files (``dt``: their step)."""
    return {"numerical_dissipation": 0.0, "dt": float(dt)}


def versions() -> dict[str, str]:
    """Versions of skfric and the numerical libraries it stands on."""
    out = {}
    for dist in ("skfric", "numpy", "scipy", "numba", "scikit-fem", "meshio"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


@dataclasses.dataclass
class Result:
    """What a run produced.

    Attributes
    ----------
    summary : dict
        JSON-ready scalars: ``mu_m`` (list), ``mu_m_first``, ``params``, ``versions``,
        ``steps``, ``dt``, ``wall_s``, ``status``, ...
    series : dict of ndarray
        Time series, one array per column of :data:`skfric.record.SERIES`.
    interface : dict of ndarray
        ``x``, ``y`` and ``area`` of the bottom nodes and the snapshots (each field
        ``(n_snapshots, n_bottom)``, plus ``U`` and ``t``).
    """

    summary: dict
    series: dict
    interface: dict

    @property
    def mu_m(self) -> list[float]:
        return self.summary["mu_m"]

    def save(self, folder) -> Path:
        """Write the result folder (created if needed; files replaced atomically)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "summary.json",
                      lambda p: p.write_text(json.dumps(self.summary, indent=2) + "\n"))
        for name, data in (("timeseries.npz", self.series), ("interface.npz", self.interface)):
            def write(p, data=data):
                with open(p, "wb") as fh:
                    np.savez_compressed(fh, **data)
            write_atomic(folder / name, write)
        return folder

    @classmethod
    def load(cls, folder) -> "Result":
        """Read a result folder written by :meth:`save` (by this or an earlier version: a
        column added since gets its value for the fixed-step loops, :func:`added_columns`)."""
        folder = Path(folder)
        summary = json.loads((folder / "summary.json").read_text())
        with np.load(folder / "timeseries.npz") as f:
            series = {k: f[k] for k in f.files}
        n = series["U"].size
        for name, value in added_columns(summary["dt"]).items():  # an earlier layout
            series.setdefault(name, np.full(n, value))
        with np.load(folder / "interface.npz") as f:
            interface = {k: f[k] for k in f.files}
        return cls(summary=summary, series=series, interface=interface)

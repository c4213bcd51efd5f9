"""The interface fields of a contact loop's state: one computation for every reader.

A run's snapshots (:class:`skfric.record.Recorder`, stored in ``interface.npz``) and its VTK
interface frames (:mod:`skfric.vtk`) both hold these fields of the bottom nodes, each
``(n_bottom,)`` or ``(n_bottom, k)``. Nodal pressure and tractions are the loop's nodal forces
divided by the node's tributary area ``a_i = int phi_i dA``, so that their linear interpolant
integrates back to the forces.

This module imports nothing from the stepping code, so readers of results can use it without
loading the kernels.
"""

from __future__ import annotations

import numpy as np

#: Scalar fields, each ``(n_bottom,)``.
SCALAR_FIELDS = ("p", "sigma_fric", "fric_over_p", "slip_speed", "slip")

#: Fields stored in a run's snapshots: the scalars and the in-plane velocity components.
SNAPSHOT_FIELDS = SCALAR_FIELDS + ("vx", "vy")


def interface_fields(loop, bottom_area: np.ndarray, bottom_nodes: np.ndarray,
                     slip_threshold: float) -> dict[str, np.ndarray]:
    """The interface fields of the loop's current state (copies, not views).

    Parameters
    ----------
    loop : skfric.stepping.ContactLoop
        Or any object with ``u``, ``v`` (ndof,), ``normal``, ``speed`` (n_bottom,) and
        ``traction`` (n_bottom, 2) in force units.
    bottom_area : ndarray, shape (n_bottom,)
        Tributary area of each bottom node.
    bottom_nodes : ndarray, shape (n_bottom,), int
        Mesh node of each bottom node.
    slip_threshold : float
        A node in contact slips when its speed exceeds this (the paper's ``v_e``).

    Returns
    -------
    dict
        ``p`` (pressure), ``sigma_fric`` (``|t|``, the frictional stress), ``fric_over_p``
        (NaN where ``p = 0``, the lifted region), ``slip_speed``, ``slip`` (bool: faster
        than ``slip_threshold`` while in contact), each ``(n_bottom,)``; ``traction``
        ``(n_bottom, 2)`` (stress units), ``velocity`` and ``displacement`` ``(n_bottom, 3)``.
    """
    area = np.asarray(bottom_area, dtype=float)
    force = np.asarray(loop.traction, dtype=float)
    p = np.asarray(loop.normal, dtype=float) / area
    sigma = np.hypot(force[:, 0], force[:, 1]) / area
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(p > 0, sigma / np.where(p > 0, p, 1.0), np.nan)
    speed = np.array(loop.speed, dtype=float)
    return {"p": p, "sigma_fric": sigma, "fric_over_p": ratio, "slip_speed": speed,
            "slip": (speed > slip_threshold) & (p > 0), "traction": force / area[:, None],
            "velocity": np.asarray(loop.v, dtype=float).reshape(-1, 3)[bottom_nodes],
            "displacement": np.asarray(loop.u, dtype=float).reshape(-1, 3)[bottom_nodes]}


def snapshot_fields(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The :data:`SNAPSHOT_FIELDS` of :func:`interface_fields`' result."""
    snap = {k: fields[k] for k in SCALAR_FIELDS}
    snap["vx"] = fields["velocity"][:, 0]
    snap["vy"] = fields["velocity"][:, 1]
    return snap


__all__ = ["SCALAR_FIELDS", "SNAPSHOT_FIELDS", "interface_fields", "snapshot_fields"]

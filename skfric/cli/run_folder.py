"""The result folder of ``skfric run``: its default name, and refusing an earlier run's."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from .. import presets
from .errors import UsageError
from .settings import library_default

#: Files of a result folder that ``skfric run`` writes (``--force`` removes them first).
RESULT_FILES = ("summary.json", "timeseries.npz", "interface.npz", "ratio_vs_U.png",
                "step_vs_U.png")
RESULT_FOLDERS = ("checkpoints", "vtk")

#: Longest law tag in a folder name; a longer spec is shortened to its name and a hash.
_MAX_LAW_TAG = 40


def _law_tag(spec: str) -> str:
    spec = spec.strip()
    tag = "".join(c if c.isalnum() or c in "._" else "-" for c in spec.replace("=", ""))
    if len(tag) > _MAX_LAW_TAG:
        tag = tag.split("-", 1)[0] + "-" + hashlib.sha256(spec.encode()).hexdigest()[:8]
    return tag


def default_out(params, given: dict) -> Path:
    """``runs/<preset>_L.._W.._P.._dx..`` and, appended, every other given setting that
    differs from the default case's value.

    Parameters
    ----------
    params : skfric.params.SimulationParams
        The run's parameters.
    given : dict
        The settings given on the command line (:func:`skfric.cli.settings.given`).
    """
    g, load, num = params.geometry, params.loading, params.numerics
    name = given.get("preset", library_default("preset"))
    default = presets.preset(name)
    folder = f"{name}_L{g.L:g}_W{g.W:g}_P{load.p_ext:g}_dx{g.dx:g}"
    if g.H != default.geometry.H:
        folder += f"_H{g.H:g}"
    if load.v_rod != default.loading.v_rod:
        folder += f"_V{load.v_rod:g}"
    if load.rod_side is not None:
        folder += f"_rod{load.rod_side:g}"
    if "law" in given:
        folder += f"_law-{_law_tag(given['law'])}"
    if num.integrator == "implicit":
        folder += f"_implicit{num.dt_factor:g}"
    if num.integrator == "adaptive":
        folder += "_adaptive"
    if num.half:
        folder += "_half"
    if num.tol != default.numerics.tol:
        folder += f"_tol{num.tol:g}"
    if num.dt_max is not None:
        folder += f"_dtmax{num.dt_max:g}"
    if num.dt is not None:
        folder += f"_dt{num.dt:g}"
    if num.record_du is not None:
        folder += f"_rec{num.record_du:g}"
    if num.relax != default.numerics.relax:
        folder += f"_relax-{num.relax}"
    if num.relax == "ramp" and (num.relax_ramp_t, num.relax_hold_t) != (
            default.numerics.relax_ramp_t, default.numerics.relax_hold_t):
        folder += f"_ramp{num.relax_ramp_t:g}-{num.relax_hold_t:g}"
    return Path("runs") / folder


def claim_out(out: Path, force: bool) -> None:
    """Refuse a result folder that holds an earlier run, unless ``force``; with ``force``
    remove that run's files (only those skfric writes).

    Raises
    ------
    UsageError
        Without ``force``, for a folder with an earlier run (naming its status and the ways on).
    """
    earlier = [out / f for f in RESULT_FILES + RESULT_FOLDERS if (out / f).exists()]
    if not earlier:
        return
    if not force:
        try:
            status = json.loads((out / "summary.json").read_text())["status"]
        except (OSError, ValueError, KeyError):
            status = "unfinished"
        raise UsageError(
            f"--out {out} holds the results of an earlier run (status: {status}); continue "
            f"or extend it with 'skfric run --resume {out} [--u-end U]', choose another "
            "--out, or overwrite it with --force")
    for path in earlier:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()

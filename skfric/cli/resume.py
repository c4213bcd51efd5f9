"""The parameters of a resumed ``skfric run``: the checkpoint's, extended by a few flags."""

from __future__ import annotations

import dataclasses

import laws

from .. import checkpoint, params, presets
from .errors import UsageError

#: Settings a resumed run may change (it goes further, or records more on the way): the
#: checkpoint's extendable parameters and the command line's ``snapshot_du``.
EXTENDABLE = checkpoint.EXTENDABLE + ("snapshot_du",)

#: The extendable parameters taken as given (the snapshots are merged with the stored ones).
_REPLACED = tuple(k for k in checkpoint.EXTENDABLE if k != "snapshot_u")


def law_text(law) -> str:
    """A law as its spec, or its description when it has none (per-node parameters)."""
    try:
        return laws.to_spec(law)
    except ValueError:
        return str(law.describe())


def _stored_values(stored) -> dict:
    """The checkpoint's value of every setting that is a field of its geometry, loading or
    numerics (the settings that are plain numbers or names)."""
    values = {}
    for part in (stored.geometry, stored.loading, stored.numerics):
        values.update(dataclasses.asdict(part))
    values.update(params.rod_resolved(stored.to_dict())["loading"])  # rod_side None = 0.1 H
    return values


def _differences(given: dict, stored) -> list[str]:
    """``--flag value (the checkpoint's: ...)`` for every given setting that a resume may
    not change and that differs from the checkpoint's."""
    values = _stored_values(stored)
    differ = []
    for key, value in given.items():
        if key in EXTENDABLE:
            continue
        if key == "law":
            # the law a fresh run of these flags would have (a velocity-weakening spec takes
            # the preset's values for the keys it leaves out)
            same = presets.preset_law(given.get("preset", presets.DEFAULT_PRESET),
                                      stored.loading.v_rod, value) == stored.law
            have = law_text(stored.law)
        elif key == "preset":
            same = presets.preset(value).material == stored.material
            have = f"material {stored.material}"
        else:
            same, have = value == values[key], values[key]
        if not same:
            differ.append(f"--{key.replace('_', '-')} {value} (the checkpoint's: {have})")
    return differ


def resume_params(args, given: dict, stored):
    """The parameters of a resumed run: the checkpoint's, extended by :data:`EXTENDABLE`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``skfric run`` flags (``out``, ``resume``).
    given : dict
        The settings given on the command line.
    stored : skfric.params.SimulationParams
        The checkpoint's parameters.

    Raises
    ------
    UsageError
        Naming every other flag whose value differs from the checkpoint's.
    """
    differ = _differences(given, stored)
    if args.out is not None and args.out.resolve() != args.resume.resolve():
        differ.append(f"--out {args.out} (a resumed run writes into --resume {args.resume})")
    if differ:
        raise UsageError("a resumed run keeps its checkpoint's parameters; these flags differ "
                         "from them: " + "; ".join(differ) + ". Only --u-end, "
                         "--stop-after-events, --until-stationary, --snapshot-u and "
                         "--snapshot-du may change")
    changes = {k: given[k] for k in _REPLACED if k in given}
    u_end = changes.get("u_end", stored.u_end)
    snapshots = tuple(given.get("snapshot_u", ()))
    if "snapshot_du" in given:
        snapshots += presets.snapshots_every(given["snapshot_du"], u_end)
    if snapshots:
        changes["snapshot_u"] = tuple(sorted(set(stored.snapshot_u) | set(snapshots)))
    return stored.replace(**changes) if changes else stored

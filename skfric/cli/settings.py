"""The flags of a run's settings, one table for ``skfric run`` and ``skfric sweep``.

Every setting of :data:`skfric.presets.SETTINGS` has one entry here: its flag, the type of
a value, metavar, argument group and help text. ``skfric run`` adds each as a flag of one
value, ``skfric sweep`` the same ones as list flags (every combination is a case), so the
two subcommands cannot describe a setting differently. A yes/no setting (``half``) is a
flag without a value in ``skfric run`` and a list of ``true``/``false`` (or ``1``/``0``,
``yes``/``no``) in ``skfric sweep``. The default shown in the help is
read from :func:`skfric.presets.preset`'s signature or :class:`skfric.params.Numerics`,
never written here a second time.
"""

from __future__ import annotations

import dataclasses
import inspect
from functools import cache

from .arglist import ListArg

#: Argument groups of the setting flags, in the order the help shows them.
GROUPS = ("block and load", "how far, and what to record", "time stepping")


@dataclasses.dataclass(frozen=True)
class SettingFlag:
    """The command-line flag of one setting of :data:`skfric.presets.SETTINGS`.

    Attributes
    ----------
    setting : str
        The setting (the ``argparse`` dest); the flag is ``--`` and the setting with ``-``
        for ``_``.
    group : str
        One of :data:`GROUPS`.
    kind : callable
        Converts one value (``float``, ``int``, ``str``, :func:`boolean`).
    metavar : str
        Name of a value in the usage line.
    help : str
        What the setting does; the default is appended.
    unset : str
        What the default means when the library's default is None (or empty).
    more : str
        Help text after the default (for example the list of laws).
    choices : tuple of str or None
        The allowed values, checked by ``argparse`` in ``skfric run``.
    several : bool
        One run takes a list of values (``snapshot_u``).
    swept : bool
        ``skfric sweep`` offers the setting (:data:`skfric.sweep.SETTINGS`).
    switch : bool
        A yes/no setting: ``skfric run`` takes the bare flag for yes (``kind`` is
        :func:`boolean` for the sweep's lists).
    """

    setting: str
    group: str
    kind: type
    metavar: str
    help: str
    unset: str = "none"
    more: str = ""
    choices: tuple | None = None
    several: bool = False
    swept: bool = True
    switch: bool = False

    @property
    def flag(self) -> str:
        """The option string, e.g. ``--p-ext``."""
        return "--" + self.setting.replace("_", "-")


def boolean(text: str) -> bool:
    """A yes/no value: ``true``/``1``/``yes`` or ``false``/``0``/``no`` (any case).

    Raises
    ------
    ValueError
        For any other text.
    """
    value = {"true": True, "1": True, "yes": True,
             "false": False, "0": False, "no": False}.get(text.strip().lower())
    if value is None:
        raise ValueError(f"{text!r} is not true or false (nor 1 or 0, yes or no)")
    return value


def library_default(setting: str):
    """The library's default of a setting: :func:`skfric.presets.preset`'s keyword (its
    ``name`` for ``preset``), else the :class:`skfric.params.Numerics` field, else None."""
    from ..params import Numerics
    from ..presets import preset
    keywords = inspect.signature(preset).parameters
    name = "name" if setting == "preset" else setting
    if name in keywords:
        return keywords[name].default
    fields = {f.name: f.default for f in dataclasses.fields(Numerics)}
    return fields.get(setting)


def default_text(entry: SettingFlag) -> str:
    """``default 0.006``, or ``default: <what None means>``."""
    value = library_default(entry.setting)
    if value is None or value == ():
        return f"default: {entry.unset}"
    return f"default {value:g}" if isinstance(value, float) else f"default {value}"


def help_text(entry: SettingFlag) -> str:
    """The full help of a setting's flag, the same in ``run`` and ``sweep``."""
    return f"{entry.help} ({default_text(entry)}){entry.more}"


@cache
def table() -> tuple[SettingFlag, ...]:
    """Every setting's flag, in the order of the help (built on first use: it imports
    the laws and the presets)."""
    import laws

    from ..params import INTEGRATORS, RELAXATIONS, Numerics
    from ..presets import PRESETS, VE_OVER_VROD, preset, preset_law
    block, stages, stepping = GROUPS
    example = preset()  # the default case: what the unset numerics resolve to
    safety = Numerics().safety
    records_per_dx = example.geometry.dx / example.record_du
    return (
        SettingFlag("preset", block, str, "NAME", "named parameter set: material, law and "
                    "rod speed", more="; one of " + ", ".join(PRESETS), choices=PRESETS),
        SettingFlag("L", block, float, "L", "block length L along the push"),
        SettingFlag("W", block, float, "W", "block width W"),
        SettingFlag("H", block, float, "H", "block height H"),
        SettingFlag("dx", block, float, "DX", "cube side of the mesh"),
        SettingFlag("p_ext", block, float, "P", "top pressure P_ext/E"),
        SettingFlag("v_rod", block, float, "V", "rod speed V_rod", unset="the preset's"),
        SettingFlag("rod_side", block, float, "SIDE", "side of the square rod, a whole "
                    "number of --dx, centred on the face y = 0",
                    unset="0.1 H, the paper's"),
        SettingFlag("law", block, str, "SPEC", "friction law, NAME or NAME:key=value,..., "
                    "e.g. coulomb:mu_s=0.38,mu_k=0.1",
                    unset="the preset's velocity-weakening law, "
                          f"v_e = {VE_OVER_VROD:g} V_rod",
                    more=". A velocity-weakening spec keeps the preset's values for the "
                         "keys it leaves out (mu_s 0.38, mu_k 0.1, v_c "
                         + " or ".join(f"{preset_law(name).v_c:g} ({name})"
                                       for name in PRESETS)
                         + "). The other laws and their defaults: "
                         + "; ".join(line for line in laws.spec_help().splitlines()
                                     if not line.startswith("velocity-weakening:"))),
        SettingFlag("u_end", stages, float, "U", "final rod displacement U",
                    more="; a larger value extends a resumed run (or the finished cases of "
                         "a sweep run again) from the last checkpoint"),
        SettingFlag("stop_after_events", stages, int, "N", "stop before --u-end once N "
                    "stick-slip events are over", unset="run to --u-end"),
        SettingFlag("until_stationary", stages, int, "N", "stop before --u-end once the bulk "
                    "cycles are stationary (the last three bulk mu_M after the first within "
                    "0.5 %% and no trend, or the last four alternating) or N bulk events are "
                    "over (N >= 4)",
                    unset="no stationarity test"),
        # a list of instants belongs to one run: sweeping it would give each case one instant
        SettingFlag("snapshot_u", stages, float, "U", "rod displacements at which interface "
                    "snapshots are stored", more="; a list: spaces or commas", several=True,
                    swept=False),
        SettingFlag("snapshot_du", stages, float, "DU", "store an interface snapshot every "
                    "DU of U up to --u-end"),
        SettingFlag("record_du", stages, float, "DU", "U between two records of the time "
                    "series", unset=f"dx/{records_per_dx:g}"),
        SettingFlag("dt", stepping, float, "DT", "time step of the explicit integrator",
                    unset=f"{safety:g} x the stable step"),
        SettingFlag("integrator", stepping, str, "NAME", "time integrator, "
                    + " or ".join(INTEGRATORS), choices=INTEGRATORS,
                    more="; implicit: damping implicit, interface condensed, at --dt-factor "
                         "x the stable step; check its result by halving --dt-factor (docs: "
                         "Performance); adaptive: elasticity and damping implicit, the "
                         "interface solved every step, the step chosen by --tol"),
        SettingFlag("dt_factor", stepping, float, "F", "implicit step / explicit stable "
                    "step", more="; required with --integrator implicit"),
        SettingFlag("tol", stepping, float, "TOL", "error per step of --integrator "
                    "adaptive, a fraction of the displacement scale P_ext H / E"),
        SettingFlag("dt_max", stepping, float, "DT", "largest step of --integrator adaptive",
                    unset="the step that moves the rod dx/100"),
        SettingFlag("relax", stepping, str, "NAME", "how the block comes to rest under the "
                    "load before the push, " + ", ".join(RELAXATIONS), choices=RELAXATIONS,
                    more="; speed: friction on until every nodal speed is below "
                         f"{Numerics().relax_v_tol:g} V_rod (the state depends on the "
                         "integrator); static: the frictionless static equilibrium by a "
                         "direct solve, then friction on (the same start for every "
                         "integrator); ramp: friction on, the pressure ramped over "
                         "--relax-ramp-t and held for --relax-hold-t"),
        SettingFlag("relax_ramp_t", stepping, float, "T", "pressure ramp time of --relax "
                    "ramp"),
        SettingFlag("relax_hold_t", stepping, float, "T", "hold time at full pressure of "
                    "--relax ramp"),
        SettingFlag("half", stepping, boolean, "BOOL", "solve the half x <= W/2 of the "
                    "block (symmetric about x = W/2 with the rod centred) and report the "
                    "whole block's results; with --integrator adaptive only; W/(2 dx) whole",
                    more="; in skfric sweep a list of true/false", switch=True),
    )


def add_run_flags(parser) -> dict:
    """Add every setting as a flag of one value (a list for ``snapshot_u``) to
    ``parser``; return its argument groups by title (for the subcommand's other flags)."""
    groups = {title: parser.add_argument_group(title) for title in GROUPS}
    for entry in table():
        options = dict(dest=entry.setting, default=None, metavar=entry.metavar,
                       help=help_text(entry))
        if entry.switch:
            del options["metavar"]
            groups[entry.group].add_argument(entry.flag, action="store_true", **options)
        elif entry.several:
            groups[entry.group].add_argument(entry.flag, action=ListArg, kind=entry.kind,
                                             **options)
        else:
            groups[entry.group].add_argument(entry.flag, type=entry.kind,
                                             choices=entry.choices, **options)
    return groups


def add_sweep_flags(parser) -> dict:
    """Add every swept setting as a list flag to ``parser`` (law specs hold commas, so
    laws are separated by spaces only); return its argument groups by title."""
    groups = {title: parser.add_argument_group(title) for title in GROUPS}
    for entry in table():
        if entry.swept:
            # choices are checked when the cases are built: argparse would check them
            # before a comma-separated list is split
            groups[entry.group].add_argument(
                entry.flag, dest=entry.setting, action=ListArg, kind=entry.kind,
                commas=entry.setting != "law", default=None, metavar=entry.metavar,
                help=help_text(entry))
    return groups


def given(args, swept: bool = False) -> dict:
    """The settings given on the command line (setting -> value); those not given are
    left to the preset. ``swept``: only the settings ``skfric sweep`` offers."""
    return {e.setting: getattr(args, e.setting) for e in table()
            if (e.swept or not swept) and getattr(args, e.setting, None) is not None}

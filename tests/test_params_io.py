"""Parameters as JSON and the conventions of the Python API (numbers, law specs, replace)."""

import json

import numpy as np
import pytest

import laws
import skfric
from skfric import Geometry, Loading, Material, Numerics, SimulationParams
from skfric.presets import DEFAULT_U_END, PRESETS, default_params, preset


def _law_cases():
    """Every registered law with its defaults, per-node arrays, and named parameter sets."""
    cases = {name: laws.from_spec(name) for name in laws.spec_names()}
    cases["rate-state-per-node"] = laws.RateState(
        a=[0.01, 0.012, 0.011], b=[0.015, 0.016, 0.014], d_c=2e-5, evolution="slip",
        theta0=[0.5, 0.6, 0.7])
    cases["velocity-weakening-per-node"] = laws.VelocityWeakening(
        mu_s=np.array([0.38, 0.4]), mu_k=[0.1, 0.12], v_e=1e-6)
    cases["otsuki2013-v_e"] = laws.otsuki2013(v_e=5e-7)
    return cases


LAWS = _law_cases()


def _through_json(d):
    return json.loads(json.dumps(d))


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_round_trips_through_json(name):
    """to_dict/from_dict did not exist: a run's parameters could not be rebuilt from its
    summary.json (checkpoints pickled them instead)."""
    p = preset(name, snapshot_u=(1e-3, 2e-3), stop_after_events=2,
               numerics=Numerics(integrator="implicit", dt_factor=50))
    for d in (p.to_dict(), _through_json(p.to_dict())):
        q = SimulationParams.from_dict(d)
        assert q == p
        assert q.to_dict() == p.to_dict()


@pytest.mark.parametrize("key", sorted(LAWS))
def test_every_law_round_trips_through_json(key):
    """A law of each kind (per-node arrays and named sets included) must come back with
    the same parameters, through the params dict and through JSON."""
    p = preset(law=LAWS[key])
    d = _through_json(p.to_dict())
    q = SimulationParams.from_dict(d)
    assert q.to_dict() == p.to_dict()
    assert q == p  # laws compare by value
    assert type(q.law) is type(p.law)
    again = laws.from_dict(_through_json(LAWS[key].describe()))
    assert again.describe() == LAWS[key].describe()


def test_to_dict_keeps_the_summary_json_layout():
    """Old summary.json files must stay readable: the key layout is the old describe()'s,
    with fields added at the end."""
    d = preset().to_dict()
    assert list(d) == ["geometry", "material", "loading", "law", "numerics", "u_end",
                       "snapshot_u", "stop_after_events", "until_stationary"]
    assert d["geometry"] == {"L": 1.0, "W": 2.0, "H": 1.0, "dx": 0.1}
    assert d["law"]["name"] == "velocity-weakening"


def test_from_dict_fills_fields_missing_from_an_older_file():
    """A summary.json written before a field existed (here the integrator) still reads."""
    d = preset().to_dict()
    del d["numerics"]["integrator"], d["numerics"]["dt_factor"], d["stop_after_events"]
    del d["until_stationary"]
    assert SimulationParams.from_dict(d) == preset()


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(colour="red"), "'colour'; allowed: geometry"),
    (lambda d: d["geometry"].update(Lx=2.0), "'Lx' of geometry; allowed: L, W, H, dx"),
    (lambda d: d["law"].update(mu=0.3), "unknown parameter 'mu' for law 'velocity-weakening'"),
    (lambda d: d["law"].update(name="nope"), "unknown friction law 'nope'; allowed: "),
    (lambda d: d["loading"].update(p_ext=-1.0), "p_ext = -1.0 is outside the allowed range"),
])
def test_from_dict_errors_name_the_entry(edit, message):
    """A bad or foreign parameter file must fail with the entry's name, not a TypeError."""
    d = preset().to_dict()
    edit(d)
    with pytest.raises(ValueError, match=message):
        SimulationParams.from_dict(d)


# ------------------------------------------------------------------------ numpy numbers

def test_numpy_scalars_are_accepted_and_stored_as_python_numbers():
    """numpy ints and floats are numbers like Python's, and are stored as Python numbers so
    that to_dict() stays plain JSON."""
    p = preset(L=np.float64(1.0), W=np.int64(2), H=np.int32(1), dx=np.float64(0.1),
               p_ext=np.float64(0.006), v_rod=np.float64(2.83e-5), u_end=np.float64(0.01),
               snapshot_u=np.array([1e-3, 2e-3]), stop_after_events=np.int64(3),
               numerics=Numerics(safety=np.float64(0.8), relax_v_tol=np.int64(1),
                                 relax_t_max=np.float32(100.0), record_du=np.float64(1e-5)))
    assert p == preset(W=2.0, u_end=0.01, snapshot_u=(1e-3, 2e-3),
                       stop_after_events=3,
                       numerics=Numerics(safety=0.8, relax_v_tol=1.0, relax_t_max=100.0,
                                         record_du=1e-5))
    assert type(p.geometry.W) is float and type(p.stop_after_events) is int
    assert type(p.numerics.relax_v_tol) is float
    json.dumps(p.to_dict())  # would fail on numpy ints


@pytest.mark.parametrize("make", [
    lambda: Material(nu=np.float64(0.3), E=np.int64(2), eta1=np.float32(1.5)),
    lambda: Loading(p_ext=np.float64(0.004), v_rod=np.int64(1), rod_side=np.float64(0.1),
                    rod_x=np.int64(1), rod_z=np.float64(0.5)),
    lambda: Numerics(integrator="implicit", dt_factor=np.int64(50)),
    lambda: Numerics(dt=np.float64(1e-4)),
], ids=["material", "loading", "implicit", "dt"])
def test_every_part_takes_numpy_scalars(make):
    """Material, Loading and Numerics refused numpy numbers like the geometry did."""
    part = make()
    for value in vars(part).values():
        assert value is None or type(value) in (float, str, bool)


def test_laws_take_numpy_scalars_and_describe_to_json():
    """Guards the laws' checks (np.asarray, which already took numpy numbers): numpy
    numbers must keep working there, and describe() must turn them into plain JSON."""
    law = laws.VelocityWeakening(mu_s=np.float32(0.4), mu_k=np.int64(0), v_c=np.float64(1e-3))
    d = law.describe()
    assert d == {"name": "velocity-weakening", "mu_s": float(np.float32(0.4)), "mu_k": 0.0,
                 "v_c": 1e-3, "v_e": 0.0}
    json.dumps(d)
    json.dumps(laws.RateState(a=np.float64(0.02), theta0=np.int64(2)).describe())


@pytest.mark.parametrize("make, name", [
    (lambda: preset(W=True), "W"),
    (lambda: preset(stop_after_events=np.float64(3.0)), "stop_after_events"),
    (lambda: preset(stop_after_events=np.bool_(True)), "stop_after_events"),
    (lambda: Material(nu=np.bool_(False)), "nu"),
    (lambda: Numerics(safety="0.5"), "safety"),
    (lambda: Loading(rod_x="middle"), "rod_x"),
])
def test_non_numbers_are_still_refused(make, name):
    """Accepting numbers.Real must not let bools, strings or non-integer counts through
    (W=True and a string rod_x were accepted before)."""
    with pytest.raises(ValueError, match=rf"^{name} = .* allowed range"):
        make()


# ------------------------------------------------------------------------ law specs

def test_preset_takes_a_law_spec_with_the_runs_rod_speed():
    """preset(law=...) takes a law spec as well as a FrictionLaw instance or None."""
    assert preset(law="coulomb:mu_s=0.4").law == laws.Coulomb(mu_s=0.4)
    p = preset(law="velocity-weakening", v_rod=1e-5)
    # v_e from this run's v_rod, v_c the preset's: the same law as no spec
    assert p.law == laws.VelocityWeakening(v_c=4.81e-4, v_e=0.025 * 1e-5)
    assert p.law == preset(v_rod=1e-5).law
    with pytest.raises(ValueError, match="unknown friction law 'nope'"):
        preset(law="nope")


# ------------------------------------------------------------------------ replace

@pytest.mark.parametrize("changes, message", [
    ({"u_edn": 1.0}, r"unknown parameter 'u_edn'; allowed: geometry, .*u_end"),
    ({"geometry__Lx": 2.0}, r"unknown parameter 'Lx' of geometry in 'geometry__Lx'; "
                            r"allowed: L, W, H, dx"),
    ({"geom__L": 2.0}, r"unknown part 'geom' in 'geom__L'; allowed parts: geometry, "
                       r"material, loading, law, numerics"),
    ({"law__mu": 0.3}, r"unknown parameter 'mu' of law in 'law__mu'; allowed: mu_s, mu_k"),
])
def test_replace_with_a_misspelt_field_names_it(changes, message):
    """dataclasses.replace raised a TypeError that neither named the part nor listed the
    allowed fields."""
    with pytest.raises(ValueError, match=message):
        preset().replace(**changes)


def test_replace_reaches_into_every_part():
    """Guards nested replacement (each part, the law included, validated again) against
    the new checks of field names."""
    p = preset().replace(geometry__L=2.0, material__nu=0.3, loading__p_ext=0.004,
                         numerics__safety=0.5, law__mu_s=0.5, u_end=0.02)
    assert (p.geometry.L, p.material.nu, p.loading.p_ext, p.numerics.safety, p.law.mu_s,
            p.u_end) == (2.0, 0.3, 0.004, 0.5, 0.5, 0.02)
    with pytest.raises(ValueError, match="^mu_k "):
        preset().replace(law__mu_s=0.05)


# ------------------------------------------------------------------------ defaults

def test_default_params_is_the_cli_default_case():
    """default_params() and preset() stopped at u_end = 0.01, before the first bulk slip,
    while `skfric run` without flags goes to 0.032."""
    p = default_params()
    assert p == skfric.preset() == preset("iwashita2023-corrected", L=1, W=2, H=1, dx=0.1,
                                          p_ext=0.006, u_end=DEFAULT_U_END)
    assert DEFAULT_U_END == 0.032 and p.u_end == DEFAULT_U_END
    assert (p.geometry.L, p.geometry.W, p.geometry.H, p.geometry.dx, p.loading.p_ext) == \
        (1.0, 2.0, 1.0, 0.1, 0.006)

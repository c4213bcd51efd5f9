"""Every invalid parameter raises ValueError naming it and its allowed range."""

import pytest

import laws
import skfric
from skfric import Geometry, Loading, Material, Numerics, SimulationParams

from conftest import small_params

CASES = [
    (lambda: Material(nu=0.5), "nu"),
    (lambda: Material(nu=-1.0), "nu"),
    (lambda: Material(E=0.0), "E"),
    (lambda: Material(rho=-1.0), "rho"),
    (lambda: Material(eta1=-0.1), "eta1"),
    (lambda: Material(eta2=-0.1), "eta2"),
    (lambda: Geometry(H=0.0), "H"),
    (lambda: Geometry(L=-1.0), "L"),
    (lambda: Geometry(W=0.0), "W"),
    (lambda: Geometry(dx=0.0), "dx"),
    (lambda: Geometry(L=1.05, dx=0.1), "L / dx"),
    (lambda: Geometry(L=0.9, W=0.9, H=1.0, dx=0.3), "H / dx"),
    (lambda: Loading(p_ext=0.0), "p_ext"),
    (lambda: Loading(v_rod=-2e-5), "v_rod"),
    (lambda: SimulationParams(loading=Loading(p_ext=0.2)), "p_ext / E"),
    (lambda: SimulationParams(material=Material(E=0.05)), "p_ext / E"),
    (lambda: laws.VelocityWeakening(mu_s=0.1, mu_k=0.38), "mu_k"),
    (lambda: laws.VelocityWeakening(v_c=0.0), "v_c"),
    (lambda: laws.VelocityWeakening(v_c=1e-4, v_e=2e-4), "v_e"),
    (lambda: laws.Coulomb(mu_s=-0.1), "mu_s"),
    (lambda: laws.ConstantFriction(-1.0), "coefficient"),
    (lambda: small_params(rod_side=0.15, dx=0.1), "rod_side / dx"),
    (lambda: SimulationParams(geometry=Geometry(W=0.2, dx=0.1),
                              loading=Loading(rod_side=0.3)), "rod_x"),
    (lambda: SimulationParams(loading=Loading(rod_side=1.0)), "rod_z"),
    (lambda: Numerics(dt=0.0), "dt"),
    (lambda: Numerics(safety=1.5), "safety"),
    (lambda: SimulationParams(u_end=0.0), "u_end"),
    (lambda: SimulationParams(law="coulomb"), "law"),
    (lambda: skfric.preset("nope"), "preset"),
]


@pytest.mark.parametrize("make, name", CASES, ids=[c[1] + str(i) for i, c in enumerate(CASES)])
def test_invalid_value_names_parameter(make, name):
    with pytest.raises(ValueError, match="allowed range|must|not one of") as err:
        make()
    assert name in str(err.value)


def test_dt_above_stability_limit_is_refused():
    sim = skfric.Simulation(small_params())
    with pytest.raises(ValueError, match="dt = .* exceeds the stability limit"):
        skfric.Simulation(small_params(dt=1.01 * sim.dt_stable))


def test_presets_differ_by_the_author_correction():
    paper = skfric.preset("iwashita2023")
    corr = skfric.preset("iwashita2023-corrected")
    assert paper.material.eta1 == 2.0 and corr.material.eta1 == 1.41
    assert paper.loading.v_rod == 2e-5 and corr.loading.v_rod == 2.83e-5
    assert paper.law.v_c == 3.4e-4 and corr.law.v_c == 4.81e-4
    for p in (paper, corr):
        assert p.material.eta2 == p.material.eta1 and p.material.nu == 0.34
        assert p.law.v_e == pytest.approx(0.025 * p.loading.v_rod)
        assert (p.law.mu_s, p.law.mu_k) == (0.38, 0.1)


def test_params_are_frozen_and_to_dict_is_json():
    import dataclasses
    import json
    p = skfric.preset()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.geometry.L = 3.0
    text = json.dumps(p.to_dict())
    assert '"velocity-weakening"' in text
    q = p.replace(geometry__L=2.0, u_end=0.5)
    assert q.geometry.L == 2.0 and q.u_end == 0.5 and p.geometry.L == 1.0

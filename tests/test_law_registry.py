"""One registry of friction laws: user laws by name, in specs, descriptions and plug-ins."""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import laws
from laws import registry
from laws.amontons import _coulomb_kernel


@dataclasses.dataclass(frozen=True, eq=False)
class HalfCoulomb(laws.FrictionLaw):
    """A user law: Coulomb friction with mu_k = mu_s / 2 (reuses the built-in kernel)."""

    mu_s: float = 0.3

    name = "half-coulomb"
    param_names = ("mu_s", "mu_k")
    kernel = _coulomb_kernel

    def validate(self):
        laws.check_array("mu_s", self.mu_s, low=0.0)

    def kernel_params(self):
        return (self.mu_s, 0.5 * np.asarray(self.mu_s, dtype=float))

    def mu(self, v, state=None):
        v = np.abs(np.asarray(v, dtype=float))
        return np.where(v > 0, 0.5 * self.mu_s, self.mu_s) * np.ones_like(v)

    @property
    def mu_static(self):
        return self.mu_s


def soft_coulomb(mu_s: float = 0.2) -> laws.Coulomb:
    """A user factory: a named parameter set."""
    return laws.Coulomb(mu_s=mu_s, mu_k=0.5 * mu_s)


@pytest.fixture
def user_laws():
    """Register the user laws for one test and take them out again afterwards."""
    saved = dict(registry._LAWS)
    laws.register(HalfCoulomb)
    laws.register(soft_coulomb, name="soft")
    yield
    registry._LAWS.clear()
    registry._LAWS.update(saved)


def test_a_registered_user_law_works_in_specs_and_descriptions(user_laws):
    """laws.from_spec and the parameters' JSON knew only the built-in laws (two tables,
    neither open to users)."""
    assert "half-coulomb" in laws.spec_names() and "soft" in laws.spec_names()
    assert laws.spec_keys("half-coulomb") == {"mu_s": 0.3}
    assert "half-coulomb: mu_s=0.3" in laws.spec_help()
    law = laws.from_spec("Half_Coulomb:mu_s=0.4")
    assert law == HalfCoulomb(mu_s=0.4)
    assert laws.to_spec(law) == "half-coulomb:mu_s=0.4"
    per_node = HalfCoulomb(mu_s=[0.3, 0.4])
    assert laws.from_dict(json.loads(json.dumps(per_node.describe()))) == per_node
    assert laws.from_spec("soft:mu_s=0.3") == laws.Coulomb(0.3, 0.15)

    import skfric
    p = skfric.preset(law="half-coulomb", u_end=0.01)
    assert skfric.SimulationParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_register_refuses_a_taken_name_and_ignores_a_repeat(user_laws):
    """Two laws under one name would make a result file ambiguous."""
    laws.register(HalfCoulomb)  # the same object again: nothing happens
    laws.register(soft_coulomb, name="soft")
    with pytest.raises(ValueError, match="law name 'coulomb' is already registered for "
                                         "laws.amontons.Coulomb"):
        laws.register(soft_coulomb, name="coulomb")

    @dataclasses.dataclass(frozen=True, eq=False)
    class Impostor(HalfCoulomb):
        pass

    with pytest.raises(ValueError, match="'half-coulomb' is already registered"):
        laws.register(Impostor)


def test_a_reloaded_module_may_register_its_law_again(user_laws):
    """Reloading a module that registers its law (a notebook, importlib.reload) defines a
    new class object of the same name; refusing it would make the module unreloadable."""
    # The class statement run again in this module's name, as a reload does.
    scope = {"__name__": HalfCoulomb.__module__, "base": HalfCoulomb,
             "dataclasses": dataclasses}
    exec("@dataclasses.dataclass(frozen=True, eq=False)\n"
         "class HalfCoulomb(base):\n"
         "    pass\n", scope)
    again = scope["HalfCoulomb"]
    assert again is not HalfCoulomb and again.__qualname__ == HalfCoulomb.__qualname__
    laws.register(again)
    assert laws.registered()["half-coulomb"] is again


@pytest.mark.parametrize("obj, name, message", [
    (HalfCoulomb, "other", "differs from the class attribute name = 'half-coulomb'"),
    (soft_coulomb, "so:ft", "must be non-empty and contain none of"),
    (soft_coulomb, "", "must be non-empty"),
    (0.3, None, "must be a laws.FrictionLaw subclass or a function"),
    (dict, None, "must be a laws.FrictionLaw subclass or a function"),
])
def test_register_refuses_what_cannot_be_looked_up(user_laws, obj, name, message):
    """A name that a spec cannot spell, or a class under a name its descriptions do not
    carry, could never be found again."""
    with pytest.raises(ValueError, match=message):
        laws.register(obj, name=name)


def test_unknown_names_list_the_registered_ones():
    """The error of an unknown law must say what is allowed, in specs and descriptions."""
    with pytest.raises(ValueError, match="unknown friction law 'mylaw'; allowed: "
                                         "velocity-weakening, coulomb"):
        laws.from_dict({"name": "mylaw"})
    with pytest.raises(ValueError, match="must be a mapping with a 'name'"):
        laws.from_dict({"mu_s": 0.3})


# ---------------------------------------------------------------------- entry points

_MODULE = '''
import dataclasses

import numpy as np

import laws
from laws.amontons import _coulomb_kernel


@dataclasses.dataclass(frozen=True, eq=False)
class MyLaw(laws.FrictionLaw):
    """Constant friction coefficient, installed through an entry point."""

    coefficient: float = 0.3

    name = "mylaw"
    param_names = ("mu_s", "mu_k")
    kernel = _coulomb_kernel

    def validate(self):
        laws.check_array("coefficient", self.coefficient, low=0.0)

    def kernel_params(self):
        return (self.coefficient, self.coefficient)

    def mu(self, v, state=None):
        return np.full(np.shape(v), float(self.coefficient))

    @property
    def mu_static(self):
        return self.coefficient
'''


def _install_fake_distribution(root):
    """A package 'mypkg' and its dist-info with two entry points (one of them broken)."""
    (root / "mypkg").mkdir()
    (root / "mypkg" / "__init__.py").write_text("")
    (root / "mypkg" / "module.py").write_text(_MODULE)
    info = root / "mylaw_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mylaw-pkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[skfric.laws]\nmylaw = mypkg.module:MyLaw\nbroken = mypkg.missing:Nope\n")


def _env(root):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")]))
    return env


def test_an_installed_entry_point_law_is_found_by_name(tmp_path):
    """A law of another package was unknown in a process that had not imported it (a
    dask worker, the command line); the skfric.laws entry points make it known, and a
    broken entry point only warns."""
    _install_fake_distribution(tmp_path)
    script = textwrap.dedent("""
        import json, warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            import laws
            lazy = not laws.registry._entry_points_loaded
            names = laws.spec_names()
            law = laws.from_spec("mylaw:coefficient=0.25")
            again = laws.from_dict(law.describe())
        print(json.dumps({"lazy": lazy, "names": names, "type": type(law).__module__ + "." +
                          type(law).__name__, "same": again == law,
                          "warnings": [str(w.message) for w in caught]}))
    """)
    out = subprocess.run([sys.executable, "-c", script], env=_env(tmp_path), cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["lazy"]  # importing laws does not scan the installed packages
    assert "mylaw" in report["names"] and "broken" not in report["names"]
    assert report["type"] == "mypkg.module.MyLaw" and report["same"]
    assert len(report["warnings"]) == 1  # loaded once for the three look-ups
    assert "entry point 'broken' = 'mypkg.missing:Nope'" in report["warnings"][0]


def test_the_command_line_runs_an_entry_point_law(tmp_path):
    """`skfric run --law mylaw` must work for an installed user law, end to end."""
    _install_fake_distribution(tmp_path)
    out_dir = tmp_path / "run"
    cmd = [sys.executable, "-W", "ignore::RuntimeWarning", "-m", "skfric.cli", "run",
           "--law", "mylaw:coefficient=0.3", "--L", "0.2", "--W", "0.2", "--dx", "0.1",
           "--p-ext", "0.01", "--u-end", "2e-5", "--threads", "1", "--quiet",
           "--out", str(out_dir)]
    done = subprocess.run(cmd, env=_env(tmp_path), cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["params"]["law"] == {"name": "mylaw", "coefficient": 0.3}

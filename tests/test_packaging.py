"""Packaging: one version, the license, the extras, ``python -m skfric``, lazy imports."""

import importlib.metadata
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import skfric
from skfric.optional import require

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (a clean ``sys.modules``)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


def test_version_has_one_source():
    """Catches a version written twice (pyproject and the package) that drifted apart."""
    assert "version" not in PYPROJECT["project"]
    assert "version" in PYPROJECT["project"]["dynamic"]
    assert skfric.__version__ == importlib.metadata.version("skfric")


def test_version_is_read_without_importing_the_package():
    """Catches a ``__version__`` that setuptools can no longer read statically, so that a
    build would import skfric (and numba) in the isolated build environment."""
    pytest.importorskip("setuptools")
    out = _python(
        "import sys\n"
        "sys.modules['numba'] = None\n"
        "from setuptools.config.expand import read_attr\n"
        "print(read_attr('skfric.__version__', root_dir='.'))\n"
        "print(sorted(m for m in sys.modules if m.startswith('skfric')))\n")
    assert out.returncode == 0, out.stderr
    version, modules = out.stdout.split("\n")[:2]
    assert version == skfric.__version__
    assert modules == "[]"


def test_license_file_matches_the_declared_license():
    """Catches a LICENSE file missing from the distribution or naming another license."""
    assert PYPROJECT["project"]["license"] == "BSD-3-Clause"
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    assert "the skfric developers" in text
    meta = importlib.metadata.metadata("skfric")
    assert meta["License-Expression"] == "BSD-3-Clause"
    assert set(dict(u.split(", ", 1) for u in meta.get_all("Project-URL"))) == {
        "Homepage", "Documentation", "Source", "Issues"}


def test_heavy_packages_are_extras_and_the_test_extra_brings_them():
    """Catches pyvista or dask back in the core dependencies, and a ``[test]`` extra that
    leaves out a package the tests need."""
    core = " ".join(PYPROJECT["project"]["dependencies"])
    assert "pyvista" not in core and "dask" not in core
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert any(d.startswith("pyvista") for d in extras["viz"])
    assert any(d.startswith("dask[distributed]") for d in extras["sweep"])
    assert extras["all"] == ["skfric[viz,sweep]"]
    assert "skfric[all,docs]" in extras["test"]


def test_require_names_the_extra():
    """Catches a missing optional package that surfaces as a bare ModuleNotFoundError, with
    no hint of the extra that installs it."""
    with pytest.raises(ImportError, match=r"pip install 'skfric\[sweep\]'") as err:
        require("skfric_no_such_module.client", "sweep", "skfric.sweep")
    assert "'skfric_no_such_module'" in str(err.value)
    assert "skfric.sweep needs" in str(err.value)
    assert isinstance(err.value.__cause__, ModuleNotFoundError)
    assert require("json", "sweep", "a test").dumps([1]) == "[1]"


def test_analysis_does_not_load_the_3d_kernels():
    """Catches an eager import (in ``skfric/__init__.py`` or the analysis package) that makes
    the 1D theory compile the 3D stepping code, or load the command line that sits above
    it."""
    out = _python("import skfric.analysis, sys\n"
                  "print(' '.join(sorted(m for m in sys.modules if m.startswith('skfric'))))")
    assert out.returncode == 0, out.stderr
    loaded = set(out.stdout.split())
    assert "skfric.analysis" in loaded
    heavy = {"skfric.stepping", "skfric.simulation", "skfric.cli"}
    assert not loaded & heavy


def test_top_level_names_resolve_lazily():
    """Catches a lazy top-level name that no longer reaches its object, vanished from
    ``dir(skfric)`` or ``from skfric import *``, or a submodule no longer reachable as an
    attribute of the package."""
    from skfric.params import Geometry
    from skfric.simulation import Simulation

    assert skfric.Geometry is Geometry and skfric.Simulation is Simulation
    assert set(skfric.__all__) <= set(dir(skfric))
    namespace = {}
    exec("from skfric import *", namespace)
    assert set(skfric.__all__) <= set(namespace)
    with pytest.raises(AttributeError, match="no_such_name"):
        skfric.no_such_name  # noqa: B018
    # submodules stay reachable as attributes after a plain ``import skfric``
    assert skfric.presets.preset is skfric.preset


def test_python_m_skfric_help():
    """Catches a package that ``python -m skfric`` cannot run (no ``__main__``)."""
    out = subprocess.run([sys.executable, "-m", "skfric", "--help"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: skfric")
    for command in ("run", "sweep", "figures", "theory"):
        assert command in out.stdout


def test_python_m_skfric_version():
    """Catches ``--version`` missing or printing something other than the package's
    version."""
    out = subprocess.run([sys.executable, "-m", "skfric", "--version"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"skfric {skfric.__version__}"

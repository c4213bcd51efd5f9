"""The examples run (quick settings), so they cannot rot: each writes a non-trivial figure."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"examples_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _check_png(path: Path):
    """A real figure: a PNG of some size with more than a few colours in it."""
    import matplotlib.image

    assert path.is_file() and path.stat().st_size > 20_000
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 400
    colours = np.unique(img.reshape(-1, img.shape[-1]), axis=0)
    assert len(colours) > 50  # lines, text and antialiasing, not a blank canvas


def test_swap_laws(tmp_path):
    module = _load("swap_laws")
    info = module.main(out_dir=tmp_path, quick=True)
    _check_png(info["png"])
    runs = info["runs"]
    assert len(runs) >= 3
    ratio = {spec: result.series["ratio"] for spec, (_, result, _) in runs.items()}
    # the laws made a difference on the same block: final F_T/F_N differ between laws
    finals = sorted(r[-1] for r in ratio.values())
    assert np.min(np.diff(finals)) > 1e-3
    # the paper's law slips before U = 0.01 H; the example's block is test_block's H/4 block,
    # whose first peak is 0.26866 (bounded there by the time-step spread, 2e-3)
    law, result, _ = runs["velocity-weakening"]
    assert result.mu_m and result.mu_m[0] == pytest.approx(0.26866, rel=2e-3)
    # constant friction: Amontons, F_T/F_N saturates at mu (1 %: the block is still loading
    # its last nodes at U = 0.01 H)
    assert ratio["constant:coefficient=0.3"][-1] == pytest.approx(0.3, rel=0.01)


def test_custom_law(tmp_path):
    module = _load("custom_law")
    info = module.main(out_dir=tmp_path, quick=True)
    _check_png(info["png"])
    law, result = info["law"], info["result"]
    assert law.name == "exponential-weakening" and "skfric" not in type(law).__module__
    # the law ran in the core loop: stick-slip with mu_K < mu_M < mu_S
    assert result.mu_m and law.mu_k < result.mu_m[0] < law.mu_s
    # its kernel solves its own implicit balance: s + a mu(s) = w, mu = the law at s
    params = law.param_array(1)
    state = law.initial_state(1)
    for w, a in ((1e-3, 1e-3), (5e-4, 1e-3), (1e-3, 1.0), (0.5, 1e-2), (2e-4, 1e-3)):
        s, mu = law.slip(w, a, 1e-3, params, 0, state)
        if s > 0:
            assert s + a * mu == pytest.approx(w, rel=1e-13)
            assert mu == pytest.approx(float(law.mu(s)), rel=1e-12)
        else:
            assert w <= a * law.mu_s
